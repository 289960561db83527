"""Collision: links against the terrain, leg against leg and against the body (DESIGN §6).

Only feet may touch the terrain (the contact check judges how), and the wheels and the body's
underside while the body rests or the robot is labelled ``sprawling``. Every other link — hips,
thighs, shanks — must stay farther than :attr:`~quadc.limits.Thresholds.clearance` (0:
touching counts) from the solid terrain (sand at its unloaded rim, the laid stones), and the
body and its wheels must not come closer than it at other times; merely touching is the
contact check's business there, which knows lift-off and touch-down (the sample where the
wheels leave the ground). Shanks meet sand at its loaded surface, not its rim: sand gives way
to a shank as to a foot. A shank whose foot stands over a stones case may also touch a laid
stone: the foot goes down to the case floor among stones whose layout nobody planning the
motion can know (DESIGN §3), and a loose stone against a lower leg is what the paper's robot
met too (§V-B). The case floor and walls stay forbidden. Legs must stay farther than the
clearance from each other and from the body; shapes on the same body or on a parent and its
child (a thigh and its shank, a hip and the body) are not compared, since their joint holds
them together.

Two phases, so that the cost grows with the number of near pairs:

1. Broad phase, vectorised over all samples: each link is held in a few spheres (at most
   :data:`~quadc.check.geometry.COVER_SLACK` beyond it), measured exactly against the
   terrain's envelope boxes (:class:`~quadc.check.geometry.TerrainGeometry`); link pairs by
   their axis-aligned boxes in the base frame. Both give lower bounds of the true distance.
2. Narrow phase: every (sample, link, box) or (sample, link, link) whose bound is below
   ``clearance +`` :data:`NARROW_BAND` is measured exactly with coal (``coal.distance``, signed:
   negative is the penetration depth), the link placed by the sample's link pose times the
   geometry's placement in its link frame (``robot.collision_model``).

So a reported clearance is exact whenever it is below ``clearance + NARROW_BAND``, and above
that it is a lower bound, at most :data:`CLEARANCE_CAP`.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np

from quadc.check import kernels
from quadc.check.context import CheckContext
from quadc.check.geometry import BoxSet, Placement, RobotGeometry
from quadc.check.violation import CheckResult, Violation, grouped
from quadc.robot import LEGS

KINDS = ("collision",)

#: Pairs whose broad-phase bound is within this of the clearance are measured exactly [m].
NARROW_BAND = 0.01
#: Links whose single bounding sphere comes this close to the terrain are bounded again by
#: their tighter spheres [m]; so reported clearances below it are within about
#: :data:`~quadc.check.geometry.COVER_SLACK` of the truth, and above it coarser bounds.
REFINE = 0.1
#: Clearances are reported up to this [m]: beyond it nothing is near.
CLEARANCE_CAP = 0.5


def _transform(where: Placement, k: int) -> coal.Transform3s:
    return coal.Transform3s(
        np.ascontiguousarray(where.rotation[k]), np.ascontiguousarray(where.origin[k])
    )


def _signed_request() -> coal.DistanceRequest:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    return request


_REQUEST = _signed_request()


def _distance(
    geom_a: object, tf_a: coal.Transform3s, geom_b: object, tf_b: coal.Transform3s
) -> float:
    return float(coal.distance(geom_a, tf_a, geom_b, tf_b, _REQUEST, coal.DistanceResult()))


@dataclass(frozen=True)
class TerrainDistances:
    """Distances from the robot's links to the terrain, for the samples and shapes that count.

    Attributes:
        distance: (N, G) [m]; ``inf`` for shapes and samples that are not checked (feet;
            the body and wheels while they may touch).
        box: the nearest box where measured exactly (N, G), else -1.
        stone: that box is a stone (N, G).
    """

    distance: np.ndarray
    box: np.ndarray
    stone: np.ndarray


def _cutoff(ctx: CheckContext) -> float:
    return ctx.thresholds.clearance + NARROW_BAND


def terrain_distances(ctx: CheckContext) -> TerrainDistances:
    """The links' distances to the terrain, sample by sample (each row of its own)."""
    cutoff = _cutoff(ctx)
    geom = ctx.robot_geometry
    poses = ctx.shape_poses
    n = ctx.n
    legs, body = geom.indices("HIP", "THIGH", "SHANK"), geom.indices("base", "WHEEL")
    distance = np.full((n, len(geom)), np.inf)
    box = np.full((n, len(geom)), -1)
    stone = np.zeros((n, len(geom)), dtype=bool)
    checked = np.zeros((n, len(geom)), dtype=bool)
    checked[:, legs] = True
    checked[:, body] = ~ctx.body_allowed[:, None]
    envelope = ctx.terrain_geometry.envelope

    # Coarse: one sphere per shape, shape by shape.
    rows_of = [np.flatnonzero(checked[:, g]) for g in range(len(geom))]
    counted = [g for g in range(len(geom)) if rows_of[g].size]
    if not counted:
        return TerrainDistances(distance, box, stone)
    coarse = envelope.signed_distance(
        np.concatenate([poses[g].origin[rows_of[g]] for g in counted]),
        np.concatenate([np.full(rows_of[g].size, geom.shapes[g].bound_radius) for g in counted]),
        CLEARANCE_CAP,
    )
    start = 0
    for g in counted:
        distance[rows_of[g], g] = coarse[start : start + rows_of[g].size]
        start += rows_of[g].size

    # Fine: each near shape's covering spheres.
    near_of = [np.flatnonzero(distance[:, g] < REFINE) for g in range(len(geom))]
    refined = [g for g in range(len(geom)) if near_of[g].size]
    if refined:
        boxes = envelope.sorted_boxes
        for g in refined:
            r = near_of[g]
            part = kernels.covers_to_boxes(
                poses[g].origin[r],
                poses[g].rotation[r],
                geom.shapes[g].cover,
                geom.shapes[g].cover_radius,
                CLEARANCE_CAP,
                boxes,
            )
            distance[r, g] = np.maximum(distance[r, g], part)
    _narrow(ctx, cutoff, distance, box, stone)
    return TerrainDistances(np.minimum(distance, CLEARANCE_CAP), box, stone)


