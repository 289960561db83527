"""Tables for the physics replay tests, made by hand while the compiler does not exist.

:func:`crawl_table` walks a few steps on level ground with a statically stable crawl (one
leg at a time, the body first shifted over the other three feet), the good case that moves.
The ``broken_*`` functions damage exactly one thing of a good table from the middle on, so
that a test can assert that the replay names that thing.
"""

from __future__ import annotations

import numpy as np

from quadc.configurations import standard_posture
from quadc.ik import solve_legs
from quadc.robot import JOINT_NAMES, LEGS, Robot, quat_to_matrix
from quadc.trajectory import TableMeta, Trajectory
from tests.tables import packaged_robot

#: Swing order of the crawl: a hind leg, then the front leg on its side (paper §IV-A).
CRAWL_ORDER = ("LH", "LF", "RH", "RF")


def _smoothstep(s: np.ndarray) -> np.ndarray:
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def crawl_table(
    robot: Robot | None = None,
    *,
    cycles: int = 1,
    step_m: float = 0.1,
    lift_m: float = 0.06,
    shift_s: float = 0.6,
    swing_s: float = 0.6,
    hold_s: float = 0.3,
    sway_m: float = 0.06,
    raise_m: float = 0.0,
    rate_hz: int = 100,
    mission: str = "crawl",
) -> Trajectory:
    """A static crawl on level ground in backward_standing: ``cycles`` × 4 steps of ``step_m``.

    Before each swing the body moves (feet planted) so that its centre lies over the centroid
    of the three stance feet, ~0.1 m inside the support triangle; then the swing foot rises
    ``lift_m``, moves ``step_m`` forward and lands. The body ends centred over the feet, so
    the table's last body x is ``cycles · step_m`` ahead of its first.

    Args:
        robot: the robot (the packaged one when None).
        cycles: gait cycles (each moves every foot once) [-].
        step_m: foot advance per step [m].
        lift_m: swing height [m].
        shift_s: duration of each body shift [s].
        swing_s: duration of each swing [s].
        hold_s: rest at the start and the end [s].
        rate_hz: sample rate [Hz].
        mission: the table's mission name.
    """
    robot = robot or packaged_robot()
    posture = standard_posture(robot, "backward_standing")
    feet = posture.feet_in_base + posture.base_in_world  # world, identity start pose
    body = posture.base_in_world + np.array([0.0, 0.0, raise_m])
    n_shift, n_swing, n_hold = (round(v * rate_hz) for v in (shift_s, swing_s, hold_s))
    bodies: list[np.ndarray] = []
    feet_rows: list[np.ndarray] = []
    contacts: list[np.ndarray] = []
    gait: list[str] = []

    def emit(b: np.ndarray, f: np.ndarray, c: np.ndarray, label: str) -> None:
        bodies.append(b.copy())
        feet_rows.append(f.copy())
        contacts.append(c.copy())
        gait.append(label)

    all_down = np.ones(4, dtype=bool)
    for _ in range(n_hold):
        emit(body, feet, all_down, "stand")
    for _ in range(cycles):
        for pair in (CRAWL_ORDER[:2], CRAWL_ORDER[2:]):
            # One shift serves both swings of a side: the body moves across, toward the
            # other side's feet, which bear load through both (paper §IV-A's crawl).
            side = 1.0 if pair[0][0] == "R" else -1.0
            target = body.copy()
            target[0] = feet[:, 0].mean() + step_m / 2 - posture.feet_in_base[:, 0].mean()
            target[1] = side * sway_m
            start = body.copy()
            for k in range(1, n_shift + 1):
                body = start + _smoothstep(np.array(k / n_shift)) * (target - start)
                emit(body, feet, all_down, "walking")
            for leg in pair:
                i = LEGS.index(leg)
                lifted = all_down.copy()
                lifted[i] = False
                foot0 = feet[i].copy()
                for k in range(1, n_swing + 1):
                    s = k / n_swing
                    f = feet.copy()
                    f[i] = foot0 + np.array(
                        [step_m * _smoothstep(np.array(s)), 0.0, lift_m * np.sin(np.pi * s) ** 2]
                    )
                    emit(body, f, lifted if k < n_swing else all_down, "walking")
                feet[i] = foot0 + np.array([step_m, 0.0, 0.0])
    # Centre the body over the feet again, then rest.
    target = body.copy()
    target[:2] = feet[:, :2].mean(axis=0) - posture.feet_in_base[:, :2].mean(axis=0)
    start = body.copy()
    for k in range(1, n_shift + 1):
        body = start + _smoothstep(np.array(k / n_shift)) * (target - start)
        emit(body, feet, all_down, "walking")
    for _ in range(n_hold):
        emit(body, feet, all_down, "stand")
    gait[-1] = "stand"

    base = np.array(bodies)
    feet_world = np.array(feet_rows)
    feet_in_base = feet_world - base[:, None, :]  # identity attitude throughout
    joints = solve_legs(robot, feet_in_base, posture.knees, context="crawl_table")
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (base.shape[0], 1))
    meta = TableMeta(
        mission=mission, robot=robot.name, urdf_sha256=robot.urdf_sha256, rate_hz=rate_hz
    )
    return Trajectory.from_samples(
        meta,
        base_position=base,
        base_quat=quat,
        joints=joints,
        contacts=np.array(contacts),
        body_contact=False,
        configuration="backward_standing",
        gait=gait,
    )


