"""Configuration switches (paper §III, Figs. 7–9).

* Within the mammal configurations (Fig. 8): one leg at a time, while the other three hold the
  body statically stable, the leg lifts its foot, swings it out along a ray that is clear of
  the terrain, inverts its knee by Eq. (1) — θ2' = θ2 + θ3, θ3' = −θ3, which keeps the foot
  where it is because thigh and shank are equal ("the rhombus") — and puts the foot back on
  its foothold. Linear in joint space the flip passes through the *straight* leg, never
  through the KFE dead zone around the full fold (robot/README.md); straight, the leg is 0.6 m
  long, which is why the flip happens with the leg pointing forward-up (front legs) or
  backward-up (hind legs) rather than down at the ground.
* Mammal → sprawling, only from outward_standing (Fig. 7): the paper slides the feet out while
  lowering the body (Fig. 9) and calls the sliding harmful; quadc steps each foot out under
  static balance instead (the alternative the paper names) — a loaded foot never slides — and
  then lowers the body onto its wheels with the feet planted, knees rising above the body.
* Sprawling → mammal: "without horizontal sliding": the legs stretch to lift the body into a
  non-standard outward_standing, then each foot steps back under its hip.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from quadc.configurations import (
    SPRAWL_REACH_FRACTION,
    Configuration,
    mammal_configuration,
    resting_height,
    stance_height,
)
from quadc.exceptions import JointLimitError, UnreachableError
from quadc.gaits.builder import FREE_FOOT_CLEARANCE, GaitBuilder, GaitError
from quadc.gaits.climbing import EDGE_MARGIN
from quadc.gaits.motion import FeetMove, JointMove, Piece, Stance
from quadc.ik import Knee, check_leg_limits, knee_flip, leg_ik
from quadc.mission import Stones
from quadc.robot import LEGS, quat_to_matrix

#: The order legs move in static gaits and switches: each hind leg before the front leg of
#: its side, which keeps the support triangles large (the "lateral sequence" crawl).
LEG_ORDER = (2, 0, 3, 1)  # LH, LF, RH, RF
#: Foot lifts tried before a flip, as a fraction of the hip's height over the foot [-]: low
#: first; high when a low sweep would cut through a step or the sill.
FLIP_LIFTS = (0.15, 0.45, 0.7)
#: Clearance of a flipping leg's links over the terrain [m].
LEG_CLEARANCE = 0.02
#: Hip-foot span at which the knee is flipped [m] (5/6 of the 0.6 m leg).
FLIP_SPAN_FRACTION = 5 / 6
#: Candidate flip directions, degrees from straight down, tried in order [deg].
FLIP_ANGLES_DEG = (80.0, 95.0, 110.0, 125.0)
#: Clearance of the straight leg over the terrain during a flip [m].
FLIP_CLEARANCE = 0.06


def configuration_of(knees: np.ndarray) -> str:
    """The mammal configuration label of four knee directions."""
    return mammal_configuration(Knee(int(knees[0])), Knee(int(knees[2]))).value


def _flip_joints(
    b: GaitBuilder, stance: Stance, leg: int, angle: float, knee: int, span: float | None = None
) -> np.ndarray:
    """Leg joints (3,) with the HAA kept, the hip–foot line ``angle`` from down, the given knee
    and ``span`` (default: the flip span)."""
    geo = b.robot.legs[LEGS[leg]]
    q = stance.solve(b.robot)[3 * leg : 3 * leg + 3]
    if span is None:
        span = FLIP_SPAN_FRACTION * (geo.thigh + geo.shank)
    kfe = knee * math.acos((span**2 - geo.thigh**2 - geo.shank**2) / (2 * geo.thigh * geo.shank))
    gamma = math.atan2(geo.shank * math.sin(kfe), geo.thigh + geo.shank * math.cos(kfe))
    return np.array([q[0], angle - gamma, kfe])


def _leg_angle_span(b: GaitBuilder, leg: int, joints: np.ndarray) -> tuple[float, float]:
    """Direction from down [rad] and span [m] of a leg's hip–foot line in its plane."""
    geo = b.robot.legs[LEGS[leg]]
    q2, q3 = float(joints[1]), float(joints[2])
    gamma = math.atan2(geo.shank * math.sin(q3), geo.thigh + geo.shank * math.cos(q3))
    span = math.hypot(geo.thigh + geo.shank * math.cos(q3), geo.shank * math.sin(q3))
    return q2 + gamma, span