def _narrow(
    ctx: CheckContext, cutoff: float, distance: np.ndarray, box: np.ndarray, stone: np.ndarray
) -> None:
    """Measure exactly, in place, the (sample, shape) distances below ``cutoff``."""
    geom = ctx.robot_geometry
    poses = ctx.shape_poses
    rows, shapes = np.nonzero(distance < cutoff)
    if rows.size == 0:
        return
    terrain = ctx.terrain_geometry
    shank_shapes = geom.indices("SHANK")
    exact = np.full(rows.size, np.inf)
    best_box = np.full(rows.size, -1)
    best_stone = np.zeros(rows.size, dtype=bool)
    centres, radii, owners = [], [], []
    for g in np.unique(shapes).tolist():
        at = np.flatnonzero(shapes == g)
        c = geom.spheres(g, poses[g].rows(rows[at]))
        centres.append(c.reshape(-1, 3))
        radii.append(np.full(c.shape[0] * c.shape[1], geom.shapes[g].cover_radius))
        owners.append(np.repeat(at, c.shape[1]))
    points, radius, owner = map(np.concatenate, (centres, radii, owners))
    # Shanks meet the sand at its loaded surface (TerrainGeometry.yielding), all else at
    # its rim; both views list the same boxes in the same order.
    shank = np.isin(shapes[owner], shank_shapes)
    sets: tuple[tuple[BoxSet, bool, np.ndarray], ...] = (
        (terrain.solid, False, ~shank),
        (terrain.yielding, False, shank),
        (terrain.stones, True, np.ones_like(shank)),
    )
    for boxes, is_stone, mine in sets:
        if not mine.any():
            continue
        sphere, near = boxes.near(points[mine], radius[mine], cutoff)
        if sphere.size == 0:
            continue
        sphere_owner = owner[mine][sphere]
        pairs = np.unique(np.stack([sphere_owner, near], axis=1), axis=0)
        objects = boxes.coal_objects
        for c_index, b in pairs.tolist():
            k, g = int(rows[c_index]), int(shapes[c_index])
            d = _distance(geom.shapes[g].geometry, _transform(poses[g], k), *objects[b])
            if d < exact[c_index]:
                exact[c_index], best_box[c_index], best_stone[c_index] = d, b, is_stone
    # Boxes the narrow phase did not measure are at least `cutoff` away (broad phase).
    bound = np.maximum(distance[rows, shapes], cutoff)
    distance[rows, shapes] = np.minimum(exact, bound)
    measured = exact <= bound
    box[rows[measured], shapes[measured]] = best_box[measured]
    stone[rows[measured], shapes[measured]] = best_stone[measured]