def _replace(traj: Trajectory, **arrays: np.ndarray) -> Trajectory:
    return Trajectory(
        time=traj.time,
        base_position=arrays.get("base_position", traj.base_position),
        base_quat=arrays.get("base_quat", traj.base_quat),
        joints=arrays.get("joints", traj.joints),
        contacts=arrays.get("contacts", traj.contacts),
        body_contact=traj.body_contact,
        configuration=traj.configuration,
        gait=traj.gait,
        meta=traj.meta,
    )


def _ramp(traj: Trajectory, start_s: float, ramp_s: float) -> np.ndarray:
    """0 before ``start_s``, smoothly 1 after ``start_s + ramp_s`` (N,)."""
    return _smoothstep(np.clip((traj.time - start_s) / ramp_s, 0.0, 1.0))


def broken_plan_drops_body(traj: Trajectory, *, start_s: float, dz: float = -0.2) -> Trajectory:
    """The table's body z lowered by ``dz`` from ``start_s`` on; the joints are unchanged.

    The plan thinks the body is 0.2 m lower than the joints put it: a tracking error.
    """
    base = np.array(traj.base_position)
    base[:, 2] += dz * _ramp(traj, start_s, 0.3)
    return _replace(traj, base_position=base)


def broken_collapse(traj: Trajectory, *, start_s: float, robot: Robot | None = None) -> Trajectory:
    """From ``start_s`` the joints go to the sprawling posture while the plan keeps the body up.

    The legs splay and the body drops onto its wheels: a fall, and the body on the ground.
    """
    robot = robot or packaged_robot()
    sprawl = standard_posture(robot, "sprawling").joints
    w = _ramp(traj, start_s, 0.4)[:, None]
    joints = (1.0 - w) * np.asarray(traj.joints) + w * sprawl
    return _replace(traj, joints=joints)


def broken_leg_into_ground(
    traj: Trajectory,
    *,
    start_s: float,
    leg: str = "LF",
    depth_m: float = 0.1,
    robot: Robot | None = None,
) -> Trajectory:
    """From ``start_s`` one foot is driven ``depth_m`` into the ground (IK of the lower target).

    The leg cannot go through the ground, so it lifts its corner of the body: the body tilts
    and rises off the plan.
    """
    robot = robot or packaged_robot()
    i = LEGS.index(leg)
    kin = robot.kinematics(traj.base_position, traj.base_quat, traj.joints)
    feet = kin.feet()
    feet[:, i, 2] -= depth_m * _ramp(traj, start_s, 0.5)
    rot = quat_to_matrix(traj.base_quat)
    feet_in_base = np.einsum("nji,nlj->nli", rot, feet - np.asarray(traj.base_position)[:, None])
    knees = np.sign(np.asarray(traj.joints)[:, 2::3])
    joints = solve_legs(robot, feet_in_base, knees, context="broken_leg_into_ground")
    return _replace(traj, joints=joints)


def broken_never_lifts(traj: Trajectory, *, leg: str, robot: Robot | None = None) -> Trajectory:
    """One leg's swings flattened onto the ground: the foot slides where it should step.

    The foot keeps the path of the table in x and y but stays at its first row's height (the
    table must start on level ground), while the contact columns still say it swings.
    """
    robot = robot or packaged_robot()
    i = LEGS.index(leg)
    kin = robot.kinematics(traj.base_position, traj.base_quat, traj.joints)
    feet = kin.feet()
    feet[:, i, 2] = feet[0, i, 2]
    rot = quat_to_matrix(traj.base_quat)
    feet_in_base = np.einsum("nji,nlj->nli", rot, feet - np.asarray(traj.base_position)[:, None])
    knees = np.sign(np.asarray(traj.joints)[:, 2::3])
    joints = solve_legs(robot, feet_in_base, knees, context="broken_never_lifts")
    return _replace(traj, joints=joints)


def broken_joint(
    traj: Trajectory, *, start_s: float, joint: str, angle: float, ramp_s: float = 0.5
) -> Trajectory:
    """From ``start_s`` one joint is driven to ``angle`` [rad] (through the body, say)."""
    j = JOINT_NAMES.index(joint)
    joints = np.array(traj.joints)
    w = _ramp(traj, start_s, ramp_s)
    joints[:, j] = (1.0 - w) * joints[:, j] + w * angle
    return _replace(traj, joints=joints)


__all__ = [
    "CRAWL_ORDER",
    "broken_collapse",
    "broken_joint",
    "broken_leg_into_ground",
    "broken_never_lifts",
    "broken_plan_drops_body",
    "crawl_table",
]
