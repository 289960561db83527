#!/usr/bin/env python3
"""Write robot/thu_quad2.urdf, the THU-QUAD II model of Table I of the paper.

Every figure is defined once here and traced in robot/README.md. Inertias are computed from the
simple solid each link is modelled as, so that they are physically valid by construction.
Run ``python robot/make_urdf.py`` after changing a figure; tests fail when the committed URDF
and this script disagree.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

# --- Table I -----------------------------------------------------------------------------
BODY_LENGTH = 0.72  # overall length, Table I [m]
OVERALL_WIDTH = 0.40  # overall width across the feet, Table I [m]
THIGH = 0.30  # thigh length, §III ("both 0.3m") [m]
SHANK = 0.30  # shank length [m]
TOTAL_MASS = 45.0  # Table I [kg]
LEG_MASS = 8.0  # "about 8 kg for each leg", Table I [kg]
EFFORT = 61.0  # joint continuous torque, Table I [Nm]
VELOCITY = round(15 * 2 * math.pi / 60, 4)  # 15 rpm, Table I [rad/s] = 1.5708
HAA_RANGE_DEG = 360.0  # Table I
HFE_RANGE_DEG = 330.0  # Table I
KFE_RANGE_DEG = 330.0  # Table I

# --- assumptions (robot/README.md gives the reasons) ---------------------------------------
BODY_WIDTH = 0.18  # [m]
BODY_HEIGHT = 0.12  # [m]
HIP_X = 0.30  # HAA joints at x = ±HIP_X [m]
HIP_Y = 0.09  # HAA joints at y = ±HIP_Y, on the body's side faces [m]
HFE_OFFSET = 0.04  # HAA → HFE lateral offset [m]
KNEE_OFFSET = 0.045  # lateral offset of the knee linkage: the shank runs beside the thigh [m]
FOOT_RADIUS = 0.025  # [m]
THIGH_RADIUS = 0.02  # [m]
SHANK_RADIUS = 0.018  # [m]
HIP_RADIUS = 0.045  # HFE/KFE drive housing, a cylinder about y [m]
HIP_MASS = 4.5  # the HFE drive and the KFE drive that works the knee linkage [kg]
THIGH_MASS = 2.2  # thigh tube and the knee push rod [kg]
SHANK_MASS = 1.0  # [kg]
FOOT_MASS = 0.3  # [kg]
WHEEL_MASS = 0.25  # [kg]
WHEEL_RADIUS = 0.05  # [m]
WHEEL_WIDTH = 0.03  # [m]
WHEEL_X = 0.22  # wheels at x = ±WHEEL_X [m]
WHEEL_Y = 0.065  # wheels at y = ±WHEEL_Y [m]: as far out as the thighs leave room for (README)
WHEEL_DROP = 0.06  # wheel centre below the body's underside [m]
ACTIVE_WHEELS = ("LH", "RH")  # two active (driven) wheels, two passive, Table I / §II
DEAD_ZONE_DEG = 30.0  # 360 - 330
BODY_MASS = TOTAL_MASS - 4 * LEG_MASS - 4 * WHEEL_MASS

LEGS = ("LF", "RF", "LH", "RH")


def _f(value: float) -> str:
    """Print a float the same way on every machine: shortest repr, no -0."""
    return repr(float(f"{value:.15g}") + 0.0)


def _vec(*values: float) -> str:
    return " ".join(_f(v) for v in values)


def _inertia_box(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    return (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)


def _inertia_cylinder(m: float, r: float, h: float, axis: str) -> tuple[float, float, float]:
    along = m * r * r / 2
    across = m * (3 * r * r + h * h) / 12
    return {
        "x": (along, across, across),
        "y": (across, along, across),
        "z": (across, across, along),
    }[axis]


def _inertial(m: float, com: tuple[float, float, float], diag: tuple[float, float, float]) -> str:
    ixx, iyy, izz = diag
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(*com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" '
        f'izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _shape(kind: str, geometry: str, xyz: tuple[float, float, float], rpy: str, colour: str) -> str:
    text = f"    <{kind}>\n"
    text += f'      <origin xyz="{_vec(*xyz)}" rpy="{rpy}"/>\n'
    text += f"      <geometry>{geometry}</geometry>\n"
    if kind == "visual":
        text += f'      <material name="{colour}"/>\n'
    text += f"    </{kind}>\n"
    return text


def _link(
    name: str,
    m: float,
    com: tuple[float, float, float],
    diag: tuple[float, float, float],
    geometry: str,
    xyz: tuple[float, float, float],
    rpy: str,
    colour: str,
) -> str:
    return (
        f'  <link name="{name}">\n'
        + _inertial(m, com, diag)
        + _shape("visual", geometry, xyz, rpy, colour)
        + _shape("collision", geometry, xyz, rpy, colour)
        + "  </link>\n"
    )


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    axis: str = "",
    limit: tuple[float, float] | None = None,
) -> str:
    text = f'  <joint name="{name}" type="{kind}">\n'
    text += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    text += f'    <origin xyz="{_vec(*xyz)}" rpy="0 0 0"/>\n'
    if axis:
        text += f'    <axis xyz="{axis}"/>\n'
    if limit is not None:
        text += (
            f'    <limit lower="{_f(limit[0])}" upper="{_f(limit[1])}" '
            f'effort="{_f(EFFORT)}" velocity="{_f(VELOCITY)}"/>\n'
        )
        text += '    <dynamics damping="0.1" friction="0.0"/>\n'
    text += "  </joint>\n"
    return text


def _half_range(range_deg: float) -> float:
    return math.radians(range_deg / 2)


def urdf() -> str:
    """The URDF text."""
    parts = [
        '<?xml version="1.0"?>\n',
        "<!-- Generated by robot/make_urdf.py; edit that script, not this file. -->\n",
        "<!-- THU-QUAD II (Ye et al., Table I); robot/README.md traces every figure. -->\n",
        '<robot name="thu_quad2">\n',
        '  <material name="body"><color rgba="0.25 0.3 0.35 1"/></material>\n',
        '  <material name="hip"><color rgba="0.8 0.45 0.1 1"/></material>\n',
        '  <material name="link"><color rgba="0.7 0.7 0.72 1"/></material>\n',
        '  <material name="foot"><color rgba="0.1 0.1 0.1 1"/></material>\n',
        '  <material name="wheel"><color rgba="0.15 0.15 0.15 1"/></material>\n',
    ]
    body = f'<box size="{_vec(BODY_LENGTH, BODY_WIDTH, BODY_HEIGHT)}"/>'
    parts.append(
        _link(
            "base",
            BODY_MASS,
            (0.0, 0.0, 0.0),
            _inertia_box(BODY_MASS, BODY_LENGTH, BODY_WIDTH, BODY_HEIGHT),
            body,
            (0.0, 0.0, 0.0),
            "0 0 0",
            "body",
        )
    )
    haa = (-math.pi, math.pi)  # 360°: hard stops at ±180° (leg straight up), never continuous
    hfe = (-_half_range(HFE_RANGE_DEG), _half_range(HFE_RANGE_DEG))
    kfe = (-_half_range(KFE_RANGE_DEG), _half_range(KFE_RANGE_DEG))
    hip_len = HFE_OFFSET
    for leg in LEGS:
        sx = 1.0 if leg[1] == "F" else -1.0
        sy = 1.0 if leg[0] == "L" else -1.0
        parts.append(f"  <!-- {leg} leg -->\n")
        parts.append(
            _joint(
                f"{leg}_HAA",
                "revolute",
                "base",
                f"{leg}_HIP",
                (sx * HIP_X, sy * HIP_Y, 0.0),
                "1 0 0",
                haa,
            )
        )
        hip_geom = f'<cylinder radius="{_f(HIP_RADIUS)}" length="{_f(hip_len)}"/>'
        parts.append(
            _link(
                f"{leg}_HIP",
                HIP_MASS,
                (0.0, sy * hip_len / 2, 0.0),
                _inertia_cylinder(HIP_MASS, HIP_RADIUS, hip_len, "y"),
                hip_geom,
                (0.0, sy * hip_len / 2, 0.0),
                f"{_f(math.pi / 2)} 0 0",
                "hip",
            )
        )
        parts.append(
            _joint(
                f"{leg}_HFE",
                "revolute",
                f"{leg}_HIP",
                f"{leg}_THIGH",
                (0.0, sy * HFE_OFFSET, 0.0),
                "0 1 0",
                hfe,
            )
        )
        thigh_geom = f'<cylinder radius="{_f(THIGH_RADIUS)}" length="{_f(THIGH)}"/>'
        parts.append(
            _link(
                f"{leg}_THIGH",
                THIGH_MASS,
                (0.0, 0.0, -THIGH / 2),
                _inertia_cylinder(THIGH_MASS, THIGH_RADIUS, THIGH, "z"),
                thigh_geom,
                (0.0, 0.0, -THIGH / 2),
                "0 0 0",
                "link",
            )
        )
        parts.append(
            _joint(
                f"{leg}_KFE",
                "revolute",
                f"{leg}_THIGH",
                f"{leg}_SHANK",
                (0.0, sy * KNEE_OFFSET, -THIGH),
                "0 1 0",
                kfe,
            )
        )
        shank_len = SHANK - FOOT_RADIUS
        shank_geom = f'<cylinder radius="{_f(SHANK_RADIUS)}" length="{_f(shank_len)}"/>'
        parts.append(
            _link(
                f"{leg}_SHANK",
                SHANK_MASS,
                (0.0, 0.0, -shank_len / 2),
                _inertia_cylinder(SHANK_MASS, SHANK_RADIUS, shank_len, "z"),
                shank_geom,
                (0.0, 0.0, -shank_len / 2),
                "0 0 0",
                "link",
            )
        )
        parts.append(
            _joint(f"{leg}_FOOT_JOINT", "fixed", f"{leg}_SHANK", f"{leg}_FOOT", (0.0, 0.0, -SHANK))
        )
        foot_i = 2 / 5 * FOOT_MASS * FOOT_RADIUS**2
        parts.append(
            _link(
                f"{leg}_FOOT",
                FOOT_MASS,
                (0.0, 0.0, 0.0),
                (foot_i, foot_i, foot_i),
                f'<sphere radius="{_f(FOOT_RADIUS)}"/>',
                (0.0, 0.0, 0.0),
                "0 0 0",
                "foot",
            )
        )
    for leg in LEGS:
        sx = 1.0 if leg[1] == "F" else -1.0
        sy = 1.0 if leg[0] == "L" else -1.0
        kind = "active" if leg in ACTIVE_WHEELS else "passive"
        parts.append(f"  <!-- {leg} wheel ({kind}) -->\n")
        z = -BODY_HEIGHT / 2 - WHEEL_DROP
        parts.append(
            _joint(
                f"{leg}_WHEEL_JOINT",
                "fixed",
                "base",
                f"{leg}_WHEEL",
                (sx * WHEEL_X, sy * WHEEL_Y, z),
            )
        )
        parts.append(
            _link(
                f"{leg}_WHEEL",
                WHEEL_MASS,
                (0.0, 0.0, 0.0),
                _inertia_cylinder(WHEEL_MASS, WHEEL_RADIUS, WHEEL_WIDTH, "y"),
                f'<cylinder radius="{_f(WHEEL_RADIUS)}" length="{_f(WHEEL_WIDTH)}"/>',
                (0.0, 0.0, 0.0),
                f"{_f(math.pi / 2)} 0 0",
                "wheel",
            )
        )
    parts.append("</robot>\n")
    return "".join(parts)


def main() -> int:
    out = Path(__file__).with_name("thu_quad2.urdf")
    out.write_text(urdf(), encoding="utf-8", newline="\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
