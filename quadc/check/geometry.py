"""Geometry the checks share: the terrain as boxes, the robot's collision shapes, distances.

The terrain is :meth:`quadc.terrain.Terrain.boxes` (the ONE terrain truth), seen as four
:class:`BoxSet` views (:class:`TerrainGeometry`):

- ``support``: what a loaded foot or a resting wheel stands on: the columns without the stones,
  the sand at its loaded surface. Each box carries a ``band``: how far above its top a loaded
  contact may still be resting — the sink on sand (a foot between the loaded and the unloaded
  surface), the stone size on a stones case (the planner sends feet to the floor; the laid
  stones, which it cannot know, may hold them up to that much higher).
- ``solid``: what nothing but a loaded contact may enter: the columns with the sand at its rim
  (unloaded), plus ``stones``, the laid stones.
- ``yielding``: ``solid`` as a shank meets it: the sand at its loaded surface. Sand gives way
  to a shank as far as to a foot: the end of a shank over a foot sunk into the sand sinks with
  it (the gaits plan shanks against the same surface).
- ``envelope``: ``solid`` without the stones but each stones case raised by its stone size, a
  set of few boxes that contains every stone: distances to it are lower bounds of distances to
  ``solid``, which makes it the broad phase.

Distances are signed (negative inside) and exact for points and spheres against boxes
(:meth:`BoxSet.signed_distance`); a query measures each sphere against the boxes within its
reach in x only (compiled loops, :mod:`quadc.check.kernels`), so the work grows with the number
of nearby (sphere, box) pairs, not their product. Robot links (:class:`RobotGeometry`) are
bounded by spheres for the broad phase, and measured exactly with coal, which ships with
Pinocchio, in the narrow phase.

Frames: ``rotation`` matrices map a shape's or box's own axes to the world (columns are its
axes); coal cylinders and capsules lie along their own z.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import coal
import numpy as np

from quadc.check import kernels
from quadc.exceptions import RobotModelError
from quadc.mission import Sand, Stones
from quadc.robot import Kinematics, Robot
from quadc.terrain import Box, Terrain

#: Largest amount [m] by which the spheres that bound a link may reach beyond it; smaller
#: means more spheres per link and a tighter broad phase.
COVER_SLACK = 0.01


@dataclass(frozen=True, eq=False)
class Spheres:
    """Spheres as the box queries take them, prepared once to be measured against several sets.

    Attributes:
        points: centres (M, 3), C-contiguous [m].
        radii: their radii (M,) [m].
    """

    points: np.ndarray
    radii: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, radii: np.ndarray | float) -> Spheres:
        """Spheres at ``points`` (M, 3) [m] with ``radii`` ((M,) or one for all) [m]."""
        points = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
        m = points.shape[0]
        radii = np.ascontiguousarray(np.broadcast_to(np.asarray(radii, dtype=float), (m,)))
        return cls(points, radii)


@dataclass(frozen=True, eq=False)
class BoxSet:
    """Boxes as arrays, for vectorised distance queries.

    Attributes:
        boxes: the terrain's boxes, as :class:`~quadc.terrain.Box`.
        center: box centres (B, 3) [m].
        rotation: box axes in the world (B, 3, 3).
        half: half sides (B, 3) [m].
        x_lo: smallest x of each box (B,) [m].
        x_hi: largest x of each box (B,) [m].
        band: height above the top a loaded contact may rest at (B,) [m] (see the module).
    """

    boxes: tuple[Box, ...]
    center: np.ndarray
    rotation: np.ndarray
    half: np.ndarray
    x_lo: np.ndarray
    x_hi: np.ndarray
    band: np.ndarray

    @classmethod
    def of(cls, boxes: Sequence[Box], band: Sequence[float] | None = None) -> BoxSet:
        """A set of boxes; ``band`` defaults to 0 for each."""
        boxes = tuple(boxes)
        n = len(boxes)
        center = np.array([b.center for b in boxes]).reshape(n, 3)
        rotation = np.array([b.rotation for b in boxes]).reshape(n, 3, 3)
        half = np.array([b.half_extents for b in boxes]).reshape(n, 3)
        reach_x = np.einsum("bj,bj->b", np.abs(rotation[:, 0, :]), half)
        return cls(
            boxes=boxes,
            center=center,
            rotation=rotation,
            half=half,
            x_lo=center[:, 0] - reach_x,
            x_hi=center[:, 0] + reach_x,
            band=np.zeros(n) if band is None else np.asarray(band, dtype=float),
        )

    def __len__(self) -> int:
        return len(self.boxes)

    @cached_property
    def _aligned(self) -> np.ndarray:
        return np.all(np.abs(self.rotation - np.eye(3)) == 0.0, axis=(1, 2))

    @cached_property
    def coal_objects(self) -> list[tuple[coal.Box, coal.Transform3s]]:
        """Each box as a coal shape and its placement in the world."""
        return [
            (coal.Box(*(2.0 * h)), coal.Transform3s(r, c))
            for c, r, h in zip(self.center, self.rotation, self.half, strict=True)
        ]

    @cached_property
    def sorted_boxes(self) -> tuple:
        """The boxes sorted by their smallest x, as :mod:`quadc.check.kernels` takes them."""
        order = np.argsort(self.x_lo, kind="stable")
        widest = float((self.x_hi - self.x_lo).max()) if len(self) else 0.0
        return (
            np.ascontiguousarray(self.center[order]),
            np.ascontiguousarray(self.rotation[order]),
            np.ascontiguousarray(self.half[order]),
            np.ascontiguousarray(self._aligned[order]),
            np.ascontiguousarray(self.x_lo[order]),
            np.ascontiguousarray(self.x_hi[order]),
            order.astype(np.int64),
            widest,
        )

    def signed_distance(
        self, points: np.ndarray | Spheres, radii: np.ndarray | float, reach: float
    ) -> np.ndarray:
        """Signed distance of spheres to the union of the boxes (M,) [m].

        Args:
            points: sphere centres (M, 3) [m], or :class:`Spheres` prepared once for several
                queries (``radii`` is then theirs and ignored).
            radii: sphere radii, (M,) or one for all [m].
            reach: distances up to this are exact [m]; beyond it the result may be ``inf``.

        Returns:
            The smallest signed distance over the boxes, negative when a sphere overlaps a box
            (by at least that much), ``inf`` when no box is within ``reach``.
        """
        return self.nearest(points, radii, reach)[0]

    def nearest(
        self, points: np.ndarray | Spheres, radii: np.ndarray | float, reach: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`signed_distance`, and the index of the nearest box (M,), -1 when none."""
        spheres = points if isinstance(points, Spheres) else Spheres.of(points, radii)
        m = spheres.radii.size
        if m == 0 or len(self) == 0:
            return np.full(m, np.inf), np.full(m, -1)
        return kernels.spheres_to_boxes(spheres.points, spheres.radii, reach, self.sorted_boxes)

    def near(
        self, points: np.ndarray | Spheres, radii: np.ndarray | float, cutoff: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every (sphere, box) pair closer than ``cutoff``.

        Returns:
            Indices of the spheres (P,) and of the boxes (P,).
        """
        spheres = points if isinstance(points, Spheres) else Spheres.of(points, radii)
        if spheres.radii.size == 0 or len(self) == 0:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        return kernels.spheres_near_boxes(spheres.points, spheres.radii, cutoff, self.sorted_boxes)


def _raised(box: Box, by: float) -> Box:
    """The box with its top raised by ``by`` [m] (an axis-aligned column)."""
    center = box.center + np.array([0.0, 0.0, by / 2])
    half = box.half_extents + np.array([0.0, 0.0, by / 2])
    return replace(box, center=center, half_extents=half)


@dataclass(frozen=True, eq=False)
class TerrainGeometry:
    """The terrain's boxes as the checks see them (see the module docstring).

    Attributes:
        support: where loaded feet and resting wheels stand, with their bands.
        solid: columns with the sand unloaded; what no link may enter (with ``stones``).
        yielding: ``solid`` with the sand at its loaded surface, for the shanks.
        stones: the laid stones.
        envelope: ``solid`` with each stones case raised to cover its stones.
        loose: which ``support`` boxes are stones cases' floors, covered by stones the planner
            cannot know (DESIGN §3).
    """

    support: BoxSet
    solid: BoxSet
    yielding: BoxSet
    stones: BoxSet
    envelope: BoxSet
    loose: np.ndarray  # (len(support),): the support box is a stones case's floor

    @classmethod
    def of(cls, terrain: Terrain) -> TerrainGeometry:
        """The views of one terrain."""
        support, bands, solid, envelope, loose = [], [], [], [], []
        stones, yielding = [], []
        for box in terrain.boxes():
            if box.kind == "stone":
                stones.append(box)
                continue
            seg = terrain.segments[box.segment] if box.segment >= 0 else None
            band = 0.0
            rim = box
            cover = box
            if box.kind == "sand" and isinstance(seg, Sand):
                band = seg.sink
                rim = cover = _raised(box, seg.sink)
            elif box.kind == "stones_case" and isinstance(seg, Stones):
                band = seg.stone_size
                cover = _raised(box, seg.stone_size)
            support.append(box)
            loose.append(box.kind == "stones_case")
            bands.append(band)
            solid.append(rim)
            yielding.append(box)
            envelope.append(cover)
        return cls(
            support=BoxSet.of(support, bands),
            solid=BoxSet.of(solid),
            yielding=BoxSet.of(yielding),
            stones=BoxSet.of(stones),
            envelope=BoxSet.of(envelope),
            loose=np.array(loose, dtype=bool),
        )

    def solid_distance(
        self, points: np.ndarray | Spheres, radii: np.ndarray | float, reach: float
    ) -> np.ndarray:
        """Signed distance of spheres to the solid terrain, stones included (M,) [m].

        Exact up to ``reach``; beyond it a value above ``reach`` (possibly ``inf``).
        """
        spheres = points if isinstance(points, Spheres) else Spheres.of(points, radii)
        columns = self.solid.signed_distance(spheres, radii, reach)
        stones = self.stones.signed_distance(spheres, radii, reach)
        return np.minimum(columns, stones)


# -- the robot's collision shapes ---------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Shape:
    """One collision geometry of the robot, placed in its link's frame.

    Attributes:
        index: index in ``robot.collision_model.geometryObjects``.
        link: the link (frame) it belongs to, e.g. ``LF_SHANK``.
        leg: ``LF``, ``RF``, ``LH``, ``RH``, or ``body`` for the base and the wheels.
        part: ``HIP``, ``THIGH``, ``SHANK``, ``FOOT``, ``WHEEL`` or ``base``.
        joint: the Pinocchio joint that moves it.
        geometry: the coal shape.
        rotation: the shape's axes in the link frame (3, 3).
        translation: the shape's origin in the link frame (3,) [m].
        kind: ``box``, ``cylinder``, ``capsule`` or ``sphere``.
        half: half extents along the shape's own axes of its bounding box (3,) [m].
        radius: radius of a cylinder, capsule or sphere [m] (0 for a box).
        half_length: half length of a cylinder or capsule along its z [m].
        cover: centres (K, 3) of spheres, in the shape's frame, whose union holds the shape.
        cover_radius: their radius [m]: at most :data:`COVER_SLACK` beyond the side of a
            cylinder or capsule, a little more past a cylinder's flat ends; boxes are held by
            the spheres through the corners of near-cubic cells.
        bound_radius: radius of one sphere about the shape's origin that holds it [m].
    """

    index: int
    link: str
    leg: str
    part: str
    joint: int
    geometry: object
    rotation: np.ndarray
    translation: np.ndarray
    kind: str
    half: np.ndarray
    radius: float
    half_length: float
    cover: np.ndarray
    cover_radius: float
    bound_radius: float


@dataclass(frozen=True)
class Placement:
    """Where a shape is for N samples.

    Attributes:
        rotation: the shape's axes in the world (N, 3, 3).
        origin: the shape's origin in the world (N, 3) [m].
    """

    rotation: np.ndarray
    origin: np.ndarray

    def rows(self, rows: np.ndarray | slice) -> Placement:
        """The placements of some samples."""
        return Placement(self.rotation[rows], self.origin[rows])


def _cover(
    kind: str, half: np.ndarray, radius: float, half_length: float
) -> tuple[np.ndarray, float]:
    """Spheres that hold a shape: along the axis of a cylinder or capsule, on a grid for a box."""
    if kind == "sphere":
        return np.zeros((1, 3)), radius
    big = radius + COVER_SLACK
    reach = math.sqrt(big * big - radius * radius)  # half the axial length one sphere holds
    if kind == "cylinder":
        # K equal cells along the axis, a sphere through each cell's rims: R² = r² + (h/K)².
        # It reaches R - h/K past the flat ends and R - r past the side.
        count = max(1, math.ceil(half_length / reach - 1e-9))
        cell = half_length / count
        centres = np.zeros((count, 3))
        centres[:, 2] = np.linspace(-half_length + cell, half_length - cell, count)
        return centres, math.sqrt(radius * radius + cell * cell)
    if kind == "capsule":
        # Spheres on the axis from end to end at spacing s hold it when R² ≥ r² + (s/2)².
        count = max(2, math.ceil(half_length / reach - 1e-9) + 1)
        step = 2.0 * half_length / (count - 1)
        centres = np.zeros((count, 3))
        centres[:, 2] = np.linspace(-half_length, half_length, count)
        return centres, math.sqrt(radius * radius + (step / 2) ** 2)
    # A box: a grid of near-cubic cells, each held by the sphere through its corners.
    side = 2.0 * half
    cell_side = float(side.min())
    counts = [max(1, math.ceil(s / cell_side - 1e-9)) for s in side]
    axes = [np.linspace(-h + h / c, h - h / c, c) for h, c in zip(half, counts, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    cell_half = half / np.array(counts)
    return grid, float(np.linalg.norm(cell_half))


class RobotGeometry:
    """The robot's collision shapes, their world placements and the pairs to check.

    Args:
        robot: the robot; its ``collision_model`` holds the shapes.

    Raises:
        RobotModelError: a collision geometry is of a kind the checker cannot bound (meshes).
    """

    def __init__(self, robot: Robot) -> None:
        model = robot.model
        shapes = []
        for i, obj in enumerate(robot.collision_model.geometryObjects):
            frame = model.frames[obj.parentFrame]
            link = frame.name
            geometry = obj.geometry
            kind = type(geometry).__name__.lower()
            # obj.placement is relative to the parent joint; kin gives the link frames.
            in_link = frame.placement.inverse() * obj.placement
            if kind == "box":
                half = np.array(geometry.halfSide, dtype=float)
                radius = half_length = 0.0
            elif kind in ("cylinder", "capsule"):
                radius = float(geometry.radius)
                half_length = float(geometry.halfLength)
                half = np.array(
                    [radius, radius, half_length + (radius if kind == "capsule" else 0)]
                )
            elif kind == "sphere":
                radius = float(geometry.radius)
                half_length = 0.0
                half = np.full(3, radius)
            else:
                raise RobotModelError(
                    robot.urdf_path,
                    f"collision geometry of {link} is a {type(geometry).__name__}; the checker "
                    "handles boxes, cylinders, capsules and spheres",
                )
            part = "base" if link == "base" else link.split("_", 1)[1]
            leg = "body" if part in ("base", "WHEEL") else link.split("_", 1)[0]
            cover, cover_radius = _cover(kind, half, radius, half_length)
            bound = float(np.linalg.norm(cover, axis=1).max()) + cover_radius
            shapes.append(
                Shape(
                    index=i,
                    link=link,
                    leg=leg,
                    part=part,
                    joint=int(obj.parentJoint),
                    geometry=geometry,
                    rotation=np.array(in_link.rotation),
                    translation=np.array(in_link.translation),
                    kind=kind,
                    half=half,
                    radius=radius,
                    half_length=half_length,
                    cover=cover,
                    cover_radius=cover_radius,
                    bound_radius=bound,
                )
            )
        self.shapes: tuple[Shape, ...] = tuple(shapes)
        parents = list(model.parents)

        def adjacent(a: Shape, b: Shape) -> bool:
            return a.joint == b.joint or parents[a.joint] == b.joint or parents[b.joint] == a.joint

        # Self-collision pairs (DESIGN §6: leg against leg, and against the body): every two
        # shapes on bodies that are neither the same nor parent and child.
        self.self_pairs = np.array(
            [
                (i, j)
                for i, a in enumerate(shapes)
                for j, b in enumerate(shapes)
                if i < j and not adjacent(a, b)
            ],
            dtype=int,
        ).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.shapes)

    def indices(self, *parts: str) -> np.ndarray:
        """Indices of the shapes of the given parts (``HIP``, ``base`` ...)."""
        return np.array([i for i, s in enumerate(self.shapes) if s.part in parts], dtype=int)

    def poses(self, kin: Kinematics, which: Iterable[int] | None = None) -> list[Placement]:
        """World placements of every shape, in :attr:`shapes` order (or of the shapes
        ``which``, in that order)."""
        out = []
        for s in self.shapes if which is None else [self.shapes[g] for g in which]:
            r_link, p_link = kin.rotations[s.link], kin.positions[s.link]
            same = bool(np.array_equal(s.rotation, np.eye(3)))
            rotation = r_link if same else np.einsum("nij,jk->nik", r_link, s.rotation)
            origin = (
                p_link
                if not s.translation.any()
                else p_link + np.einsum("nij,j->ni", r_link, s.translation)
            )
            out.append(Placement(rotation, origin))
        return out

    def spheres(self, g: int, where: Placement) -> np.ndarray:
        """World centres (n, K, 3) of shape g's bounding spheres (radius ``cover_radius``)."""
        cover = self.shapes[g].cover
        out = np.repeat(where.origin[:, None, :], cover.shape[0], axis=1)
        for axis in range(3):
            if cover[:, axis].any():
                out += cover[None, :, axis, None] * where.rotation[:, None, :, axis]
        return out

    def half_extent(self, g: int, rotation: np.ndarray) -> np.ndarray:
        """Half extents (n, 3) of shape g's axis-aligned bounding box, for its axes (n, 3, 3)."""
        s = self.shapes[g]
        if s.kind == "sphere":
            return np.full((rotation.shape[0], 3), s.radius)
        if s.kind == "capsule":
            return s.half_length * np.abs(rotation[:, :, 2]) + s.radius
        if s.kind == "cylinder":
            # A disc of radius r with unit normal a spans r·sqrt(1 - a_i²) along axis i.
            axis = rotation[:, :, 2]
            across = np.sqrt(np.maximum(1.0 - axis * axis, 0.0))  # rounding below 0
            return s.half_length * np.abs(axis) + s.radius * across
        return np.abs(rotation) @ s.half


__all__ = [
    "COVER_SLACK",
    "BoxSet",
    "Placement",
    "RobotGeometry",
    "Shape",
    "Spheres",
    "TerrainGeometry",
]