def _ray_clear(b: GaitBuilder, stance: Stance, leg: int, angle: float) -> bool:
    """Is the straight leg along ``angle`` clear of the terrain and within the HFE range?"""
    geo = b.robot.legs[LEGS[leg]]
    if abs(angle) > geo.upper[1]:
        return False
    q = stance.solve(b.robot).copy()
    q[3 * leg : 3 * leg + 3] = [q[3 * leg], angle, 0.0]
    kin = b.robot.kinematics(stance.base[None], stance.quat[None], q[None])
    hip = kin.positions[f"{LEGS[leg]}_THIGH"][0]
    tip = kin.positions[f"{LEGS[leg]}_FOOT"][0]
    s = np.linspace(0.0, 1.0, 25)[:, None]
    points = hip + s * (tip - hip)
    reach = b.robot.foot_radius + FLIP_CLEARANCE
    top = b.terrain.top(points[:, 0])
    return bool((points[:, 2] - reach > top).all())


def flip_pieces(b: GaitBuilder, stance: Stance, leg: int, where: str) -> list[Piece]:
    """Pieces that invert one leg's knee in place, starting from ``stance``.

    The foot lifts, the leg swings out to a flip direction whose straight leg is clear of the
    terrain, the knee inverts by Eq. (1), and the foot returns. Low lifts and flat flip angles
    are tried first; each candidate's whole sweep is held against the terrain, first with the
    robot :data:`~quadc.gaits.builder.REPLAY_CREEP` off its plan either way too (after a long
    forward_standing stretch, RF's low sweep met a doorsill's face 5 cm nearer than planned
    and the robot fell), and CRAWL_CREEP further behind once it has crawled
    (:meth:`~quadc.gaits.builder.GaitBuilder.creep_behind`), then as planned.
    """
    geo = b.robot.legs[LEGS[leg]]
    height = float(stance.base[2] - stance.feet[leg, 2])
    plain: list[Piece] | None = None  # the first sweep clear as planned only
    for fraction in FLIP_LIFTS:
        for deg in FLIP_ANGLES_DEG:
            angle = -geo.end * math.radians(deg)  # front legs forward, hind legs backward
            try:
                pieces = _flip_candidate(b, stance, leg, angle, fraction * height, where)
            except (UnreachableError, JointLimitError, GaitError):
                continue
            if pieces is None:
                continue
            sweeps = [p for p in pieces if isinstance(p, JointMove)]
            if all(
                b.foot_clearance(p, [leg], c) >= FREE_FOOT_CLEARANCE
                for c in b.off_plan()
                for p in sweeps
            ):
                return pieces
            plain = plain or pieces
    if plain is not None:
        return plain
    raise GaitError(
        where, f"{LEGS[leg]} has no room to flip its knee: every sweep of the leg meets the terrain"
    )


