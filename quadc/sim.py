"""Physics replay of a Trajectory in MuJoCo: the second, independent opinion (DESIGN §6).

The paper simulated every task in V-REP with the Newton engine before it played the joint
angles on the robot (paper §V). quadc's checker is quasi-static; this module replays a table
with contacts, friction and torque-limited actuators, on a scene built from the same
:class:`~quadc.terrain.Terrain` the checker uses, and reports whether the table really carries
the robot where the plan says it goes.

The model (:func:`build_model`):

- The robot is ``robot.urdf_path`` loaded through :class:`mujoco.MjSpec`, with a free joint on
  ``base`` and static bodies kept (``fusestatic = False``), so that the feet and wheels are
  bodies of their own and every geom is named by the link it belongs to. Joints are matched
  by name to :data:`~quadc.robot.JOINT_NAMES`; MuJoCo's file order is never relied on.
- One position servo per joint, ``tau = kp (q_ref - q) + kv (qd_ref - qd)``, clamped to the
  URDF effort (61 Nm). The velocity feed-forward ``qd_ref`` (the table's slope) enters through
  the servo's set point, ``ctrl = q_ref + kv / kp · qd_ref``, so that the damping stays in
  MuJoCo's implicit integration. :data:`KP`, :data:`KV` and :data:`ARMATURE` give the reasons
  for their values. MuJoCo drops the URDF velocity limits; the checker owns those.
- The course is :meth:`Terrain.boxes` as static box geoms in the world body, stones included,
  laid from the mission's seed or from ``seed``. Feet, wheels and terrain share the mission's
  Coulomb friction (MuJoCo takes the larger of two geoms' coefficients; every geom gets the
  same one), with elliptic friction cones.
- Collisions between adjacent links are excluded, by the checker's rule (quadc.check): links
  that move with one joint (a shank and its foot, the base and its wheels) or with a joint
  and its parent (a thigh and its foot, a hip and the wheels). This adds to MuJoCo's own
  body-and-parent rule; every other robot–robot pair collides, and such a contact is
  reported.

The replay (:func:`simulate`): the robot is put at the table's first row, held there for
``settle_s`` while the contacts load, then the table is played (the set points interpolated
linearly at every physics step), then the last row is held for ``hold_s``. Times in the report
are table times: the settle runs from ``-settle_s`` to 0 and the hold after the table's end.

Tracking errors compare the simulated base pose directly with the table's base pose, which is
where the plan thinks the body is, over the whole run. The verdict (:attr:`SimReport.ok`):
the final body x within :data:`GOAL_TOLERANCE` of the goal, position tracking within
:data:`POSITION_TOLERANCE`, attitude within :data:`ATTITUDE_TOLERANCE_DEG`, no fall, and no
link other than a foot touching the terrain (the wheels and the body may while the table says
the body rests, ``body_contact`` = 1, or the configuration is ``sprawling``; a shank may brush
a stone while its own foot stands on that stones case, as the checker allows — the stones are
loose, and the simulator's fixed boxes are harder than them), no foot touching
it in the middle of a swing (a stumble, or a leg that never lifts), and no two links of the
robot touching. Servo saturation is reported, not judged: the checker owns the torque limit.

MuJoCo is the ``sim`` extra (``pip install quadc[sim]``); it is imported here only, and its
absence raises :class:`SimulatorUnavailableError`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time as _time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from quadc.exceptions import InputError, QuadcError
from quadc.limits import DEFAULT_THRESHOLDS
from quadc.mission import Stones
from quadc.robot import JOINT_NAMES, LEGS, LINK_NAMES, Robot, quat_to_matrix
from quadc.terrain import Box, Terrain

if TYPE_CHECKING:
    from quadc.trajectory import Trajectory

# --- the servos ----------------------------------------------------------------------------
#: Position gain of every joint servo [Nm/rad]: the stiffness of a harmonic-drive joint
#: module under position control. A knee of a three-leg stance carries up to ~50 Nm, so the
#: static error stays near 0.005 rad. Softer servos let the legs flex whenever a foot lifts:
#: the body twists about the vertical and the stance feet roll with it, so the heading of an
#: open-loop replay drifts — on missions/gap.yaml 5.5° at 3000, 2.4° at 6000, 1.3° at 10000
#: (before the walking gait alternated its leg order; now ~0.05°) — and at 1000 a crawl of
#: 0.2 m covers only 0.085 m.
KP = 10000.0
#: Velocity gain of every joint servo [Nm·s/rad]: with the armature and a leg's inertia about
#: its joint (~0.15 kg·m² with the armature) the servo is about critically damped,
#: 2·sqrt(kp·I) ≈ 77.
KV = 80.0
#: Extra no-slip iterations of MuJoCo's solver: its soft contacts let a foot loaded along a
#: slope creep downhill under a friction coefficient far above the slope's tangent (0.6 on a
#: 15° slope, tan 15° = 0.27): without them the robot slides 0.3 m back on missions/slopes.yaml
#: and falls. Real rubber feet on wood do not creep.
NOSLIP_ITERATIONS = 3
#: Armature of every joint [kg·m²]: the reflected rotor inertia of a geared module, rotor
#: inertia ~5e-6 kg·m² times a gear ratio of 100 squared. It bounds a joint's effective
#: inertia from below, so the servo's frequency sqrt(kp / I) stays ~220 rad/s, well within
#: the 2 ms step (ω·dt ≈ 0.45) even for the light shank and foot.
ARMATURE = 0.05
#: Physics step [s], with ``implicitfast``. At 1 ms the standing and crawling tables give the
#: same errors to 0.5 mm, at 4 ms to 1 mm; 2 ms keeps a factor of two in hand for the hard
#: impacts of feet on edges and stones (the contacts' 20 ms time constant wants at least two
#: steps; MuJoCo's servos and contacts stay stable at 2 ms with kp = 10000).
DEFAULT_TIMESTEP = 0.002
#: Time the first row is held before the replay, while the contacts load [s].
SETTLE_S = 0.5
#: Time the last row is held after the replay [s]: a robot that is falling shows it here.
HOLD_S = 0.5

# --- the verdict ---------------------------------------------------------------------------
#: Largest |final body x - goal x| of a successful replay [m] (issue 7).
GOAL_TOLERANCE = 0.15
#: Largest distance of the simulated body from the planned one [m].
POSITION_TOLERANCE = 0.15
#: Largest rotation of the simulated body from the planned one [deg].
ATTITUDE_TOLERANCE_DEG = 15.0
#: A fall: the body more than this below the planned height [m] ...
FALL_DROP = 0.2
#: ... or its up axis tilted more than this from the planned one (roll and pitch) [deg].
FALL_TILT_DEG = 45.0
#: After a fall the replay goes on this long, then stops [s]: nothing after it matters.
AFTER_FALL_S = 0.5
#: Contacts of the wheels and the body count as expected this long before and after a row
#: that says the body rests [s]: the body touches down a little before or after the plan.
BODY_CONTACT_GRACE_S = 0.1
#: A foot that the table has in swing may touch the terrain this close to a row in which it
#: bears load [s]; further into the swing a touch is a stumble (or a leg that never lifts)...
SWING_CONTACT_GRACE_S = 0.1
#: ... unless the table itself holds the foot this close to the terrain's top [m]: a static
#: gait lifts and lowers its feet slowly, and a servo-held body settles a few millimetres
#: towards the lifted leg, so the sole may brush the ground at the start and the end of a
#: swing. Far from any stance (SWING_FAR_S) a touch counts however low the table's foot is.
SWING_AIRBORNE = 0.02
SWING_FAR_S = 0.2
#: A swinging foot's touch counts only when it lasts this long [s]: a foot that never lifts
#: stays on the ground through its whole swing (half a second and more), while a crawling
#: foot brushing a stone, or the ground as the body settles a few millimetres lower on
#: stones than the plan assumes, touches for some tens of milliseconds.
SWING_CONTACT_MIN_S = 0.12
#: Detections of one contact pair closer than this are one interval [s].
CONTACT_MERGE_GAP_S = 0.02
#: Frames per second of a ``video``.
VIDEO_FPS = 30
#: Width and height of a ``video`` [px]: software EGL renders ~60 frames/s at this size.
VIDEO_SIZE = (640, 360)

_GEOM_TERRAIN, _GEOM_FOOT, _GEOM_WHEEL, _GEOM_BASE, _GEOM_LINK = range(5)
_TERRAIN_RGBA = {
    "ground": (0.55, 0.6, 0.55, 1.0),
    "sand": (0.85, 0.75, 0.5, 1.0),
    "stone": (0.5, 0.45, 0.4, 1.0),
    "case_wall": (0.6, 0.45, 0.3, 1.0),
    "stones_case": (0.6, 0.45, 0.3, 1.0),
    "hole": (0.2, 0.2, 0.2, 1.0),
}
_DEFAULT_RGBA = (0.7, 0.7, 0.65, 1.0)


class SimulatorUnavailableError(QuadcError):
    """MuJoCo (the ``sim`` extra) is not installed: exit 2, with how to install it."""

    exit_code = 2

    def __init__(self, detail: str) -> None:
        self.detail = detail
        super().__init__(
            f"the physics replay needs MuJoCo, which is not available ({detail}); "
            "install it with `pip install quadc[sim]`"
        )


class SimInputError(InputError):
    """The table cannot be replayed on this robot or terrain (exit 2)."""


def _mujoco() -> Any:
    """Import MuJoCo, with offscreen EGL rendering when there is no display."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    try:
        import mujoco
    except ImportError as err:
        raise SimulatorUnavailableError(str(err)) from err
    return mujoco