def _what(ctx: CheckContext, terrain: TerrainDistances, k: int, g: int) -> str:
    """The terrain box a shape is nearest to, for messages."""
    b = int(terrain.box[k, g])
    if b < 0:
        return "the terrain"
    geometry = ctx.terrain_geometry
    box = (geometry.stones if terrain.stone[k, g] else geometry.solid).boxes[b]
    if box.segment < 0:
        return "the ground"
    seg = ctx.terrain.segments[box.segment]
    if box.kind == seg.type:
        return f"terrain.{box.segment} ({seg.type})"
    return f"the {box.kind.replace('_', ' ')} of terrain.{box.segment} ({seg.type})"


def _segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between segments p1–q1 and p2–q2 (m, 3), points allowed (Ericson, §5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("mi,mi->m", d1, d1)
    e = np.einsum("mi,mi->m", d2, d2)
    f = np.einsum("mi,mi->m", d2, r)
    c = np.einsum("mi,mi->m", d1, r)
    b = np.einsum("mi,mi->m", d1, d2)
    tiny = 1e-18
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = a * e - b * b
        s = np.where(denom > tiny, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > tiny, (b * s + f) / e, 0.0)
        s = np.where(
            t < 0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1, np.clip((b - c) / a, 0.0, 1.0), s)
        )
        s = np.where(a > tiny, s, 0.0)
        t = np.clip(t, 0.0, 1.0)
    gap = p1 + s[:, None] * d1 - (p2 + t[:, None] * d2)
    return np.linalg.norm(gap, axis=1)


def _axis(geom: RobotGeometry, g: int, where: Placement) -> tuple[np.ndarray, np.ndarray]:
    """End points (n, 3) of the core segment of a sphere, cylinder or capsule."""
    half = where.rotation[:, :, 2] * geom.shapes[g].half_length
    return where.origin - half, where.origin + half


_Blocks = list[tuple[np.ndarray, np.ndarray, np.ndarray]]
#: :func:`_blocks` of each geometry in use (the time law's process asks for them at every
#: batch of samples).
_BLOCKS: weakref.WeakKeyDictionary[RobotGeometry, _Blocks] = weakref.WeakKeyDictionary()


def _blocks(geom: RobotGeometry) -> _Blocks:
    """Groups of self-collision pairs culled together: (shapes A, shapes B, pair indices),
    worked out once per geometry.

    Leg against leg (whole legs), leg against the body (the leg without its hip, which the
    body holds), and within a leg (the hip against the shank and foot).
    """
    blocks = _BLOCKS.get(geom)
    if blocks is None:
        blocks = _BLOCKS[geom] = _group_pairs(geom)
    return blocks


def _group_pairs(geom: RobotGeometry) -> _Blocks:
    pairs = geom.self_pairs
    leg_of = np.array([s.leg for s in geom.shapes])
    part_of = np.array([s.part for s in geom.shapes])
    legs = [leg for leg in dict.fromkeys(leg_of.tolist()) if leg != "body"]
    groups: list[tuple[np.ndarray, np.ndarray]] = []
    for index, leg in enumerate(legs):
        for other in legs[index + 1 :]:
            groups.append((np.flatnonzero(leg_of == leg), np.flatnonzero(leg_of == other)))
        outer = np.flatnonzero((leg_of == leg) & (part_of != "HIP"))
        groups.append((outer, np.flatnonzero(leg_of == "body")))
        hip = np.flatnonzero((leg_of == leg) & (part_of == "HIP"))
        partners = np.setdiff1d(pairs[np.isin(pairs, hip).any(axis=1)], hip)
        groups.append((hip, np.intersect1d(partners, outer)))
    out = []
    claimed = np.zeros(len(pairs), dtype=bool)
    for a, b in groups:
        inside = (np.isin(pairs[:, 0], a) & np.isin(pairs[:, 1], b)) | (
            np.isin(pairs[:, 0], b) & np.isin(pairs[:, 1], a)
        )
        inside &= ~claimed
        claimed |= inside
        if inside.any():
            out.append((a, b, np.flatnonzero(inside)))
    if not claimed.all():  # pairs of an unusual model: compared without group culling
        every = np.arange(len(geom.shapes))
        out.append((every, every, np.flatnonzero(~claimed)))
    return out


