"""Robot: canonical joint order by name, vectorised kinematics against Pinocchio and MuJoCo."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from quadc.robot import JOINT_NAMES, LEGS, Robot

URDF = Path(__file__).resolve().parent.parent / "robot" / "thu_quad2.urdf"


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot()


def _random_states(robot: Robot, n: int, seed: int):
    rng = np.random.default_rng(seed)
    joints = rng.uniform(robot.lower, robot.upper, size=(n, 12))
    base = rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return base, quat, joints


def test_joints_are_in_canonical_order_by_name(robot):
    assert robot.joint_names == JOINT_NAMES
    for k, name in enumerate(JOINT_NAMES):
        jid = robot.model.getJointId(name)
        assert robot.q_index[k] == robot.model.joints[jid].idx_q
    # Pinocchio's own order is not ours: it sorts the legs.
    assert list(robot.model.names[2:5]) == ["LF_HAA", "LF_HFE", "LF_KFE"]
    assert robot.model.names[5] == "LH_HAA"


def test_vectorised_kinematics_equal_pinocchio(robot):
    base, quat, joints = _random_states(robot, 40, 1)
    kin = robot.kinematics(base, quat, joints)
    q = robot.q_pin(base, quat, joints)
    com = robot.com(kin)
    grav = robot.gravity_torques(kin)
    jac = robot.foot_jacobians(kin)
    for n in range(q.shape[0]):
        pin.framesForwardKinematics(robot.model, robot.data, q[n])
        for link in kin.positions:
            oMf = robot.data.oMf[robot.model.getFrameId(link)]
            assert np.allclose(oMf.translation, kin.positions[link][n], atol=1e-12)
            assert np.allclose(oMf.rotation, kin.rotations[link][n], atol=1e-12)
        assert np.allclose(robot.pin_com(q[n]), com[n], atol=1e-12)
        assert np.allclose(robot.pin_gravity(q[n]), grav[n], atol=1e-10)
        pin.computeJointJacobians(robot.model, robot.data, q[n])
        for i, leg in enumerate(LEGS):
            fid = robot.model.getFrameId(f"{leg}_FOOT")
            full = pin.getFrameJacobian(robot.model, robot.data, fid, pin.LOCAL_WORLD_ALIGNED)
            assert np.allclose(full[:3, robot.v_index[3 * i : 3 * i + 3]], jac[n, i], atol=1e-12)


def _numpy_chain(robot: Robot, base, quat, joints):
    """Link poses down each leg in NumPy, each joint turned by Rodrigues' formula: the oracle
    of the compiled chain (positions, rotations and joint axes by link and joint name)."""
    from quadc.robot import LINK_KINDS, quat_to_matrix

    def turned(frames, axis, angle):
        skew = np.array(
            [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
        )
        s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
        return frames @ (np.eye(3) + s * skew + (1.0 - c) * (skew @ skew))

    rot_base = quat_to_matrix(quat)
    positions, rotations, axes = {"base": base}, {"base": rot_base}, {}
    for i, leg in enumerate(LEGS):
        geo = robot.legs[leg]
        positions[f"{leg}_WHEEL"] = base + rot_base @ robot.wheel_in_base[i]
        rotations[f"{leg}_WHEEL"] = rot_base
        p, r = base, rot_base
        offsets = (geo.hip_in_base, geo.hfe_in_hip, geo.kfe_in_thigh)
        for j, (kind, offset) in enumerate(zip(LINK_KINDS[:3], offsets, strict=True)):
            axis = robot._axes[geo.joints[j]]
            p = p + r @ offset
            axes[geo.joints[j]] = r @ axis
            r = turned(r, axis, joints[:, 3 * i + j])
            positions[f"{leg}_{kind}"], rotations[f"{leg}_{kind}"] = p, r
        positions[f"{leg}_FOOT"] = p + r @ geo.foot_in_shank
        rotations[f"{leg}_FOOT"] = r
    return {"positions": positions, "rotations": rotations, "axes": axes}


def test_compiled_kinematics_equal_the_numpy_chain(robot):
    """Link poses run compiled along the legs (robot._chain_poses); a NumPy chain with
    Rodrigues' rotations gives the same poses, the shanks' rotations alone are the same, and
    one row of a base, a quaternion or joints stands for every sample."""
    base, quat, joints = _random_states(robot, 200, 2)
    fast = robot.kinematics(base, quat, joints)
    for table, values in _numpy_chain(robot, base, quat, joints).items():
        for name, value in values.items():
            assert np.allclose(getattr(fast, table)[name], value, atol=1e-14, rtol=0.0), name
    shanks = robot.shank_rotations(quat, joints)
    for i, leg in enumerate(LEGS):
        assert np.array_equal(shanks[:, i], fast.rotations[f"{leg}_SHANK"])
    one = robot.kinematics(base[:5], quat[:1], joints[:1])
    for k in range(5):
        alone = robot.kinematics(base[k], quat[0], joints[0])
        assert np.array_equal(one.feet()[k], alone.feet()[0])


def test_the_compiled_com_is_numpys_sum_bit_for_bit(robot):
    """The CoM is compiled; it has the bits of NumPy's sum over the bodies (the planner's
    decisions, and with them every table, rest on them), from the chain's arrays or from the
    link dictionaries alone."""
    from quadc.robot import Kinematics

    for n, seed in ((1, 3), (17, 4), (500, 5)):
        base, quat, joints = _random_states(robot, n, seed)
        kin = robot.kinematics(base, quat, joints)
        total = np.zeros((n, 3))
        for name, mass in robot._body_mass.items():
            lever = np.einsum("nij,j->ni", kin.rotations[name], robot._body_com[name])
            total += mass * (kin.positions[name] + lever)
        expected = total / robot.mass
        assert np.array_equal(robot.com(kin), expected)
        plain = Kinematics(kin.positions, kin.rotations, kin.axes)
        assert plain.chain is None
        assert np.array_equal(robot.com(plain), expected)


def _mujoco():
    spec = mujoco.MjSpec.from_file(str(URDF))
    spec.compiler.fusestatic = False
    spec.body("base").add_freejoint()
    model = spec.compile()
    return model, mujoco.MjData(model)


def test_pinocchio_and_mujoco_feet_agree(robot):
    model, data = _mujoco()
    base, quat, joints = _random_states(robot, 50, 2)
    free = next(i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_FREE)
    qadr = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): model.jnt_qposadr[j]
        for j in range(model.njnt)
    }
    q_pin = robot.q_pin(base, quat, joints)
    for n in range(base.shape[0]):
        data.qpos[:] = 0.0
        adr = model.jnt_qposadr[free]
        data.qpos[adr : adr + 3] = base[n]
        x, y, z, w = quat[n]
        data.qpos[adr + 3 : adr + 7] = [w, x, y, z]  # MuJoCo: w, x, y, z
        for k, name in enumerate(JOINT_NAMES):
            data.qpos[qadr[name]] = joints[n, k]
        mujoco.mj_kinematics(model, data)
        for leg in LEGS:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{leg}_FOOT")
            assert np.allclose(
                data.xpos[body], robot.frame_position(q_pin[n], f"{leg}_FOOT"), atol=1e-9
            )


def test_wheel_contacts_touch_level_ground_when_the_body_rests(robot):
    height = -robot.wheel_in_base[:, 2].max() + robot.wheel_radius
    kin = robot.kinematics(
        np.array([[0.0, 0.0, height]]), np.array([[0, 0, 0, 1.0]]), np.zeros((1, 12))
    )
    assert np.allclose(robot.wheel_contacts(kin)[0, :, 2], 0.0, atol=1e-12)
