"""The MuJoCo physics replay: the model it builds, good tables that succeed, broken ones that
fail with the reason named (issue 7)."""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

# MuJoCo picks its GL backend when first imported: offscreen EGL unless a display exists.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
mujoco = pytest.importorskip("mujoco")

from quadc.configurations import standard_posture  # noqa: E402
from quadc.mission import load_mission, parse_mission  # noqa: E402
from quadc.robot import JOINT_NAMES, Robot, quat_to_matrix  # noqa: E402
from quadc.sim import (  # noqa: E402
    ARMATURE,
    KP,
    KV,
    SimInputError,
    SimModel,
    SimReport,
    SimulatorUnavailableError,
    alternate_seed,
    build_model,
    matrix_to_quat_wxyz,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    simulate,
    stone_seeds,
    with_stone_seed,
)
from quadc.terrain import Terrain  # noqa: E402
from quadc.trajectory import TableMeta, Trajectory  # noqa: E402
from tests.sim_tables import (  # noqa: E402
    broken_collapse,
    broken_joint,
    broken_leg_into_ground,
    broken_never_lifts,
    broken_plan_drops_body,
    crawl_table,
)
from tests.tables import body_shift_table, packaged_robot  # noqa: E402

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
FLAT = """\
schema_version: 1
name: flat
terrain:
  - {type: flat, length: 3.0}
"""


@pytest.fixture(scope="module")
def robot() -> Robot:
    return packaged_robot()


@pytest.fixture(scope="module")
def flat() -> Terrain:
    return Terrain.from_mission(parse_mission(FLAT, "flat.yaml"))


@pytest.fixture(scope="module")
def stones() -> Terrain:
    return Terrain.from_mission(load_mission(MISSIONS / "sand_stones.yaml"))


@pytest.fixture(scope="module")
def shift() -> Trajectory:
    return body_shift_table()


def run(traj: Trajectory, terrain: Terrain, robot: Robot, **kwargs: Any) -> SimReport:
    """Replay with the table's own last body x as the goal (a short table, not a mission)."""
    return simulate(traj, terrain, robot, goal_x=float(traj.base_position[-1, 0]), **kwargs)


def hold_table(
    robot: Robot,
    configuration: str,
    *,
    label: str | None = None,
    body_contact: bool | None = None,
    seconds: float = 1.0,
) -> Trajectory:
    posture = standard_posture(robot, configuration)
    n = round(seconds * 100) + 1
    meta = TableMeta(mission="hold", robot=robot.name, urdf_sha256=robot.urdf_sha256, rate_hz=100)
    return Trajectory.from_samples(
        meta,
        base_position=np.tile(posture.base_in_world, (n, 1)),
        base_quat=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        joints=np.tile(posture.joints, (n, 1)),
        contacts=True,
        body_contact=posture.body_contact if body_contact is None else body_contact,
        configuration=label or configuration,
        gait="stand",
    )


# --- the model -----------------------------------------------------------------------------
def test_model_has_one_servo_per_joint_mapped_by_name(robot: Robot, flat: Terrain) -> None:
    sim = build_model(robot, flat)
    m = sim.model
    assert m.nu == 12
    assert sim.joint_names == JOINT_NAMES
    mujoco_order = [m.joint(i).name for i in range(m.njnt) if m.joint(i).name in JOINT_NAMES]
    pinocchio_order = [robot.model.names[i] for i in range(2, robot.model.njoints)]
    assert mujoco_order != pinocchio_order  # the two tools disagree: names must decide
    for k, name in enumerate(JOINT_NAMES):
        act = sim.actuator_ids[k]
        assert m.actuator(act).name == name
        joint = m.joint(name)
        assert m.actuator_trnid[act, 0] == joint.id
        assert sim.qpos_adr[k] == joint.qposadr[0]
        assert sim.dof_adr[k] == joint.dofadr[0]
        assert m.actuator_forcelimited[act]
        np.testing.assert_array_equal(m.actuator_forcerange[act], [-61.0, 61.0])
        assert m.actuator_gainprm[act, 0] == KP
        np.testing.assert_array_equal(m.actuator_biasprm[act, :3], [0.0, -KP, -KV])
        assert m.dof_armature[joint.dofadr[0]] == ARMATURE
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == 0.002
    assert m.body("base").id == sim.base_body
    assert m.jnt_type[m.body_jntadr[sim.base_body]] == mujoco.mjtJoint.mjJNT_FREE
    # Static bodies are kept, so feet and wheels are named links of their own.
    links = set(sim.geom_link.values())
    assert {"LF_FOOT", "RH_WHEEL", "base", "LH_SHANK"} <= links