def _flip_candidate(
    b: GaitBuilder, stance: Stance, leg: int, angle: float, lift: float, where: str
) -> list[Piece] | None:
    """The flip's pieces for one direction and lift, or None if they are not clear."""
    geo = b.robot.legs[LEGS[leg]]
    old = int(stance.knees[leg])
    start_q = _flip_joints(b, stance, leg, angle, old)
    end_q2, _ = knee_flip(start_q[1], start_q[2])
    if max(abs(start_q[1]), abs(float(end_q2))) > geo.upper[1] - 1e-9:
        return None
    if not _ray_clear(b, stance, leg, angle):
        return None
    new_knees = stance.knees.copy()
    new_knees[leg] = -old
    foot = stance.feet[leg]
    lifted = foot + np.array([0.0, 0.0, lift])
    unload = stance.contacts.copy()
    unload[leg] = False
    up = FeetMove(
        stance,
        {leg: (lifted, lift / 3, -lift / 3)},
        contacts=unload,
        gait="transition",
        configuration="switching",
    )
    pieces: list[Piece] = [up]
    q_up = up.end.solve(b.robot)
    rot = quat_to_matrix(stance.quat[None])[0]
    lifted_in_hip = (lifted - stance.base) @ rot - geo.hip_in_base
    q_down_new = q_up.copy()
    q_down_new[3 * leg : 3 * leg + 3] = leg_ik(geo, lifted_in_hip, Knee(-old), context=where)[0]
    _, folded = _leg_angle_span(b, leg, q_up[3 * leg : 3 * leg + 3])
    # Folded, the knee's half-angle γ adds to the thigh's angle: keep it inside the HFE range.
    room = geo.upper[1] - math.radians(3.0) - abs(angle)
    if room <= 0:
        return None
    least = 2 * geo.thigh * math.cos(min(room, math.radians(89.0)))
    folded = max(folded, least)
    waypoints = []
    # Rotate folded (the foot circles close to the hip), extend along the clear ray, flip by
    # Eq. (1), retract along the ray with the new knee, rotate back folded.
    for knee, span in ((old, folded), (old, None)):
        q = q_up.copy()
        q[3 * leg : 3 * leg + 3] = _flip_joints(b, up.end, leg, angle, knee, span)
        waypoints.append((q, stance.knees))
    q_flip = waypoints[-1][0].copy()
    flipped = knee_flip(q_flip[3 * leg + 1], q_flip[3 * leg + 2])  # Eq. (1)
    q_flip[3 * leg + 1], q_flip[3 * leg + 2] = float(flipped[0]), float(flipped[1])
    waypoints.append((q_flip, new_knees))
    q_back = q_up.copy()
    q_back[3 * leg : 3 * leg + 3] = _flip_joints(b, up.end, leg, angle, -old, folded)
    waypoints.append((q_back, new_knees))
    waypoints.append((q_down_new, new_knees))
    current = up.end
    for target, knees in waypoints:
        check_leg_limits(geo, target[3 * leg : 3 * leg + 3], context=where)
        kin = b.robot.kinematics(current.base[None], current.quat[None], target[None])
        move = JointMove(
            current,
            target,
            kin.feet()[0],
            knees,
            gait="transition",
            configuration="switching",
            start_joints=current.solve(b.robot),
        )
        if (
            b.leg_clearance(move, [leg]) < LEG_CLEARANCE
            or b.foot_clearance(move, [leg]) < FREE_FOOT_CLEARANCE
        ):
            return None
        pieces.append(move)
        current = move.end
    q_c = q_down_new
    current = current.with_(
        feet=np.where(np.arange(4)[:, None] == leg, lifted, current.feet), joints=q_c
    )
    down = FeetMove(
        current,
        {leg: (foot, -lift / 3, lift / 3)},
        knees=new_knees,
        contacts=stance.contacts,
        gait="transition",
        configuration="switching",
    )
    pieces.append(down)
    return pieces


def switch_configuration(b: GaitBuilder, target: Configuration, where: str) -> None:
    """Switch within the mammal configurations, one leg at a time (Fig. 8)."""
    switch_knees(b, np.array([int(k) for k in target.knees]), where)


