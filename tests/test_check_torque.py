"""Statics: torques against the effort limit, friction, and agreement with Pinocchio."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from quadc.check import run_checks, torque
from quadc.check.context import CheckContext
from quadc.check.statics import solve_statics
from quadc.robot import LEGS, Robot, default_urdf
from quadc.terrain import Terrain
from tests.check_tables import (
    flat_terrain,
    kinds,
    mission,
    shift_table,
    slope_mission_text,
    slope_table,
)
from tests.tables import packaged_robot


@pytest.fixture(scope="module")
def weak_robot(tmp_path_factory: pytest.TempPathFactory) -> Robot:
    """THU-QUAD II with 15 Nm servos instead of 61 Nm: the standing knees need about 20."""
    text = default_urdf().read_text(encoding="utf-8").replace('effort="61.0"', 'effort="15.0"')
    path: Path = tmp_path_factory.mktemp("robot") / "weak.urdf"
    path.write_text(text, encoding="utf-8")
    return Robot(path)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _pinocchio_torques(robot: Robot, ctx: CheckContext, k: int) -> np.ndarray:
    """g(q) − Σ Jᵀ f with Pinocchio, J the frame Jacobian moved to the contact point (nv,)."""
    model, data = robot.model, robot.data
    table = ctx.trajectory
    q = robot.q_pin(table.base_position[k], table.base_quat[k], table.joints[k])[0]
    tau = np.array(pin.computeGeneralizedGravity(model, data, q))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    statics = ctx.statics
    for i, leg in enumerate(LEGS):
        frame = model.getFrameId(f"{leg}_FOOT")
        jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        offset = statics.contact_points[k, i] - data.oMf[frame].translation
        point = jac[:3] - _skew(offset) @ jac[3:]
        tau -= point.T @ statics.forces[k, i]
    return tau


@pytest.mark.parametrize("make", [shift_table, slope_table], ids=["flat", "slope"])
def test_qp_torques_are_pinocchios_and_the_floating_base_balances(make) -> None:
    robot = packaged_robot()
    table = make()
    terrain = (
        flat_terrain()
        if make is shift_table
        else Terrain.from_mission(mission(slope_mission_text(20)))
    )
    ctx = CheckContext(table, terrain, robot)
    assert ctx.statics.balanced.all()
    weight = robot.mass * robot.gravity
    for k in (0, table.n // 2, table.n - 1):
        tau = _pinocchio_torques(robot, ctx, k)
        assert np.allclose(tau[robot.v_index], ctx.statics.torques[k], atol=1e-6)
        assert np.abs(tau[:6]).max() < 1e-5 * weight  # forces and moments balance gravity
        assert np.allclose(ctx.statics.forces[k, 4:], 0.0)  # wheels unloaded


def test_clean_table_passes_with_its_torque_fraction() -> None:
    result = torque.check(CheckContext(shift_table(), flat_terrain(), packaged_robot()))
    assert result.violations == []
    assert 0.1 < result.summary["max_torque_fraction"] < 1.0
    assert result.summary["statics_failures"] == 0


def test_a_robot_whose_effort_limit_is_lowered_is_a_torque_violation(weak_robot: Robot) -> None:
    report = run_checks(shift_table(), flat_terrain(), weak_robot)
    assert kinds(report) == {"torque"}
    # The best forces spread the load until several joints share the largest fraction.
    joints = {v.joint for v in report.violations}
    assert {"LF_KFE", "RF_KFE", "LH_KFE", "RH_KFE"} <= joints
    for v in report.violations:
        assert v.limit == 15.0 and v.value > 15.0 and "Nm" in v.message
    assert report.summary["max_torque_fraction"] > 1.0


def test_a_slope_steeper_than_the_friction_allows_is_a_friction_violation() -> None:
    table = slope_table(angle_deg=20.0)
    good = mission(slope_mission_text(20))
    assert run_checks(table, Terrain.from_mission(good), packaged_robot(), good.limits).ok
    slippery = mission(slope_mission_text(20, "{friction: 0.3}"))  # atan 0.3 = 16.7° < 20°
    report = run_checks(table, Terrain.from_mission(slippery), packaged_robot(), slippery.limits)
    assert kinds(report) == {"friction"}
    (v,) = report.violations
    assert v.leg == "LF,RF,LH,RH" and v.value > 0 and v.samples == table.n
    assert "μ = 0.3" in v.message


def test_a_solver_failure_is_reported_never_replaced() -> None:
    ctx = CheckContext(shift_table(), flat_terrain(), packaged_robot())
    statics = ctx.statics
    solved = statics.solved.copy()
    solved[10:13] = False
    failure = statics.failure.copy()
    failure[10:13] = "friction cone"
    failed = dataclasses.replace(statics, solved=solved, failure=failure)
    ctx = CheckContext(shift_table(), flat_terrain(), packaged_robot(), given={"statics": failed})
    result = torque.check(ctx)
    (v,) = result.violations
    assert v.kind == "friction" and v.samples == 3 and v.time == ctx.time[10]
    assert "sample 10" in v.message and "friction cone" in v.message and "LF,RF,LH,RH" in v.message
    assert result.summary["statics_failures"] == 3
    assert np.isnan(result.series["torque_fraction"][10:13]).all()


def test_holds_are_solved_once_with_the_same_answer() -> None:
    robot = packaged_robot()
    ctx = CheckContext(shift_table(), flat_terrain(), robot)
    every = solve_statics(robot, ctx.kin, ctx.loaded, ctx.normals, 0.6)
    assert np.allclose(ctx.statics.torques, every.torques, atol=1e-7)
    assert (ctx.statics.solved == every.solved).all()


def test_the_active_set_shortcut_gives_qpoases_optimum_on_a_whole_mission(monkeypatch) -> None:
    """Most samples are solved on a neighbour's active set and certified by their KKT
    conditions (statics._solve_all); the answer is the optimum qpOASES finds on every sample,
    over the crawl's wheels, three-leg stances and slopes of a reference mission."""
    from quadc.check import statics as module
    from tests.missions import compiled

    result = compiled("sand_stones")
    ctx = CheckContext(result.trajectory, result.terrain, result.robot, result.mission.limits)
    args = (ctx.robot, ctx.kin, ctx.loaded, ctx.normals, result.mission.limits.friction)
    by_qpoases = []
    solve_rows = module._solve_rows

    def counted(problem, rows, batch):
        by_qpoases.append(rows.size)
        return solve_rows(problem, rows, batch)

    monkeypatch.setattr(module, "_solve_rows", counted)
    fast = solve_statics(*args)
    assert sum(by_qpoases) < 0.2 * ctx.n  # the shortcut carries most samples
    monkeypatch.setattr(module, "_SEED_STRIDES", ())  # qpOASES alone, every sample
    exact = solve_statics(*args)
    assert fast.solved.all() and exact.solved.all()
    assert ctx.loaded[:, 4:].any() and (ctx.loaded[:, :4].sum(axis=1) == 3).any()
    assert np.abs(fast.torque_fraction - exact.torque_fraction).max() < 1e-8
    # Off the worst joint the forces are not unique (the QP's ε decides between them).
    assert np.abs(fast.residual - exact.residual).max() < 1e-9