def test_force_limits_come_from_the_urdf_by_joint_name(
    robot: Robot, flat: Terrain, tmp_path: Path
) -> None:
    text = robot.urdf_text
    start = text.index('<joint name="RH_KFE"')
    end = text.index("</joint>", start)
    joint = text[start:end].replace('effort="61.0"', 'effort="50.0"')
    urdf = tmp_path / "weak_knee.urdf"
    urdf.write_text(text[:start] + joint + text[end:], encoding="utf-8")
    sim = build_model(Robot(urdf), flat)
    limits = {
        sim.model.actuator(a).name: sim.model.actuator_forcerange[a, 1] for a in sim.actuator_ids
    }
    assert limits.pop("RH_KFE") == 50.0
    assert set(limits.values()) == {61.0}


def test_terrain_boxes_become_static_geoms_with_their_rotation(robot: Robot) -> None:
    terrain = Terrain.from_mission(load_mission(MISSIONS / "stairs_slope.yaml"))
    sim = build_model(robot, terrain, friction=0.5)
    m = sim.model
    boxes = terrain.boxes()
    assert len(sim.terrain_geoms) == len(boxes)
    assert any(b.kind == "slope" for b in boxes)
    for gid, box in sim.terrain_geoms.items():
        assert m.geom_bodyid[gid] == 0
        assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX
        np.testing.assert_allclose(m.geom_size[gid], box.half_extents, atol=1e-12)
        np.testing.assert_allclose(m.geom_pos[gid], box.center, atol=1e-12)
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, m.geom_quat[gid])
        np.testing.assert_allclose(rotation.reshape(3, 3), box.rotation, atol=1e-12)
        assert m.geom_friction[gid, 0] == 0.5
    feet = [g for g, link in sim.geom_link.items() if link.endswith("_FOOT")]
    assert len(feet) == 4
    assert all(m.geom_friction[g, 0] == 0.5 for g in feet)


def test_adjacent_links_are_excluded_and_no_link_touches_another_standing(
    robot: Robot, flat: Terrain
) -> None:
    sim = build_model(robot, flat)
    m = sim.model
    # The checker's rule: same Pinocchio joint, or a joint and its parent.
    for pair in [
        ("base", "LF_HIP"),
        ("LF_SHANK", "LF_FOOT"),
        ("base", "RH_WHEEL"),
        ("LF_THIGH", "LF_FOOT"),
        ("LF_HIP", "RH_WHEEL"),
    ]:
        assert pair in sim.excluded_pairs
    assert ("LF_THIGH", "LF_WHEEL") not in sim.excluded_pairs
    assert ("base", "LF_THIGH") not in sim.excluded_pairs
    assert m.nexclude == len(sim.excluded_pairs)
    signatures = {(int(sig) >> 16, int(sig) & 0xFFFF) for sig in m.exclude_signature}
    for a, b in sim.excluded_pairs:
        ids = sorted((m.body(a).id, m.body(b).id))
        assert tuple(ids) in signatures
    for config in ("outward_standing", "forward_standing", "sprawling"):
        report = simulate(
            hold_table(robot, config, seconds=0.2),
            flat,
            robot,
            goal_x=0.0,
            settle_s=0.2,
            hold_s=0.1,
        )
        assert report.ok, (config, report.reasons)


@pytest.mark.parametrize(
    "xyzw",
    [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [0.1, -0.2, 0.3, 0.9273618495495703]],
)
def test_quaternion_orders(xyzw: list[float]) -> None:
    q = np.array(xyzw) / np.linalg.norm(xyzw)
    wxyz = quat_xyzw_to_wxyz(q)
    assert wxyz[0] == q[3]
    np.testing.assert_array_equal(quat_wxyz_to_xyzw(wxyz), q)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, wxyz)
    np.testing.assert_allclose(rotation.reshape(3, 3), quat_to_matrix(q[None])[0], atol=1e-12)