def switch_knees(b: GaitBuilder, wanted: np.ndarray, where: str) -> None:
    """Flip, one leg at a time, every knee that differs from ``wanted`` (4,)."""
    if np.array_equal(b.stance.knees, wanted):
        return
    target = configuration_of(wanted)
    b.events.append((float(b.stance.base[0]), f"switch to {target}"))
    square_feet(b, where)
    for leg in LEG_ORDER:
        if b.stance.knees[leg] == wanted[leg]:
            continue
        base_z, pitch = b.stance.base[2], b.stance.pitch
        desired = float(b.stance.feet[:, 0].mean())
        b.shift_for(
            [leg],
            functools.partial(_flip_pieces_of, b, leg, where),
            base_z=base_z,
            pitch=pitch,
            desired_x=desired,
            gait="transition",
            where=where,
        )
        done = np.array_equal(b.stance.knees, wanted)
        b.stance = b.stance.with_(configuration=target if done else "switching")
    b.stance = b.stance.with_(configuration=target)


#: How far a foot may stand from under its hip before a switch squares it [m].
SQUARE_TOLERANCE = 0.04


def square_feet(b: GaitBuilder, where: str) -> None:
    """Step the feet under their hips (around their mean x) before knees are flipped.

    A switch that interrupts a gait cycle finds the feet staggered; flipping a knee then
    stands the robot on a narrow triangle that loads one knee with most of the weight — more
    than position-controlled legs can hold, although a clever force distribution (the check's
    QP) could. Under the hips each flip stands on a right triangle of the other three feet.
    """
    centre = float(b.stance.feet[:, 0].mean())
    targets = b.stance.feet.copy()
    for leg in range(4):
        home = b.hip_x(leg, centre)
        if abs(b.stance.feet[leg, 0] - home) > SQUARE_TOLERANCE:
            targets[leg] = b.safe_foot(leg, home, where)
    _step_feet(b, targets, where, b.stance.configuration)


def flip_leg(b: GaitBuilder, leg: int, where: str) -> None:
    """Invert one leg's knee in place (the per-leg rule: bend to the downhill direction)."""
    b.shift_for(
        [leg],
        functools.partial(_flip_pieces_of, b, leg, where),
        base_z=b.stance.base[2],
        pitch=b.stance.pitch,
        desired_x=float(b.stance.feet[:, 0].mean()),
        gait="transition",
        where=where,
    )
    b.stance = b.stance.with_(configuration=configuration_of(b.stance.knees))


def _flip_pieces_of(b: GaitBuilder, leg: int, where: str, stance: Stance) -> list[Piece]:
    """:func:`flip_pieces` with the stance last, for :meth:`GaitBuilder.shift_for`."""
    return flip_pieces(b, stance, leg, where)


def _step_pieces(
    b: GaitBuilder, leg: int, target: np.ndarray, where: str, configuration: str, stance: Stance
) -> list[Piece]:
    """A transition step's swing from ``stance``, for :meth:`GaitBuilder.shift_for`."""
    return [
        b.swing_piece(
            stance, leg, target, gait="transition", where=where, configuration=configuration
        )
    ]


def _step_feet(b: GaitBuilder, targets: np.ndarray, where: str, configuration: str) -> None:
    """Move each foot to its target, one at a time under static balance (transition steps)."""
    for leg in LEG_ORDER:
        target = targets[leg]
        if np.abs(target - b.stance.feet[leg]).max() < 1e-9:
            continue
        b.shift_for(
            [leg],
            functools.partial(_step_pieces, b, leg, target, where, configuration),
            base_z=b.stance.base[2],
            pitch=b.stance.pitch,
            desired_x=float(b.stance.base[0]),
            gait="transition",
            where=where,
        )