# --- quaternions ---------------------------------------------------------------------------
def quat_xyzw_to_wxyz(quat: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from the tables' x, y, z, w order to MuJoCo's w, x, y, z."""
    q = np.asarray(quat, dtype=float)
    return q[..., [3, 0, 1, 2]]


def quat_wxyz_to_xyzw(quat: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from MuJoCo's w, x, y, z order to the tables' x, y, z, w."""
    q = np.asarray(quat, dtype=float)
    return q[..., [1, 2, 3, 0]]


def matrix_to_quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion w, x, y, z (w ≥ 0) of a rotation matrix (3, 3) (Shepperd's method)."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = np.array(
            [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        )
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array(
            [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        )
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = np.array(
            [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        )
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = np.array(
            [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


# --- stone layouts -------------------------------------------------------------------------
def stone_seeds(terrain: Terrain) -> tuple[int, ...]:
    """Seeds of the terrain's stones cases, in course order (empty without stones)."""
    return tuple(s.seed for s in terrain.segments if isinstance(s, Stones))


def alternate_seed(terrain: Terrain) -> int | None:
    """A stone layout other than the planned one: the first case's seed + 1 (None: no stones).

    The crawling gait must not depend on where the stones lie (DESIGN §3), so a table is
    replayed on this layout as well as on the planned one.
    """
    seeds = stone_seeds(terrain)
    if not seeds:
        return None
    return (seeds[0] + 1) % (2**63)


def with_stone_seed(terrain: Terrain, seed: int | None) -> Terrain:
    """The same course with every stones case laid from ``seed`` (``terrain`` itself if None).

    Raises:
        SimInputError: the seed is not an integer in 0 .. 2^63 - 1.
    """
    if seed is None:
        return terrain
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not (0 <= int(seed) < 2**63)
    ):
        raise SimInputError(f"a stone seed must be an integer in 0 .. 2^63 - 1 (got {seed!r})")
    if not stone_seeds(terrain):
        return terrain
    segments = [
        dataclasses.replace(s, seed=int(seed)) if isinstance(s, Stones) else s
        for s in terrain.segments
    ]
    return Terrain(segments, start_x=terrain.start_x, goal_x=terrain.goal_x)


# --- the model -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SimModel:
    """A compiled MuJoCo scene and the maps from quadc's names to MuJoCo's indices.

    Attributes:
        model: the compiled ``mujoco.MjModel``.
        joint_names: :data:`~quadc.robot.JOINT_NAMES`, the order of the arrays below.
        qpos_adr: index of each joint in ``qpos`` (12,).
        dof_adr: index of each joint in ``qvel`` (12,).
        actuator_ids: the servo of each joint (12,).
        effort: the servos' force limits, from the URDF (12,) [Nm].
        base_body: body id of ``base``.
        base_qpos_adr: first ``qpos`` index of the base's free joint (position, then w, x, y, z).
        geom_link: robot geom id → link name.
        terrain_geoms: terrain geom id → the :class:`~quadc.terrain.Box` it was made from.
        excluded_pairs: robot link pairs that never collide (see :func:`adjacent_links`).
        kp: servo position gain [Nm/rad].
        kv: servo velocity gain [Nm·s/rad].
        armature: joint armature [kg·m²].
        friction: Coulomb friction of every contact [-].
        timestep: physics step [s].
        stone_seeds: seeds the stones were laid from.
    """

    model: Any
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    effort: np.ndarray
    base_body: int
    base_qpos_adr: int
    geom_link: dict[int, str]
    terrain_geoms: dict[int, Box]
    excluded_pairs: tuple[tuple[str, str], ...]
    kp: float
    kv: float
    armature: float
    friction: float
    timestep: float
    stone_seeds: tuple[int, ...]
    geom_role: np.ndarray = field(repr=False)


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise SimInputError(f"{name} must be a number (got {value!r})")
    if not (math.isfinite(value) and value > 0):
        raise SimInputError(f"{name} must be finite and > 0 (got {value!r})")
    return float(value)


def adjacent_links(robot: Robot) -> tuple[tuple[str, str], ...]:
    """Link pairs that may overlap by design and never count as touching, as the checker has it.

    Two links are adjacent when the same joint moves them (fixed links merged into their
    parent, as Pinocchio does: a shank and its foot, the base and its wheels) or one's joint is
    the parent of the other's (a hip and the base or a wheel, a thigh and its shank or foot).
    """
    model = robot.model
    joint_of = {}
    for frame in model.frames:
        if frame.name in LINK_NAMES and frame.type == pin.FrameType.BODY:
            joint_of[frame.name] = int(frame.parentJoint)
    parents = list(model.parents)
    names = [n for n in LINK_NAMES if n in joint_of]
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            ja, jb = joint_of[a], joint_of[b]
            if ja == jb or parents[ja] == jb or parents[jb] == ja:
                pairs.append((a, b))
    return tuple(pairs)


def build_model(
    robot: Robot,
    terrain: Terrain,
    *,
    friction: float = DEFAULT_THRESHOLDS.friction,
    timestep: float = DEFAULT_TIMESTEP,
    kp: float = KP,
    kv: float = KV,
    armature: float = ARMATURE,
) -> SimModel:
    """Build the MuJoCo scene: the robot from its URDF, servos, and the course's boxes.

    Args:
        robot: the robot; its URDF file is loaded.
        terrain: the course (its stones laid as they are in it; see :func:`with_stone_seed`).
        friction: Coulomb friction of feet, wheels, links and terrain [-].
        timestep: physics step [s].
        kp: servo position gain [Nm/rad].
        kv: servo velocity gain [Nm·s/rad].
        armature: joint armature [kg·m²].

    Raises:
        SimulatorUnavailableError: MuJoCo is not installed.
        SimInputError: a parameter is not positive, or MuJoCo cannot use the URDF.
    """
    mujoco = _mujoco()
    friction = _positive("friction", friction)
    timestep = _positive("timestep", timestep)
    kp = _positive("kp", kp)
    kv = _positive("kv", kv)
    armature = _positive("armature", armature)
    try:
        spec = mujoco.MjSpec.from_file(str(robot.urdf_path))
    except ValueError as err:
        raise SimInputError(f"{robot.urdf_path}: MuJoCo cannot load the URDF: {err}") from err
    spec.compiler.fusestatic = False
    spec.compiler.discardvisual = True
    spec.modelname = f"{robot.name}_replay"
    free = spec.body("base").add_freejoint()
    free.name = "base_free"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    # A diverging replay must stay visible as such, not restart from the model's rest pose.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET

    effort = np.asarray(robot.effort_limit, dtype=float)
    for name, limit in zip(JOINT_NAMES, effort, strict=True):
        joint = spec.joint(name)
        if joint is None:
            raise SimInputError(f"{robot.urdf_path}: MuJoCo finds no joint {name}")
        joint.armature = armature
        act = spec.add_actuator()
        act.name = name
        act.target = name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kv)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-float(limit), float(limit)]

    for geom in spec.geoms:
        geom.friction = [friction, 0.005, 0.0001]
    excluded = adjacent_links(robot)
    for a, b in excluded:
        exclude = spec.add_exclude()
        exclude.bodyname1 = a
        exclude.bodyname2 = b

    boxes = terrain.boxes()
    world = spec.worldbody
    for i, box in enumerate(boxes):
        g = world.add_geom()
        g.name = f"terrain_{i}_{box.kind}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = [float(v) for v in box.half_extents]
        g.pos = [float(v) for v in box.center]
        g.quat = [float(v) for v in matrix_to_quat_wxyz(box.rotation)]
        g.friction = [friction, 0.005, 0.0001]
        g.rgba = list(_TERRAIN_RGBA.get(box.kind, _DEFAULT_RGBA))
    light = world.add_light()
    light.pos = [0.0, 0.0, 5.0]
    light.dir = [0.0, 0.3, -1.0]
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720

    try:
        model = spec.compile()
    except ValueError as err:
        raise SimInputError(f"{robot.urdf_path}: MuJoCo cannot compile the scene: {err}") from err

    qpos_adr = np.array([model.joint(n).qposadr[0] for n in JOINT_NAMES])
    dof_adr = np.array([model.joint(n).dofadr[0] for n in JOINT_NAMES])
    actuator_ids = np.array([model.actuator(n).id for n in JOINT_NAMES])
    base_body = model.body("base").id
    geom_link: dict[int, str] = {}
    terrain_geoms: dict[int, Box] = {}
    role = np.full(model.ngeom, _GEOM_TERRAIN, dtype=np.int64)
    for gid in range(model.ngeom):
        body = int(model.geom_bodyid[gid])
        if body == 0:
            name = model.geom(gid).name
            terrain_geoms[gid] = boxes[int(name.split("_")[1])]
            continue
        link = model.body(body).name
        geom_link[gid] = link
        if link.endswith("_FOOT"):
            role[gid] = _GEOM_FOOT
        elif link.endswith("_WHEEL"):
            role[gid] = _GEOM_WHEEL
        elif link == "base":
            role[gid] = _GEOM_BASE
        else:
            role[gid] = _GEOM_LINK
    return SimModel(
        model=model,
        joint_names=JOINT_NAMES,
        qpos_adr=qpos_adr,
        dof_adr=dof_adr,
        actuator_ids=actuator_ids,
        effort=effort,
        base_body=base_body,
        base_qpos_adr=int(model.joint("base_free").qposadr[0]),
        geom_link=geom_link,
        terrain_geoms=terrain_geoms,
        excluded_pairs=excluded,
        kp=kp,
        kv=kv,
        armature=armature,
        friction=friction,
        timestep=timestep,
        stone_seeds=stone_seeds(terrain),
        geom_role=role,
    )


# --- the report ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactInterval:
    """An unexpected contact, over the interval it lasted.

    Attributes:
        link: the robot link that touched; a foot only touches unexpectedly in the middle of
            its swing (see :data:`SWING_CONTACT_GRACE_S`).
        other: what it touched: a terrain box kind (``ground``, ``tread``, ``stone`` ...) or
            another link of the robot.
        segment: the terrain segment (-1 the ground before or after the course); None for a
            link of the robot.
        start: first detection, table time [s].
        end: last detection, table time [s].
    """

    link: str
    other: str
    segment: int | None
    start: float
    end: float

    @property
    def what(self) -> str:
        """``ground``, ``tread (terrain.2)`` or ``link RF_SHANK``."""
        if self.segment is None:
            return f"link {self.other}"
        if self.segment < 0:
            return self.other
        return f"{self.other} (terrain.{self.segment})"

    def describe(self) -> str:
        """One line for a report."""
        swing = " in swing" if self.link.endswith("_FOOT") else ""
        return (
            f"{self.link} touched {self.what}{swing} from t = {self.start:.3f} s to "
            f"{self.end:.3f} s"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "link": self.link,
            "other": self.other,
            "segment": self.segment,
            "start": self.start,
            "end": self.end,
        }


@dataclass(frozen=True)
class SimReport:
    """What the physics replay found.

    Attributes:
        ok: the replay succeeded (see the module docstring); else ``reasons`` says why.
        reasons: one line per failed criterion, naming the quantity, the time and the limit.
        travelled: simulated body x at the end minus the table's first body x [m].
        planned_travel: the table's last body x minus its first [m].
        final_x: simulated body x at the end [m].
        goal_x: the goal body x the verdict uses [m].
        goal_error: ``final_x - goal_x`` [m].
        max_position_error: largest distance of the simulated body from the table's [m].
        max_position_error_time: when it was largest, table time [s].
        max_attitude_error_deg: largest rotation of the simulated body from the table's [deg].
        max_attitude_error_time: when it was largest [s].
        fell: the body fell (see :data:`FALL_DROP`, :data:`FALL_TILT_DEG`).
        fall_time: when it first did [s], or None.
        unexpected_contacts: contacts of links other than the feet with the terrain (wheels
            and body outside a resting phase), of feet in mid-swing, and between links,
            grouped into intervals.
        saturation_fraction: fraction of physics steps of the replay and hold in which some
            servo was at its effort limit [-].
        saturation_by_joint: that fraction for each joint, canonical order [-].
        max_torque_fraction: largest servo torque over the effort limit [-].
        settle_drift: distance the body moved while the first row was held [m].
        simulated_s: simulated time, settle and hold included [s].
        wall_s: wall-clock time of the physics loop, video rendering excluded [s].
        real_time_factor: ``simulated_s / wall_s`` [-].
        timestep: physics step [s].
        stone_seeds: seeds of the stone layouts simulated (empty without stones).
        video: the video written, or None.
        notes: remarks that are not failures (a video that could not be rendered, say).
    """

    ok: bool
    reasons: tuple[str, ...]
    travelled: float
    planned_travel: float
    final_x: float
    goal_x: float
    goal_error: float
    max_position_error: float
    max_position_error_time: float
    max_attitude_error_deg: float
    max_attitude_error_time: float
    fell: bool
    fall_time: float | None
    unexpected_contacts: tuple[ContactInterval, ...]
    saturation_fraction: float
    saturation_by_joint: dict[str, float]
    max_torque_fraction: float
    settle_drift: float
    simulated_s: float
    wall_s: float
    real_time_factor: float
    timestep: float
    stone_seeds: tuple[int, ...]
    video: str | None = None
    notes: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The report as a JSON-ready dict (finite floats, lists, None)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "unexpected_contacts":
                value = [c.to_json() for c in value]
            elif isinstance(value, tuple):
                value = list(value)
            elif isinstance(value, dict):
                value = dict(value)
            out[f.name] = value
        return out


# --- the replay ----------------------------------------------------------------------------
def _relative_rotation_angle(r_a: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Angle (N,) of the rotation from r_a to r_b, both (N, 3, 3) [rad]."""
    trace = np.einsum("nij,nij->n", r_a, r_b)
    cos = np.clip((trace - 1.0) / 2.0, -1.0, 1.0)  # rounding only: both are rotations
    return np.arccos(cos)


class _Video:
    """Offscreen frames to an MP4 (skips with a note when no renderer or encoder exists)."""

    def __init__(self, mujoco: Any, sim: SimModel, path: Path, notes: list[str]) -> None:
        self.writer: Any = None
        self.renderer: Any = None
        self.path = path
        self.tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix}")
        try:
            import imageio.v2 as imageio

            self.renderer = mujoco.Renderer(sim.model, height=VIDEO_SIZE[1], width=VIDEO_SIZE[0])
            self.writer = imageio.get_writer(
                str(self.tmp), fps=VIDEO_FPS, codec="libx264", macro_block_size=2
            )
        except Exception as err:  # no EGL/OSMesa, no imageio-ffmpeg: skip the video
            notes.append(f"no video: {type(err).__name__}: {err}".strip())
            self.close(keep=False)
            return
        self.shadow_flag = mujoco.mjtRndFlag.mjRND_SHADOW
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = sim.base_body
        self.camera.distance = 2.2
        self.camera.elevation = -15.0
        self.camera.azimuth = 110.0

    def frame(self, data: Any) -> None:
        if self.writer is None:
            return
        self.renderer.update_scene(data, camera=self.camera)
        # Shadows cost a software renderer five times the frame; the video does without.
        self.renderer.scene.flags[self.shadow_flag] = False
        self.writer.append_data(self.renderer.render())

    def close(self, keep: bool) -> str | None:
        """Finish the file (renamed into place when ``keep``); the path written, or None."""
        wrote = self.writer is not None
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
        if keep and wrote and self.tmp.exists():
            os.replace(self.tmp, self.path)
            return str(self.path)
        if self.tmp.exists():
            self.tmp.unlink()
        return None


def _widen(mask: np.ndarray, rows: int) -> np.ndarray:
    """A boolean mask (N, ...) made True up to ``rows`` rows before and after each True."""
    out = mask.copy()
    for shift in range(1, rows + 1):
        out[shift:] |= mask[:-shift]
        out[:-shift] |= mask[shift:]
    return out


def _body_rest_rows(traj: Trajectory) -> np.ndarray:
    """Rows (N,) where the wheels and body may touch the terrain, widened by the grace time."""
    rest = np.asarray(traj.body_contact, dtype=bool) | (
        np.asarray(traj.configuration) == "sprawling"
    )
    return _widen(rest, math.ceil(BODY_CONTACT_GRACE_S * traj.rate_hz))


def _planned_feet(traj: Trajectory, robot: Robot) -> np.ndarray:
    """Foot centres (N, 4, 3) of the table, by forward kinematics."""
    return robot.kinematics(traj.base_position, traj.base_quat, traj.joints).feet()


def _swing_rows(traj: Trajectory, robot: Robot, terrain: Terrain, feet: np.ndarray) -> np.ndarray:
    """Rows (N, 4) where a foot must not touch the terrain (``feet``: :func:`_planned_feet`).

    In swing, beyond the grace time of a stance, where the table holds the foot clearly in
    the air (:data:`SWING_AIRBORNE`) — or, whatever the table's height, far from any stance
    (:data:`SWING_FAR_S`).
    """
    loaded = np.asarray(traj.contacts, dtype=bool)
    rate = traj.rate_hz
    beyond = ~_widen(loaded, math.ceil(SWING_CONTACT_GRACE_S * rate))
    far = ~_widen(loaded, math.ceil(SWING_FAR_S * rate))
    top = terrain.top(feet[..., 0].ravel()).reshape(feet.shape[:2])
    airborne = feet[..., 2] - robot.foot_radius - top > SWING_AIRBORNE
    return (beyond & airborne) | far


def _stance_on_stones(traj: Trajectory, terrain: Terrain, feet: np.ndarray) -> np.ndarray:
    """Rows (N, 4) where a foot is planted (loaded) over a stones case."""
    x = feet[..., 0]
    over = terrain.kind_in(x.ravel(), ("stones",)).reshape(x.shape)
    return over & np.asarray(traj.contacts, dtype=bool)


def _brushes_loose_stone(c: ContactInterval, on_stones: np.ndarray, rate: int) -> bool:
    """A shank against a stone while its own foot stands on that case, all along the touch.

    The stones are loose (DESIGN §3) and unknown to the planner: a foot that goes down among
    them may meet one with the end of its shank, which the checker allows; the simulator's
    stones are fixed boxes, harder than loose ones, and such a touch is noted, not judged.
    """
    if not (c.link.endswith("_SHANK") and c.other == "stone"):
        return False
    leg = LEGS.index(c.link[:2])
    rows = np.arange(
        max(0, math.floor(c.start * rate)), min(on_stones.shape[0], math.ceil(c.end * rate) + 1)
    )
    return bool(rows.size) and bool(on_stones[rows, leg].all())


_PAIR_OK, _PAIR_BAD, _PAIR_BAD_UNLESS_RESTING, _PAIR_FOOT = range(4)


def _pair_classes(role: np.ndarray) -> np.ndarray:
    """(ngeom, ngeom) class of a contact between two geoms, by their roles.

    A foot on the terrain is fine unless it swings; a wheel or the body on the terrain is
    fine while the body rests; any other link on the terrain, or two links of the robot, is
    not.
    """
    r1, r2 = role[:, None], role[None, :]
    terrain1, terrain2 = r1 == _GEOM_TERRAIN, r2 == _GEOM_TERRAIN
    other = np.where(terrain1, r2, r1)
    with_terrain = terrain1 ^ terrain2
    out = np.full((role.size, role.size), _PAIR_OK, dtype=np.int8)
    out[~terrain1 & ~terrain2] = _PAIR_BAD
    out[with_terrain & (other == _GEOM_LINK)] = _PAIR_BAD
    out[with_terrain & ((other == _GEOM_WHEEL) | (other == _GEOM_BASE))] = _PAIR_BAD_UNLESS_RESTING
    out[with_terrain & (other == _GEOM_FOOT)] = _PAIR_FOOT
    return out


def _group_contacts(
    events: Iterable[tuple[float, str, str, int | None]], gap: float
) -> tuple[ContactInterval, ...]:
    spans: dict[tuple[str, str, int | None], list[list[float]]] = {}
    for t, link, other, seg in events:
        runs = spans.setdefault((link, other, seg), [])
        if runs and t - runs[-1][1] <= gap:
            runs[-1][1] = t
        else:
            runs.append([t, t])
    out = [
        ContactInterval(link, other, seg, a, b)
        for (link, other, seg), runs in spans.items()
        for a, b in runs
    ]
    return tuple(sorted(out, key=lambda c: (c.start, c.link, c.other)))


def simulate(
    trajectory: Trajectory,
    terrain: Terrain,
    robot: Robot,
    *,
    goal_x: float | None = None,
    friction: float = DEFAULT_THRESHOLDS.friction,
    settle_s: float = SETTLE_S,
    hold_s: float = HOLD_S,
    timestep: float = DEFAULT_TIMESTEP,
    seed: int | None = None,
    video: str | Path | None = None,
    kp: float = KP,
    kv: float = KV,
    armature: float = ARMATURE,
    trace: dict[str, np.ndarray] | None = None,
) -> SimReport:
    """Replay a table in MuJoCo on the course and judge it (see the module docstring).

    Args:
        trajectory: the table.
        terrain: the course the table was made for.
        robot: the robot the table was made for (its URDF hash must match the table's).
        goal_x: body x the table must reach [m]; default: the terrain's goal. A table that
            does only part of a course (a test's short table) passes its own last body x.
        friction: Coulomb friction [-]; pass the mission's ``limits.friction``.
        settle_s: time the first row is held before the replay [s], ≥ 0.
        hold_s: time the last row is held after it [s], ≥ 0.
        timestep: physics step [s].
        seed: lay the stones from this seed instead of the mission's (another layout).
        video: write an MP4 of the replay here (skipped, with a note, when no offscreen
            renderer or encoder is available).
        kp: servo position gain [Nm/rad].
        kv: servo velocity gain [Nm·s/rad].
        armature: joint armature [kg·m²].
        trace: when a dict is given, it is filled with the run's samples, one per physics
            step: ``time`` (table time [s]), ``base_position`` (N, 3) [m], ``base_quat``
            (N, 4) x, y, z, w, ``torque`` (N, 12) servo torques [Nm], ``joints`` (N, 12)
            [rad], ``reference`` (N, 12) the servos' position set points [rad].

    Returns:
        The report; :attr:`SimReport.ok` is the verdict.

    Raises:
        SimulatorUnavailableError: MuJoCo is not installed.
        SimInputError: the table is for another robot, or a parameter is out of range.
    """
    mujoco = _mujoco()
    traj = trajectory
    if traj.meta.urdf_sha256 != robot.urdf_sha256:
        raise SimInputError(
            f"the table was made for robot {traj.meta.robot} with urdf_sha256="
            f"{traj.meta.urdf_sha256}, but {robot.urdf_path} has urdf_sha256="
            f"{robot.urdf_sha256}"
        )
    for name, value in (("settle_s", settle_s), ("hold_s", hold_s)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise SimInputError(f"{name} must be finite and >= 0 (got {value!r})")
    if goal_x is not None and not math.isfinite(goal_x):
        raise SimInputError(f"goal_x must be finite (got {goal_x!r})")
    course = with_stone_seed(terrain, seed)
    sim = build_model(
        robot, course, friction=friction, timestep=timestep, kp=kp, kv=kv, armature=armature
    )
    m = sim.model
    d = mujoco.MjData(m)
    dt = sim.timestep
    rate = traj.rate_hz
    duration = traj.duration
    joints = np.asarray(traj.joints, dtype=float)
    joint_rate = np.vstack([np.diff(joints, axis=0) * rate, np.zeros((1, 12))])
    ff = sim.kv / sim.kp

    # The first row, at rest.
    b = sim.base_qpos_adr
    d.qpos[b : b + 3] = traj.base_position[0]
    d.qpos[b + 3 : b + 7] = quat_xyzw_to_wxyz(traj.base_quat[0])
    d.qpos[sim.qpos_adr] = joints[0]
    d.ctrl[sim.actuator_ids] = joints[0]
    mujoco.mj_forward(m, d)

    n_settle = round(settle_s / dt)
    n_replay = math.ceil(duration / dt - 1e-9)
    n_hold = round(hold_s / dt)
    n_total = n_settle + n_replay + n_hold
    t0 = -n_settle * dt
    times = t0 + dt * np.arange(1, n_total + 1)  # table time after each step
    # Set points for every step, from the time at its start: the table interpolated
    # linearly, the first row before it and the last row after it, with the table's slope
    # as velocity feed-forward (zero while holding).
    t_start = np.clip(times - dt, 0.0, duration)
    s_row = t_start * rate
    k_row = np.minimum(s_row.astype(int), traj.n - 2)
    a_row = (s_row - k_row)[:, None]
    reference = joints[k_row] + a_row * (joints[k_row + 1] - joints[k_row])
    moving = ((times - dt) > 0.0) & ((times - dt) < duration)
    ctrl = reference + ff * joint_rate[k_row] * moving[:, None]
    # Rows (for each step) at which the wheels and body may touch the terrain.
    step_rows = np.clip(np.rint(times * rate).astype(int), 0, traj.n - 1)
    resting = _body_rest_rows(traj)[step_rows]
    planned_feet = _planned_feet(traj, robot)
    swinging = _swing_rows(traj, robot, terrain, planned_feet)[step_rows]
    is_foot = sim.geom_role == _GEOM_FOOT
    foot_leg = np.full(m.ngeom, -1, dtype=np.int64)
    for gid, link in sim.geom_link.items():
        if link.endswith("_FOOT"):
            foot_leg[gid] = LEGS.index(link[:2])
    pair_class = _pair_classes(sim.geom_role)

    qpos_log = np.empty((n_total, m.nq))
    force_log = np.empty((n_total, m.nu))
    events: list[tuple[float, int, int]] = []
    notes: list[str] = []
    video_out = _Video(mujoco, sim, Path(video), notes) if video is not None else None
    frame_every = max(1, round(1.0 / (VIDEO_FPS * dt)))
    plan_z = np.asarray(traj.base_position[:, 2], dtype=float)
    cos_tilt = math.cos(math.radians(FALL_TILT_DEG))
    rot_plan_all = quat_to_matrix(traj.base_quat)
    badqacc = mujoco.mjtWarning.mjWARN_BADQACC
    act = sim.actuator_ids
    ctrl_slice = slice(0, 12) if np.array_equal(act, np.arange(12)) else act
    fell_at: float | None = None
    diverged_at: float | None = None
    steps = n_total
    render_s = 0.0  # rendering a video is not physics: kept out of the real-time factor
    # MuJoCo prints its warnings on stdout, which would spoil --json: collect them instead.
    mujoco_warnings: list[str] = []
    previous_handler = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: mujoco_warnings.append(str(text).strip()))
    wall0 = _time.perf_counter()
    try:
        for i in range(n_total):
            d.ctrl[ctrl_slice] = ctrl[i]
            mujoco.mj_step(m, d)
            qpos_log[i] = d.qpos
            force_log[i] = d.actuator_force
            if d.ncon:
                pairs = d.contact.geom[: d.ncon]
                cls = pair_class[pairs[:, 0], pairs[:, 1]]
                bad = (cls == _PAIR_BAD) | ((cls == _PAIR_BAD_UNLESS_RESTING) & ~resting[i])
                foot = cls == _PAIR_FOOT
                if foot.any():
                    g = np.where(is_foot[pairs[:, 0]], pairs[:, 0], pairs[:, 1])
                    bad |= foot & swinging[i, foot_leg[g]]
                if bad.any():
                    t = float(times[i])
                    events.extend((t, int(g1), int(g2)) for g1, g2 in pairs[bad])
            if video_out is not None and i % frame_every == 0:
                render0 = _time.perf_counter()
                video_out.frame(d)
                render_s += _time.perf_counter() - render0
            if i % 10 == 9:
                if d.warning[badqacc].number or not np.isfinite(d.qpos).all():
                    diverged_at = float(times[i])
                    steps = i + 1
                    break
                if fell_at is None:
                    row = step_rows[i]
                    z_axis = quat_to_matrix(quat_wxyz_to_xyzw(d.qpos[b + 3 : b + 7])[None])[0][:, 2]
                    tilt_cos = float(z_axis @ rot_plan_all[row][:, 2])
                    if d.qpos[b + 2] < plan_z[row] - FALL_DROP or tilt_cos < cos_tilt:
                        fell_at = float(times[i])
                elif times[i] - fell_at >= AFTER_FALL_S:
                    steps = i + 1
                    break
    except BaseException:
        if video_out is not None:
            video_out.close(keep=False)
        raise
    finally:
        mujoco.set_mju_user_warning(previous_handler)
    wall = _time.perf_counter() - wall0 - render_s
    video_path = video_out.close(keep=True) if video_out is not None else None
    if mujoco_warnings:
        notes.append(f"MuJoCo warned {len(mujoco_warnings)} time(s); first: {mujoco_warnings[0]}")

    if diverged_at is not None:  # judge what happened before the state stopped being finite
        finite = np.isfinite(qpos_log[:steps]).all(axis=1) & np.isfinite(force_log[:steps]).all(
            axis=1
        )
        steps = int(np.argmin(finite)) if not finite.all() else steps
        steps = max(steps, 1)
        qpos_log[:steps] = np.nan_to_num(qpos_log[:steps])  # the first step may be the bad one

    # -- judge ------------------------------------------------------------------------------
    times = times[:steps]
    base_pos = qpos_log[:steps, b : b + 3]
    base_quat = qpos_log[:steps, b + 3 : b + 7]
    torques = force_log[:steps][:, act]
    saturated = np.abs(torques) >= sim.effort * (1.0 - 1e-9)
    max_torque = float((np.abs(torques) / sim.effort).max()) if steps else 0.0
    if trace is not None:
        trace.update(
            time=times,
            base_position=base_pos,
            base_quat=quat_wxyz_to_xyzw(base_quat),
            torque=torques,
            joints=qpos_log[:steps][:, sim.qpos_adr],
            reference=reference[:steps],
        )
    t_plan = np.clip(times, 0.0, duration)
    plan_pos = np.column_stack(
        [np.interp(t_plan, traj.time, traj.base_position[:, j]) for j in range(3)]
    )
    # Nearest-row orientation: the rows are 1/rate apart, far finer than the 15° tolerance.
    rows = np.clip(np.rint(t_plan * rate).astype(int), 0, traj.n - 1)
    rot_plan = rot_plan_all[rows]
    rot_sim = quat_to_matrix(quat_wxyz_to_xyzw(base_quat))
    pos_err = np.linalg.norm(base_pos - plan_pos, axis=1)
    att_err = np.degrees(_relative_rotation_angle(rot_plan, rot_sim))
    tilt = np.degrees(
        np.arccos(np.clip(np.einsum("ni,ni->n", rot_plan[:, :, 2], rot_sim[:, :, 2]), -1.0, 1.0))
    )
    drop = plan_pos[:, 2] - base_pos[:, 2]
    fall_idx = np.flatnonzero((drop > FALL_DROP) | (tilt > FALL_TILT_DEG))
    fell = bool(fall_idx.size)
    fall_time = float(times[fall_idx[0]]) if fell else None

    contacts = _group_contacts(
        (
            (
                t,
                sim.geom_link[g1] if g1 in sim.geom_link else sim.geom_link[g2],
                *_other(sim, g1, g2),
            )
            for t, g1, g2 in events
        ),
        CONTACT_MERGE_GAP_S,
    )
    contacts = tuple(
        c
        for c in contacts
        if not c.link.endswith("_FOOT") or c.end - c.start >= SWING_CONTACT_MIN_S
    )
    on_stones = _stance_on_stones(traj, terrain, planned_feet)
    brushed = tuple(c for c in contacts if _brushes_loose_stone(c, on_stones, traj.rate_hz))
    contacts = tuple(c for c in contacts if c not in brushed)
    if brushed:
        longest = max(c.end - c.start for c in brushed)
        notes.append(
            f"{len(brushed)} touch(es) of a shank against a stone beside its planted foot "
            f"(longest {longest:.2f} s), allowed: a loose stone gives way, as the checker "
            "allows it"
        )

    replay = times > 0.0
    sat_any = saturated[replay].any(axis=1) if replay.any() else np.zeros(0, dtype=bool)
    sat_fraction = float(sat_any.mean()) if sat_any.size else 0.0
    sat_joint = saturated[replay].mean(axis=0) if replay.any() else np.zeros(12)
    settle_end = n_settle - 1
    settle_drift = (
        float(np.linalg.norm(base_pos[settle_end] - traj.base_position[0]))
        if 0 <= settle_end < steps
        else 0.0
    )
    first_x = float(traj.base_position[0, 0])
    final_x = float(base_pos[-1, 0])
    goal = float(course.goal_x if goal_x is None else goal_x)
    goal_error = final_x - goal
    i_pos = int(np.argmax(pos_err))
    i_att = int(np.argmax(att_err))

    reasons: list[str] = []
    if diverged_at is not None:
        reasons.append(
            f"unstable: MuJoCo's accelerations diverged by t = {diverged_at:.3f} s (a violent "
            "motion, or a physics step too large for the servos and contacts)"
        )
    if fell:
        i_f = int(fall_idx[0])
        why = (
            f"the body is {drop[i_f]:.3f} m below the planned height (a fall is > {FALL_DROP:g} m)"
            if drop[i_f] > FALL_DROP
            else f"the body is tilted {tilt[i_f]:.1f}° from the planned attitude "
            f"(a fall is > {FALL_TILT_DEG:g}°)"
        )
        reasons.append(f"fall: at t = {fall_time:.3f} s {why}")
    if abs(goal_error) > GOAL_TOLERANCE:
        reasons.append(
            f"goal: the body ends at x = {final_x:.3f} m, {goal_error:+.3f} m from the goal "
            f"x = {goal:.3f} m (allowed ±{GOAL_TOLERANCE:g} m; it travelled "
            f"{final_x - first_x:.3f} m of the planned {traj.base_position[-1, 0] - first_x:.3f} m)"
        )
    if pos_err[i_pos] > POSITION_TOLERANCE:
        delta = base_pos[i_pos] - plan_pos[i_pos]
        reasons.append(
            f"position tracking: at t = {times[i_pos]:.3f} s the body is {pos_err[i_pos]:.3f} m "
            f"from the planned position (dx {delta[0]:+.3f}, dy {delta[1]:+.3f}, dz "
            f"{delta[2]:+.3f} m; allowed {POSITION_TOLERANCE:g} m)"
        )
    if att_err[i_att] > ATTITUDE_TOLERANCE_DEG:
        reasons.append(
            f"attitude tracking: at t = {times[i_att]:.3f} s the body is turned "
            f"{att_err[i_att]:.1f}° from the planned attitude (allowed "
            f"{ATTITUDE_TOLERANCE_DEG:g}°)"
        )
    for c in contacts:
        reasons.append(f"unexpected contact: {c.describe()}")
    if sat_fraction > 0:
        worst = int(np.argmax(sat_joint))
        notes.append(
            f"servos at the effort limit {100 * sat_fraction:.1f}% of the time "
            f"(most: {JOINT_NAMES[worst]}, {100 * sat_joint[worst]:.1f}%)"
        )
    simulated = steps * dt
    return SimReport(
        ok=not reasons,
        reasons=tuple(reasons),
        travelled=final_x - first_x,
        planned_travel=float(traj.base_position[-1, 0] - first_x),
        final_x=final_x,
        goal_x=goal,
        goal_error=goal_error,
        max_position_error=float(pos_err[i_pos]),
        max_position_error_time=float(times[i_pos]),
        max_attitude_error_deg=float(att_err[i_att]),
        max_attitude_error_time=float(times[i_att]),
        fell=fell,
        fall_time=fall_time,
        unexpected_contacts=contacts,
        saturation_fraction=sat_fraction,
        saturation_by_joint={n: float(v) for n, v in zip(JOINT_NAMES, sat_joint, strict=True)},
        max_torque_fraction=max_torque,
        settle_drift=settle_drift,
        simulated_s=simulated,
        wall_s=wall,
        real_time_factor=simulated / max(wall, 1e-9),
        timestep=dt,
        stone_seeds=sim.stone_seeds,
        video=video_path,
        notes=tuple(notes),
    )


def _other(sim: SimModel, g1: int, g2: int) -> tuple[str, int | None]:
    """What the robot geom of a contact pair touched: (name, segment or None for a link)."""
    if g1 in sim.geom_link and g2 in sim.geom_link:
        return sim.geom_link[g2], None
    box = sim.terrain_geoms[g1 if g1 in sim.terrain_geoms else g2]
    return box.kind, box.segment


__all__ = [
    "ARMATURE",
    "ATTITUDE_TOLERANCE_DEG",
    "DEFAULT_TIMESTEP",
    "FALL_DROP",
    "FALL_TILT_DEG",
    "GOAL_TOLERANCE",
    "HOLD_S",
    "KP",
    "KV",
    "POSITION_TOLERANCE",
    "SETTLE_S",
    "ContactInterval",
    "SimInputError",
    "SimModel",
    "SimReport",
    "SimulatorUnavailableError",
    "adjacent_links",
    "alternate_seed",
    "build_model",
    "matrix_to_quat_wxyz",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "simulate",
    "stone_seeds",
    "with_stone_seed",
]