def test_matrix_to_quat_matches_mujoco() -> None:
    rng = np.random.default_rng(3)
    for q in [*rng.normal(size=(50, 4)), [0, 0, 0, 1.0], [1.0, 0, 0, 0], [0, 1.0, 0, 0]]:
        q = np.asarray(q) / np.linalg.norm(q)
        rotation = quat_to_matrix(q[None])[0]
        ours = matrix_to_quat_wxyz(rotation)
        theirs = np.zeros(4)
        mujoco.mju_mat2Quat(theirs, rotation.ravel())
        theirs = theirs if theirs[0] >= 0 else -theirs
        np.testing.assert_allclose(ours, theirs, atol=1e-12)


def test_two_stone_seeds_lay_two_layouts(robot: Robot, stones: Terrain) -> None:
    other = alternate_seed(stones)
    assert stone_seeds(stones) == (7,)
    assert other == 8
    planned = build_model(robot, stones)
    moved = build_model(robot, with_stone_seed(stones, other))
    again = build_model(robot, with_stone_seed(stones, 7))
    assert moved.stone_seeds == (8,)

    def layout(sim: SimModel) -> np.ndarray:
        ids = sorted(g for g, b in sim.terrain_geoms.items() if b.kind == "stone")
        m = sim.model
        return np.hstack([m.geom_pos[ids], m.geom_size[ids], m.geom_quat[ids]])

    assert len(layout(planned)) > 100
    assert np.array_equal(layout(planned), layout(again))  # a seed is one layout

    # Another seed lays every stone anew: where it stands, how big and how high it is.
    a, b = layout(planned), layout(moved)
    assert a.shape == b.shape
    tops_a, tops_b = a[:, 2] + a[:, 5], b[:, 2] + b[:, 5]
    assert np.abs(tops_a - tops_b).mean() > 0.004  # heights are drawn in [0.02, 0.04] m
    assert np.abs(a[:, :2] - b[:, :2]).max() > 0.002
    np.testing.assert_array_equal(layout(planned), layout(again))


def test_stone_seed_is_checked(stones: Terrain, flat: Terrain) -> None:
    assert with_stone_seed(flat, 5) is flat
    assert with_stone_seed(stones, None) is stones
    with pytest.raises(SimInputError, match="stone seed"):
        with_stone_seed(stones, -1)


# --- good tables ---------------------------------------------------------------------------
def test_standing_body_shift_succeeds(robot: Robot, flat: Terrain, shift: Trajectory) -> None:
    report = run(shift, flat, robot)
    assert report.ok, report.reasons
    assert report.reasons == ()
    assert report.planned_travel == pytest.approx(0.04)
    assert report.travelled == pytest.approx(0.04, abs=0.005)
    assert abs(report.goal_error) < 0.005
    assert report.max_position_error < 0.01  # a few mm of sag in the servos and contacts
    assert report.max_attitude_error_deg < 0.5
    assert not report.fell and report.fall_time is None
    assert report.unexpected_contacts == ()
    assert report.saturation_fraction == 0.0
    assert 0.2 < report.max_torque_fraction < 1.0
    assert report.simulated_s == pytest.approx(0.5 + shift.duration + 0.5, abs=0.003)
    assert report.real_time_factor > 0
    assert report.timestep == 0.002
    document = json.loads(json.dumps(report.to_json(), allow_nan=False))
    assert document["ok"] is True
    assert set(document["saturation_by_joint"]) == set(JOINT_NAMES)


def test_standing_succeeds_on_both_stone_layouts(
    robot: Robot, stones: Terrain, shift: Trajectory
) -> None:
    for seed in (None, alternate_seed(stones)):
        report = run(shift, stones, robot, seed=seed)
        assert report.ok, (seed, report.reasons)
        assert report.stone_seeds == ((7,) if seed is None else (8,))


