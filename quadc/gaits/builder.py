"""The machinery every gait shares: a stance, pieces appended to it, and static balance.

A :class:`GaitBuilder` holds the robot's current :class:`~quadc.gaits.motion.Stance` and the
list of pieces so far. Gaits call its verbs — :meth:`shift_for_swing`, :meth:`swing`,
:meth:`move_body`, :meth:`move_joints` — which append pieces and advance the stance.

Static balance is planned, not hoped for: before a foot leaves the ground the body is moved so
that the centre of mass — computed from the model with every leg where it will be along the
coming motion, not "under the body centre" as the paper assumes — keeps the planning margin
over the support triangle of the three other feet at every point of that motion.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from quadc.check.collision import pair_gaps
from quadc.check.geometry import RobotGeometry
from quadc.check.kernels import _beyond_faces
from quadc.exceptions import InfeasibleError, JointLimitError, UnreachableError
from quadc.gaits.balance import inset_point
from quadc.gaits.motion import BodyMove, FeetMove, JointMove, Piece, Stance, SurfaceNormals
from quadc.geometry import convex_hull, polygon_margins
from quadc.ik import _REACH_SLACK, _leg_table, _solve_feet, solve_legs
from quadc.jit import njit
from quadc.robot import (
    LEGS,
    Kinematics,
    Robot,
    _chain_poses,
    _com,
    _quat_to_matrix,
    pitch_quat,
    quat_to_matrix,
)
from quadc.terrain import Terrain, _find

#: Margin the planner keeps over the check threshold (stability) [m]: the quasi-static time
#: law still accelerates the body a little, and the swing leg's own motion shifts the CoM.
PLAN_MARGIN_EXTRA = 0.015
#: More margin [m] per unit of change of grade (tan of the slope) within GRADE_CHANGE_REACH
#: of a support foot, up to SLOPE_MARGIN_MAX. The replay comes to a change of grade off its
#: plan (knees forward down a slope it creeps ahead), so a foot planned on one side of it
#: lands on the other, higher or lower than planned, and its leg takes more or less load than
#: the plan gives it. MuJoCo, two 11.9° slopes down 1.5 m apart: the body 8-11 cm ahead of its
#: plan, with hind feet by the second slope's top and then front feet by its foot, as LF and
#: then RH lifted the body rolled 6° and 10° towards them, RF's knee at its 61 Nm, and the two
#: feet touched the slope in their swings; with 2 cm more the roll stayed within 6°.
SLOPE_MARGIN_RATE = 0.1
SLOPE_MARGIN_MAX = 0.02
#: How far from a support foot a change of grade counts (SLOPE_MARGIN_RATE) [m].
GRADE_CHANGE_REACH = 0.12
#: Least clearance of a swinging foot sphere over the terrain's top [m].
SWING_CLEARANCE = 0.06
#: Longest hip–foot span a planted leg is given, as a fraction of its full reach [-]: Rule 2
#: would stretch the legs on the lower level straight when one foot is up a step.
SPAN_LIMIT_FRACTION = 0.93
#: How far behind its plan the planner holds a crawling robot's shanks against the stones of a
#: case whose feet stand off it [m] (see :meth:`GaitBuilder.leg_clearance`): over 0.04 m
#: stones a crawl lags its plan by 4-5 cm at the case's end.
CRAWL_SHANK_LAG = 0.05
#: How far a foot sphere may seem to dip into the surface at its own foothold [m]: a rolled
#: foot resting on a kink, measured at a finite number of points (the check allows 2 mm).
FOOTHOLD_TOLERANCE = 5e-4
#: Largest joint torque, as a fraction of the effort limit, the planner accepts on three feet
#: with the load each foot carries by geometry alone (no help from friction) [-]. The check's
#: QP finds the best force distribution; position-controlled legs do not, so the planner
#: leaves this much room.
PLAN_TORQUE_FRACTION = 0.85
#: ... and the most it accepts when no body position does better (steep stairs) [-].
PLAN_TORQUE_FRACTION_MAX = 0.95
#: Samples of a piece at which balance and clearance are evaluated.
_PROBE = np.linspace(0.0, 1.0, 17)
#: Samples at which the legs' clearance of the terrain is measured along a piece.
_CLEARANCE = np.linspace(0.0, 1.0, 25)
#: Samples at which a body shift's legs are held against the body.
_SHIFT_SELF = np.linspace(0.0, 1.0, 5)
#: The landed end of a swing.
_LANDED = np.array([1.0])
#: Samples at which a foot's gap to the terrain is measured along a joint-space move.
_FOOT_GRID = np.linspace(0.0, 1.0, 129)
#: Samples at which a piece is checked for reach and joint limits before it is accepted.
_VALIDATE = np.linspace(0.0, 1.0, 65)


#: Least gap the planner leaves between the walking body (its underside, its wheels) and the
#: terrain's top [m]; the checker counts 2 mm as resting.
BODY_CLEARANCE = 0.02
#: Least gap any walking piece may leave between the body (its box, its wheels) and the
#: terrain [m]; a piece that comes nearer is refused. BODY_CLEARANCE is what the body's pitch
#: aims for; this is the floor, above the checker's 2 mm of resting.
BODY_TERRAIN_FLOOR = 0.005
#: How far back a body shift's CoM target moves when the body would meet the terrain [m]:
#: up steep stairs, the front feet on a landing and a hind foot three treads down, the CoM
#: carried forward brings the hind wheels into the riser ahead of them.
BODY_SHIFT_BACK = 0.03
#: How much higher a body shift puts the body when a leg would meet it [m], and how many
#: times: down steep stairs Rule 2 lowers the body with the front feet, and a hind leg still
#: on the tread above folds its thigh into the body's box (RH, 0.7 mm, four steps of
#: 0.158/0.276 m); knees forward, a shift lowered 2.8 cm for a swing over a gap brought RH's
#: thigh onto its wheel (0.3 mm, two steps of 0.125 m down, then a 0.219 m gap).
BODY_RAISE = 0.01
BODY_RAISES = 6
#: Least gap a swinging foot keeps to the terrain between lifting off and coming down [m]:
#: the checker's contact tolerance (2 mm) and as much again.
FREE_FOOT_CLEARANCE = 0.004
#: Horizontal room a foot rising past the face of higher terrain ahead keeps from it while
#: below the face's top, where it can [m]. A walking body drifts from its plan (in MuJoCo
#: about 1.5 cm per metre forward_standing, from the servos' compliance: twice the gain
#: halves it; 3.5 cm ahead after 2.4 m), and a foot that meets the face it climbs stumbles or
#: drags up it. A curve that comes nearer rises first: up and back from its foothold by what
#: the room lacks, up to MAX_RETREAT, or else straight up
#: (:func:`~quadc.gaits.motion.swing_curve`).
RISING_FACE_GAP = 0.06
#: ... and from a slope that rises ahead, straight up [m]: moving back first made the robot
#: fall climbing the steepest slope (20.9°) in MuJoCo.
RISING_SLOPE_GAP = 0.03
#: Farthest a rising foot moves back from its foothold to keep RISING_FACE_GAP [m].
MAX_RETREAT = 0.04
#: Least retreat worth its path [m].
MIN_RETREAT = 0.005
#: How far over the highest top before its landing a straight rise lifts a foot [m].
RISE_OVER_TOP = 0.01
#: Least gap the planner leaves between a thigh or shank and the terrain [m]: room for the
#: servos' tracking error (0.5 mm let a shank brush a tread's nose in MuJoCo on steep stairs).
LEG_TERRAIN_CLEARANCE = 0.005
#: Least gap a leg keeps to the terrain once its foot has landed, where a foothold allows it
#: [m]: a body lagging its plan by a centimetre or two lands the foot as much short, and a
#: knee bent backward then lays its shank on a rim it stepped over (out of a 6.6 cm sand
#: case, planned 9 mm clear, it touched the wall in MuJoCo for 1.7 s).
LANDED_LEG_CLEARANCE = 0.015
#: How far the robot may be off its plan along x, either way, with a walking step's landed
#: leg still LEG_TERRAIN_CLEARANCE off the terrain and a flipping knee's foot
#: FREE_FOOT_CLEARANCE, where another foothold or sweep allows it [m], behind it more after a
#: long walk with the knees backward (GaitBuilder.creep_behind): the open-loop replay creeps
#: (backward_standing about -0.4 to -0.9 cm per metre, forward_standing +1.5). 5 m into a
#: course, out of a 4.6 cm sand case, a foot landed 3.4 cm short and its knee-backward shank,
#: planned 18 mm clear, lay on the wall for 2.3 s. Calibrated in MuJoCo: 3 cm leaves a 0.26 s
#: touch; 4 cm moves sand_stones' sand exit, and that table then fails on its own stones.
REPLAY_CREEP = 0.035
#: How much further behind its plan the robot may be once it has crawled [m]: a crawl lags by
#: 2-8 cm over 1.5 m of 4 cm stones in MuJoCo (in phase 2 its feet slip back on the stones),
#: and the heading it loses there moves a foot at the side another centimetre. Out of a sand
#: case 1.5 m after 0.85 m of stones the front feet came down 5.5 cm short, on the wall.
CRAWL_CREEP = 0.03
#: How far behind its plan [m] the replay creeps per metre the body moves with every knee
#: backward, counted where that comes to more than REPLAY_CREEP (GaitBuilder.creep_behind).
#: MuJoCo: 2.9 cm after 7.7 m of flat, 4.1 cm after 5.7 m through two 4.6 cm sand cases, and
#: 4.5 cm after 4.8 m up a 12.5° slope and through a 9.8 cm sand case, where a foot stepping
#: out over the case's far wall met it (seed 28).
BACKWARD_CREEP_RATE = 0.01
#: How far ahead of its plan [m] the replay creeps per metre the body moves with every knee
#: forward, which takes back the creep behind (MuJoCo: 1.5 cm per metre on the flat, more
#: down slopes).
FORWARD_CREEP_RATE = 0.015
#: A swinging foot keeps FREE_FOOT_CLEARANCE with the robot off its plan where it is this far
#: or more off the terrain as planned [m]: lifting off and landing it stands on its footing.
SWING_AIR = 0.02
#: The gaits whose steps allow for the replay's creep (the others place their feet where they
#: must).
_STEPPING_GAITS = ("walking", "climbing")
#: The ground whose changes of grade margin_on counts (stairs and sills have faces).
_EVEN_GROUND = ("flat", "slope", "ground")
#: Least gap the planner leaves between a thigh or shank and the body or a wheel [m]; the
#: checker fails any overlap.
SELF_CLEARANCE = 0.001
#: Sideways bows [m] (outward positive; the middle control points of the foot's path moved
#: by this much) that a swing tries, in order, when its leg would come near the body. Inward
#: first: a foot lifted high beside the body has its leg abducted, and bowing it in turns the
#: thigh away from the body's side.
SWING_BOWS = (-0.02, -0.04, -0.06, -0.08, 0.02, 0.04)
#: Radii of the thigh and shank collision cylinders (robot/README.md) [m], as the planner
#: approximates them by their axes.
THIGH_RADIUS = 0.02
SHANK_RADIUS = 0.018
_NO_FEET = np.empty((0, 3))
#: Where along a thigh or shank the planner samples its axis (fractions from its top).
_LINK_SAMPLES = np.linspace(0.0, 1.0, 7)


@njit(cache=True)
def _fit_height_of(
    base: np.ndarray, rot: np.ndarray, feet: np.ndarray, hips: np.ndarray, limit: float
) -> float:
    """:meth:`GaitBuilder.fit_height`, compiled: ``hips`` (4, 4) holds each leg's hip in the
    base (3) and its lateral offset."""
    z = base[2]
    for _ in range(20):
        worst = -np.inf
        for i in range(4):
            p2 = 0.0
            for c in range(3):
                local = (
                    (feet[i, 0] - base[0]) * rot[0, c]
                    + (feet[i, 1] - base[1]) * rot[1, c]
                    + (feet[i, 2] - z) * rot[2, c]
                ) - hips[i, c]
                p2 += local * local
            worst = max(worst, math.sqrt(max(p2 - hips[i, 3] ** 2, 0.0)))
        excess = worst - limit
        if excess <= 1e-6:
            break
        z -= excess + 1e-4
    return z


@njit(cache=True)
def _fit_com_kernel(
    com_xy: np.ndarray,
    start: np.ndarray,
    base_z: float,
    quat: np.ndarray,
    feet: np.ndarray,
    landing: np.ndarray,
    knees: np.ndarray,
    hips: np.ndarray,
    limit: float,
    legs: np.ndarray,
    slack: float,
    chain: tuple[np.ndarray, np.ndarray, np.ndarray],
    bodies: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    mass: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`GaitBuilder._fit_com`'s iteration, compiled (``landing`` empty for none).
    Returns the base and, where the IK refused a target, the feet in the base frame it was
    given (4, 3), for :func:`~quadc.ik.solve_legs` to report (else empty)."""
    rot = _quat_to_matrix(quat.reshape(1, 4))[0]
    base = np.array([start[0], start[1], base_z])
    knee_rows = knees.reshape(1, 4).astype(np.float64)
    have_before = False
    before_base = np.zeros(2)
    before_com = np.zeros(2)
    in_base = np.empty((1, 4, 3))
    for _ in range(30):
        base[2] = _fit_height_of(np.array([base[0], base[1], base_z]), rot, feet, hips, limit)
        if landing.shape[0]:
            base[2] = min(base[2], _fit_height_of(base, rot, landing, hips, limit))
        for i in range(4):
            for c in range(3):
                in_base[0, i, c] = (
                    (feet[i, 0] - base[0]) * rot[0, c]
                    + (feet[i, 1] - base[1]) * rot[1, c]
                    + (feet[i, 2] - base[2]) * rot[2, c]
                )
        joints, bad = _solve_feet(in_base, knee_rows, legs, slack)
        if bad.any():
            return base, in_base[0].copy()
        pos, rots, _ = _chain_poses(base.reshape(1, 3), quat.reshape(1, 4), joints, *chain)
        com = _com(pos, rots, bodies[2], bodies[3], bodies[0], bodies[1], mass)[0]
        e0, e1 = com_xy[0] - com[0], com_xy[1] - com[1]
        g0, g1 = 1.0, 1.0
        if have_before:
            m0, m1 = base[0] - before_base[0], base[1] - before_base[1]
            if abs(m0) > 1e-12:
                g0 = min(max((com[0] - before_com[0]) / m0, 0.5), 2.0)
            if abs(m1) > 1e-12:
                g1 = min(max((com[1] - before_com[1]) / m1, 0.5), 2.0)
        have_before = True
        before_base[0], before_base[1] = base[0], base[1]
        before_com[0], before_com[1] = com[0], com[1]
        base[0] += e0 / g0
        base[1] += e1 / g1
        if max(abs(e0), abs(e1)) < 1e-9:
            break
    return base, np.empty((0, 3))