def pair_bounds(
    geom: RobotGeometry,
    i: int,
    j: int,
    at_i: Placement,
    at_j: Placement,
    bound: np.ndarray,
    cutoff: float,
) -> np.ndarray:
    """``bound`` (n,) on the distance of shapes i and j (placed at ``at_i``, ``at_j``),
    tightened where it is below ``cutoff`` by the bounds of the shapes themselves."""
    bound = bound.copy()
    if geom.shapes[i].kind != "box" and geom.shapes[j].kind != "box":
        # Two spheres, cylinders or capsules: the distance of their core segments less both
        # radii bounds them (exactly for spheres and capsules).
        near = np.flatnonzero(bound < cutoff)
        core = _segment_distance(*_axis(geom, i, at_i.rows(near)), *_axis(geom, j, at_j.rows(near)))
        tighter = core - geom.shapes[i].radius - geom.shapes[j].radius
        bound[near] = np.maximum(bound[near], tighter)
        return bound
    # A link against the body's box: its spheres measured exactly against the box are a
    # tighter bound, which keeps thighs beside the body out of the narrow phase.
    if geom.shapes[j].kind == "box":
        i, j, at_i, at_j = j, i, at_j, at_i
    box, other = geom.shapes[i], geom.shapes[j]
    if other.kind == "box":
        return bound
    near = np.flatnonzero(bound < cutoff)
    sphere = kernels.covers_to_placed_box(
        at_j.origin[near],
        at_j.rotation[near],
        other.cover,
        other.cover_radius,
        at_i.origin[near],
        at_i.rotation[near],
        box.half,
    )
    bound[near] = np.maximum(bound[near], sphere)
    near = near[bound[near] < cutoff]
    if other.kind in ("cylinder", "capsule") and near.size:
        # Tighter still: the capsule round the cylinder, exact at its side.
        ends = np.stack(_axis(geom, j, at_j.rows(near)), axis=1)
        local = (ends - at_i.origin[near, None]) @ at_i.rotation[near]
        capsule = kernels.segment_box_distances(
            np.ascontiguousarray(local[:, 0]), np.ascontiguousarray(local[:, 1]), box.half
        )
        bound[near] = np.maximum(bound[near], capsule - other.radius)
    return bound


def pair_gaps(
    geom: RobotGeometry,
    pairs: Sequence[tuple[int, int]],
    placed: Mapping[int, Placement],
    cutoff: float,
) -> np.ndarray:
    """Distances (P, n) of the shape pairs ``pairs`` at their placements ``placed`` (by shape
    index), as the checker measures them: :func:`pair_bounds` from no bound, and the exact
    distance (:func:`pair_distances`) where those come within ``cutoff``, for all the pairs
    in one call (the planner asks for four pairs a leg, hundreds of times).
    """
    n = next(iter(placed.values())).origin.shape[0] if placed else 0
    out = np.empty((len(pairs), n))
    for p, (i, j) in enumerate(pairs):
        out[p] = pair_bounds(geom, i, j, placed[i], placed[j], np.full(n, -np.inf), cutoff)
    which, rows = np.nonzero(out < cutoff)  # (pair, sample) within the cutoff
    if rows.size:
        shapes = list(placed)
        slot = {g: k for k, g in enumerate(shapes)}
        pair_shapes = np.array(pairs, dtype=int).reshape(-1, 2)[which]
        first, second = pair_shapes[:, 0], pair_shapes[:, 1]
        out[which, rows] = _distances_at(
            geom,
            first,
            second,
            [placed[g] for g in shapes],
            np.array([slot[g] for g in first.tolist()], dtype=int),
            np.array([slot[g] for g in second.tolist()], dtype=int),
            rows,
        )
    return out


def _distances_at(
    geom: RobotGeometry,
    first: np.ndarray,
    second: np.ndarray,
    placements: Sequence[Placement],
    at_first: np.ndarray,
    at_second: np.ndarray,
    rows: np.ndarray,
) -> np.ndarray:
    """Exact distances (m,) of shapes ``first[k]`` and ``second[k]`` (:func:`pair_distances`)
    at sample ``rows[k]``, their placements ``placements[at_first[k]]`` and
    ``placements[at_second[k]]``."""
    return pair_distances(
        geom,
        first,
        second,
        _gather(placements, at_first, rows),
        _gather(placements, at_second, rows),
    )


def _gather(placements: Sequence[Placement], at: np.ndarray, rows: np.ndarray) -> Placement:
    """The placements ``placements[at[k]]`` at sample ``rows[k]`` (m,), taken shape by shape:
    stacking every shape's placements first would copy all their samples for a few."""
    rotation = np.empty((rows.shape[0], 3, 3))
    origin = np.empty((rows.shape[0], 3))
    for g in np.unique(at).tolist():
        mine = np.flatnonzero(at == g)
        taken = placements[g].rows(rows[mine])
        rotation[mine] = taken.rotation
        origin[mine] = taken.origin
    return Placement(rotation, origin)


