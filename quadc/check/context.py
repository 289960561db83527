"""What every check needs about one table, computed once (DESIGN §1: Trajectory, Terrain, Robot).

The checker sees only the table, the terrain and the robot — never the planner's intentions —
so that a table edited by hand or made elsewhere is checked the same way. Everything the
checks share is derived here from those three, lazily and once: the link poses of every
sample, the centre of mass, which contacts the table declares loaded, the surface normals
under them, the distances of feet and wheels to the terrain, the placements of the collision
shapes, and the statics QP's answer.

Contacts are numbered as :func:`quadc.check.statics.solve_statics` takes them: the four feet in
LEGS order (LF, RF, LH, RH), then the four wheels (:data:`CONTACT_NAMES`). A foot is loaded
when its ``<leg>_contact`` flag is 1; the four wheels are loaded together while
``body_contact`` is 1 (the body rests on them).
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, TypeVar

import numpy as np

from quadc.check.geometry import Placement, RobotGeometry, Spheres, TerrainGeometry
from quadc.check.statics import StaticsResult, solve_statics
from quadc.limits import DEFAULT_THRESHOLDS, Thresholds
from quadc.robot import LEGS, Kinematics, Robot
from quadc.terrain import Terrain
from quadc.trajectory import Trajectory

#: The eight contacts, in the order of the statics QP: feet, then wheels.
CONTACT_NAMES: tuple[str, ...] = (*LEGS, *(f"{leg}_WHEEL" for leg in LEGS))
#: Distances of feet and wheels to the terrain are exact up to this [m]; farther ones are
#: reported as at least this.
GAP_REACH = 0.5

T = TypeVar("T")

_TERRAINS: weakref.WeakKeyDictionary[Terrain, TerrainGeometry] = weakref.WeakKeyDictionary()
_ROBOTS: weakref.WeakKeyDictionary[Robot, RobotGeometry] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class Gaps:
    """Distances of spheres (feet, or wheels taken as spheres of their rim) to the terrain.

    Attributes:
        support: signed distance to the support surface (N, 4) [m]: 0 when resting on it.
        band: how far above the support surface the contact may still rest (N, 4) [m] (the
            sand's sink, a stones case's stone size; 0 elsewhere).
        solid: signed distance to the solid terrain, unloaded sand and laid stones (N, 4) [m].
        loose: the nearest support is a stones case's floor, under stones the table's author
            cannot know (N, 4).
    """

    support: np.ndarray
    band: np.ndarray
    solid: np.ndarray
    loose: np.ndarray


def _subset(kin: Kinematics, rows: np.ndarray) -> Kinematics:
    return Kinematics(
        {k: v[rows] for k, v in kin.positions.items()},
        {k: v[rows] for k, v in kin.rotations.items()},
        {k: v[rows] for k, v in kin.axes.items()},
    )


class CheckContext:
    """One table, its terrain and its robot, with the quantities the checks share.

    Args:
        trajectory: the table.
        terrain: the terrain it is checked on.
        robot: the robot it drives.
        thresholds: the check thresholds (the mission's ``limits``).
        given: quantities of :meth:`shared`, by name, already computed for these samples
            (``quadc compile`` computes them piece by piece as it times the motion).

    Attributes:
        trajectory, terrain, robot, thresholds: as given.
        n: number of samples.
        time: sample times (N,) [s].
        dt: sample period [s].
        kin: world poses of every link for every sample.
    """

    def __init__(
        self,
        trajectory: Trajectory,
        terrain: Terrain,
        robot: Robot,
        thresholds: Thresholds = DEFAULT_THRESHOLDS,
        given: Mapping[str, Any] | None = None,
    ) -> None:
        self._shared: dict[str, Any] = dict(given or {})
        self.trajectory = trajectory
        self.terrain = terrain
        self.robot = robot
        self.thresholds = thresholds
        self.n = trajectory.n
        self.time = trajectory.time
        self.dt = trajectory.dt
        self.kin = robot.kinematics(
            trajectory.base_position, trajectory.base_quat, trajectory.joints
        )

    def give(self, quantities: Mapping[str, Any]) -> None:
        """Quantities of :meth:`shared` computed elsewhere for these samples, by name, given
        after the context was made (``quadc compile``'s come once the checks that need none
        of them have run: :data:`~quadc.check.WITHOUT_PER_SAMPLE`)."""
        for name, value in quantities.items():
            self._shared.setdefault(name, value)

    def shared(self, name: str, compute: Callable[[CheckContext], T]) -> T:
        """A per-sample quantity the checks share, computed once (or given): ``compute`` must
        give each sample's rows from that sample alone, so that the rows of a part of the
        table are the quantity of that part (:func:`take_rows`, :func:`join_rows`)."""
        if name not in self._shared:
            self._shared[name] = compute(self)
        return self._shared[name]

    # -- bodies and contacts --------------------------------------------------------------
    @cached_property
    def com(self) -> np.ndarray:
        """Centre of mass (N, 3) [m]."""
        return self.robot.com(self.kin)

    @cached_property
    def feet(self) -> np.ndarray:
        """Foot centres (N, 4, 3), LEGS order [m]."""
        return self.kin.feet()

    @cached_property
    def wheels(self) -> np.ndarray:
        """Wheel centres (N, 4, 3) [m]."""
        return self.kin.wheels()

    @cached_property
    def loaded(self) -> np.ndarray:
        """Contacts the table declares loaded (N, 8): feet by their flags, wheels together."""
        out = np.empty((self.n, 8), dtype=bool)
        out[:, :4] = self.trajectory.contacts
        out[:, 4:] = self.trajectory.body_contact[:, None]
        return out

    @cached_property
    def body_allowed(self) -> np.ndarray:
        """Samples where the wheels and the body's underside may touch the terrain (N,).

        While the body rests (``body_contact``) or the robot is labelled ``sprawling``.
        """
        return self.trajectory.body_contact | (self.trajectory.configuration == "sprawling")

    @cached_property
    def contact_points(self) -> np.ndarray:
        """Where each contact touches (N, 8, 3): feet one radius along -normal, wheel rims [m]."""
        feet = self.feet - self.robot.foot_radius * self.normals[:, :4]
        return np.concatenate([feet, self.robot.wheel_contacts(self.kin)], axis=1)

    @cached_property
    def normals(self) -> np.ndarray:
        """Unit surface normals under each contact (N, 8, 3).

        From the terrain's inclination at the contact's x (DESIGN §2: the course is 2.5-D):
        slopes tilt the normal about y, treads, floors, sand and stones are level.
        """
        x = np.concatenate([self.feet[..., 0], self.robot.wheel_contacts(self.kin)[..., 0]], 1)
        angle = np.asarray(self.terrain.slope_angle(x), dtype=float)
        out = np.zeros((self.n, 8, 3))
        out[..., 0] = -np.sin(angle)
        out[..., 2] = np.cos(angle)
        return out

    # -- geometry -------------------------------------------------------------------------
    @cached_property
    def terrain_geometry(self) -> TerrainGeometry:
        """The terrain as boxes (shared by all tables checked on this Terrain)."""
        geometry = _TERRAINS.get(self.terrain)
        if geometry is None:
            geometry = _TERRAINS[self.terrain] = TerrainGeometry.of(self.terrain)
        return geometry

    @cached_property
    def robot_geometry(self) -> RobotGeometry:
        """The robot's collision shapes (shared by all tables checked with this Robot)."""
        geometry = _ROBOTS.get(self.robot)
        if geometry is None:
            geometry = _ROBOTS[self.robot] = RobotGeometry(self.robot)
        return geometry

    @cached_property
    def shape_poses(self) -> list[Placement]:
        """World placements of the collision shapes, in ``robot_geometry.shapes`` order."""
        return self.robot_geometry.poses(self.kin)

    def _gaps(self, centres: np.ndarray, radius: float) -> Gaps:
        geometry = self.terrain_geometry
        points = Spheres.of(centres.reshape(-1, 3), radius)  # sorted once, for three sets
        support, box = geometry.support.nearest(points, radius, GAP_REACH)
        # A band (sand's sink, a case's stones) lies on the box's top face: it counts only
        # for a sphere above that face, not one beside the box nearest to its edge.
        x = centres.reshape(-1, 3)[:, 0]
        k = np.maximum(box, 0)
        over = (box >= 0) & (x >= geometry.support.x_lo[k]) & (x <= geometry.support.x_hi[k])
        band = np.where(over, geometry.support.band[k], 0.0)
        loose = over & geometry.loose[k]
        solid = geometry.solid_distance(points, radius, GAP_REACH)
        shape = centres.shape[:-1]
        return Gaps(
            np.minimum(support, GAP_REACH).reshape(shape),
            band.reshape(shape),
            np.minimum(solid, GAP_REACH).reshape(shape),
            loose.reshape(shape),
        )

    @cached_property
    def foot_gaps(self) -> Gaps:
        """Distances of the foot spheres to the terrain (N, 4), LEGS order."""
        return self._gaps(self.feet, self.robot.foot_radius)

    @cached_property
    def wheel_gaps(self) -> Gaps:
        """Distances of the wheels to the terrain (N, 4), each a sphere of its rim radius.

        Exact for a wheel whose axle is parallel to the surface and to the edges near it, which
        is the case on this 2.5-D course while the body is not rolled.
        """
        return self._gaps(self.wheels, self.robot.wheel_radius)

    # -- statics --------------------------------------------------------------------------
    @property
    def statics(self) -> StaticsResult:
        """The statics QP's answer for every sample (DESIGN §6), see :func:`solve_statics`."""
        return self.shared("statics", statics)


def statics(ctx: CheckContext) -> StaticsResult:
    """The statics QP's answer for every sample of a context (:attr:`CheckContext.statics`).

    A sample identical to the one before it (a hold) has the same answer, so where holds make
    up a tenth of the table or more the QP is solved once per run of identical samples (below
    that, picking the samples out costs more than it saves).
    """
    traj = ctx.trajectory
    key = np.concatenate(
        [
            traj.base_position,
            traj.base_quat,
            traj.joints,
            ctx.loaded.astype(float),
            ctx.normals.reshape(ctx.n, -1),
        ],
        axis=1,
    )
    new = np.ones(ctx.n, dtype=bool)
    new[1:] = np.any(key[1:] != key[:-1], axis=1)
    rows = np.flatnonzero(new) if new.sum() <= 0.9 * ctx.n else np.arange(ctx.n)
    result = solve_statics(
        ctx.robot,
        _subset(ctx.kin, rows) if rows.size < ctx.n else ctx.kin,
        ctx.loaded[rows],
        ctx.normals[rows],
        ctx.thresholds.friction,
        com=ctx.com[rows],
    )
    if rows.size == ctx.n:
        return result
    expand = np.cumsum(new) - 1

    def spread(value: Any) -> Any:
        per_row = isinstance(value, np.ndarray) and value.shape[:1] == (rows.size,)
        return value[expand] if per_row else value

    return StaticsResult(
        **{f.name: spread(getattr(result, f.name)) for f in dataclasses.fields(result)}
    )


def take_rows(value: Any, rows: slice) -> Any:
    """The rows of a per-sample quantity (:meth:`CheckContext.shared`): an array's, its own
    ``take_rows``'s, a frozen dataclass's arrays' (the rest as they are), a tuple's items'."""
    if isinstance(value, np.ndarray):
        return value[rows]
    if hasattr(value, "take_rows"):  # its own way
        return value.take_rows(rows)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.replace(
            value,
            **{f.name: take_rows(getattr(value, f.name), rows) for f in dataclasses.fields(value)},
        )
    if isinstance(value, tuple):
        return tuple(take_rows(v, rows) for v in value)
    return value


def join_rows(parts: Sequence[Any]) -> Any:
    """Per-sample quantities of consecutive parts of a table joined into the whole's (the
    inverse of :func:`take_rows`)."""
    first = parts[0]
    if isinstance(first, np.ndarray):
        return np.concatenate(parts)
    if hasattr(first, "join_rows"):  # its own way
        return first.join_rows(parts)
    if dataclasses.is_dataclass(first) and not isinstance(first, type):
        return dataclasses.replace(
            first,
            **{
                f.name: join_rows([getattr(p, f.name) for p in parts])
                for f in dataclasses.fields(first)
            },
        )
    if isinstance(first, tuple):
        return tuple(join_rows([p[k] for p in parts]) for k in range(len(first)))
    return first


__all__ = [
    "CONTACT_NAMES",
    "GAP_REACH",
    "CheckContext",
    "Gaps",
    "join_rows",
    "statics",
    "take_rows",
]
