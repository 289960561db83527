"""The URDF of THU-QUAD II: three independent parsers accept it; Table I read back from it."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from quadc.robot import JOINT_NAMES, LEGS, Robot, default_urdf

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "robot" / "thu_quad2.urdf"


def _check_urdf() -> list[str]:
    """The command that runs urdfdom's check_urdf: Debian's, or the one in pin's cmeel wheel."""
    found = shutil.which("check_urdf")
    if found:
        return [found]
    prefix = Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    binary = prefix / "site-packages" / "cmeel.prefix" / "bin" / "check_urdf"
    return [str(binary)]


def test_urdfdom_check_urdf_accepts_the_model():
    cmd = _check_urdf()
    env = dict(os.environ)
    lib = Path(cmd[0]).resolve().parent.parent / "lib"
    env["LD_LIBRARY_PATH"] = f"{lib}:{env.get('LD_LIBRARY_PATH', '')}"
    result = subprocess.run([*cmd, str(URDF)], capture_output=True, text=True, env=env, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Successfully Parsed XML" in result.stdout
    assert "robot name is: thu_quad2" in result.stdout
    for leg in LEGS:
        assert f"{leg}_FOOT" in result.stdout


def test_pinocchio_parses_twelve_revolute_joints():
    model = pin.buildModelFromUrdf(str(URDF), pin.JointModelFreeFlyer())
    assert model.nq == 7 + 12 and model.nv == 6 + 12
    names = set(model.names[2:])
    assert names == set(JOINT_NAMES)
    for name in JOINT_NAMES:
        joint = model.joints[model.getJointId(name)]
        assert joint.shortname() in ("JointModelRX", "JointModelRY")


def _mujoco_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(URDF))
    spec.compiler.fusestatic = False
    spec.body("base").add_freejoint()
    return spec.compile()


def test_mujoco_compiles_with_a_free_joint():
    model = _mujoco_model()
    assert model.njnt == 13  # free joint + 12 hinges
    assert model.nq == 7 + 12
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)}
    assert set(JOINT_NAMES) <= names
    assert math.isclose(float(model.body_mass.sum()), 45.0, abs_tol=1e-9)


def test_table_one_figures_from_the_parsed_file():
    robot = Robot(URDF)
    assert math.isclose(robot.mass, 45.0, abs_tol=1e-9)  # Table I: 45 kg
    leg_masses = robot.standing_mass_fraction
    for leg in LEGS:
        mass = sum(leg_masses[f"{leg}_{k}"] for k in ("HIP", "THIGH", "SHANK")) * robot.mass
        assert math.isclose(mass, 8.0, abs_tol=1e-9)  # "about 8 kg for each leg"
        geo = robot.legs[leg]
        assert math.isclose(geo.thigh, 0.3) and math.isclose(geo.shank, 0.3)  # both 0.3 m
    ranges = (robot.upper - robot.lower).reshape(4, 3)
    assert np.allclose(np.degrees(ranges), [360.0, 330.0, 330.0], atol=1e-9)
    assert np.all(robot.effort_limit == 61.0)  # continuous torque 61 Nm
    assert np.allclose(robot.velocity_limit, 15 * 2 * math.pi / 60, atol=5e-5)  # 15 rpm
    # Size L x W x H with fully stretched legs: 0.72 m x 0.4 m x 0.6 m.
    assert math.isclose(robot.body_size[0], 0.72)
    outer = max(abs(geo.hip_in_base[1] + geo.lateral) for geo in robot.legs.values())
    assert math.isclose(2 * (outer + robot.foot_radius), 0.40, abs_tol=1e-9)
    stretched = robot.kinematics(np.zeros((1, 3)), np.array([[0, 0, 0, 1.0]]), np.zeros((1, 12)))
    assert np.allclose(stretched.feet()[0, :, 2], -0.6)


def test_every_link_has_valid_inertia_and_terrain_links_have_collision_geometry():
    root = ET.parse(URDF).getroot()
    for link in root.findall("link"):
        inertia = link.find("inertial/inertia")
        assert inertia is not None, link.get("name")
        i = np.array(
            [
                [float(inertia.get(a)) for a in row]
                for row in (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))
            ]
        )
        eig = np.linalg.eigvalsh(i)
        assert eig.min() > 0, link.get("name")
        assert eig[0] + eig[1] >= eig[2] - 1e-15, link.get("name")  # triangle inequality
        shapes = [g.tag for g in link.findall("collision/geometry/*")]
        assert shapes and set(shapes) <= {"box", "cylinder", "sphere"}, link.get("name")
    for leg in LEGS:
        foot = root.find(f"link[@name='{leg}_FOOT']/collision/geometry/sphere")
        assert foot is not None


def test_four_wheels_under_the_body_two_active():
    robot = Robot(URDF)
    wheels = robot.wheel_in_base
    assert np.all(wheels[:, 2] < -robot.body_size[2] / 2)  # under the body
    assert np.all(np.abs(wheels[:, :2]) < robot.body_size[:2] / 2)
    text = URDF.read_text()
    assert text.count("wheel (active)") == 2 and text.count("wheel (passive)") == 2


def test_committed_urdf_matches_its_generator():
    sys.path.insert(0, str(ROOT / "robot"))
    try:
        import make_urdf
    finally:
        sys.path.pop(0)
    assert make_urdf.urdf() == URDF.read_text(encoding="utf-8")


def test_default_robot_is_the_checkout_model():
    assert default_urdf().read_text() == URDF.read_text()


@pytest.mark.parametrize("bad", ["missing.urdf", "not_xml"])
def test_bad_robot_files_raise_robot_model_error(tmp_path, bad):
    from quadc.exceptions import RobotModelError

    path = tmp_path / bad
    if bad == "not_xml":
        path.write_text("<robot name='x'><link name='base'/>")
    with pytest.raises(RobotModelError) as info:
        Robot(path)
    assert str(path) in str(info.value)