def to_sprawling(
    b: GaitBuilder, where: str, latest: float = math.inf, *, creep: float = 0.0
) -> None:
    """outward_standing → sprawling (Fig. 9), without a foot ever sliding.

    The feet step out a little beyond the hips (:data:`SPREAD`), the body goes straight down
    onto its wheels with them planted (the knees fold up above the hips), then, resting on its
    wheels, the robot moves its unloaded feet out to the sprawling posture, knees above the
    body. The paper slides the feet out while lowering and calls the sliding harmful; stepping
    them all the way out on three loaded legs would put half the weight on a leg reaching far
    from its hip.

    A body that walked past ``latest`` (the plan's x: the last steps land where they can)
    first moves back to it on its four feet. Further forward, the sprawled front feet, held
    back by the case's edge, would stand too near their hips to be lifted onto the case.
    ``creep`` [m]: how far ahead of its plan the robot may be (the planner's
    :func:`~quadc.planner.creep_ahead`); the sprawled feet keep that much more from an edge.
    """
    if b.stance.configuration != Configuration.OUTWARD.value:
        raise GaitError(where, "sprawling is reached from outward_standing only (Fig. 7)")
    if b.stance.base[0] > latest:
        back = b.stance.base.copy()
        back[0] = latest
        b.move_body(back, b.stance.pitch, gait="transition", configuration="switching")
    b.events.append((float(b.stance.base[0]), "switch to sprawling"))
    x = float(b.stance.base[0])
    _step_feet(b, _spread(b, x, where), where, Configuration.OUTWARD.value)
    rest_z, rest_pitch = resting_pose(b, x, where)
    _refuse_wheels_on_stones(b, x, rest_pitch, where)
    b.move_body(
        np.array([x, 0.0, rest_z]),
        rest_pitch,
        gait="transition",
        configuration="switching",
        body_contact=True,
    )
    b.stance = b.stance.with_(configuration=Configuration.SPRAWLING.value)
    targets = {}
    for leg in range(4):
        geo = b.robot.legs[LEGS[leg]]
        reach = SPRAWL_REACH_FRACTION * (geo.thigh + geo.shank)
        want = b.hip_x(leg, x) + geo.end * reach
        # Not over an edge: a foot carried up a case this close to its hip would need the
        # thigh straight up; the crawl takes the feet onto it, far from the hips. Nor within
        # the creep more of it: a robot that came down stairs ahead of its plan laid a front
        # shank on the case's wall.
        foot_x = float(b.stance.feet[leg, 0])
        edges = [e.x for e in b.terrain.edges if (e.x - foot_x) * geo.end > 0]
        if edges:
            nearest = min(edges, key=lambda e: abs(e - foot_x))
            short = nearest - geo.end * (b.robot.foot_radius + EDGE_MARGIN + creep)
            want = min(want, short) if geo.end > 0 else max(want, short)
        targets[leg] = b.safe_foot(leg, want, where)
    b.add(feet_in_the_air(b, targets, where, gait="transition"), where)


def _refuse_wheels_on_stones(b: GaitBuilder, x: float, pitch: float, where: str) -> None:
    """Raise GaitError where the body, lying down on its wheels at x (pitched ``pitch``),
    would bring a wheel down on a stones case.

    The planner cannot see the stones (DESIGN §3): it lowers the wheels to the case floor,
    and a wheel meets a stone up to ``stone_size`` early, while the body is still being
    lowered — a collision the checker finds, since the body may touch the terrain only once
    it rests. That happens where the ground between the last edge and the case is shorter
    than the lying body (obstacles packed closer than the property test's courses).
    """
    r = b.robot.wheel_radius
    for placed in b.terrain.placed:
        if not isinstance(placed.segment, Stones):
            continue
        for k in range(4):
            centre = float(wheel_x(b, k, x, pitch))
            into = min(centre + r, placed.x1) - max(centre - r, placed.x0)
            if into > 0.0:
                seg = placed.segment
                raise GaitError(
                    where,
                    f"there is no room to lie down on the wheels before terrain.{seg.index} "
                    f"({seg.type}): a wheel would come down {into:.3f} m onto the case, on "
                    "stones the planner cannot see; the ground before the case is shorter "
                    "than the lying body",
                )


