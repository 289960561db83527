"""The course as surfaces: the ONE terrain truth of quadc (DESIGN §1, §3).

:class:`Terrain` lays a mission's segments end to end from x = 0, each starting at the level
where the previous one ended (ground level at the start is z = 0), and answers every question
that the planner, the checker, the simulator and the plots ask about the ground. The course is
2.5-D: its surface depends on x only, except for the stones, whose true layout
(:meth:`Terrain.laid_height`, :attr:`Terrain.stones`) only the checker and the simulator may
look at; the planner sees the stones case as its worst case (:meth:`Terrain.top`).

Internally the profile is a sorted list of pieces, each linear in x (a flat, a tread, a
slope, a hole bottom, a case wall ...). All queries are vectorised over numpy arrays of x [m]
and take the value of the piece that starts at or before x: at a vertical edge, ``height``,
``level``, ``kind`` and ``segment_at`` give the surface to the right of it (+x side), while
``top`` gives the higher of the two sides, since a swing foot must clear both.

Geometry beyond DESIGN §3, decided here:

- A sand case has walls :data:`CASE_WALL` thick inside its length, whose rim z0 + height is
  the surface there; the sand between them is the loaded surface z0 + height − sink. A
  stones case is a block of the floor height (the stones lie on it; no wall stands above the
  floor).
- A gap's hole bottom lies :data:`HOLE_DEPTH` below the level, the "at least 1 m deep" hole.
- The course is :data:`TERRAIN_WIDTH` wide across y, centred on y = 0, for the collision
  boxes; the surface functions ignore y.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from quadc.jit import njit
from quadc.mission import Doorsill, Flat, Gap, Sand, Segment, Slope, Stairs, Stones

if TYPE_CHECKING:
    from quadc.mission import Mission

#: Depth of a gap's hole below the level around it [m] (DESIGN §3: at least 1 m).
HOLE_DEPTH = 1.0
#: Width of the course across y, centred on y = 0 [m]: four times the robot's 0.72 m length
#: class of footprint, so that a robot that drifts sideways still finds the ground.
TERRAIN_WIDTH = 3.0
#: Length of the ground boxes before the start and after the end (or the goal) [m].
GROUND_MARGIN = 3.0
#: Thickness of a sand case's walls along x [m] (18 mm plywood, like the paper's wooden
#: cases, §V-B); thinner when the case is shorter than four walls.
CASE_WALL = 0.018
#: Stones are laid over |y| ≤ this [m]: the robot's 0.4 m width and its sprawled feet.
STONE_FIELD_HALF_WIDTH = 0.5
#: Grid pitch of the stones, as a multiple of stone_size [-]; with the jitter below, the
#: stones neither overlap each other nor cross the case's ends (a stone's half diagonal is
#: at most 0.71 stone_size).
STONE_PITCH = 1.6
#: Largest displacement of a stone from its grid point, as a fraction of the pitch [-].
STONE_JITTER = 0.05
#: Chance that a grid point holds a stone [-] (which points stay empty is drawn from the seed).
#: 1: the case is filled, as the paper's is (Fig. 19); two seeds still lay different fields,
#: every stone's place, size, height (2-4 cm for 4 cm stones) and yaw drawn anew. Sparser
#: fields are harsher than the paper's: a wheel drops into a hole while its diagonal partner
#: stands on a stone, and four rigid wheels 0.12 m apart then rock the resting body by up to
#: 18° (seen in MuJoCo at 0.7).
STONE_DENSITY = 1.0
#: Collision boxes reach this far below the lowest surface of the course [m].
FLOOR_MARGIN = 0.1

_EPS = 1e-12
#: How far the terrain's top polyline (:attr:`Terrain.top_profile`) reaches beyond the course's
#: ends [m].
PROFILE_REACH = 10.0


@dataclass(frozen=True)
class Edge:
    """A vertical discontinuity of the support surface.

    Attributes:
        x: position along the course [m].
        z_low: the lower side's surface height [m].
        z_high: the higher side's surface height [m].
        direction: ``up`` when the surface rises in +x, else ``down``.
        segment: index of the segment the edge belongs to (risers and front faces to the
            segment that starts there, back faces to the one that ends there).
    """

    x: float
    z_low: float
    z_high: float
    direction: str
    segment: int

    @property
    def height(self) -> float:
        """Height of the face [m]."""
        return self.z_high - self.z_low


@dataclass(frozen=True, eq=False)
class Box:
    """A solid box of the course, for collision checks and the MuJoCo scene.

    Attributes:
        center: centre in the world frame (3,) [m].
        half_extents: half sides along the box's own axes (3,) [m].
        rotation: box axes in the world frame (3, 3) (columns are the box's x, y, z).
        kind: ``ground``, ``flat``, ``doorsill``, ``tread``, ``slope``, ``slope_fill``,
            ``hole``, ``case_wall``, ``sand``, ``stones_case`` or ``stone``.
        segment: index of its segment, -1 for the ground before and after the course.
    """

    center: np.ndarray
    half_extents: np.ndarray
    rotation: np.ndarray
    kind: str
    segment: int

    def __post_init__(self) -> None:
        for name in ("center", "half_extents", "rotation"):
            array = np.array(getattr(self, name), dtype=float)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @property
    def top(self) -> float:
        """Highest z of the box [m]."""
        return float(self.center[2] + np.abs(self.rotation[2]) @ self.half_extents)


class Foothold(NamedTuple):
    """An interval of x where a foot centre may be placed.

    Attributes:
        x0: start [m] (``-inf`` for the ground before the course).
        x1: end [m] (``inf`` for the ground after it).
        kind: the segment type, or ``ground``.
        segment: segment index, -1 for the ground.
    """

    x0: float
    x1: float
    kind: str
    segment: int


@dataclass(frozen=True)
class PlacedSegment:
    """A segment where the course lays it.

    Attributes:
        segment: the mission's segment.
        x0: start along x [m].
        x1: end along x [m].
        z0: level before it [m].
        z1: level after it [m].
    """

    segment: Segment
    x0: float
    x1: float
    z0: float
    z1: float


@dataclass(frozen=True, eq=False)
class _StoneField:
    """The stones of one case on their jittered grid (nx, ny), for fast point queries."""

    segment: int
    x0: float
    x1: float
    floor: float
    px: float
    py: float
    cx: np.ndarray
    cy: np.ndarray
    half: np.ndarray  # (nx, ny, 3)
    cos: np.ndarray
    sin: np.ndarray
    present: np.ndarray  # (nx, ny) bool: the grid point holds a stone

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.cx.shape[0]), int(self.cx.shape[1]))


def _lay_stones(placed: PlacedSegment, seg: Stones) -> _StoneField:
    """Lay a stones case's stones from its seed, deterministically.

    ``numpy.random.default_rng(seed)`` draws one (nx·ny, 7) array of uniforms, row by row
    along x then y: jitter x, jitter y, side x, side y, height, yaw, presence. numpy promises
    the same stream for the same seed and numpy version.
    """
    size = seg.stone_size
    pitch = STONE_PITCH * size
    nx = int(seg.length // pitch)
    ny = int(2 * STONE_FIELD_HALF_WIDTH // pitch)
    px = seg.length / nx if nx else seg.length
    py = 2 * STONE_FIELD_HALF_WIDTH / ny if ny else 2 * STONE_FIELD_HALF_WIDTH
    u = np.random.default_rng(seg.seed).random((nx * ny, 7)).reshape(nx, ny, 7)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    jitter = STONE_JITTER * pitch
    cx = placed.x0 + (i + 0.5) * px + (2 * u[..., 0] - 1) * jitter
    cy = -STONE_FIELD_HALF_WIDTH + (j + 0.5) * py + (2 * u[..., 1] - 1) * jitter
    half = 0.5 * size * (0.5 + 0.5 * u[..., 2:5])
    yaw = math.pi * u[..., 5]
    return _StoneField(
        segment=seg.index,
        x0=placed.x0,
        x1=placed.x1,
        floor=placed.z0 + seg.height,
        px=px,
        py=py,
        cx=cx,
        cy=cy,
        half=half,
        cos=np.cos(yaw),
        sin=np.sin(yaw),
        present=u[..., 6] < STONE_DENSITY,
    )


@njit(cache=True)
def _find(x0: np.ndarray, v: float, right: bool) -> int:
    """``np.searchsorted(x0, v, side) - 1`` clamped to the pieces: the piece holding v."""
    lo, hi = 0, x0.size
    while lo < hi:
        mid = (lo + hi) // 2
        if x0[mid] < v or (right and x0[mid] == v):
            lo = mid + 1
        else:
            hi = mid
    return min(max(lo - 1, 0), x0.size - 1)


@njit(cache=True, error_model="numpy")
def _lookup(
    x: np.ndarray, a: np.ndarray, b: np.ndarray, x0: np.ndarray, x1: np.ndarray, right: bool
) -> np.ndarray:
    """:func:`_interpolate` at the piece holding each x (the one starting at x when ``right``,
    the one ending there otherwise); NaN at NaN."""
    out = np.empty(x.size)
    for k in range(x.size):
        if math.isnan(x[k]):
            out[k] = math.nan
            continue
        i = _find(x0, x[k], right)
        u = (x[k] - x0[i]) / (x1[i] - x0[i]) if a[i] != b[i] else 0.0
        out[k] = a[i] * (1.0 - u) + b[i] * u
    return out


@njit(cache=True, error_model="numpy")  # x / 0 is inf, as in NumPy
def _interpolate(
    idx: np.ndarray, x: np.ndarray, a: np.ndarray, b: np.ndarray, x0: np.ndarray, x1: np.ndarray
) -> np.ndarray:
    """Piece ``idx[k]``'s value at ``x[k]``: from ``a`` at its ``x0`` to ``b`` at its ``x1``,
    linear (a level piece exactly ``a``); NaN at NaN. Compiled: the planner asks for a few
    points at a time, thousands of times."""
    out = np.empty(x.size)
    for k in range(x.size):
        i = idx[k]
        if math.isnan(x[k]):
            out[k] = math.nan
            continue
        u = (x[k] - x0[i]) / (x1[i] - x0[i]) if a[i] != b[i] else 0.0
        out[k] = a[i] * (1.0 - u) + b[i] * u
    return out


def _out(values: np.ndarray) -> np.ndarray:
    """Arrays as they are; a 0-d result as a numpy scalar."""
    return values[()] if isinstance(values, np.ndarray) else values


class Terrain:
    """The course built from a mission's segments.

    Args:
        segments: the segments, in course order, laid end to end from x = 0.
        start_x: body centre x at the start [m].
        goal_x: body centre x at the goal [m]; default: the end of the last segment.

    Attributes:
        segments: the segments.
        placed: each segment with its x span and levels.
        start_x: body centre x at the start [m].
        end_x: x at the end of the last segment [m].
        goal_x: body centre x at the goal [m].
    """

    def __init__(
        self, segments: Sequence[Segment], *, start_x: float = 0.0, goal_x: float | None = None
    ) -> None:
        if not segments:
            raise ValueError("a terrain needs at least one segment")
        self.segments: tuple[Segment, ...] = tuple(segments)
        placed = []
        x = z = 0.0
        for seg in self.segments:
            x1 = x + seg.extent  # the running sum of quadc.mission, bit for bit
            z1 = z + seg.level_change
            placed.append(PlacedSegment(seg, x, x1, z, z1))
            x, z = x1, z1
        self.placed: tuple[PlacedSegment, ...] = tuple(placed)
        self.start_x = float(start_x)
        self.end_x = x
        self.goal_x = float(goal_x) if goal_x is not None else x
        self._build_pieces()

    @classmethod
    def from_mission(cls, mission: Mission) -> Terrain:
        """The terrain of a validated mission."""
        return cls(mission.terrain, start_x=mission.start.x, goal_x=mission.goal_x)

    # -- the piecewise-linear profile -----------------------------------------------------
    def _build_pieces(self) -> None:
        # Each row: x0, x1, segment, kind, part, then the support height, the top and the
        # level at x0, and their common change over the piece (only slopes have one).
        rows: list[tuple[float, float, int, str, str, float, float, float, float]] = []

        def add(
            x0: float,
            x1: float,
            seg: int,
            part: str,
            h: float,
            t: float,
            lvl: float,
            rise: float = 0.0,
        ) -> None:
            kind = "ground" if seg < 0 else self.segments[seg].type
            rows.append((x0, x1, seg, kind, part, h, t, lvl, rise))

        add(-math.inf, 0.0, -1, "ground", 0.0, 0.0, 0.0)
        for p in self.placed:
            s, i, x0, x1, z0 = p.segment, p.segment.index, p.x0, p.x1, p.z0
            if isinstance(s, Flat):
                add(x0, x1, i, "flat", z0, z0, z0)
            elif isinstance(s, Doorsill):
                add(x0, x1, i, "doorsill", z0 + s.height, z0 + s.height, z0)
            elif isinstance(s, Stairs):
                for k in range(s.steps):
                    a = x0 + k * s.run
                    b = x1 if k == s.steps - 1 else x0 + (k + 1) * s.run
                    tread = z0 + (k + 1) * s.rise
                    add(a, b, i, "tread", tread, tread, tread)
            elif isinstance(s, Slope):
                add(x0, x1, i, "slope", z0, z0, z0, s.rise)
            elif isinstance(s, Gap):
                add(x0, x1, i, "hole", z0 - HOLE_DEPTH, z0 - HOLE_DEPTH, z0)
            elif isinstance(s, Sand):
                wall = min(CASE_WALL, s.length / 4)
                rim = z0 + s.height
                add(x0, x0 + wall, i, "case_wall", rim, rim, z0)
                add(x0 + wall, x1 - wall, i, "sand", rim - s.sink, rim, z0)
                add(x1 - wall, x1, i, "case_wall", rim, rim, z0)
            elif isinstance(s, Stones):
                floor = z0 + s.height
                add(x0, x1, i, "stones_case", floor, floor + s.stone_size, z0)
            else:  # pragma: no cover - every segment class is handled above
                raise TypeError(f"no geometry for {type(s).__name__}")
        z_end = self.placed[-1].z1
        add(self.end_x, math.inf, -1, "ground", z_end, z_end, z_end)

        cols = list(zip(*rows, strict=True))
        self._x0 = np.array(cols[0], dtype=float)
        self._x1 = np.array(cols[1], dtype=float)
        self._seg = np.array(cols[2], dtype=int)
        self._kind = np.array(cols[3], dtype=str)
        self._part = tuple(cols[4])
        # Values at both ends of each piece, interpolated so that the ends are exact.
        rise = np.array(cols[8], dtype=float)
        self._h = np.array(cols[5], dtype=float), np.array(cols[5], dtype=float) + rise
        self._t = np.array(cols[6], dtype=float), np.array(cols[6], dtype=float) + rise
        self._l = np.array(cols[7], dtype=float), np.array(cols[7], dtype=float) + rise
        with np.errstate(invalid="ignore"):
            self._grad = np.where(rise != 0.0, rise / (self._x1 - self._x0), 0.0)

    def _index(self, x: np.ndarray, side: str = "right") -> np.ndarray:
        idx = np.searchsorted(self._x0, x, side=side) - 1  # type: ignore[call-overload]
        return np.minimum(np.maximum(idx, 0), self._x0.size - 1)

    def _linear(
        self, idx: np.ndarray, x: np.ndarray, ends: tuple[np.ndarray, np.ndarray]
    ) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        flat = _interpolate(
            np.ascontiguousarray(idx, dtype=np.int64).ravel(),
            np.ascontiguousarray(x).ravel(),
            ends[0],
            ends[1],
            self._x0,
            self._x1,
        )
        return flat.reshape(x.shape)

    def _at(
        self, x: np.ndarray, ends: tuple[np.ndarray, np.ndarray], side: str = "right"
    ) -> np.ndarray:
        """``_linear(_index(x, side), x, ends)`` in one compiled pass."""
        x = np.asarray(x, dtype=float)
        flat = _lookup(np.ascontiguousarray(x).ravel(), *ends, self._x0, self._x1, side == "right")
        return flat.reshape(x.shape)

    def _categorical_index(self, x: np.typing.ArrayLike) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if np.isnan(x).any():
            raise ValueError("x must not be NaN: there is no segment at NaN")
        return self._index(x)

    # -- surface queries ------------------------------------------------------------------
    def height(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Support surface for a foot at x [m]: where a loaded foot's lowest point rests.

        Flat, doorsill, stairs and slope: the geometric surface; sand: the loaded surface
        z0 + height − sink (the case walls: their rim); stones: the case floor z0 + height;
        a gap: the hole bottom, :data:`HOLE_DEPTH` below the level.

        Args:
            x: positions along the course [m], any shape.

        Returns:
            Heights [m], the shape of ``x``.
        """
        x = np.asarray(x, dtype=float)
        return _out(self._at(x, self._h))

    def top(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Highest terrain at x that a swinging foot must clear [m].

        Sand: its unloaded rim z0 + height; stones: the floor plus stone_size (the worst
        case, since the layout is unknown to the robot); else the support surface. At an
        edge, the higher side.
        """
        x = np.asarray(x, dtype=float)
        right = self._at(x, self._t, "right")
        left = self._at(x, self._t, "left")
        return _out(np.maximum(right, left))

    def level(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Nominal level of the course at x [m]: the surface with the obstacles removed.

        Stairs treads and slopes are the level; a doorsill, a gap and a sand or stones case
        stand on (or sink into) the level they start at.
        """
        x = np.asarray(x, dtype=float)
        return _out(self._at(x, self._l))

    def slope_angle(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Inclination of the support surface at x [rad], positive uphill in +x."""
        x = np.asarray(x, dtype=float)
        angle = np.arctan(self._grad[self._index(x)])
        return _out(np.where(np.isnan(x), np.nan, angle))

    def slope_pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """Where each piece of the profile starts (P,) [m] and its gradient dz/dx (P,):
        :meth:`slope_angle` at x is the arctangent of the gradient of the last piece starting
        at or before x."""
        return self._x0.copy(), self._grad.copy()

    def kind(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Segment type at x (``ground`` before x = 0 and from the end on), as strings.

        Raises:
            ValueError: some x is NaN (the numeric queries return NaN there instead).
        """
        return _out(self._kind[self._categorical_index(x)])

    def segment_at(self, x: np.typing.ArrayLike) -> np.ndarray:
        """Index of the segment at x, -1 on the ground before and after the course.

        Raises:
            ValueError: some x is NaN.
        """
        return _out(self._seg[self._categorical_index(x)])

    def kind_in(self, x: np.typing.ArrayLike, kinds: tuple[str, ...]) -> np.ndarray:
        """``np.isin(kind(x), kinds)``, decided once per piece of the profile.

        Raises:
            ValueError: some x is NaN.
        """
        return _out(np.isin(self._kind, kinds)[self._categorical_index(x)])

    @cached_property
    def piece_table(
        self,
    ) -> tuple[
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
        np.ndarray,
    ]:
        """The profile's pieces as compiled kernels take them: where each starts and ends
        (P,) [m], :meth:`top` and :meth:`height` at both ends (P,) [m], and whether it is
        stones and sand (P,). :meth:`top` at x is the larger of the pieces holding x from the
        right and from the left (:func:`_find`), the rest the one from the right."""
        return (
            self._x0,
            self._x1,
            *self._t,
            *self._h,
            np.isin(self._kind, ("stones",)),
            np.isin(self._kind, ("sand",)),
        )

    @cached_property
    def top_profile(self) -> np.ndarray:
        """The terrain's top (:meth:`top`) as a polyline of (x, z) vertices (P, 2) [m]: along
        each piece of the profile, vertical at every edge, level for :data:`PROFILE_REACH`
        before the course and after its end."""
        x0 = np.clip(self._x0, -PROFILE_REACH, self.end_x + PROFILE_REACH)
        x1 = np.clip(self._x1, -PROFILE_REACH, self.end_x + PROFILE_REACH)
        return np.stack(
            [np.column_stack([x0, x1]).ravel(), np.column_stack(self._t).ravel()], axis=1
        )

    def is_hole(self, x: np.typing.ArrayLike) -> np.ndarray:
        """True where there is no surface to stand on (inside a gap, [x0, x0 + width))."""
        return self.kind_in(x, ("gap",))

    def laid_height(self, x: np.typing.ArrayLike, y: np.typing.ArrayLike) -> np.ndarray:
        """True surface at (x, y) [m], with the stones laid from their seed.

        For the checker and the simulator only: the planner must not depend on the layout.
        Everywhere but on a stones case this is :meth:`height`.

        Args:
            x: positions along the course [m].
            y: lateral positions [m], broadcast against ``x``.
        """
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        x, y = xb.ravel(), yb.ravel()
        z = np.array(self.height(x), dtype=float)
        for field in self._stone_fields:
            nx, ny = field.shape
            inside = (x >= field.x0) & (x < field.x1) & ~np.isnan(y)
            if nx == 0 or ny == 0 or not inside.any():
                continue
            xs, ys = x[inside], y[inside]
            best = z[inside]
            i0 = np.floor((xs - field.x0) / field.px).astype(int)
            j0 = np.floor((ys + STONE_FIELD_HALF_WIDTH) / field.py).astype(int)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    i, j = i0 + di, j0 + dj
                    valid = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
                    i, j = np.clip(i, 0, nx - 1), np.clip(j, 0, ny - 1)
                    dx, dy = xs - field.cx[i, j], ys - field.cy[i, j]
                    c, s = field.cos[i, j], field.sin[i, j]
                    half = field.half[i, j]
                    hit = (
                        valid
                        & field.present[i, j]
                        & (np.abs(c * dx + s * dy) <= half[:, 0])
                        & (np.abs(-s * dx + c * dy) <= half[:, 1])
                    )
                    best = np.where(hit, np.maximum(best, field.floor + 2 * half[:, 2]), best)
            z[inside] = best
        z[np.isnan(y)] = np.nan
        return _out(z.reshape(xb.shape))

    # -- features -------------------------------------------------------------------------
    @cached_property
    def edges(self) -> tuple[Edge, ...]:
        """Every vertical discontinuity of the support surface, in x order.

        Risers, doorsill front and back faces, gap walls, and the rims of sand and stones
        cases (a sand case's inner wall faces too, when the sand sinks). Two faces at one x
        (a gap's far wall under a doorsill's front face) make one edge.
        """
        edges = []
        for k in range(1, self._x0.size):
            x = float(self._x0[k])
            left = float(self._linear(np.array(k - 1), np.array(x), self._h))
            right = float(self._linear(np.array(k), np.array(x), self._h))
            if abs(right - left) <= _EPS:
                continue
            a, b = int(self._seg[k - 1]), int(self._seg[k])
            if a == b or a < 0:
                owner = b
            elif b < 0:
                owner = a
            else:  # the segment that starts here owns the face if it rises or drops at once
                owner = b if abs(right - self.placed[b].z0) > _EPS else a
            edges.append(
                Edge(x, min(left, right), max(left, right), "up" if right > left else "down", owner)
            )
        return tuple(edges)

    @cached_property
    def holes(self) -> tuple[tuple[float, float], ...]:
        """Intervals [x0, x1) without a surface (gaps; adjacent gaps merged) [m]."""
        holes: list[list[float]] = []
        for x0, x1, kind in zip(self._x0, self._x1, self._kind, strict=True):
            if kind != "gap":
                continue
            if holes and holes[-1][1] == x0:
                holes[-1][1] = float(x1)
            else:
                holes.append([float(x0), float(x1)])
        return tuple((a, b) for a, b in holes)

    def safe_footholds(self, margin: float) -> list[Foothold]:
        """Intervals of positive length where a foot centre is ``margin`` from every edge.

        Each interval lies within one segment (or the ground) and keeps at least ``margin``
        horizontally from every edge and hole. Slope kinks (a slope meeting a flat) are not
        edges: a sphere foot rests on a kink, so intervals merely split there.

        Args:
            margin: least horizontal distance from an edge or hole [m], ≥ 0.

        Raises:
            ValueError: ``margin`` is negative or not finite.
        """
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be finite and >= 0 (got {margin!r})")
        blocked = sorted(
            [(e.x - margin, e.x + margin) for e in self.edges]
            + [(a - margin, b + margin) for a, b in self.holes]
        )
        spans: list[tuple[float, float, str, int]] = []
        for x0, x1, seg, kind in zip(self._x0, self._x1, self._seg, self._kind, strict=True):
            if kind == "gap":
                continue
            if spans and spans[-1][3] == seg:
                spans[-1] = (spans[-1][0], float(x1), str(kind), int(seg))
            else:
                spans.append((float(x0), float(x1), str(kind), int(seg)))
        footholds = []
        for x0, x1, kind, seg in spans:
            start = x0
            for a, b in blocked:
                if b <= start or a >= x1:
                    continue
                if a > start:
                    footholds.append(Foothold(start, a, kind, seg))
                start = max(start, b)
            if x1 > start:
                footholds.append(Foothold(start, x1, kind, seg))
        return [f for f in footholds if f.x1 > f.x0]

    @cached_property
    def _stone_fields(self) -> tuple[_StoneField, ...]:
        return tuple(
            _lay_stones(p, p.segment) for p in self.placed if isinstance(p.segment, Stones)
        )

    @cached_property
    def stones(self) -> tuple[Box, ...]:
        """The stones, laid from each case's seed (checker and simulator only).

        Boxes with sides in [0.5, 1]·stone_size, heights in [0.5, 1]·stone_size and a random
        yaw, resting on the case floor, on a grid of pitch :data:`STONE_PITCH`·stone_size
        jittered by :data:`STONE_JITTER` of the pitch, over the case's length and
        |y| ≤ :data:`STONE_FIELD_HALF_WIDTH`; a grid point holds a stone with probability
        :data:`STONE_DENSITY`.
        """
        boxes = []
        for field in self._stone_fields:
            for i, j in np.ndindex(field.shape):
                if not field.present[i, j]:
                    continue
                c, s = field.cos[i, j], field.sin[i, j]
                half = field.half[i, j]
                boxes.append(
                    Box(
                        center=np.array([field.cx[i, j], field.cy[i, j], field.floor + half[2]]),
                        half_extents=half,
                        rotation=np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                        kind="stone",
                        segment=field.segment,
                    )
                )
        return tuple(boxes)

    def boxes(self) -> tuple[Box, ...]:
        """Solid boxes that make up the whole course (collision checks, MuJoCo scene).

        The ground :data:`GROUND_MARGIN` before the start and after the end or the goal; a
        column from below the lowest surface up to each flat, tread, doorsill, case wall,
        sand (its loaded surface), stones floor and hole bottom (a gap's walls are the faces
        of its neighbours' columns); a slope as a pitched box whose top face is the slope,
        on a fill column; and the stones. All :data:`TERRAIN_WIDTH` wide, centred on y = 0.
        A pitched slope box's ends are square to the slope, so below its ends it reaches
        slightly (thickness × sin(angle)) under its neighbours' surfaces.
        """
        bottom = float(min(self._h[0].min(), self._h[1].min())) - FLOOR_MARGIN
        half_y = TERRAIN_WIDTH / 2
        out: list[Box] = []

        def column(a: float, b: float, top: float, kind: str, seg: int) -> None:
            out.append(
                Box(
                    center=np.array([(a + b) / 2, 0.0, (top + bottom) / 2]),
                    half_extents=np.array([(b - a) / 2, half_y, (top - bottom) / 2]),
                    rotation=np.eye(3),
                    kind=kind,
                    segment=seg,
                )
            )

        for k in range(self._x0.size):
            part, seg = self._part[k], int(self._seg[k])
            a, b = float(self._x0[k]), float(self._x1[k])
            h, h1 = float(self._h[0][k]), float(self._h[1][k])
            if part == "ground":
                if seg < 0 and not math.isfinite(a):
                    a = min(0.0, self.start_x) - GROUND_MARGIN
                if not math.isfinite(b):
                    b = max(self.end_x, self.goal_x) + GROUND_MARGIN
                column(a, b, h, "ground", seg)
            elif part == "slope":
                rise = h1 - h
                angle = math.atan2(rise, b - a)
                thickness = abs(rise) + FLOOR_MARGIN
                normal = np.array([-math.sin(angle), 0.0, math.cos(angle)])
                mid_top = np.array([(a + b) / 2, 0.0, h + rise / 2])
                c, s = math.cos(-angle), math.sin(-angle)  # about +y by -angle: x → uphill
                out.append(
                    Box(
                        center=mid_top - normal * thickness / 2,
                        half_extents=np.array([math.hypot(b - a, rise) / 2, half_y, thickness / 2]),
                        rotation=np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]),
                        kind="slope",
                        segment=seg,
                    )
                )
                column(a, b, min(h, h + rise), "slope_fill", seg)
            else:
                column(a, b, h, part, seg)
        return (*out, *self.stones)


def build_terrain(mission: Mission) -> Terrain:
    """The terrain of a validated mission (same as :meth:`Terrain.from_mission`)."""
    return Terrain.from_mission(mission)


__all__ = [
    "CASE_WALL",
    "GROUND_MARGIN",
    "HOLE_DEPTH",
    "STONE_FIELD_HALF_WIDTH",
    "STONE_JITTER",
    "STONE_PITCH",
    "TERRAIN_WIDTH",
    "Box",
    "Edge",
    "Foothold",
    "PlacedSegment",
    "Terrain",
    "build_terrain",
]