def test_crawl_walks_as_far_as_planned(robot: Robot, flat: Terrain) -> None:
    table = crawl_table(robot, cycles=2)
    report = run(table, flat, robot)
    assert report.ok, report.reasons
    assert report.planned_travel == pytest.approx(0.2)
    assert report.travelled == pytest.approx(0.2, abs=0.02)
    assert report.max_position_error < 0.03


def test_goal_defaults_to_the_terrain_goal(robot: Robot, flat: Terrain, shift: Trajectory) -> None:
    report = simulate(shift, flat, robot)
    assert report.goal_x == flat.goal_x == 3.0
    assert not report.ok
    assert len(report.reasons) == 1
    assert report.reasons[0].startswith("goal: the body ends at x = 0.0")


def test_wheels_may_touch_only_while_the_body_rests(robot: Robot, flat: Terrain) -> None:
    resting = hold_table(robot, "sprawling", seconds=0.4)
    assert run(resting, flat, robot).ok
    unlabelled = hold_table(robot, "sprawling", label="switching", body_contact=False, seconds=0.4)
    report = run(unlabelled, flat, robot)
    assert not report.ok
    touched = {c.link for c in report.unexpected_contacts}
    assert touched <= {"base", "LF_WHEEL", "RF_WHEEL", "LH_WHEEL", "RH_WHEEL"}
    assert {"LF_WHEEL", "RH_WHEEL"} <= touched
    assert all(r.startswith("unexpected contact: ") for r in report.reasons)


# --- broken tables -------------------------------------------------------------------------
def test_plan_that_drops_the_body_fails_on_tracking(
    robot: Robot, flat: Terrain, shift: Trajectory
) -> None:
    report = run(broken_plan_drops_body(shift, start_s=0.8), flat, robot)
    assert not report.ok
    assert not report.fell  # the robot stands; the plan is what went down
    assert report.max_position_error == pytest.approx(0.2, abs=0.01)
    assert len(report.reasons) == 1
    assert report.reasons[0].startswith("position tracking: at t = ")
    assert "dz +0.19" in report.reasons[0]


def test_collapsing_legs_are_a_fall_onto_the_wheels(
    robot: Robot, flat: Terrain, shift: Trajectory
) -> None:
    report = run(broken_collapse(shift, start_s=0.8), flat, robot)
    assert not report.ok
    assert report.fell and report.fall_time is not None
    assert 0.8 < report.fall_time < 1.6
    assert report.reasons[0].startswith(f"fall: at t = {report.fall_time:.3f} s the body is")
    assert "below the planned height" in report.reasons[0]
    wheels = [c for c in report.unexpected_contacts if c.link.endswith("_WHEEL")]
    assert wheels and all(c.segment is not None for c in wheels)
    assert any("unexpected contact: LF_WHEEL touched" in r for r in report.reasons)
    assert report.saturation_fraction > 0
    # The replay stops half a second after the fall.
    assert report.simulated_s == pytest.approx(0.5 + report.fall_time + 0.5, abs=0.03)


def test_leg_driven_into_the_ground_tips_the_robot_over(
    robot: Robot, flat: Terrain, shift: Trajectory
) -> None:
    report = run(broken_leg_into_ground(shift, start_s=0.8, leg="LF", depth_m=0.1), flat, robot)
    assert not report.ok
    assert report.fell
    assert any(r.startswith("attitude tracking: ") for r in report.reasons)
    assert "tilted" in report.reasons[0]


def test_joint_through_the_body_is_an_unexpected_contact(
    robot: Robot, flat: Terrain, shift: Trajectory
) -> None:
    table = broken_joint(shift, start_s=0.8, joint="LF_HAA", angle=-1.6)
    report = run(table, flat, robot)
    assert not report.ok
    assert not report.fell
    hits = {(c.link, c.other) for c in report.unexpected_contacts}
    # The thigh swung inward meets the body or the wheel fixed under it, whichever is nearer.
    assert hits & {("LF_THIGH", "base"), ("LF_THIGH", "LF_WHEEL")}
    contact = next(c for c in report.unexpected_contacts if c.other in ("base", "LF_WHEEL"))
    assert contact.segment is None and contact.what == f"link {contact.other}"
    assert 0.8 < contact.start < contact.end
    assert any(
        r.startswith(f"unexpected contact: LF_THIGH touched link {contact.other} from t = ")
        for r in report.reasons
    )
    assert report.saturation_by_joint["LF_HAA"] > 0.3


