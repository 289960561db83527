"""The gait builder's measure of the body against the terrain, held to a brute-force one, and
the terrain's top polyline it measures against."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from quadc.compiler import initial_stance
from quadc.gaits.builder import BODY_RAISE, BODY_RAISES, GaitBuilder, GaitError, _region_distances
from quadc.mission import parse_mission
from quadc.terrain import Terrain
from tests.tables import packaged_robot

#: A doorsill whose face stands 0.37 m ahead of the body's centre at the start, then stairs.
COURSE = """schema_version: 1
terrain:
  - {type: flat, length: 0.37}
  - {type: doorsill, height: 0.2, depth: 0.3}
  - {type: flat, length: 0.4}
  - {type: slope, length: 0.8, angle_deg: 20}
"""


@pytest.fixture(scope="module")
def builder() -> GaitBuilder:
    return _builder_on(COURSE)


def _builder_on(text: str) -> GaitBuilder:
    """A gait builder at the start of the course ``text``, the robot standing."""
    mission = parse_mission(text, "course.yaml")
    terrain = Terrain.from_mission(mission)
    robot = packaged_robot()
    return GaitBuilder(robot, terrain, initial_stance(robot, terrain, mission), 0.03)


def _brute_clearance(b: GaitBuilder, base: np.ndarray, pitch: float) -> tuple[float, bool]:
    """Gap between the body's outline (wheel circles, box) and the terrain by dense sampling
    of both [m], and whether they overlap."""
    r = b.robot
    c, s = np.cos(pitch), np.sin(pitch)

    def world(local: np.ndarray) -> np.ndarray:  # (x, z) in the base frame → world
        return base[[0, 2]] + np.column_stack(
            [c * local[:, 0] + s * local[:, 1], -s * local[:, 0] + c * local[:, 1]]
        )

    t = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    shapes = [
        world(
            np.column_stack([w[0] + r.wheel_radius * np.cos(t), w[2] + r.wheel_radius * np.sin(t)])
        )
        for w in r.wheel_in_base
    ]
    hx, _, hz = r.body_size / 2
    u = np.linspace(-1.0, 1.0, 721)
    box = np.concatenate(
        [np.column_stack([u * hx, np.full_like(u, z)]) for z in (-hz, hz)]
        + [np.column_stack([np.full_like(u, x), u * hz]) for x in (-hx, hx)]
    )
    shapes.append(world(box))
    outline = np.concatenate(shapes)
    xs = np.linspace(base[0] - 0.6, base[0] + 0.6, 2401)
    top = b.terrain.top(xs)
    surface = [np.column_stack([xs, top])]
    for e in b.terrain.edges:  # the faces, sampled too
        if abs(e.x - base[0]) < 0.6:
            zs = np.linspace(e.z_low, e.z_high, 401)
            surface.append(np.column_stack([np.full_like(zs, e.x), zs]))
    terrain = np.concatenate(surface)
    gap = float(
        min(
            np.linalg.norm(outline[i : i + 500, None] - terrain[None], axis=-1).min()
            for i in range(0, outline.shape[0], 500)
        )
    )
    overlap = bool((outline[:, 1] < b.terrain.top(outline[:, 0]) - 1e-9).any())
    return gap, overlap


#: (body x, height, pitch [deg], feet moved along x). The sill's face is at x = 0.37 m, its
#: top 0.2 m high; the front wheel's centre is 0.22 m ahead of the base and 0.12 m below it.
POSES = [
    (0.0, 0.40, 0.0, 0.0),  # clear above everything: the wheels over the floor
    (0.09, 0.28, 0.0, 0.0),  # the front wheel 1 cm from the face, beside it
    (0.10, 0.36, 0.0, 0.0),  # ... above the sill's corner, diagonally
    (0.11, 0.36, 0.0, 0.0),
    (0.04, 0.27, 0.0, 0.0),  # the box's front underside 1 cm over the sill's top
    (0.06, 0.29, 4.0, 0.0),  # ... pitched nose-down
    (0.12, 0.30, 0.0, 0.0),  # the front wheel into the face
    (1.25, 0.30, -20.0, 1.25),  # on the slope, parallel to it
    (1.25, 0.30, -5.0, 1.25),  # ... the rear wheels into it
]


@pytest.mark.parametrize(("x", "z", "pitch_deg", "feet_dx"), POSES)
def test_the_bodys_clearance_is_the_exact_gap_to_the_terrain(builder, x, z, pitch_deg, feet_dx):
    b = builder
    base = np.array([x, 0.0, z])
    pitch = np.radians(pitch_deg)
    feet = np.array([b.foot_on_ground(leg, b.stance.feet[leg, 0] + feet_dx) for leg in range(4)])
    stance = b.stance.with_(base=base, pitch=pitch, feet=feet)
    piece = b.body_move(stance, base, pitch, gait="walking")  # at rest in that pose
    measured = b.body_terrain_clearance(piece)
    gap, overlap = _brute_clearance(b, base, pitch)
    if overlap:
        assert measured < 0.0
    else:
        assert measured == pytest.approx(gap, abs=1.5e-3)


def test_the_poses_above_meet_the_sill_and_miss_it(builder):
    """The poses above are not all on one side: some overlap the terrain, some clear it."""
    results = [
        _brute_clearance(builder, np.array([x, 0.0, z]), np.radians(p))[1] for x, z, p, _ in POSES
    ]
    assert any(results) and not all(results)


def test_a_body_resting_on_its_wheels_is_not_measured(builder):
    b = builder
    stance = b.stance.with_(body_contact=True)
    piece = b.body_move(stance, stance.base, stance.pitch, gait="crawling")
    assert b.body_terrain_clearance(piece) == np.inf


def test_the_top_profile_is_the_terrains_top():
    terrain = Terrain.from_mission(parse_mission(COURSE, "sill.yaml"))
    profile = terrain.top_profile
    assert np.all(np.diff(profile[:, 0]) >= 0.0)
    xs = np.linspace(-1.0, terrain.end_x + 1.0, 4001)
    assert np.allclose(np.interp(xs, profile[:, 0], profile[:, 1]), terrain.top(xs), atol=1e-3)
    faces = {e.x for e in terrain.edges}
    vertical = profile[1:][np.diff(profile[:, 0]) == 0.0]
    assert faces <= set(vertical[:, 0])


def test_the_region_distance_is_the_distance_to_the_terrain():
    terrain = Terrain.from_mission(parse_mission(COURSE, "sill.yaml"))
    profile = terrain.top_profile
    rng = np.random.default_rng(5)
    points = np.column_stack([rng.uniform(0.2, 1.9, 400), rng.uniform(-0.05, 0.45, 400)])
    # The polyline sampled every 0.1 mm along its length, verticals included.
    dense = np.concatenate(
        [
            np.linspace(a, b, 1 + int(np.ceil(np.hypot(*(b - a)) / 1e-4)))
            for a, b in itertools.pairwise(profile)
            if abs(a[0] - 1.0) < 2.0
        ]
    )
    brute = np.array([np.linalg.norm(dense - p, axis=1).min() for p in points])
    inside = points[:, 1] < terrain.top(points[:, 0])
    assert inside.any() and not inside.all()
    measured = _region_distances(points, profile)
    assert np.allclose(measured, np.where(inside, -brute, brute), atol=1e-4)


def test_a_foot_climbing_a_face_rises_back_from_it_when_the_curve_comes_near():
    from quadc.gaits.builder import (
        LEG_TERRAIN_CLEARANCE,
        MAX_RETREAT,
        RISING_FACE_GAP,
        LegTerrainError,
    )
    from quadc.gaits.motion import FeetMove

    b = _builder_on(COURSE.replace("height: 0.2", "height: 0.12"))
    r = b.robot.foot_radius
    start_gap = 0.035  # between the standing foot sphere and the sill's face at x = 0.37
    feet = b.stance.feet.copy()
    feet[0] = b.foot_on_ground(0, 0.37 - r - start_gap)
    stance = b.stance.with_(feet=feet)
    target = np.array([0.47, feet[0, 1], 0.12 + r])
    # Landed there, LF's shank stands 11.8 mm from the sill's corner: short of the 1.5 cm a
    # landed leg keeps where a nudged foothold allows it, so the walking gait would nudge it.
    with pytest.raises(LegTerrainError, match=r"landed at x = 0.470 m, would stand 11.8 mm"):
        b.swing_piece(stance, 0, target, gait="walking")
    b.landed_clearance = LEG_TERRAIN_CLEARANCE  # as the walking gait does where none does
    b.creep_checks = False
    piece = b.swing_piece(stance, 0, target, gait="walking")
    lift, land, _ = piece.shapes[0]
    curve = FeetMove(stance, {0: (target, lift, land)}, gait="walking")
    assert b.rising_room(curve, 0)[0] < RISING_FACE_GAP  # the plain curve comes nearer
    rising = piece.curves[0]
    assert rising.rise > 0.12 and rising.retreat is not None  # so this one rises first...
    back = RISING_FACE_GAP - start_gap  # ...moving back by what the room lacks
    assert back < MAX_RETREAT
    assert np.allclose(rising.retreat, [-back, 0.0, 0.0], atol=1e-3)
    path = piece.foot_paths(np.linspace(0.0, 1.0, 2001))[:, 0]
    assert path[:, 0].min() == pytest.approx(feet[0, 0] - back, abs=1e-3)  # never further back
    # While the sphere is under the sill's top (and 1 cm) the foot only moves away from the
    # face, and it passes the top RISING_FACE_GAP from it.
    first_over = int(np.argmax(path[:, 2] - r >= 0.12 + 0.01))
    assert np.all(np.diff(path[:first_over, 0]) <= 1e-12)
    room_at_top = 0.37 - (path[first_over, 0] + r)
    assert room_at_top == pytest.approx(RISING_FACE_GAP, abs=1e-3)
    # The path is C¹: no jump of the foot's speed along s at the rise's end.
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert np.abs(np.diff(speed)).max() < 0.05 * speed.max()
    # On the flat the curve is kept.
    flat = b.swing_piece(stance, 2, stance.feet[2] + [0.15, 0.0, 0.0], gait="walking")
    assert flat.curves[2].rise == 0.0 and b.rising_room(flat, 2)[0] == np.inf


def test_a_walking_foot_stepping_down_behind_a_face_comes_down_straight_when_creep_asks():
    """Off a doorsill onto the floor 7.5 cm past its far face, the plain curve comes down past
    the sill's corner clear as planned, but not with the robot 3.5 cm behind its plan (the
    replay's creep, seen 3-5 cm after a stones case): a walking swing then comes down straight
    over its landing from above the sill; a transition keeps the curve."""
    from quadc.gaits.builder import (
        _FOOT_GRID,
        FREE_FOOT_CLEARANCE,
        REPLAY_CREEP,
        RISE_OVER_TOP,
        RISING_FACE_GAP,
        SWING_AIR,
    )
    from quadc.gaits.motion import FeetMove

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.05}\n"
        "  - {type: doorsill, height: 0.15, depth: 0.25}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    b = _builder_on(text)
    r = b.robot.foot_radius
    feet = b.stance.feet.copy()
    feet[0] = b.foot_on_ground(0, 0.22)  # LF on the sill, whose far face is at x = 0.3
    stance = b.stance.with_(feet=feet, base=b.stance.base + [0.08, 0.0, 0.0])
    target = b.foot_on_ground(0, 0.375)

    piece = b.swing_piece(stance, 0, target, gait="walking")
    curve = FeetMove(stance, {0: (target, *piece.shapes[0])}, gait="walking")
    path = curve.foot_paths(_FOOT_GRID)[:, 0]
    air = path[b.foot_gaps(path) >= SWING_AIR]
    assert b.foot_gaps(air).min() > FREE_FOOT_CLEARANCE  # clear as planned...
    gap, shift = b.creep_gap(curve, 0)
    assert gap < FREE_FOOT_CLEARANCE and shift == -REPLAY_CREEP  # ...not 3.5 cm behind it
    assert not b.creep_clear(curve, 0)
    room, fall = b.falling_room(curve, 0)
    assert room < RISING_FACE_GAP and fall == pytest.approx(0.15 + RISE_OVER_TOP + r - target[2])
    dropped = piece.curves[0]
    assert dropped.drop == pytest.approx(fall) and dropped.rise == 0.0
    assert b.creep_clear(piece, 0) and b.falling_room(piece, 0)[0] > room
    path = piece.foot_paths(np.linspace(0.0, 1.0, 2001))[:, 0]
    down = path[path[:, 0] > target[0] - 1e-9]  # where it is over its landing: straight down
    assert down[0, 2] == pytest.approx(target[2] + fall, abs=1e-3)
    assert np.allclose(down[:, 1], target[1]) and np.all(np.diff(down[:, 2]) < 0.0)
    # A transition places its feet where it must: the plain curve.
    moved = b.swing_piece(stance, 0, target, gait="transition")
    assert moved.curves[0].drop == 0.0
    assert np.array_equal(moved.foot_paths(_FOOT_GRID), curve.foot_paths(_FOOT_GRID))


def test_a_swing_that_cannot_allow_for_the_creep_is_refused_first_and_after_a_crawl_more():
    """5.5 cm past a doorsill's far face not even a straight drop clears the sill's corner with
    the robot 3.5 cm behind its plan: the walking swing is refused (so that the walking gait
    tries the nudged footholds), and kept only in its fallback pass; 7.5 cm past it clears
    3.5 cm, but not the 6.5 cm allowed for once the robot has crawled."""
    from quadc.gaits.builder import (
        CRAWL_CREEP,
        FREE_FOOT_CLEARANCE,
        LEG_TERRAIN_CLEARANCE,
        REPLAY_CREEP,
        LegTerrainError,
    )
    from quadc.gaits.motion import FeetMove

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.05}\n"
        "  - {type: doorsill, height: 0.15, depth: 0.25}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    b = _builder_on(text)
    feet = b.stance.feet.copy()
    feet[0] = b.foot_on_ground(0, 0.22)  # LF on the sill, whose far face is at x = 0.3
    stance = b.stance.with_(feet=feet, base=b.stance.base + [0.08, 0.0, 0.0])
    near, far = b.foot_on_ground(0, 0.355), b.foot_on_ground(0, 0.375)
    with pytest.raises(LegTerrainError, match=r"swing to x = 0\.355 m .*3\.5 cm behind its plan"):
        b.swing_piece(stance, 0, near, gait="walking")
    b.landed_clearance = LEG_TERRAIN_CLEARANCE  # the walking gait's fallback passes:
    with pytest.raises(LegTerrainError, match=r"3\.5 cm behind its plan"):
        b.swing_piece(stance, 0, near, gait="walking")  # the first still allows for the creep
    b.creep_checks = False  # the last does not
    kept = b.swing_piece(stance, 0, near, gait="walking")
    assert b.creep_gap(kept, 0)[0] < FREE_FOOT_CLEARANCE
    b.landed_clearance = 0.015
    b.creep_checks = True
    assert b.creep_behind() == REPLAY_CREEP
    out = b.swing_piece(stance, 0, far, gait="walking")
    assert b.creep_clear(out, 0)
    b.pieces.append(FeetMove(b.stance, {}, gait="crawling"))  # the robot has crawled
    assert b.creep_behind() == pytest.approx(REPLAY_CREEP + CRAWL_CREEP)
    assert not b.creep_clear(out, 0)
    with pytest.raises(LegTerrainError, match=r"6\.5 cm behind its plan"):
        b.swing_piece(stance, 0, far, gait="walking")


def test_a_leg_in_the_terrain_is_refused_naming_the_leg(builder):
    from quadc.gaits.builder import LegTerrainError
    from quadc.gaits.motion import FeetMove

    stance = builder.stance
    for leg, name in enumerate(("LF", "RF", "LH", "RH")):
        into = stance.feet[leg] + np.array([0.0, 0.0, -0.05])  # the foot 5 cm into the ground
        piece = FeetMove(stance, {leg: (into, 0.02, 0.02)}, gait="walking")
        with pytest.raises(LegTerrainError, match=rf"x = 0\.000 m \(walking\): {name}'s thigh or"):
            builder.validate(piece)
        gaps = builder.leg_gaps(piece, range(4))
        assert int(np.argmin(gaps)) == leg and gaps[leg] < 0.0
        assert builder.leg_clearance(piece, range(4)) == gaps.min()
        assert np.isinf(builder.leg_clearance(piece, []))


def test_a_walking_step_keeps_its_landed_leg_clear_of_a_rim_with_the_robot_off_its_plan():
    """Out of a low sand case, knees backward, the landed shank slants back over the wall: a
    body 3.5 cm behind its plan (the replay's creep) would lay it on the wall, so a walking
    step lands further out, further still after a crawl (6.5 cm); a transition, which places
    its feet where it must, does not ask."""
    from quadc.gaits.builder import (
        _LANDED,
        LANDED_LEG_CLEARANCE,
        LEG_TERRAIN_CLEARANCE,
        REPLAY_CREEP,
        LegTerrainError,
    )
    from quadc.gaits.motion import FeetMove

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.1}\n"
        "  - {type: sand, length: 0.2, height: 0.046, sink: 0.0}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    b = _builder_on(text)
    assert list(b.stance.knees) == [-1, -1, -1, -1]
    feet = b.stance.feet.copy()
    feet[0] = b.foot_on_ground(0, 0.25)  # LF in the case, its far wall at x = 0.3
    stance = b.stance.with_(feet=feet)
    near, far = b.foot_on_ground(0, 0.375), b.foot_on_ground(0, 0.40)
    b.landed_clearance = LEG_TERRAIN_CLEARANCE  # measure the landings without refusing them
    b.creep_checks = False
    landed = b.swing_piece(stance, 0, near, gait="walking")
    assert b.leg_clearance(landed, [0], _LANDED) > LANDED_LEG_CLEARANCE  # as planned: clear
    assert b.leg_clearance(landed, [0], _LANDED, -REPLAY_CREEP) < LEG_TERRAIN_CLEARANCE
    b.creep_checks = True  # the walking gait's first fallback pass: still refused
    with pytest.raises(LegTerrainError, match=r"landed at x = 0\.375 m.*3\.5 cm behind its plan"):
        b.swing_piece(stance, 0, near, gait="walking")
    b.landed_clearance = LANDED_LEG_CLEARANCE
    with pytest.raises(LegTerrainError, match=r"landed at x = 0\.375 m.*3\.5 cm behind its plan"):
        b.swing_piece(stance, 0, near, gait="walking")
    out = b.swing_piece(stance, 0, far, gait="walking")
    assert b.leg_clearance(out, [0], _LANDED, -REPLAY_CREEP) >= LEG_TERRAIN_CLEARANCE
    b.swing_piece(stance, 0, near, gait="transition")
    # Once the robot has crawled it may be CRAWL_CREEP further behind (seed 25: 5.7 cm after
    # 1.3 m of stones, and a stance shank lay on a sand case's wall for 1.1 s).
    b.pieces.append(FeetMove(b.stance, {}, gait="crawling"))
    with pytest.raises(LegTerrainError, match=r"landed at x = 0\.400 m.*6\.5 cm behind its plan"):
        b.swing_piece(stance, 0, far, gait="walking")
    further = b.swing_piece(stance, 0, b.foot_on_ground(0, 0.43), gait="walking")
    assert b.leg_clearance(further, [0], _LANDED, -b.creep_behind()) >= LEG_TERRAIN_CLEARANCE


def test_a_nudged_foothold_past_the_steps_reach_is_tried_at_the_reach(monkeypatch):
    """Out of a low sand case, knees backward, the foothold by the wall would lay the landed
    shank on it with the robot 3.5 cm behind its plan, and the first nudge forward is past the
    step's reach: the farthest foothold within reach is tried next, and keeps clear. Before,
    every nudge was skipped and the relaxed search (no creep allowed for) landed the foot by
    the wall: with body shifts a few millimetres deeper, a_landed_leg_at_a_sand_case_after_stones'
    RF was 1 cm short of its nudge, and its shank lay on the case's far wall for 2 s in
    physics."""
    from quadc.gaits import walking
    from quadc.gaits.builder import _LANDED, LEG_TERRAIN_CLEARANCE, REPLAY_CREEP
    from quadc.gaits.climbing import foothold_intervals

    text = (
        "schema_version: 1\nterrain:\n  - {type: flat, length: 0.1}\n"
        "  - {type: sand, length: 0.2, height: 0.046, sink: 0.0}\n"
        "  - {type: flat, length: 1.0}\n"
    )
    b = _builder_on(text)
    feet = b.stance.feet.copy()
    feet[0] = b.foot_on_ground(0, 0.25)  # LF in the case, its far wall at x = 0.3
    b.stance = b.stance.with_(feet=feet)
    intervals = foothold_intervals(b.terrain, b.robot)
    tried: list[float] = []
    step_to = walking._step_to

    def recorded(builder, leg, target_x, *args):
        tried.append(target_x)
        return step_to(builder, leg, target_x, *args)

    monkeypatch.setattr(walking, "_step_to", recorded)
    params = walking.WalkParams(stride=0.25, max_step=0.15)  # reach: x = 0.40
    next_x = 0.375 - b.hip_x(0, 0.0)  # LF's hip over the first foothold past the wall
    walking._step(b, 0, intervals, next_x, params, False, None)
    assert tried == pytest.approx([0.375, 0.40])  # +0.04 (0.415) is past the reach
    assert b.stance.feet[0, 0] == pytest.approx(0.40)
    landed = b.pieces[-1]
    assert b.leg_clearance(landed, [0], _LANDED, -REPLAY_CREEP) >= LEG_TERRAIN_CLEARANCE


def test_the_creep_allowed_for_behind_grows_with_a_long_walk_knees_backward():
    """The replay creeps behind its plan with the knees backward and ahead with them forward:
    behind, a walking step allows for REPLAY_CREEP, or BACKWARD_CREEP_RATE per metre walked
    knees backward less FORWARD_CREEP_RATE per metre knees forward where that is more, and
    CRAWL_CREEP more once the robot has crawled; taking pieces back takes their creep back."""
    from types import SimpleNamespace

    from quadc.gaits.builder import (
        BACKWARD_CREEP_RATE,
        CRAWL_CREEP,
        FORWARD_CREEP_RATE,
        REPLAY_CREEP,
    )

    b = _builder_on("schema_version: 1\nterrain:\n  - {type: flat, length: 9.0}\n")
    backward = b.stance
    forward = backward.with_(knees=np.ones(4, dtype=int))

    def move(stance, dx: float, gait: str = "walking") -> None:
        """A stand-in piece: the body moves dx along x in ``stance``'s knees."""
        end = stance.with_(base=b.stance.base + [dx, 0.0, 0.0])
        b.pieces.append(
            SimpleNamespace(start=b.stance.with_(knees=stance.knees), end=end, gait=gait)
        )
        b.stance = end

    assert b.creep_behind() == REPLAY_CREEP
    move(backward, 3.0)
    assert b.creep_behind() == REPLAY_CREEP  # 3 cm expected: within the allowance
    move(backward, 2.0)
    assert b.creep_behind() == pytest.approx(5.0 * BACKWARD_CREEP_RATE)
    mark = b.mark()
    move(forward, 1.0)
    assert b.creep_behind() == pytest.approx(5.0 * BACKWARD_CREEP_RATE - FORWARD_CREEP_RATE)
    move(forward, 2.0)
    assert b.creep_behind() == REPLAY_CREEP  # taken back by the walk knees forward
    b.undo(mark)
    assert b.creep_behind() == pytest.approx(5.0 * BACKWARD_CREEP_RATE)
    move(backward, 0.5, gait="crawling")
    assert b.creep_behind() == pytest.approx(5.5 * BACKWARD_CREEP_RATE + CRAWL_CREEP)


def test_the_margin_a_shift_keeps_grows_with_a_change_of_grade_by_its_support_feet():
    """SLOPE_MARGIN_RATE more per unit of the largest change of grade within
    GRADE_CHANGE_REACH of a support foot, up to SLOPE_MARGIN_MAX; on the flat and on an even
    slope the planner's margin."""
    from quadc.gaits.builder import GRADE_CHANGE_REACH, SLOPE_MARGIN_MAX, SLOPE_MARGIN_RATE

    b = _builder_on(
        "schema_version: 1\nterrain:\n  - {type: flat, length: 1.2}\n"
        "  - {type: slope, length: 1.0, angle_deg: -5}\n  - {type: flat, length: 0.5}\n"
        "  - {type: slope, length: 1.0, angle_deg: 20}\n  - {type: flat, length: 1.0}\n"
    )
    support = b.stance.feet[:3].copy()
    assert support[:, 0].max() < 1.2 - GRADE_CHANGE_REACH  # all on the first flat
    assert b.margin_on(support) == b.margin
    support[0, 0] = 1.6  # one foot in the middle of the 5° slope down
    assert b.margin_on(support) == b.margin
    support[0, 0] = 1.2 - GRADE_CHANGE_REACH / 2  # by its top
    assert b.margin_on(support) == pytest.approx(
        b.margin + SLOPE_MARGIN_RATE * np.tan(np.radians(5.0))
    )
    support[1, 0] = 2.7 - GRADE_CHANGE_REACH / 2  # and one by the foot of the 20° slope up
    assert b.margin_on(support) == pytest.approx(b.margin + SLOPE_MARGIN_MAX)


def segment_point_distance(a, b, p):
    """Distances (N, K) from points p (K, 2) to the segments a–b (N, 2), as NumPy did."""
    ab = (b - a)[:, None, :]
    ap = p[None, :, :] - a[:, None, :]
    length2 = np.maximum((ab * ab).sum(axis=-1), 1e-18)
    t = np.clip((ap * ab).sum(axis=-1) / length2, 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


def _numpy_leg_gaps(b, piece, legs, sigma, shifts):
    """GaitBuilder.leg_gaps_off_plan as NumPy computed it before it was compiled."""
    from quadc.gaits.builder import CRAWL_SHANK_LAG, SHANK_RADIUS, THIGH_RADIUS
    from quadc.robot import LEGS

    kin, _ = b._kinematics(piece, sigma)
    names = [LEGS[leg] for leg in legs]
    hip, knee, foot = (
        np.concatenate([kin.positions[f"{name}_{link}"] for name in names])
        for link in ("THIGH", "SHANK", "FOOT")
    )
    hip, knee, foot = (
        np.concatenate([p + np.array([shift, 0.0, 0.0]) if shift else p for shift in shifts])
        for p in (hip, knee, foot)
    )
    units = len(shifts) * len(legs)
    s = np.linspace(0.0, 1.0, 7)[None, :, None]
    shank_end = 1.0 - b.robot.foot_radius / b.robot.legs["LF"].shank
    thigh = hip[:, None] + s * (knee - hip)[:, None]
    shank = knee[:, None] + s * shank_end * (foot - knee)[:, None]
    loaded = np.tile(piece.flags(sigma)[0][:, legs].T.ravel(), len(shifts))
    foot_off_stones = ~b.terrain.kind_in(foot[:, 0], ("stones",))
    stones_count = np.repeat(loaded & foot_off_stones, s.shape[1])
    worst = np.full(units, np.inf)
    for samples, radius, strict_shank in (
        (thigh, THIGH_RADIUS, None),
        (shank, SHANK_RADIUS, stones_count),
    ):
        flat = samples.reshape(-1, 3)
        du = radius * np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
        xs = (flat[:, 0][None, :] + du[:, None]).ravel()
        under = b.terrain.top(xs)
        if strict_shank is not None:
            strict = np.tile(strict_shank, du.size)
            if piece.gait == "crawling":
                back = xs - CRAWL_SHANK_LAG
                behind = strict & b.terrain.kind_in(back, ("stones",))
                under = np.where(behind, np.maximum(under, b.terrain.top(back)), under)
            floor = b.terrain.kind_in(xs, ("sand",)) | (
                b.terrain.kind_in(xs, ("stones",)) & ~strict
            )
            under = np.where(floor, b.terrain.height(xs), under)
        under = under.reshape(du.size, -1).max(axis=0)
        gap = (flat[:, 2] - radius - under).reshape(units, -1)
        worst = np.minimum(worst, gap.min(axis=1))
    corners = b._corners
    if corners.size:
        for a, end, radius in (
            (hip, knee, THIGH_RADIUS),
            (knee, knee + shank_end * (foot - knee), SHANK_RADIUS),
        ):
            gap = segment_point_distance(a[:, [0, 2]], end[:, [0, 2]], corners) - radius
            worst = np.minimum(worst, gap.reshape(units, -1).min(axis=1))
    return worst.reshape(len(shifts), len(legs))


def test_the_compiled_leg_gaps_are_the_numpy_ones_bit_for_bit(monkeypatch):
    # Every leg-terrain gap the planner measures compiling sand_stones (sand, a doorsill-free
    # stones case crossed crawling, loaded feet on and off the case), every shift off plan.
    from quadc.compiler import compile_mission
    from tests.missions import MISSIONS_DIR

    compiled_gaps = GaitBuilder.leg_gaps_off_plan
    seen = {"calls": 0, "crawling": 0, "stones": 0}

    def both(self, piece, legs, sigma, shifts):
        legs = list(legs)
        gaps = compiled_gaps(self, piece, legs, sigma, shifts)
        if legs:
            expected = _numpy_leg_gaps(self, piece, legs, sigma, shifts)
            assert gaps.tobytes() == expected.tobytes(), (gaps, expected)
            seen["calls"] += 1
            seen["crawling"] += piece.gait == "crawling"
            feet = piece.start.feet[:, 0]
            seen["stones"] += bool(self.terrain.kind_in(feet, ("stones",)).any())
        return gaps

    monkeypatch.setattr(GaitBuilder, "leg_gaps_off_plan", both)
    compile_mission(MISSIONS_DIR / "sand_stones.yaml")
    assert seen["calls"] > 500 and seen["crawling"] > 20 and seen["stones"] > 50, seen


def _numpy_fit_com(b, com_xy, base_z, pitch, landing):
    """GaitBuilder._fit_com as NumPy computed it before it was compiled."""
    from quadc.ik import solve_legs
    from quadc.robot import pitch_quat, quat_to_matrix

    base = np.array([b.stance.base[0], b.stance.base[1], base_z])
    quat = pitch_quat(np.array([pitch]))[0]
    rot = quat_to_matrix(quat[None])[0]
    before = None
    for _ in range(30):
        base[2] = b.fit_height(np.array([base[0], base[1], base_z]), pitch, b.stance.feet)
        if landing is not None:
            base[2] = min(base[2], b.fit_height(base, pitch, landing))
        joints = solve_legs(b.robot, (b.stance.feet - base) @ rot, b.stance.knees)[0]
        kin = b.robot.kinematics(base[None], quat[None], joints[None])
        com = b.robot.com(kin)[0, :2]
        error = com_xy - com
        gain = np.ones(2)
        if before is not None:
            moved = base[:2] - before[0]
            measured = np.abs(moved) > 1e-12
            gain[measured] = (com - before[1])[measured] / moved[measured]
            gain = np.clip(gain, 0.5, 2.0)
        before = base[:2].copy(), com
        base[:2] += error / gain
        if np.abs(error).max() < 1e-9:
            break
    return base


@pytest.mark.parametrize("dx, dy, dz, pitch", [(0.05, 0.03, 0.0, 0.0), (-0.04, -0.05, -0.03, -0.2)])
def test_the_compiled_body_fit_is_the_numpy_one(builder, dx, dy, dz, pitch):
    from quadc.robot import pitch_quat

    b = builder
    kin = b.robot.kinematics(
        b.stance.base[None], pitch_quat(np.array([0.0])), b.stance.solve(b.robot)[None]
    )
    target = b.robot.com(kin)[0, :2] + np.array([dx, dy])
    landing = b.stance.feet.copy()
    landing[0, 0] += 0.1
    for land in (None, landing):
        base_z = float(b.stance.base[2]) + dz
        got = b._fit_com(target, base_z, pitch, land)
        expected = _numpy_fit_com(b, target, base_z, pitch, land)
        assert np.abs(got - expected).max() < 1e-12
        # The CoM is where it was asked for.
        joints = b.stance.with_(base=got, pitch=pitch).solve(b.robot)
        com = b.robot.com(
            b.robot.kinematics(got[None], pitch_quat(np.array([pitch])), joints[None])
        )
        assert np.abs(com[0, :2] - target).max() < 1e-8


def test_a_body_fit_out_of_reach_says_which_leg(builder):
    from quadc.exceptions import UnreachableError

    b = builder
    with pytest.raises(UnreachableError, match=r"LF|RF|LH|RH"):
        b._fit_com(b.stance.base[:2] + np.array([0.9, 0.0]), float(b.stance.base[2]), 0.0, None)


def test_the_compiled_tripod_torques_are_the_statics_ones(monkeypatch):
    # τ = g(q) - Σ Jᵀ f with the CoM's barycentric loads on three feet, as the checker's
    # statics functions give them, along every three-legged piece compiling stairs_down.
    from quadc.check.statics import contact_jacobians, contact_points
    from quadc.compiler import compile_mission
    from quadc.gaits.builder import _PROBE
    from tests.missions import MISSIONS_DIR

    compiled_torque = GaitBuilder.tripod_torque_fraction
    seen = []

    def both(self, piece, support):
        got = compiled_torque(self, piece, support)
        legs = np.flatnonzero(support)
        if legs.size == 3:
            kin, com = self._kinematics(piece, _PROBE)
            contact = contact_points(self.robot, kin, np.tile([0.0, 0.0, 1.0], (_PROBE.size, 8, 1)))
            jac = contact_jacobians(self.robot, kin, contact)
            tri = contact[:, legs, :2]
            a = np.stack([tri[:, :, 0], tri[:, :, 1], np.ones(tri.shape[:2])], axis=1)
            rhs = np.stack([com[:, 0], com[:, 1], np.ones(com.shape[0])], axis=1)
            weights = np.linalg.solve(a, rhs[..., None])[..., 0]
            torques = self.robot.gravity_torques(kin)
            for k, leg in enumerate(legs):
                force = np.zeros((weights.shape[0], 3))
                force[:, 2] = weights[:, k] * self.robot.mass * self.robot.gravity
                torques[:, 3 * leg : 3 * leg + 3] -= np.einsum("mcj,mc->mj", jac[:, leg], force)
            expected = float(np.abs(torques / self.robot.effort_limit).max())
            assert abs(got - expected) < 1e-12
            seen.append(got)
        return got

    monkeypatch.setattr(GaitBuilder, "tripod_torque_fraction", both)
    compile_mission(MISSIONS_DIR / "stairs_down.yaml")
    assert len(seen) > 100 and max(seen) > 0.3


_FLAT = "schema_version: 1\nterrain:\n  - {type: flat, length: 3.0}\n"


def _first_step_shift(b: GaitBuilder, preview: bool) -> tuple[np.ndarray, int]:
    """The body shift before LH's first swing of 0.15 m on flat ground, the way the walking
    gait asks for it, with or without the preview; and how often the swing was built."""
    from quadc.gaits.climbing import body_pose

    leg = 2  # LH
    target = b.foot_on_ground(leg, float(b.stance.feet[leg, 0]) + 0.15)
    landing = b.stance.feet.copy()
    landing[leg] = target
    built = [0]

    def swing(s):
        built[0] += 1
        return [b.plain_swing(s, leg, target, gait="walking")]

    base_z, pitch = body_pose(b.robot, b.stance.feet)
    b.shift_for(
        [leg],
        swing,
        base_z=base_z,
        pitch=pitch,
        desired_x=float(b.stance.feet[:, 0].mean()) + 0.04,
        gait="walking",
        where="test",
        landing=landing,
        preview=(lambda s: [b.plain_swing(s, leg, target, gait="walking")]) if preview else None,
    )
    return b.pieces[0].end.base.copy(), built[0]


def test_a_preview_like_the_motion_skips_building_it_where_it_falls_short_and_shifts_alike():
    """The first body position falls short of the margin along the swing (the swinging leg
    carries the CoM with it); judged on a preview equal to the swing, the search takes the
    same steps without building the swing for the positions it passes over."""
    plain, built_plain = _first_step_shift(_builder_on(_FLAT), preview=False)
    quick, built_quick = _first_step_shift(_builder_on(_FLAT), preview=True)
    assert np.array_equal(plain, quick)
    assert built_plain >= 2 and built_quick == built_plain - 1


def test_a_shift_bringing_a_leg_onto_the_body_raises_it_then_names_the_leg(monkeypatch):
    """Every leg is held against the body's box and wheels along a body shift (a stance leg
    knees forward met its wheel, RH's thigh 0.3 mm into it, with legs flexed less than 1 rad
    not held): where one would meet it, the shift is planned again BODY_RAISE higher, and
    after BODY_RAISES the error names that leg."""
    real = GaitBuilder.body_clearance
    heights: list[float] = []

    def clearance(self, piece, legs, *sigma):
        legs = list(legs)
        if 3 in legs:  # RH, a support leg of LH's swing, would meet the body
            if len(legs) == 4:
                heights.append(float(piece.end.base[2]))
            return -0.001
        return real(self, piece, legs, *sigma)

    monkeypatch.setattr(GaitBuilder, "body_clearance", clearance)
    with pytest.raises(GaitError, match=r"the thigh or shank of RH would meet the body .*LH is"):
        _first_step_shift(_builder_on(_FLAT), preview=True)
    assert len(heights) == BODY_RAISES + 1
    assert np.allclose(np.diff(heights), BODY_RAISE, atol=1e-9)