def from_sprawling(b: GaitBuilder, where: str) -> None:
    """sprawling → outward_standing: "without horizontal sliding" (§III, last paragraph).

    Resting on its wheels the robot moves its unloaded feet in near its hips, stretches its
    legs straight up into a non-standard outward_standing, and steps each foot the last
    decimetre in under its hip: the standard posture.
    """
    b.events.append((float(b.stance.base[0]), "switch to outward_standing"))
    x = float(b.stance.base[0])
    spread = _spread(b, x, where)
    b.add(feet_in_the_air(b, dict(enumerate(spread)), where, gait="transition"), where)
    level = float(spread[:, 2].mean())
    b.move_body(
        np.array([x, 0.0, level + stance_height(b.robot)]),
        0.0,
        gait="transition",
        configuration="switching",
        body_contact=False,
    )
    b.stance = b.stance.with_(configuration=Configuration.OUTWARD.value)
    home = np.array([b.safe_foot(leg, b.hip_x(leg, x), where) for leg in range(4)])
    _step_feet(b, home, where, Configuration.OUTWARD.value)


#: How far beyond its hip (forward for the front legs, backward for the hind ones) each foot
#: stands while the body goes down onto its wheels or up from them [m]: the folded knees then
#: point up above the hips instead of forward and low over the ground ahead, and a foot moved
#: this far on three loaded legs costs the hip only ~20 Nm.
SPREAD = 0.1


def _spread(b: GaitBuilder, x: float, where: str) -> np.ndarray:
    """Foot targets (4, 3) SPREAD beyond the hips of a body at x."""
    return np.array(
        [
            b.safe_foot(leg, b.hip_x(leg, x) + b.robot.legs[LEGS[leg]].end * SPREAD, where)
            for leg in range(4)
        ]
    )


#: Clearance of feet moved through the air while the body rests on its wheels [m].
RESTING_FEET_CLEARANCE = 0.03


def feet_in_the_air(
    b: GaitBuilder,
    targets: dict[int, np.ndarray],
    where: str,
    *,
    gait: str,
    clearance: float = RESTING_FEET_CLEARANCE,
    least: float | None = None,
) -> FeetMove:
    """All the given feet to their targets at once, through the air, while the body rests.

    The lift is the least that clears the terrain's top (the largest stone, the sand's rim)
    by ``clearance`` along the way, and the thighs and shanks clear it too. Where that lift
    is beyond the legs' reach or joint ranges, the clearance asked drops by a centimetre at a
    time down to ``least`` (default: ``clearance``).
    """
    least = clearance if least is None else least
    while True:
        try:
            return _through_the_air(b, targets, where, gait, clearance)
        except (UnreachableError, JointLimitError) as err:
            if clearance - 0.01 < least - 1e-9:
                raise GaitError(
                    where, f"the feet cannot move through the air clear of the terrain: {err}"
                ) from err
            clearance -= 0.01


def _through_the_air(
    b: GaitBuilder, targets: dict[int, np.ndarray], where: str, gait: str, clearance: float
) -> FeetMove:
    """:func:`feet_in_the_air` at one clearance; raises the legs' reach and limit errors."""
    lift = clearance + 0.01
    for _ in range(20):
        moves = {}
        for leg, target in targets.items():
            start = b.stance.feet[leg]
            high = max(float(start[2]), float(target[2]))
            moves[leg] = (target, high - float(start[2]) + lift, high - float(target[2]) + lift)
        piece = FeetMove(b.stance, moves, gait=gait)
        if b.clears_terrain(piece, list(targets), clearance):
            return piece
        lift += 0.015
    raise GaitError(where, "the feet cannot move through the air clear of the terrain")


def wheel_x(b: GaitBuilder, k: int, x: Any, pitch: Any) -> Any:
    """Where wheel k's centre is along x [m] with the body's centre at ``x`` pitched by
    ``pitch`` [rad] (scalars or arrays alike): its offset in the base turned in the x–z
    plane."""
    wx, wz = b.robot.wheel_in_base[k, 0], b.robot.wheel_in_base[k, 2]
    return x + wx * np.cos(pitch) + wz * np.sin(pitch)