def pair_distances(
    geom: RobotGeometry,
    first: np.ndarray,
    second: np.ndarray,
    at_first: Placement,
    at_second: Placement,
) -> np.ndarray:
    """Exact signed distances (m,) of shapes ``first[k]`` and ``second[k]`` at the k-th
    placements (coal), each pair measured in its second shape's frame."""
    relative = np.einsum("mji,mjk->mik", at_second.rotation, at_first.rotation)
    offset = np.einsum("mji,mj->mi", at_second.rotation, at_first.origin - at_second.origin)
    identity = coal.Transform3s()
    shapes = geom.shapes
    out = np.empty(len(first))
    for m, (a, b) in enumerate(
        zip(np.asarray(first).tolist(), np.asarray(second).tolist(), strict=True)
    ):
        placed = coal.Transform3s(relative[m], offset[m])
        out[m] = _distance(shapes[a].geometry, placed, shapes[b].geometry, identity)
    return out


def _pair_distances(ctx: CheckContext) -> np.ndarray:
    """Distances (N, P) of the self-collision pairs, sample by sample: exact below the
    clearance plus NARROW_BAND, else bounds."""
    cutoff = _cutoff(ctx)
    geom = ctx.robot_geometry
    poses = ctx.shape_poses
    pairs = geom.self_pairs
    n = ctx.n
    # Axis-aligned bounding boxes, shape-major (G, N, 3), and of groups of shapes.
    lo = np.empty((len(geom), n, 3))
    hi = np.empty((len(geom), n, 3))
    for g, where in enumerate(poses):
        half = geom.half_extent(g, where.rotation)
        lo[g] = where.origin - half
        hi[g] = where.origin + half
    groups: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def group(shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = tuple(shapes.tolist())
        if key not in groups:
            groups[key] = (lo[shapes].min(axis=0), hi[shapes].max(axis=0))
        return groups[key]

    def gap(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
        apart = np.maximum(lo_b - hi_a, lo_a - hi_b)
        return np.sqrt(np.square(np.maximum(apart, 0.0)).sum(axis=-1))

    out = np.empty((len(pairs), n))  # pair-major while filled
    for a, b, members in _blocks(geom):
        bound = gap(*group(a), *group(b))
        out[members] = bound[None, :]
        rows = np.flatnonzero(bound < cutoff)
        if rows.size == 0:
            continue
        for p in members.tolist():
            i, j = pairs[p]
            d = kernels.aabb_gaps(lo, hi, int(i), int(j), rows)
            out[p, rows] = np.maximum(out[p, rows], d)
            near = rows[out[p, rows] < cutoff]
            if near.size == 0:
                continue
            out[p, near] = pair_bounds(
                geom, int(i), int(j), poses[i].rows(near), poses[j].rows(near), out[p, near], cutoff
            )
    cols, rows = np.nonzero(out < cutoff)
    if rows.size:
        first, second = pairs[cols, 0], pairs[cols, 1]
        out[cols, rows] = _distances_at(geom, first, second, poses, first, second, rows)
    return np.minimum(out, CLEARANCE_CAP).T


@dataclass(frozen=True)
class SelfDistances:
    """The self-collision pairs' distances, as the check uses them: the least per sample, and
    those within the clearance (the violations), by sample and pair.

    Attributes:
        least: the least distance of any pair per sample (N,) [m] (CLEARANCE_CAP without pairs).
        near: which pairs come within the clearance (N, P).
        distance: their distances, in the order of ``np.nonzero(near)`` [m].
    """

    least: np.ndarray
    near: np.ndarray
    distance: np.ndarray

    @cached_property
    def _entries(self) -> tuple[np.ndarray, np.ndarray]:
        rows, columns = np.nonzero(self.near)
        return rows, columns

    def pair(self, p: int) -> np.ndarray:
        """Pair p's distances (N,) within the clearance, inf beyond it."""
        out = np.full(self.near.shape[0], np.inf)
        rows, columns = self._entries
        mine = columns == p
        out[rows[mine]] = self.distance[mine]
        return out

    def take_rows(self, rows: slice) -> SelfDistances:
        before = int(self.near[: rows.start].sum()) if rows.start else 0
        count = int(self.near[rows].sum())
        return SelfDistances(
            self.least[rows], self.near[rows], self.distance[before : before + count]
        )

    @staticmethod
    def join_rows(parts: Sequence[SelfDistances]) -> SelfDistances:
        return SelfDistances(
            np.concatenate([p.least for p in parts]),
            np.concatenate([p.near for p in parts]),
            np.concatenate([p.distance for p in parts]),
        )


def self_distances(ctx: CheckContext) -> SelfDistances:
    """:class:`SelfDistances` of a context, sample by sample (each row of its own)."""
    pairs = ctx.robot_geometry.self_pairs
    if not pairs.size:
        empty = np.zeros((ctx.n, 0), dtype=bool)
        return SelfDistances(np.full(ctx.n, CLEARANCE_CAP), empty, np.zeros(0))
    d = _pair_distances(ctx)
    near = d <= ctx.thresholds.clearance
    return SelfDistances(d.min(axis=1), near, d[near])


def check(ctx: CheckContext) -> CheckResult:
    """Check every link against the terrain and the legs against each other and the body."""
    clearance = ctx.thresholds.clearance
    geom = ctx.robot_geometry
    time = ctx.time
    terrain = ctx.shared("terrain_distances", terrain_distances)
    legs, body_shapes = geom.indices("HIP", "THIGH", "SHANK"), geom.indices("base", "WHEEL")
    violations: list[Violation] = []

    on_stones = ctx.terrain.kind_in(ctx.feet[..., 0].ravel(), ("stones",)).reshape(ctx.n, 4)
    for g in np.concatenate([legs, body_shapes]).tolist():
        shape = geom.shapes[g]
        d = terrain.distance[:, g]
        if shape.link.endswith("_SHANK"):
            foot_on_stones = on_stones[:, LEGS.index(shape.leg)]
            d = np.where(foot_on_stones & terrain.stone[:, g], np.inf, d)

        def message(
            k: int, g: int = g, d: np.ndarray = d, link: str = shape.link, leg: str = shape.leg
        ) -> str:
            what = _what(ctx, terrain, k, g)
            if d[k] < 0:
                verb = f"penetrates {what} by {-d[k] * 1000:.1f} mm"
            elif d[k] == 0:
                verb = f"touches {what}"
            else:
                verb = f"is {d[k] * 1000:.1f} mm from {what} (clearance {clearance * 1000:g} mm)"
            only = (
                "only feet may touch the terrain"
                if leg != "body"
                else "the body and its wheels may touch it only while resting or sprawling"
            )
            return f"{link} {verb}; {only}"

        violations += grouped(
            "collision",
            time,
            d < clearance if shape.leg == "body" else d <= clearance,
            d,
            clearance,
            message,
            leg=shape.leg,
            worst="min",
        )

    pairs = geom.self_pairs
    self_distance = ctx.shared("self_distances", self_distances)
    for p, (a, b) in enumerate(pairs.tolist()):
        first, second = geom.shapes[a], geom.shapes[b]
        if first.leg == "body":
            first, second = second, first
        d = self_distance.pair(p)

        def self_message(
            k: int, d: np.ndarray = d, x: str = first.link, y: str = second.link
        ) -> str:
            what = (
                f"overlap by {-d[k] * 1000:.1f} mm"
                if d[k] < 0
                else ("touch" if d[k] == 0 else f"come within {d[k] * 1000:.1f} mm")
            )
            return f"{x} and {y} {what}; legs must keep clear of each other and of the body"

        violations += grouped(
            "collision",
            time,
            d <= clearance,
            d,
            clearance,
            self_message,
            leg=first.leg,
            worst="min",
        )

    legs_min = terrain.distance[:, legs].min(axis=1)
    body = terrain.distance[:, body_shapes].min(axis=1) if body_shapes.size else None
    body = np.minimum(body, CLEARANCE_CAP) if body is not None else np.full(ctx.n, CLEARANCE_CAP)
    self_min = self_distance.least
    violations.sort(key=lambda v: v.time)
    return CheckResult(
        violations=violations,
        summary={
            "min_clearance": float(legs_min.min()),
            "min_body_clearance": float(body.min()),
            "min_self_clearance": float(self_min.min()),
        },
        series={"clearance": legs_min, "body_clearance": body, "self_clearance": self_min},
    )


__all__ = [
    "CLEARANCE_CAP",
    "KINDS",
    "NARROW_BAND",
    "REFINE",
    "SelfDistances",
    "TerrainDistances",
    "check",
    "self_distances",
    "terrain_distances",
]
