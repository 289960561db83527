"""``quadc info``: the robot and its five configurations, as a document and as tables."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from quadc.check.statics import solve_statics
from quadc.configurations import Configuration, Posture, standard_posture
from quadc.geometry import support_margin
from quadc.ik import Knee
from quadc.robot import JOINT_NAMES, LEGS, Robot


def posture_statics(robot: Robot, posture: Posture) -> tuple[float, float, str]:
    """Stability margin [m], worst static torque [Nm] and its joint for a standard posture."""
    base = posture.base_in_world[None]
    quat = np.array([[0.0, 0.0, 0.0, 1.0]])
    kin = robot.kinematics(base, quat, posture.joints[None])
    loaded = np.zeros((1, 8), dtype=bool)
    loaded[0, :4] = True
    loaded[0, 4:] = posture.body_contact
    normals = np.tile([0.0, 0.0, 1.0], (1, 8, 1))
    statics = solve_statics(robot, kin, loaded, normals, friction=0.6)
    points = statics.contact_points[0, loaded[0], :2]
    margin = support_margin(points, robot.com(kin)[0, :2])
    torques = np.abs(statics.torques[0])
    worst = int(np.argmax(torques))
    return margin, float(torques[worst]), JOINT_NAMES[worst]


def describe(urdf: str | Path | None = None) -> dict[str, Any]:
    """The robot's figures and its standard postures' figures, JSON-ready."""
    robot = Robot(urdf)
    leg = robot.legs["LF"]
    joints = [
        {
            "name": name,
            "lower_deg": round(math.degrees(robot.lower[k]), 3),
            "upper_deg": round(math.degrees(robot.upper[k]), 3),
            "velocity_rad_s": float(robot.velocity_limit[k]),
            "effort_nm": float(robot.effort_limit[k]),
        }
        for k, name in enumerate(JOINT_NAMES)
    ]
    configurations = []
    for config in Configuration:
        posture = standard_posture(robot, config)
        margin, torque, joint = posture_statics(robot, posture)
        configurations.append(
            {
                "name": config.value,
                "knees": {
                    name: Knee(int(k)).label for name, k in zip(LEGS, posture.knees, strict=True)
                },
                "body_height_m": round(posture.base_height, 6),
                "body_on_wheels": posture.body_contact,
                "stability_margin_m": round(margin, 6),
                "worst_static_torque_nm": round(torque, 3),
                "worst_joint": joint,
            }
        )
    return {
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf_path),
            "urdf_sha256": robot.urdf_sha256,
            "mass_kg": round(robot.mass, 6),
            "thigh_m": leg.thigh,
            "shank_m": leg.shank,
            "foot_lateral_offset_m": round(abs(leg.lateral), 6),
            "foot_radius_m": robot.foot_radius,
            "body_size_m": [float(v) for v in robot.body_size],
            "wheel_radius_m": robot.wheel_radius,
            "joints": joints,
        },
        "configurations": configurations,
    }


def render(document: dict[str, Any], console: Console) -> None:
    """Print the document as two tables."""
    rob = document["robot"]
    console.print(
        f"[bold]{rob['name']}[/bold]  {rob['mass_kg']:g} kg  thigh {rob['thigh_m']:g} m  "
        f"shank {rob['shank_m']:g} m  foot radius {rob['foot_radius_m']:g} m  "
        f"body {' x '.join(f'{v:g}' for v in rob['body_size_m'])} m"
    )
    console.print(f"urdf {rob['urdf']}  sha256 {rob['urdf_sha256'][:16]}…")
    joints = Table("joint", "lower [deg]", "upper [deg]", "velocity [rad/s]", "effort [Nm]")
    for j in rob["joints"]:
        joints.add_row(
            j["name"],
            f"{j['lower_deg']:+.1f}",
            f"{j['upper_deg']:+.1f}",
            f"{j['velocity_rad_s']:.4f}",
            f"{j['effort_nm']:g}",
        )
    console.print(joints)
    configs = Table("configuration", "knees", "height [m]", "margin [m]", "torque [Nm]", "joint")
    configs.columns[0].no_wrap = True
    for c in document["configurations"]:
        knees = " ".join(c["knees"][leg][0].upper() for leg in LEGS)
        height = f"{c['body_height_m']:.3f}" + (" w" if c["body_on_wheels"] else "")
        configs.add_row(
            c["name"],
            knees,
            height,
            f"{c['stability_margin_m']:.3f}",
            f"{c['worst_static_torque_nm']:.1f}",
            c["worst_joint"],
        )
    console.print(configs)
    console.print(
        "knees: F forward, B backward (LF RF LH RH); w: the body rests on its wheels; margin:"
        " static stability margin; torque: worst joint torque of the statics QP (61 Nm limit)"
    )


__all__ = ["describe", "posture_statics", "render"]