def test_leg_that_never_lifts_is_a_foot_touching_in_swing(robot: Robot, flat: Terrain) -> None:
    table = broken_never_lifts(crawl_table(robot, cycles=1), leg="LF")
    report = run(table, flat, robot)
    assert not report.ok
    assert {c.link for c in report.unexpected_contacts} == {"LF_FOOT"}
    swing = ~np.asarray(table.contacts)[:, 0]
    first, last = np.flatnonzero(swing)[[0, -1]] / table.rate_hz
    (contact,) = report.unexpected_contacts
    half_row = 0.5 / table.rate_hz  # steps are matched to the nearest row
    assert first + 0.1 - half_row <= contact.start < contact.end <= last + half_row
    assert report.reasons == (f"unexpected contact: {contact.describe()}",)
    assert "LF_FOOT touched flat (terrain.0) in swing from t = " in report.reasons[0]


def test_a_diverging_simulation_is_reported_not_crashed(
    robot: Robot, flat: Terrain, shift: Trajectory, capfd: pytest.CaptureFixture[str]
) -> None:
    report = run(shift, flat, robot, timestep=0.05, kp=30000.0, kv=1.0)  # far too stiff
    assert not report.ok
    assert report.reasons[0].startswith("unstable: MuJoCo's accelerations diverged by t = ")
    assert any(note.startswith("MuJoCo warned ") for note in report.notes)
    json.dumps(report.to_json(), allow_nan=False)
    assert "WARNING" not in capfd.readouterr().out  # nothing printed over a --json document


# --- bad input -----------------------------------------------------------------------------
def test_table_for_another_robot_is_refused(
    robot: Robot, flat: Terrain, shift: Trajectory, tmp_path: Path
) -> None:
    urdf = tmp_path / "other.urdf"
    shutil.copy(robot.urdf_path, urdf)
    urdf.write_text(robot.urdf_text.replace("thu_quad2", "other"), encoding="utf-8")
    with pytest.raises(SimInputError, match="urdf_sha256"):
        simulate(shift, flat, Robot(urdf))


@pytest.mark.parametrize("field", ["settle_s", "hold_s", "timestep", "kp", "friction"])
def test_bad_parameters_are_refused(
    robot: Robot, flat: Terrain, shift: Trajectory, field: str
) -> None:
    with pytest.raises(SimInputError, match=field):
        kwargs: dict[str, Any] = {field: -1.0}
        simulate(shift, flat, robot, **kwargs)


def test_missing_mujoco_names_the_extra(
    robot: Robot, flat: Terrain, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(SimulatorUnavailableError, match=r"pip install quadc\[sim\]") as info:
        build_model(robot, flat)
    assert info.value.exit_code == 2


def test_a_shank_may_brush_a_stone_only_beside_its_own_planted_foot() -> None:
    from quadc.sim import ContactInterval, _brushes_loose_stone

    on_stones = np.zeros((300, 4), dtype=bool)
    on_stones[100:200, 1] = True  # RF planted on a stones case from 1.0 s to 2.0 s
    brush = ContactInterval("RF_SHANK", "stone", 3, 1.2, 1.5)
    assert _brushes_loose_stone(brush, on_stones, 100)
    # Beyond the stance (the foot swings), another leg's shank, the case itself, a thigh.
    assert not _brushes_loose_stone(
        ContactInterval("RF_SHANK", "stone", 3, 1.8, 2.2), on_stones, 100
    )
    assert not _brushes_loose_stone(
        ContactInterval("LF_SHANK", "stone", 3, 1.2, 1.5), on_stones, 100
    )
    assert not _brushes_loose_stone(
        ContactInterval("RF_SHANK", "stones_case", 3, 1.2, 1.5), on_stones, 100
    )
    assert not _brushes_loose_stone(
        ContactInterval("RF_THIGH", "stone", 3, 1.2, 1.5), on_stones, 100
    )