def _wheel_support(b: GaitBuilder, centre_x: np.ndarray) -> np.ndarray:
    """Heights (N,) of the lowest points of wheel rims resting over ``centre_x`` (N,) [m].

    The rim is a circle: over an edge it rests on the corner, higher the nearer the corner is
    to the wheel's centre, so the height varies continuously with the wheel's x.
    """
    r = b.robot.wheel_radius
    u = np.linspace(-r, r, 41)
    ground = b.terrain.height(centre_x[:, None] + u)
    return (ground + np.sqrt(np.maximum(r * r - u * u, 0.0)) - r).max(axis=1)


def resting_poses(b: GaitBuilder, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base heights and pitches (N,) of the body resting on its wheels with its centre at x.

    Each pair of wheels rests its rims on the ground under it (on a corner, over an edge),
    looked for where the wheels are once the body has pitched (a few centimetres from where
    they would be level): a fixed point, found by iterating to a micro-radian. NaN where one
    pair of wheels would hang over a gap, or where no pitch comes to rest (a wheel at an
    edge tips over it and back as the body pitches): the body cannot rest there.
    """
    x = np.asarray(x, dtype=float)
    wheels = b.robot.wheel_in_base
    front = next(k for k in range(4) if wheels[k, 0] > 0)
    hind = next(k for k in range(4) if wheels[k, 0] < 0)
    drop = resting_height(b.robot)
    span = float(wheels[front, 0] - wheels[hind, 0])

    def supports(pitch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        def at(k: int) -> np.ndarray:
            return _wheel_support(b, wheel_x(b, k, x, pitch))

        return at(front), at(hind)

    pitch = np.zeros(x.shape)
    going = np.ones(x.shape, dtype=bool)
    hangs = np.zeros(x.shape, dtype=bool)
    for _ in range(50):
        hf, hh = supports(pitch)
        with np.errstate(invalid="ignore"):  # a drop deeper than the span: no rest
            new = np.arcsin((hh - hf) / span)
        hangs |= np.isnan(new)
        going &= np.abs(new - pitch) >= 1e-6
        if not going.any():
            break
        # Damped: a wheel beside an edge moves as the body pitches.
        pitch = np.where(going, 0.5 * (pitch + new), pitch)
    # Where no pitch comes to rest (a wheel at an edge tips over it and back as the body
    # pitches) there is no rest, as over a gap.
    hangs |= going
    hf, hh = supports(pitch)
    # The rims' lowest points are hf, hh: the wheels' centres are a radius above them, and the
    # base is the centres' offset, turned by the pitch, above those.
    r = b.robot.wheel_radius
    z = (hf + hh) / 2 + r + (drop - r) * np.cos(pitch)
    return np.where(hangs, np.nan, z), np.where(hangs, np.nan, pitch)


def resting_pose(b: GaitBuilder, x: float, where: str = "") -> tuple[float, float]:
    """Base height and pitch of the body resting on its wheels with its centre at x.

    Raises:
        GaitError: a pair of wheels would hang over a gap there, or tip over an edge.
    """
    z, pitch = resting_poses(b, np.array([x]))
    if not np.isfinite(pitch[0]):
        raise GaitError(
            where or f"x = {x:.3f} m",
            "the body cannot rest on its wheels here: a pair of them would hang over a gap "
            "or tip over an edge",
        )
    return float(z[0]), float(pitch[0])


__all__ = [
    "LEG_ORDER",
    "configuration_of",
    "feet_in_the_air",
    "flip_leg",
    "flip_pieces",
    "from_sprawling",
    "resting_pose",
    "resting_poses",
    "switch_configuration",
    "switch_knees",
    "to_sprawling",
    "wheel_x",
]