@njit(cache=True)
def _tripod_torques(
    pos: np.ndarray,
    rot: np.ndarray,
    axes: np.ndarray,
    com: np.ndarray,
    support: np.ndarray,
    bodies: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    gravity: float,
    weight: float,
    foot_radius: float,
    effort: np.ndarray,
) -> float:
    """:meth:`GaitBuilder.tripod_torque_fraction`'s arithmetic, compiled, from the poses of
    :func:`~quadc.robot._chain_poses` (positions (21, M, 3), rotations (13, M, 3, 3), joint
    axes (12, M, 3)), the CoM (M, 3) and the three ``support`` legs."""
    masses, levers, pos_rows, rot_rows = bodies
    worst = 0.0
    for s in range(com.shape[0]):
        # Barycentric weights of the CoM's projection in the feet's triangle (Cramer's rule).
        px = np.empty(3)
        py = np.empty(3)
        for k in range(3):
            foot = pos[5 + 5 * support[k], s]
            px[k], py[k] = foot[0], foot[1]
        det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0])
        if det == 0.0:  # three feet in a line hold nothing up
            return np.inf
        w = np.empty(3)
        w[1] = ((com[s, 0] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (com[s, 1] - py[0])) / det
        w[2] = ((px[1] - px[0]) * (com[s, 1] - py[0]) - (com[s, 0] - px[0]) * (py[1] - py[0])) / det
        w[0] = 1.0 - w[1] - w[2]
        for leg in range(4):
            load = 0.0
            for k in range(3):
                if support[k] == leg:
                    load = w[k] * weight
            point = pos[5 + 5 * leg, s].copy()
            point[2] -= foot_radius
            for j in range(3):
                joint = 3 * leg + j
                axis = axes[joint, s]
                origin = pos[2 + 5 * leg + j, s]
                tau = 0.0
                for body in range(1 + 3 * leg + j, 4 + 3 * leg):
                    p = pos[pos_rows[body], s]
                    r = rot[rot_rows[body], s]
                    v = levers[body]
                    cx = p[0] + ((r[0, 0] * v[0] + r[0, 2] * v[2]) + r[0, 1] * v[1]) - origin[0]
                    cy = p[1] + ((r[1, 0] * v[0] + r[1, 2] * v[2]) + r[1, 1] * v[1]) - origin[1]
                    tau += masses[body] * gravity * (axis[0] * cy - axis[1] * cx)
                if load != 0.0:
                    # The vertical load's moment: (a x (point - origin)) . ez.
                    ax_, ay_ = point[0] - origin[0], point[1] - origin[1]
                    tau -= (axis[0] * ay_ - axis[1] * ax_) * load
                worst = max(worst, abs(tau / effort[joint]))
    return worst


@njit(cache=True)
def _find_near(x0: np.ndarray, v: float, right: bool, hint: int) -> int:
    """:func:`~quadc.terrain._find`, first trying piece ``hint`` (the last one found)."""
    if 0 <= hint < x0.size:
        after = hint + 1 >= x0.size
        if right:
            if x0[hint] <= v and (after or x0[hint + 1] > v):
                return hint
        elif x0[hint] < v and (after or x0[hint + 1] >= v):
            return hint
    return _find(x0, v, right)


@njit(cache=True)
def _value_in(
    i: int, x: float, a: np.ndarray, b: np.ndarray, x0: np.ndarray, x1: np.ndarray
) -> float:
    """Piece ``i``'s value at x, as :func:`~quadc.terrain._lookup` interpolates it."""
    u = (x - x0[i]) / (x1[i] - x0[i]) if a[i] != b[i] else 0.0
    return a[i] * (1.0 - u) + b[i] * u


@njit(cache=True, error_model="numpy")
def _leg_gaps(
    hip: np.ndarray,
    knee: np.ndarray,
    foot: np.ndarray,
    loaded: np.ndarray,
    shifts: np.ndarray,
    profile: tuple,
    crawling: bool,
    corners: np.ndarray,
    link: np.ndarray,
    shank_end: float,
) -> np.ndarray:
    """:meth:`GaitBuilder.leg_gaps_off_plan`'s arithmetic, compiled: link points (L, M, 3) of
    the hips, knees and feet, ``loaded`` feet (L, M), the robot moved by each of ``shifts``
    (S,); ``profile`` the terrain's pieces (x0, x1, top at both ends, height at both ends,
    stones, sand); ``link`` the sample fractions (7,) along a link; gaps (S, L) [m]."""
    x0, x1, t0, t1, h0, h1, stones, sand = profile
    right = 0  # the piece holding the last point looked up (from the right)
    across = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    out = np.empty((shifts.size, hip.shape[0]))
    # The highest the terrain under any of these points can be (a little over, for rounding):
    # a point at least the gap found so far above it cannot lower that gap, unlooked at.
    lo, hi = np.inf, -np.inf
    for points in (hip, knee, foot):
        lo = min(lo, points[:, :, 0].min())
        hi = max(hi, points[:, :, 0].max())
    reach = max(THIGH_RADIUS, SHANK_RADIUS)
    lo += shifts.min() - reach - CRAWL_SHANK_LAG
    hi += shifts.max() + reach
    cap = -np.inf
    for i in range(_find(x0, lo, False), _find(x0, hi, True) + 1):
        cap = max(cap, t0[i], t1[i], h0[i], h1[i])
    cap += 1e-6
    for si in range(shifts.size):
        shift = shifts[si]
        for leg in range(hip.shape[0]):
            worst = np.inf
            for m in range(hip.shape[1]):
                hx, hz = hip[leg, m, 0] + shift, hip[leg, m, 2]
                kx, kz = knee[leg, m, 0] + shift, knee[leg, m, 2]
                fx, fz = foot[leg, m, 0] + shift, foot[leg, m, 2]
                strict = loaded[leg, m] and not stones[_find_near(x0, fx, True, right)]
                for part in range(2):
                    radius = THIGH_RADIUS if part == 0 else SHANK_RADIUS
                    if part == 0:
                        ax, az, ux, uz = hx, hz, kx - hx, kz - hz
                    else:
                        ax, az, ux, uz = kx, kz, fx - kx, fz - kz
                    for j in range(link.size):
                        if part == 0:
                            px, pz = ax + link[j] * ux, az + link[j] * uz
                        else:
                            px = ax + link[j] * shank_end * ux
                            pz = az + link[j] * shank_end * uz
                        if pz - radius - cap >= worst:
                            continue
                        under = -np.inf
                        for c in range(across.size):
                            x = px + radius * across[c]
                            right = _find_near(x0, x, True, right)
                            left = _find_near(x0, x, False, right)
                            here = max(
                                _value_in(right, x, t0, t1, x0, x1),
                                _value_in(left, x, t0, t1, x0, x1),
                            )
                            if part == 1:
                                if crawling and strict:
                                    back = x - CRAWL_SHANK_LAG
                                    k = _find(x0, back, True)
                                    if stones[k]:
                                        # The top there, as above.
                                        j = _find(x0, back, False)
                                        here = max(
                                            here,
                                            max(
                                                _value_in(k, back, t0, t1, x0, x1),
                                                _value_in(j, back, t0, t1, x0, x1),
                                            ),
                                        )
                                if sand[right] or (stones[right] and not strict):
                                    here = _value_in(right, x, h0, h1, x0, x1)
                            under = max(under, here)
                        worst = min(worst, pz - radius - under)
                    if part == 0:
                        bx, bz = kx, kz
                    else:
                        bx, bz = kx + shank_end * ux, kz + shank_end * uz
                    for c in range(corners.shape[0]):
                        abx, abz = bx - ax, bz - az
                        apx, apz = corners[c, 0] - ax, corners[c, 1] - az
                        length2 = max(abx * abx + abz * abz, 1e-18)
                        t = min(max((apx * abx + apz * abz) / length2, 0.0), 1.0)
                        dx, dz = apx - t * abx, apz - t * abz
                        worst = min(worst, math.sqrt(dx * dx + dz * dz) - radius)
            out[si, leg] = worst
    return out


@njit(cache=True)
def _region_distance(x: float, z: float, profile: np.ndarray) -> float:
    """Signed distance from (x, z) to the region below a polyline of vertices (P, 2) sorted by
    x, vertical where two share an x [m]: negative inside (below the polyline's top at x, the
    higher side at a vertical)."""
    near = np.inf
    top = -np.inf
    for q in range(profile.shape[0] - 1):
        ax, az = profile[q, 0], profile[q, 1]
        ux, uz = profile[q + 1, 0] - ax, profile[q + 1, 1] - az
        length2 = ux * ux + uz * uz
        t = 0.0
        if length2 > 0.0:
            t = min(max(((x - ax) * ux + (z - az) * uz) / length2, 0.0), 1.0)
        dx, dz = x - ax - t * ux, z - az - t * uz
        near = min(near, math.sqrt(dx * dx + dz * dz))
        if ux > 0.0 and ax <= x <= ax + ux:
            top = max(top, az + (x - ax) * uz / ux)
    return -near if z < top else near


@njit(cache=True)
def _region_distances(points: np.ndarray, profile: np.ndarray) -> np.ndarray:
    """:func:`_region_distance` of points (K, 2) (K,) [m]."""
    out = np.empty(points.shape[0])
    for k in range(points.shape[0]):
        out[k] = _region_distance(points[k, 0], points[k, 1], profile)
    return out


@njit(cache=True)
def _body_profile_gap(
    base: np.ndarray,
    pitch: np.ndarray,
    local: np.ndarray,
    radius: np.ndarray,
    half: np.ndarray,
    profile: np.ndarray,
) -> float:
    """Smallest gap between a body and the region below a polyline in the x–z plane [m],
    negative where they overlap, over M poses.

    The body is the union of discs (centres ``local`` (K, 2) in the base frame, radii (K,);
    radius 0 for a point) and the box of half size ``half`` (x, z) about the base. For each
    pose (base (M, 3), pitch (M,), REP-103), the discs' centres against the region
    (:func:`_region_distance`) and the polyline's vertices against the box (its signed
    distance, by the checker's :func:`~quadc.check.kernels._beyond_faces`). Exact for convex
    shapes against a polyline region: their nearest points are vertices of one of them, or a
    disc's centre's foot on a segment.
    """
    worst = np.inf
    for i in range(base.shape[0]):
        c = math.cos(pitch[i])
        s = math.sin(pitch[i])
        bx = base[i, 0]
        bz = base[i, 2]
        for j in range(local.shape[0]):
            x = bx + c * local[j, 0] + s * local[j, 1]
            z = bz - s * local[j, 0] + c * local[j, 1]
            worst = min(worst, _region_distance(x, z, profile) - radius[j])
        for q in range(profile.shape[0]):
            dx = profile[q, 0] - bx
            dz = profile[q, 1] - bz
            u = abs(c * dx - s * dz) - half[0]
            w = abs(s * dx + c * dz) - half[1]
            # The profile is the same across y: no face there bounds the box.
            worst = min(worst, _beyond_faces(u, -np.inf, w))
    return worst


class GaitError(InfeasibleError):
    """The gait cannot go on: it names where (x) and why."""

    def __init__(self, where: str, problem: str) -> None:
        self.where = where
        self.problem = problem
        super().__init__(f"{where}: {problem}")


class LegTerrainError(GaitError):
    """A leg other than its foot, or the body, would meet the terrain."""


@dataclass(frozen=True)
class Balance:
    """Result of a balance evaluation of a motion: the smallest margin and where."""

    margin: float
    sigma: float


def _swing_heights(
    stance: Stance, leg: int, target: np.ndarray, clearance: float
) -> tuple[float, float]:
    """A swing's first heights [m] above its start and its landing (:meth:`GaitBuilder.
    swing_piece`): ``clearance`` and 2 cm over the higher of the two."""
    start = stance.feet[leg]
    top_start = max(float(start[2]), float(target[2]))
    lift = clearance + 0.02 + max(0.0, top_start - float(start[2]))
    land = clearance + 0.02 + max(0.0, top_start - float(target[2]))
    return lift, land


def _off_plan(shift: float) -> str:
    """``shift`` [m] along x as the robot's place against its plan: "3.5 cm behind its plan"."""
    return f"{abs(shift) * 100:.1f} cm {'behind' if shift < 0 else 'ahead of'} its plan"


class GaitBuilder:
    """The current stance and the pieces so far.

    Args:
        robot: the robot.
        terrain: the course.
        stance: where the robot starts.
        margin: the check's stability margin [m]; the planner keeps PLAN_MARGIN_EXTRA more.
    """

    def __init__(self, robot: Robot, terrain: Terrain, stance: Stance, margin: float) -> None:
        self.robot = robot
        self.terrain = terrain
        self.stance = stance
        self.pieces: list[Piece] = []
        #: Per piece so far: whether the robot has crawled by its end, and how far ahead of
        #: its plan the replay is expected to be by then [m] (see creep_behind).
        self._creep_state: list[tuple[bool, float]] = []
        self.margin = margin + PLAN_MARGIN_EXTRA
        self.events: list[tuple[float, str]] = []  # (body x, what) for the plan summary
        #: Least gap a landed leg keeps to the terrain [m] (see LANDED_LEG_CLEARANCE); the
        #: walking gait lowers it to LEG_TERRAIN_CLEARANCE where no foothold keeps more.
        self.landed_clearance = LANDED_LEG_CLEARANCE
        #: Whether a walking step's swing and landed leg must also keep clear with the robot
        #: off its plan (:meth:`creep_gap`, :meth:`_landed_clear`); the walking gait turns it
        #: off, as its last resort, where no foothold near the chosen one does.
        self.creep_checks = True
        #: Called with each piece once no backtracking can take it back (:meth:`settle`).
        self.on_settled: Callable[[Piece], object] | None = None
        self._settled = 0

    # -- geometry -------------------------------------------------------------------------
    def hip_x(self, leg: int, base_x: float | None = None) -> float:
        """World x of a leg's HAA joint for a level body at ``base_x`` [m]."""
        x = self.stance.base[0] if base_x is None else base_x
        return float(x + self.robot.legs[LEGS[leg]].hip_in_base[0])

    def foot_y(self, leg: int) -> float:
        """Standard lateral position of a foot centre [m]."""
        geo = self.robot.legs[LEGS[leg]]
        return float(geo.hip_in_base[1] + geo.lateral)

    def foot_on_ground(self, leg: int, x: float) -> np.ndarray:
        """Foot centre standing on the support surface at x (3,) [m].

        The sphere rests where it first touches the profile under it: z = max over its width of
        height(x + u) + sqrt(r² - u²) — r / cos(angle) on a slope, and exact at a kink.
        """
        r = self.robot.foot_radius
        u = np.linspace(-r, r, 81)
        z = float((self.terrain.height(x + u) + np.sqrt(np.maximum(r * r - u * u, 0.0))).max())
        return np.array([x, self.foot_y(leg), z])

    def safe_foot(self, leg: int, desired_x: float, where: str) -> np.ndarray:
        """Foot centre on the safe foothold nearest ``desired_x`` (edges and holes avoided)."""
        from quadc.gaits.climbing import foothold_intervals

        best = None
        for x0, x1 in foothold_intervals(self.terrain, self.robot):
            x = min(max(desired_x, x0), x1)
            if best is None or abs(x - desired_x) < abs(best - desired_x):
                best = x
        if best is None or abs(best - desired_x) > 0.15:
            raise GaitError(where, f"{LEGS[leg]} has no safe foothold near x = {desired_x:.3f} m")
        return self.foot_on_ground(leg, best)

    def normals_under(self, feet: np.ndarray) -> np.ndarray:
        """Surface normals (4, 3) under foot centres (4, 3): tilted on slopes, else up."""
        return self.normal_at(feet[:, 0])

    @cached_property
    def normal_at(self) -> SurfaceNormals:
        """Surface normals (..., 3) under foot centres at x (...,), as the checks take them."""
        return SurfaceNormals(*self.terrain.slope_pieces())

    def body_move(
        self, stance: Stance, base: np.ndarray, pitch: float, **labels: object
    ) -> BodyMove:
        """A BodyMove from ``stance`` whose loaded feet roll (see :class:`BodyMove`)."""
        return BodyMove(
            stance,
            base,
            pitch,
            robot=self.robot,
            normals=self.normals_under(stance.feet),
            normal_at=self.normal_at,
            **labels,  # type: ignore[arg-type]
        )

    # -- pieces -----------------------------------------------------------------------------
    def mark(self) -> tuple[int, Stance, int]:
        """Where the plan is now, for :meth:`undo`."""
        return len(self.pieces), self.stance, len(self.events)

    def settle(self) -> None:
        """No backtracking takes back the pieces so far: hand the new ones to
        :attr:`on_settled` (the gaits call it after each cycle, the compiler after each
        action)."""
        if self.on_settled is not None:
            for piece in self.pieces[self._settled :]:
                self.on_settled(piece)
        self._settled = len(self.pieces)

    def undo(self, mark: tuple[int, Stance, int]) -> None:
        """Take back every piece and event added since ``mark``."""
        if mark[0] < self._settled:
            raise RuntimeError("a settled piece cannot be taken back")
        del self.pieces[mark[0] :], self.events[mark[2] :]
        del self._creep_state[mark[0] :]
        self.stance = mark[1]

    def add(self, piece: Piece, where: str = "") -> Piece:
        """Append a piece after checking its reach, joint limits and legs' terrain clearance."""
        self.validate(piece, where)
        self.pieces.append(piece)
        self.stance = piece.end
        return piece

    def validate(self, piece: Piece, where: str = "") -> None:
        """Raise GaitError unless a piece stays in reach, in the joint limits and clear of the
        terrain with every thigh and shank and with the body."""
        x = float(piece.start.base[0])
        where = where or f"x = {x:.3f} m ({piece.gait})"
        try:
            piece.evaluate(self.robot, _VALIDATE)
        except (UnreachableError, JointLimitError) as err:
            raise GaitError(where, str(err)) from err
        gaps = self.leg_gaps(piece, range(4))
        leg = int(np.argmin(gaps))
        if gaps[leg] < LEG_TERRAIN_CLEARANCE:
            raise LegTerrainError(
                where,
                f"{LEGS[leg]}'s thigh or shank comes within {gaps[leg] * 1000:.1f} mm of the "
                "terrain",
            )
        clearance = self.body_terrain_clearance(piece)
        if clearance < BODY_TERRAIN_FLOOR:
            raise LegTerrainError(
                where, f"the body comes within {clearance * 1000:.1f} mm of the terrain"
            )

    def foot_clearance(self, piece: Piece, legs: Iterable[int], shift: float = 0.0) -> float:
        """Smallest gap between the legs' foot spheres and the terrain's top along a piece [m],
        exactly in the x–z profile, on a grid fine enough (:data:`_FOOT_GRID`) that a foot
        swept past an edge's corner between two points comes no nearer than a millimetre
        less; ``shift`` [m] moves the robot along x first (a body off its plan)."""
        kin, _ = self._kinematics(piece, _FOOT_GRID)
        centres = kin.feet()[:, list(legs)].reshape(-1, 3) + np.array([shift, 0.0, 0.0])
        return float(self.foot_gaps(centres).min())

    def foot_gaps(self, centres: np.ndarray) -> np.ndarray:
        """Gaps (M,) between foot spheres at ``centres`` (M, 3) and the terrain's top, exactly
        in the x–z profile (:func:`_region_distance`) [m]; negative inside."""
        points = np.ascontiguousarray(centres[:, [0, 2]])
        return _region_distances(points, self.terrain.top_profile) - self.robot.foot_radius

    def leg_clearance(
        self, piece: Piece, legs: Iterable[int], sigma: np.ndarray = _CLEARANCE, shift: float = 0.0
    ) -> float:
        """Smallest gap between the legs' thighs and shanks and the terrain along a piece [m]
        (:meth:`leg_gaps`, the least of them; inf for no legs)."""
        gaps = self.leg_gaps(piece, legs, sigma, shift)
        return float(gaps.min()) if gaps.size else math.inf

    def leg_gaps(
        self, piece: Piece, legs: Iterable[int], sigma: np.ndarray = _CLEARANCE, shift: float = 0.0
    ) -> np.ndarray:
        """Smallest gap between each leg's thigh and shank and the terrain along a piece (L,)
        [m], in the order of ``legs``; ``shift`` [m] moves the robot along x first (a body off
        its plan).

        Link axes are sampled from the hip to the knee and on to where the shank's cylinder
        ends above the foot, each point allowed its link's radius. The terrain is its top
        (sand's rim, the largest stone), except for shanks over a case: over stones, which may
        meet a loose stone, only the case floor counts unless the shank's foot is loaded off
        the case (and while crawling, the largest stone up to :data:`CRAWL_SHANK_LAG` behind
        then counts too); over sand, its surface where the feet sink (and the walls' rims).
        """
        return self.leg_gaps_off_plan(piece, legs, sigma, (shift,))[0]

    def leg_gaps_off_plan(
        self, piece: Piece, legs: Iterable[int], sigma: np.ndarray, shifts: Sequence[float]
    ) -> np.ndarray:
        """:meth:`leg_gaps` with the robot moved along x by each of ``shifts`` [m] (S, L)."""
        kin, _ = self._kinematics(piece, sigma)
        leg_list = list(legs)
        if not leg_list:
            return np.zeros((len(shifts), 0))
        names = [LEGS[leg] for leg in leg_list]
        hip, knee, foot = (
            np.stack([kin.positions[f"{name}_{link}"] for name in names])
            for link in ("THIGH", "SHANK", "FOOT")
        )
        # Link axes sampled from the hip to the knee and on to where the shank's cylinder
        # ends above the foot, each point against the highest terrain across its link's
        # width (a wall beside it counts), then the edges' corners against the axes in the
        # x–z plane (beside a steep link a corner comes nearer than the terrain below).
        # Over a stones case a shank may meet a loose stone only where its foot reaches for
        # the case floor among them (the checker allows it; DESIGN §3): there only the floor
        # counts. A loaded foot that stands off the case — a sprawled front foot just past
        # it, its shank slanting back over the stones — must clear the largest stone, as the
        # checker and the physics hold it; crawling, which lags its plan (MuJoCo: 4-5 cm at a
        # case's end), the stones up to CRAWL_SHANK_LAG behind such a shank count too. In a
        # sand case the sand a foot sinks into: the end of its shank sinks with it.
        return _leg_gaps(
            hip,
            knee,
            foot,
            np.ascontiguousarray(piece.flags(sigma)[0][:, leg_list].T),
            np.asarray(shifts, dtype=float),
            self.terrain.piece_table,
            piece.gait == "crawling",
            self._corners,
            _LINK_SAMPLES,
            1.0 - self.robot.foot_radius / self.robot.legs["LF"].shank,
        )

    def _kinematics(self, piece: Piece, sigma: np.ndarray) -> tuple[Kinematics, np.ndarray]:
        """Link poses and CoM (M, 3) along a piece at one of the planner's σ grids, kept on
        the piece: balance, torque and clearance ask for the same ones."""
        memo = piece.__dict__.setdefault("_kinematics", {})
        key = (id(self.robot), sigma.tobytes())
        if key not in memo:
            points = piece.evaluate(self.robot, sigma)
            kin = self.robot.kinematics(points.base, pitch_quat(points.pitch), points.joints)
            memo[key] = kin, self.robot.com(kin)
        return memo[key]

    @cached_property
    def _self_shapes(self) -> tuple[RobotGeometry, dict[int, list[tuple[int, int]]]]:
        """The checker's collision shapes, and per leg the pairs (its thigh or shank, the
        body's box or the wheel at its corner) a leg's own motion can bring together."""
        geom = RobotGeometry(self.robot)
        index = {s.link: i for i, s in enumerate(geom.shapes)}
        pairs: dict[int, list[tuple[int, int]]] = {}
        for k, name in enumerate(LEGS):
            pairs[k] = []
            for part in ("THIGH", "SHANK"):
                for other in ("base", f"{name}_WHEEL"):
                    a, b = index[f"{name}_{part}"], index[other]
                    # In the checker's order (its self_pairs): measured as it measures them.
                    pairs[k].append((min(a, b), max(a, b)))
        return geom, pairs

    def body_clearance(
        self, piece: Piece, legs: Iterable[int], sigma: np.ndarray = _CLEARANCE
    ) -> float:
        """Smallest gap between the legs' thighs and shanks and the body (its box, the wheel
        at the leg's corner) along a piece at ``sigma`` [m], as the checker measures it (its
        bounds, and the exact distance where they come within SELF_CLEARANCE)."""
        kin, _ = self._kinematics(piece, sigma)
        geom, pairs = self._self_shapes
        wanted = [pair for leg in legs for pair in pairs[leg]]
        if not wanted:
            return math.inf
        shapes = sorted({g for pair in wanted for g in pair})
        placed = dict(zip(shapes, geom.poses(kin, shapes), strict=True))
        return float(pair_gaps(geom, wanted, placed, SELF_CLEARANCE).min())

    def body_terrain_clearance(self, piece: Piece, shift: float = 0.0) -> float:
        """Smallest gap between the body (its box and its wheels) and the terrain's top along a
        piece that does not rest on the wheels [m], in the x–z profile; negative inside; with
        the robot ``shift`` [m] along x off its plan.

        Exact for a polyline terrain (:func:`_body_profile_gap`). Only pieces that move the body
        are measured: one that holds it (a swing, a joint move) holds it where the move before
        it was measured.
        """
        if not isinstance(piece, BodyMove) or piece.start.body_contact or piece.end.body_contact:
            return np.inf
        base, pitch = piece.body_path(_CLEARANCE)
        base = base + np.array([shift, 0.0, 0.0])
        return _body_profile_gap(base, pitch, *self._body_outline, self.terrain.top_profile)

    def body_creep_clearance(self, piece: Piece) -> float:
        """The body's least gap to the terrain along a walking or climbing body move with the
        robot off its plan, REPLAY_CREEP ahead or :meth:`creep_behind` behind [m] (inf for other
        gaits and with ``creep_checks`` off). Up steep stairs, pitched 27°, a wheel planned
        18-24 mm above the next tread touched it with the robot 2.9 cm ahead."""
        if piece.gait not in _STEPPING_GAITS or not self.creep_checks:
            return math.inf
        return min(self.body_terrain_clearance(piece, shift) for shift in self.off_plan())

    @cached_property
    def _body_outline(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The body in the base frame's x–z plane: the wheels' centres and the box's lower
        corners (6, 2), their radii (6,) and the box's half size (2,) [m]."""
        r = self.robot
        half = r.body_size[[0, 2]] / 2
        local = np.concatenate([r.wheel_in_base[:, [0, 2]], [-half, half * [1.0, -1.0]]])
        return local, np.array([r.wheel_radius] * 4 + [0.0, 0.0]), half

    @cached_property
    def _corners(self) -> np.ndarray:
        """Upper corners (x, z) of the terrain's edges (K, 2) [m]."""
        return np.array([(e.x, e.z_high) for e in self.terrain.edges]).reshape(-1, 2)

    def com_along(self, piece: Piece, sigma: np.ndarray = _PROBE) -> np.ndarray:
        """CoM (M, 3) of the robot along a piece."""
        return self._kinematics(piece, sigma)[1]

    def balance_of(self, piece: Piece, support: np.ndarray) -> Balance:
        """Smallest margin of the CoM over the support polygon of ``support`` feet (4,)."""
        com = self.com_along(piece)
        hull = convex_hull(piece.start.feet[support, :2])
        margins = polygon_margins(hull, com[:, :2])
        k = int(np.argmin(margins))
        return Balance(float(margins[k]), float(_PROBE[k]))

    def tripod_torque_fraction(self, piece: Piece, support: np.ndarray) -> float:
        """Largest |τ|/τmax along a piece standing on three feet, loads by geometry alone.

        On three point feet the vertical loads are fixed by the CoM's barycentric coordinates
        in their triangle; with no tangential forces τ = g(q) - Σ Jᵀ f for those loads. This is
        what stiff position-controlled legs produce, not the friction-aided optimum the
        check's QP finds.
        """
        legs = np.flatnonzero(support)
        if legs.size != 3:
            return 0.0
        kin, com = self._kinematics(piece, _PROBE)
        assert kin.chain is not None  # the robot's own kinematics
        robot = self.robot
        return float(
            _tripod_torques(
                *kin.chain,
                com,
                legs,
                robot.com_bodies,
                robot.gravity,
                robot.mass * robot.gravity,
                robot.foot_radius,
                robot.effort_limit,
            )
        )

    def clearance_of(self, piece: FeetMove, clearance: float) -> float:
        """How far a swing falls short of its clearance (<= 0: it clears) [m].

        The moving foot spheres must never dip into the terrain's top (under their whole
        footprint), and must clear it by ``clearance`` once they are more than a foot radius
        (plus 2 cm) away, horizontally, from where they lifted off and where they land; between
        lifting off and coming down they keep FREE_FOOT_CLEARANCE from it (exactly, in the x–z
        profile).
        """
        sigma = np.linspace(0.0, 1.0, 61)
        feet = piece.foot_paths(sigma)
        worst = -np.inf
        for leg in np.flatnonzero(piece.moving):
            path = feet[:, leg]
            away = np.minimum(np.abs(path[:, 0] - path[0, 0]), np.abs(path[:, 0] - path[-1, 0]))
            far = away > self.robot.foot_radius + 0.02
            # Away from its footholds a foot clears the top (sand's rim, the largest stone);
            # at them it may sink to the loaded surface it stands on.
            short = np.where(
                far,
                clearance - self.sphere_gap(path),
                -FOOTHOLD_TOLERANCE - self.sphere_gap(path, self.terrain.height),
            )
            worst = max(worst, float(short.max()))
            # Once clear of the terrain, the foot stays clear until it comes down to land:
            # rising beside a riser it must not graze the riser's corner (the checker takes a
            # free foot within its contact tolerance for one resting on the terrain).
            gap = self.foot_gaps(path)
            clear = np.flatnonzero(gap > FREE_FOOT_CLEARANCE)
            if clear.size:
                between = gap[clear[0] : clear[-1] + 1]
                worst = max(worst, FREE_FOOT_CLEARANCE - float(between.min()))
        return worst

    def sphere_gap(self, centres: np.ndarray, surface=None) -> np.ndarray:
        """Vertical gap (M,) between foot spheres at ``centres`` (M, 3) and the terrain's top.

        Exact in the x–z profile: the sphere's underside z_c - sqrt(r² - u²) against the top
        at x_c + u, over the sphere's width; 0 for a foot standing tangent on a slope.
        """
        r = self.robot.foot_radius
        u = np.linspace(-r, r, 11)
        underside = centres[:, 2:3] - np.sqrt(np.maximum(r * r - u * u, 0.0))[None, :]
        xs = centres[:, 0:1] + u[None, :]
        top = (surface or self.terrain.top)(xs.ravel()).reshape(xs.shape)
        return (underside - top).min(axis=1)

    def solvable(self, stance: Stance) -> bool:
        try:
            stance.solve(self.robot)
        except (UnreachableError, JointLimitError):
            return False
        return True

    # -- verbs ------------------------------------------------------------------------------
    def move_body(
        self,
        base: np.ndarray,
        pitch: float,
        *,
        gait: str,
        configuration: str | None = None,
        body_contact: bool | None = None,
    ) -> Piece:
        """Move the body in a straight line with the loaded feet planted (rolling)."""
        if (
            np.abs(np.asarray(base) - self.stance.base).max() < 1e-12
            and abs(pitch - self.stance.pitch) < 1e-12
            and (body_contact is None or body_contact == self.stance.body_contact)
        ):
            return (
                self.pieces[-1]
                if self.pieces
                else self.body_move(self.stance, base, pitch, gait=gait)
            )
        try:
            piece = self.body_move(
                self.stance,
                base,
                pitch,
                gait=gait,
                configuration=configuration,
                body_contact=body_contact,
            )
        except (UnreachableError, JointLimitError) as err:
            raise GaitError(f"x = {float(self.stance.base[0]):.3f} m ({gait})", str(err)) from err
        return self.add(piece)

    def shift_for(
        self,
        lifted: list[int],
        motion: Callable[[Stance], list[Piece]],
        *,
        base_z: float,
        pitch: float,
        desired_x: float,
        gait: str,
        where: str,
        landing: np.ndarray | None = None,
        raised: int = 0,
        preview: Callable[[Stance], list[Piece]] | None = None,
    ) -> None:
        """Shift the body so the CoM stays inside the other feet's support along ``motion``.

        Args:
            lifted: the legs that will leave the ground.
            motion: builds the pieces that follow the shift from the shifted stance (so their
                CoM can be evaluated before anything is committed).
            base_z: base height for the shift [m].
            pitch: body pitch for the shift [rad].
            desired_x: where the body would like its CoM in x (progress) [m].
            gait: gait label of the shift.
            where: for error messages.
            landing: where the lifted feet will land (4, 3), so that the body is low enough
                for them too.
            raised: how many times the body has been raised by BODY_RAISE because a leg
                met it (down steep stairs, a hind leg on the tread above).
            preview: builds, cheaply, the pieces ``motion`` most often builds (a swing's
                plain curve, without the search for one that clears the terrain): where the
                CoM would leave the margin along them, the shift goes deeper into the
                triangle at once, as it would after ``motion``'s own pieces fall short.
        """
        support = np.ones(4, dtype=bool)
        support[lifted] = False
        feet_xy = self.stance.feet[support, :2]
        margin = self.margin_on(self.stance.feet[support])
        want = margin
        target = np.array([desired_x, 0.0])
        best: tuple[float, list[Piece]] | None = None  # (torque, pieces) of balanced options
        # The same, of balanced options whose body would meet the terrain off its plan.
        unsure: tuple[float, list[Piece]] | None = None
        met: float | None = None  # the body's gap to the terrain where a trial met it [m]
        for _ in range(12):
            try:
                com_xy = inset_point(feet_xy, target, want)
            except ValueError:  # no deeper point in this triangle
                break
            try:
                base, pitch = self._base_for_com(com_xy, base_z, pitch, landing)
                trial = Stance(
                    base,
                    pitch,
                    self.stance.feet,
                    self.stance.knees,
                    self.stance.contacts,
                    self.stance.body_contact,
                    self.stance.configuration,
                    gait,
                )
                trial.solve(self.robot)
                shift = self.body_move(self.stance, base, pitch, gait=gait)
                shift_clear = self.body_terrain_clearance(shift)
                if preview is not None:
                    quick = preview(shift.end)
                    short = min((self.balance_of(p, support).margin for p in quick), default=np.inf)
                    clear = min([shift_clear] + [self.body_terrain_clearance(p) for p in quick])
                    if short < margin - 1e-9 and clear >= BODY_TERRAIN_FLOOR:
                        torque = max(
                            (self.tripod_torque_fraction(p, support) for p in quick), default=0.0
                        )
                        want += max(margin - short, 0.0) + 0.002
                        if torque > PLAN_TORQUE_FRACTION:
                            want += 0.01
                        continue
                pieces = motion(shift.end)
                clear = min([shift_clear] + [self.body_terrain_clearance(p) for p in pieces])
                if clear < BODY_TERRAIN_FLOOR:
                    # The body would meet the terrain: the CoM further back in the triangle.
                    met = clear
                    target[0] -= BODY_SHIFT_BACK
                    continue
                worst = min((self.balance_of(p, support).margin for p in pieces), default=np.inf)
                torque = max((self.tripod_torque_fraction(p, support) for p in pieces), default=0.0)
            except (UnreachableError, JointLimitError) as err:
                raise GaitError(
                    where, f"no body position over the support feet reaches: {err}"
                ) from err
            if worst >= margin - 1e-9:
                if self.body_creep_clearance(shift) < BODY_TERRAIN_FLOOR:
                    # Off its plan the body would meet the terrain: the CoM further back, and
                    # this option only if none clears.
                    if unsure is None or torque < unsure[0]:
                        unsure = (torque, [shift, *pieces])
                    target[0] -= BODY_SHIFT_BACK
                    continue
                if best is None or torque < best[0]:
                    best = (torque, [shift, *pieces])
                if torque <= PLAN_TORQUE_FRACTION:
                    break
            # Deeper into the triangle: a larger margin, and loads spread over the three feet.
            want += max(margin - worst, 0.0) + 0.002
            if torque > PLAN_TORQUE_FRACTION:
                want += 0.01
        best = best or unsure
        if best is None and met is not None:
            raise LegTerrainError(
                where,
                f"every body position over the support feet brings the body within "
                f"{met * 1000:.1f} mm of the terrain while {', '.join(LEGS[k] for k in lifted)} "
                "is lifted",
            )
        if best is None or best[0] > PLAN_TORQUE_FRACTION_MAX:
            raise GaitError(
                where,
                f"no body position keeps a {margin:.3f} m margin and the joints under "
                f"{PLAN_TORQUE_FRACTION_MAX:.0%} of their torque while "
                f"{', '.join(LEGS[k] for k in lifted)} is lifted",
            )
        # The shift moves every leg (a straight body move: a leg folds or unfolds steadily
        # along it, so a few samples find it), each held against the body's box and wheels;
        # after it only the lifted legs move, and a swing holds itself clear of the body.
        chosen = best[1][0]
        if self.body_clearance(chosen, range(4), _SHIFT_SELF) < SELF_CLEARANCE:
            if raised >= BODY_RAISES:
                legs = [
                    LEGS[k]
                    for k in range(4)
                    if self.body_clearance(chosen, [k], _SHIFT_SELF) < SELF_CLEARANCE
                ]
                raise GaitError(
                    where,
                    f"the thigh or shank of {' and '.join(legs)} would meet the body (its box "
                    f"or a wheel) while {', '.join(LEGS[k] for k in lifted)} is lifted, however "
                    "high the body",
                )
            self.shift_for(
                lifted,
                motion,
                base_z=base_z + BODY_RAISE,
                pitch=pitch,
                desired_x=desired_x,
                gait=gait,
                where=where,
                landing=landing,
                raised=raised + 1,
                preview=preview,
            )
            return
        for p in best[1]:
            self.validate(p, where)
        for p in best[1]:
            self.pieces.append(p)
            self.stance = p.end

    def margin_on(self, feet: np.ndarray) -> float:
        """The margin [m] a body shift keeps over support ``feet`` (K, 3): :attr:`margin`, and
        SLOPE_MARGIN_RATE more per unit of the largest change of grade within
        GRADE_CHANGE_REACH of one of them on flat or sloped ground, up to SLOPE_MARGIN_MAX."""
        x = feet[:, 0]
        near = x[:, None] + np.array([-GRADE_CHANGE_REACH, 0.0, GRADE_CHANGE_REACH])
        grade = np.tan(self.terrain.slope_angle(near))
        even = np.isin(self.terrain.kind(near), _EVEN_GROUND).all(axis=1)
        change = np.abs(grade - grade[:, 1:2]).max(axis=1)
        worst = float(change[even].max(initial=0.0))
        return self.margin + min(SLOPE_MARGIN_RATE * worst, SLOPE_MARGIN_MAX)

    def leg_spans(self, base: np.ndarray, pitch: float, feet: np.ndarray) -> np.ndarray:
        """In-plane hip–foot spans (4,) of feet (4, 3) for a body pose [m]."""
        rot = quat_to_matrix(pitch_quat(np.array([pitch])))[0]
        feet_in_base = (feet - base) @ rot
        spans = np.empty(4)
        for i, name in enumerate(LEGS):
            geo = self.robot.legs[name]
            p = feet_in_base[i] - geo.hip_in_base
            spans[i] = np.sqrt(max(float(p @ p) - geo.lateral**2, 0.0))
        return spans

    def fit_height(self, base: np.ndarray, pitch: float, feet: np.ndarray) -> float:
        """The base height, lowered until no planted leg is stretched beyond the span limit."""
        geo = self.robot.legs["LF"]
        limit = SPAN_LIMIT_FRACTION * (geo.thigh + geo.shank)
        z = float(base[2])
        for _ in range(20):
            trial = np.array([base[0], base[1], z])
            excess = float(self.leg_spans(trial, pitch, feet).max()) - limit
            if excess <= 1e-6:
                break
            z -= excess + 1e-4
        return z

    def _base_for_com(
        self, com_xy: np.ndarray, base_z: float, pitch: float, landing: np.ndarray | None = None
    ) -> tuple[np.ndarray, float]:
        """Base position (3,) and pitch whose CoM projects onto ``com_xy``, the feet planted.

        The height is Rule 2's ``base_z``, lowered at every step as far as the planted feet (and
        the ``landing`` ones) need to stay within the span limit. The pitch is Rule 1's, unless
        the body's underside or a wheel then comes within :data:`BODY_CLEARANCE` of the terrain
        (steep stairs going down bring the hind wheels onto the landing above, where the front
        legs, stretched down the stairs, cannot lift the body): the body turns about its centre,
        away from the terrain at its low end, until it clears.
        """
        for _ in range(4):
            base = self._fit_com(com_xy, base_z, pitch, landing)
            rot = quat_to_matrix(pitch_quat(np.array([pitch])))[0]
            deficit, lever = self._body_deficit(base, rot)
            if deficit <= 0.0 or abs(lever) < 0.05:
                break
            pitch += np.sign(-lever) * (deficit + 1e-4) / abs(lever)
        return base, pitch

    def _body_deficit(self, base: np.ndarray, rot: np.ndarray) -> tuple[float, float]:
        """How far the body's underside and wheels are below BODY_CLEARANCE over the terrain's
        top [m], and the x of the lowest such point in the base frame [m]."""
        r = self.robot
        half = r.body_size / 2
        corners = np.array(
            [[sx * half[0], sy * half[1], -half[2]] for sx in (-1, 1) for sy in (-1, 1)]
        )
        local = np.concatenate([corners, r.wheel_in_base])
        points = base + local @ rot.T
        points[4:, 2] -= r.wheel_radius  # a wheel's lowest point, whatever the pitch
        gap = np.nan_to_num(self.terrain.top(points[:, 0]), nan=-np.inf) + BODY_CLEARANCE
        short = gap - points[:, 2]
        k = int(np.argmax(short))
        return float(short[k]), float(local[k, 0])

    def _fit_com(
        self, com_xy: np.ndarray, base_z: float, pitch: float, landing: np.ndarray | None
    ) -> np.ndarray:
        """Base position (3,) whose CoM projects onto ``com_xy`` at this pitch (see above):
        the height fitted to the feet (:meth:`fit_height`), then a secant step on the rate at
        which the CoM follows the base, per axis (below 1: the planted legs lag behind it),
        where the last pass measured it, until the CoM is within 1 nm."""
        robot = self.robot
        geo = robot.legs["LF"]
        base, refused = _fit_com_kernel(
            np.asarray(com_xy, dtype=float),
            np.asarray(self.stance.base, dtype=float),
            float(base_z),
            pitch_quat(np.array([pitch]))[0],
            np.ascontiguousarray(self.stance.feet, dtype=float),
            np.ascontiguousarray(landing, dtype=float) if landing is not None else _NO_FEET,
            np.asarray(self.stance.knees, dtype=np.int64),
            self._hips,
            SPAN_LIMIT_FRACTION * (geo.thigh + geo.shank),
            _leg_table(robot),
            _REACH_SLACK,
            robot.chain,
            robot.com_bodies,
            robot.mass,
        )
        if refused.size:  # the IK refused a target: solve_legs says which, and why
            solve_legs(robot, refused, self.stance.knees)
        return base

    @cached_property
    def _hips(self) -> np.ndarray:
        """Each leg's hip in the base (3) and its lateral offset, (4, 4) [m]."""
        return np.array(
            [[*self.robot.legs[name].hip_in_base, self.robot.legs[name].lateral] for name in LEGS]
        )

    def swing_piece(
        self,
        stance: Stance,
        leg: int,
        target: np.ndarray,
        *,
        gait: str,
        clearance: float = SWING_CLEARANCE,
        where: str = "",
        configuration: str | None = None,
    ) -> FeetMove:
        """A swing of one foot to ``target`` that clears the terrain by ``clearance``.

        The foot rises higher until it clears the terrain. A foot climbing a face that the
        curve would pass nearer than RISING_FACE_GAP rises past it first, moving back from it
        or straight up, when that clears too (:meth:`rising_room`, :meth:`_face_room`). A
        swing that would bring the leg's thigh or shank within SELF_CLEARANCE of the body (a
        foot lifted high beside a body shifted and pitched over steep stairs) bows its path
        sideways by the first of SWING_BOWS that keeps it clear, or fails (GaitError). A
        walking or climbing swing whose foot would not clear the terrain with the robot off
        its plan (:meth:`creep_clear`) comes down straight over its landing past the face it
        steps down from (:meth:`falling_room`), or rises higher, where that clears; else it
        fails with a LegTerrainError while ``creep_checks`` is on (the walking gait then tries
        the nudged footholds), and the first swing that fits is kept where it is off.
        """
        lift, land = _swing_heights(stance, leg, target, clearance)
        drop = 0.0

        def swings(bow: float = 0.0) -> list[FeetMove]:
            shape = (target, lift, land, bow, 0.0, 0.0, drop) if drop else (target, lift, land, bow)
            plain = FeetMove(stance, {leg: shape}, gait=gait, configuration=configuration)
            return self._face_room(plain, leg) + [plain]

        def fits(piece: FeetMove) -> bool:
            """Clear of the terrain and of the body; a straight rise or a bow out of reach
            does not fit (the plain curve is tried as it was)."""
            try:
                return (
                    self.clears_terrain(piece, [leg], clearance)
                    and self.body_clearance(piece, [leg]) >= SELF_CLEARANCE
                )
            except (UnreachableError, JointLimitError):
                return False

        def choose() -> FeetMove | None:
            """The first swing of this height that fits, or None where none clears the
            terrain (a higher one may); GaitError where the leg would meet the body."""
            *straight, plain = swings()
            for piece in straight:
                if fits(piece):
                    return piece
            if not self.clears_terrain(plain, [leg], clearance):
                return None
            if self.body_clearance(plain, [leg]) >= SELF_CLEARANCE:
                return plain
            for bow in SWING_BOWS:
                for bowed in swings(bow):
                    if fits(bowed):
                        return bowed
            # A higher swing only raises the thigh further towards the body.
            raise GaitError(
                where,
                f"{LEGS[leg]}'s thigh or shank would meet the body on its swing to "
                f"x = {target[0]:.3f} m",
            )

        # The first swing that fits is kept while others are tried for one whose foot also
        # clears the terrain with the robot off its plan (:meth:`creep_clear`): one that comes
        # down straight past the face it steps down from, where its curve comes nearer than
        # RISING_FACE_GAP to it (:meth:`falling_room`), then higher ones.
        fallback: FeetMove | None = None
        for _ in range(16):
            try:
                chosen = choose()
            except (UnreachableError, JointLimitError, GaitError):
                if fallback is None:
                    raise
                break
            if chosen is not None:
                if self.creep_clear(chosen, leg):
                    return self._landed_clear(chosen, leg, where)
                fallback = fallback or chosen
                if not drop:
                    room, fall = self.falling_room(chosen, leg)
                    if room < RISING_FACE_GAP and fall > 0.0:
                        drop = fall
                        continue
            lift += 0.03
            land += 0.03
        if fallback is not None:
            if self.creep_checks:
                # So that the walking gait tries the nudged footholds first (as for the landed
                # leg, see :meth:`_landed_clear`); where none works, this swing.
                gap, shift = self.creep_gap(fallback, leg)
                if gap < FREE_FOOT_CLEARANCE:
                    raise LegTerrainError(
                        where,
                        f"{LEGS[leg]}'s foot would come within {gap * 1000:.1f} mm of the "
                        f"terrain on its swing to x = {target[0]:.3f} m with the robot "
                        f"{_off_plan(shift)}",
                    )
            return self._landed_clear(fallback, leg, where)
        raise LegTerrainError(
            where, f"{LEGS[leg]} cannot swing clear of the terrain to x = {target[0]:.3f} m"
        )

    def plain_swing(
        self,
        stance: Stance,
        leg: int,
        target: np.ndarray,
        *,
        gait: str,
        clearance: float = SWING_CLEARANCE,
        configuration: str | None = None,
    ) -> FeetMove:
        """The swing :meth:`swing_piece` tries first where no face is near: its plain curve
        at its first height, unchecked."""
        lift, land = _swing_heights(stance, leg, target, clearance)
        shape = (target, lift, land, 0.0)
        return FeetMove(stance, {leg: shape}, gait=gait, configuration=configuration)

    def creep_clear(self, piece: FeetMove, leg: int) -> bool:
        """Whether a walking or climbing swing's foot clears the terrain with the robot off its
        plan (:meth:`creep_gap`; other gaits place their feet where they must: True)."""
        return self.creep_gap(piece, leg)[0] >= FREE_FOOT_CLEARANCE

    def creep_gap(self, piece: FeetMove, leg: int) -> tuple[float, float]:
        """The least gap [m] between a walking or climbing swing's foot and the terrain, over
        the path where the foot is SWING_AIR or more off it as planned, with the robot off its
        plan: REPLAY_CREEP ahead, or behind by :meth:`creep_behind`; and that shift [m] (inf
        and 0 for other gaits)."""
        if piece.gait not in _STEPPING_GAITS:
            return math.inf, 0.0
        path = piece.foot_paths(_FOOT_GRID)[:, leg]
        air = path[self.foot_gaps(path) >= SWING_AIR]
        if not air.size:
            return math.inf, 0.0
        return min(
            (float(self.foot_gaps(air + np.array([shift, 0.0, 0.0])).min()), shift)
            for shift in self.off_plan()
        )

    def off_plan(self) -> tuple[float, float]:
        """Where a walking or climbing step allows the robot to be off its plan along x [m]:
        :meth:`creep_behind` behind it and REPLAY_CREEP ahead."""
        return -self.creep_behind(), REPLAY_CREEP

    def creep_behind(self) -> float:
        """How far behind its plan the replay may be by now [m]: REPLAY_CREEP, or as far as it
        is expected to have crept behind where that is more, and CRAWL_CREEP more once the
        robot has crawled. The expected creep sums each body move's travel: BACKWARD_CREEP_RATE
        behind per metre with every knee backward, FORWARD_CREEP_RATE ahead with every knee
        forward."""
        # Pieces are only appended, and taken back from the end (undo): each piece's state is
        # kept, and only those added since need a look.
        crawled, ahead = self._creep_state[-1] if self._creep_state else (False, 0.0)
        for piece in self.pieces[len(self._creep_state) :]:
            knees = np.asarray(piece.end.knees)
            travel = float(piece.end.base[0] - piece.start.base[0])
            if np.all(knees < 0):
                ahead -= BACKWARD_CREEP_RATE * travel
            elif np.all(knees > 0):
                ahead += FORWARD_CREEP_RATE * travel
            crawled = crawled or piece.gait == "crawling"
            self._creep_state.append((crawled, ahead))
        creep = max(REPLAY_CREEP, -ahead)
        return creep + CRAWL_CREEP if crawled else creep

    def _landed_clear(self, piece: FeetMove, leg: int, where: str) -> FeetMove:
        """The swing, if its leg, landed, keeps ``landed_clearance`` from the terrain, and a
        walking step's LEG_TERRAIN_CLEARANCE with the robot REPLAY_CREEP ahead of its plan
        and :meth:`creep_behind` behind it; else a LegTerrainError, so that the walking gait
        tries the nudged footholds. Transitions and the crawl place their feet where they
        must. With ``landed_clearance`` lowered to LEG_TERRAIN_CLEARANCE only the robot off its
        plan is measured here (the piece's own validation measures it as planned), and with
        ``creep_checks`` off nothing."""
        shifts = [0.0] if self.landed_clearance > LEG_TERRAIN_CLEARANCE else []
        if piece.gait in _STEPPING_GAITS and self.creep_checks:
            shifts += self.off_plan()
        if not shifts:
            return piece
        gaps = self.leg_gaps_off_plan(piece, [leg], _LANDED, shifts)[:, 0]
        for shift, gap in zip(shifts, gaps.tolist(), strict=True):
            if gap < (LEG_TERRAIN_CLEARANCE if shift else self.landed_clearance):
                off = f" {_off_plan(shift)}" if shift else ""
                raise LegTerrainError(
                    where,
                    f"{LEGS[leg]}'s leg, landed at x = {piece.end.feet[leg, 0]:.3f} m, would "
                    f"stand {gap * 1000:.1f} mm from the terrain{off}",
                )
        return piece

    def _face_room(self, piece: FeetMove, leg: int) -> list[FeetMove]:
        """The swings rising past the face it climbs first, when the curve comes nearer than
        RISING_FACE_GAP to that face: up and back by what the room at the foothold lacks of
        RISING_FACE_GAP (at most MAX_RETREAT), then straight up if that leaves more room than
        the curve; else none. Up a slope only straight, within RISING_SLOPE_GAP."""
        room, rise = self.rising_room(piece, leg)
        x0, x1 = sorted((float(piece.start.feet[leg, 0]), float(piece.end.feet[leg, 0])))
        # A face proper (a riser, a doorsill's, a case's wall); a slope that rises ahead is
        # passed as before, straight up only where the curve comes within RISING_SLOPE_GAP.
        face = any(e.direction == "up" and x0 < e.x < x1 for e in self.terrain.edges)
        if room >= (RISING_FACE_GAP if face else RISING_SLOPE_GAP) or rise <= 0.0:
            return []
        lift, land, bow = piece.shapes[leg]
        target = piece.end.feet[leg]
        drop = piece.curves[leg].drop

        def rising(back: float) -> FeetMove:
            return FeetMove(
                piece.start,
                {leg: (target, lift, land, bow, rise, back, drop)},
                gait=piece.gait,
                configuration=piece.configuration,
            )

        straight = rising(0.0)
        at_foothold = self.rising_room(straight, leg)[0]
        out = [straight] if at_foothold > room else []
        back = min(MAX_RETREAT, RISING_FACE_GAP - at_foothold)
        if face and back >= MIN_RETREAT:
            out.insert(0, rising(back))
        return out

    def rising_room(self, piece: FeetMove, leg: int) -> tuple[float, float]:
        """How near a swinging foot comes to the face of the higher terrain it steps onto, before
        it is over it (the gap to the face and its corner [m]), and the straight rise that
        takes the sphere's underside RISE_OVER_TOP over the highest top before it lands [m];
        (inf, 0) for a swing that climbs no face."""
        return self._face_gap(piece.foot_paths(_FOOT_GRID)[:, leg], 1.0)

    def falling_room(self, piece: FeetMove, leg: int) -> tuple[float, float]:
        """:meth:`rising_room` backwards: how near a swinging foot comes to the face of the
        higher terrain it steps down from, once past it, and the straight drop from
        RISE_OVER_TOP over the highest top it passed to its landing [m]; (inf, 0) for a swing
        that descends past no face."""
        return self._face_gap(piece.foot_paths(_FOOT_GRID)[::-1, leg], -1.0)

    def _face_gap(self, path: np.ndarray, sign: float) -> tuple[float, float]:
        """:meth:`rising_room` of a foot path (M, 3), with x mirrored for ``sign`` = -1 (a path
        from its landing back to its lift-off then leaves the face it came down past)."""
        r = self.robot.foot_radius
        px = sign * path[:, 0]
        xs = np.arange(float(px[0]), float(px[-1]), 0.001)
        top = self.terrain.top(sign * xs)
        floor = float(path[0, 2]) - r
        higher = np.flatnonzero(top > floor + 0.01)  # NaN over a gap: not higher
        if higher.size == 0:
            return math.inf, 0.0
        face, face_top = float(xs[higher[0]]), float(top[higher[0]])
        before = px < face  # the face's corner quadrant x >= face, z <= top
        dx, dz = face - px[before], np.maximum(path[before, 2] - face_top, 0.0)
        room = float(np.hypot(dx, dz).min()) - r if before.any() else math.inf
        rise = float(np.nanmax(top)) + RISE_OVER_TOP + r - float(path[0, 2])
        return room, rise

    def clears_terrain(self, piece: FeetMove, legs: list[int], clearance: float) -> bool:
        """Whether moving feet clear the terrain by ``clearance`` (:meth:`clearance_of`) and
        their legs by LEG_TERRAIN_CLEARANCE (:meth:`leg_clearance`)."""
        return (
            self.clearance_of(piece, clearance) <= 0.0
            and self.leg_clearance(piece, legs) >= LEG_TERRAIN_CLEARANCE
        )

    def move_joints(
        self, joints: np.ndarray, knees: np.ndarray, *, gait: str, configuration: str
    ) -> Piece:
        """A joint-space move of the legs whose joints differ (body and other feet stay)."""
        start_joints = self.stance.solve(self.robot)
        kin = self.robot.kinematics(self.stance.base[None], self.stance.quat[None], joints[None])
        piece = JointMove(
            self.stance,
            joints,
            kin.feet()[0],
            knees,
            gait=gait,
            configuration=configuration,
            start_joints=start_joints,
        )
        return self.add(piece)


__all__ = [
    "FREE_FOOT_CLEARANCE",
    "GRADE_CHANGE_REACH",
    "LANDED_LEG_CLEARANCE",
    "LEG_TERRAIN_CLEARANCE",
    "PLAN_MARGIN_EXTRA",
    "REPLAY_CREEP",
    "SLOPE_MARGIN_MAX",
    "SLOPE_MARGIN_RATE",
    "SWING_CLEARANCE",
    "Balance",
    "GaitBuilder",
    "GaitError",
    "LegTerrainError",
]
