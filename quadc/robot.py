"""The robot: THU-QUAD II loaded from its URDF with Pinocchio.

:class:`Robot` wraps a Pinocchio model with a free-flyer base and exposes everything in the
canonical joint order of :data:`JOINT_NAMES`, matched by name (Pinocchio sorts the legs
LF, LH, RF, RH; quadc never relies on that). Besides the Pinocchio model it offers vectorised
kinematics for many samples at once — link poses, feet, knees, wheels, centre of mass, foot
Jacobians and generalised gravity — computed from the joint placements, axes and inertias
read out of the loaded model, so that there is one geometry and it is the URDF's. The tests
hold the vectorised results to Pinocchio's own to 1e-9.

Poses of the base are given as a position ``base_in_world`` (N, 3) and a unit quaternion
``quat_base_to_world`` (N, 4) in x, y, z, w order.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from quadc.exceptions import RobotModelError
from quadc.jit import njit

LEGS: tuple[str, ...] = ("LF", "RF", "LH", "RH")
JOINT_KINDS: tuple[str, ...] = ("HAA", "HFE", "KFE")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)
LINK_KINDS: tuple[str, ...] = ("HIP", "THIGH", "SHANK", "FOOT")
LINK_NAMES: tuple[str, ...] = (
    "base",
    *(f"{leg}_{kind}" for leg in LEGS for kind in LINK_KINDS),
    *(f"{leg}_WHEEL" for leg in LEGS),
)

_REPO_URDF = Path(__file__).resolve().parent.parent / "robot" / "thu_quad2.urdf"


def default_urdf() -> Path:
    """The packaged THU-QUAD II URDF (inside the wheel, or the checkout's ``robot/``)."""
    packaged = resources.files("quadc") / "data" / "thu_quad2.urdf"
    if packaged.is_file():
        return Path(str(packaged))
    return _REPO_URDF


@njit(cache=True)
def _chain_poses(
    base: np.ndarray,
    quat: np.ndarray,
    joints: np.ndarray,
    offsets: np.ndarray,
    wheels: np.ndarray,
    axes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Link poses of N samples along the four legs, compiled (see :meth:`Robot.kinematics`).

    The base turns by the quaternions ``quat`` (N, 4), x, y, z, w (as :func:`quat_to_matrix`).

    ``offsets`` (4, 4, 3): per leg the HAA joint in the base, HFE in the hip, KFE in the
    thigh and the foot in the shank; ``wheels`` (4, 3) in the base; ``axes`` (12,): each
    joint's coordinate axis, 0, 1 or 2 (positive: the model accepts no other). Returns
    positions (21, N, 3) — the base, then per leg its wheel, hip, thigh, shank and foot —,
    rotations (13, N, 3, 3) — the base, then per leg its hip, thigh and shank — and the
    joints' world axes (12, N, 3).
    """
    n = base.shape[0]
    pos = np.empty((21, n, 3))
    rot = np.empty((13, n, 3, 3))
    world_axes = np.empty((12, n, 3))
    rot[0] = _quat_to_matrix(quat)
    for s in range(n):
        rot_base = rot[0, s]
        pos[0, s] = base[s]
        for leg in range(4):
            for r in range(3):
                pos[1 + 5 * leg, s, r] = base[s, r] + (
                    rot_base[r, 0] * wheels[leg, 0]
                    + rot_base[r, 1] * wheels[leg, 1]
                    + rot_base[r, 2] * wheels[leg, 2]
                )
            parent_r = rot_base
            parent_p = base[s]
            for j in range(3):
                p_index, r_index, joint = 2 + 5 * leg + j, 1 + 3 * leg + j, 3 * leg + j
                for r in range(3):
                    pos[p_index, s, r] = parent_p[r] + (
                        parent_r[r, 0] * offsets[leg, j, 0]
                        + parent_r[r, 1] * offsets[leg, j, 1]
                        + parent_r[r, 2] * offsets[leg, j, 2]
                    )
                k = axes[joint]
                c = math.cos(joints[s, joint])
                sn = math.sin(joints[s, joint])
                i, m = (k + 1) % 3, (k + 2) % 3
                for r in range(3):
                    world_axes[joint, s, r] = parent_r[r, k]
                    rot[r_index, s, r, k] = parent_r[r, k]
                    rot[r_index, s, r, i] = c * parent_r[r, i] + sn * parent_r[r, m]
                    rot[r_index, s, r, m] = c * parent_r[r, m] - sn * parent_r[r, i]
                parent_r = rot[r_index, s]
                parent_p = pos[p_index, s]
            for r in range(3):
                pos[5 + 5 * leg, s, r] = parent_p[r] + (
                    parent_r[r, 0] * offsets[leg, 3, 0]
                    + parent_r[r, 1] * offsets[leg, 3, 1]
                    + parent_r[r, 2] * offsets[leg, 3, 2]
                )
    return pos, rot, world_axes


@njit(cache=True)
def _shank_rotations(quat: np.ndarray, joints: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """The shanks' world orientations (N, 4, 3, 3): :func:`_chain_poses`' rotations of the
    shanks, by the same arithmetic, without the rest of the poses."""
    n = quat.shape[0]
    base = _quat_to_matrix(quat)
    out = np.empty((n, 4, 3, 3))
    parent = np.empty((3, 3))
    child = np.empty((3, 3))
    for s in range(n):
        for leg in range(4):
            parent[:, :] = base[s]
            for j in range(3):
                joint = 3 * leg + j
                k = axes[joint]
                c = math.cos(joints[s, joint])
                sn = math.sin(joints[s, joint])
                i, m = (k + 1) % 3, (k + 2) % 3
                for r in range(3):
                    child[r, k] = parent[r, k]
                    child[r, i] = c * parent[r, i] + sn * parent[r, m]
                    child[r, m] = c * parent[r, m] - sn * parent[r, i]
                parent[:, :] = child
            out[s, leg] = parent
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of 3-vectors along the last axis, broadcast, with NumPy's own arithmetic
    (so the same bits) but without its axis handling, which dominates for small arrays."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _apply(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``rotation @ vector`` for a stack of rotations (N, 3, 3) and one vector (3,): (N, 3)."""
    return np.einsum("nij,j->ni", rotation, vector)


@njit(cache=True)
def _com(
    pos: np.ndarray,
    rot: np.ndarray,
    pos_rows: np.ndarray,
    rot_rows: np.ndarray,
    masses: np.ndarray,
    levers: np.ndarray,
    total_mass: float,
) -> np.ndarray:
    """Centre of mass (N, 3) of bodies b at positions ``pos[pos_rows[b]]`` (N, 3) and rotations
    ``rot[rot_rows[b]]`` (N, 3, 3), their centres ``levers[b]`` in their frames [m].

    The same bits as summing ``mass * (position + np.einsum("nij,j->ni", rotation, lever))``
    over the bodies in order: einsum adds a 3-term product as (x0 + x2) + x1.
    """
    n = pos.shape[1]
    out = np.zeros((n, 3))
    for b in range(masses.shape[0]):
        p = pos[pos_rows[b]]
        r = rot[rot_rows[b]]
        v0, v1, v2 = levers[b, 0], levers[b, 1], levers[b, 2]
        m = masses[b]
        for k in range(n):
            for i in range(3):
                out[k, i] += m * (p[k, i] + ((r[k, i, 0] * v0 + r[k, i, 2] * v2) + r[k, i, 1] * v1))
    for k in range(n):
        for i in range(3):
            out[k, i] /= total_mass
    return out


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4) in x, y, z, w order."""
    q = np.ascontiguousarray(np.asarray(quat_xyzw, dtype=float).reshape(-1, 4))
    return _quat_to_matrix(q)


@njit(cache=True)
def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    r = np.empty((q.shape[0], 3, 3))
    for k in range(q.shape[0]):
        x, y, z, w = q[k, 0], q[k, 1], q[k, 2], q[k, 3]
        r[k, 0, 0] = 1 - 2 * (y * y + z * z)
        r[k, 0, 1] = 2 * (x * y - z * w)
        r[k, 0, 2] = 2 * (x * z + y * w)
        r[k, 1, 0] = 2 * (x * y + z * w)
        r[k, 1, 1] = 1 - 2 * (x * x + z * z)
        r[k, 1, 2] = 2 * (y * z - x * w)
        r[k, 2, 0] = 2 * (x * z - y * w)
        r[k, 2, 1] = 2 * (y * z + x * w)
        r[k, 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def pitch_quat(pitch: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) x, y, z, w of a pure pitch about y [rad]; positive pitch = nose down."""
    half = 0.5 * np.asarray(pitch, dtype=float)
    out = np.zeros((half.shape[0], 4))
    out[:, 1] = np.sin(half)
    out[:, 3] = np.cos(half)
    return out


@dataclass(frozen=True)
class Leg:
    """One leg's geometry, read from the model.

    Attributes:
        name: ``LF``, ``RF``, ``LH`` or ``RH``.
        side: +1 for a left leg, -1 for a right one.
        end: +1 for a front leg, -1 for a hind one.
        joints: the leg's joint names (HAA, HFE, KFE).
        hip_in_base: origin of the HAA joint in the base frame [m].
        hfe_in_hip: origin of the HFE joint in the HIP frame [m].
        kfe_in_thigh: origin of the KFE joint in the THIGH frame [m].
        foot_in_shank: centre of the foot in the SHANK frame [m].
        lower: lower position limits (HAA, HFE, KFE) [rad].
        upper: upper position limits [rad].
    """

    name: str
    side: int
    end: int
    joints: tuple[str, str, str]
    hip_in_base: np.ndarray
    hfe_in_hip: np.ndarray
    kfe_in_thigh: np.ndarray
    foot_in_shank: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def thigh(self) -> float:
        """Thigh length, HFE axis to KFE axis in the leg plane [m]."""
        return float(-self.kfe_in_thigh[2])

    @property
    def shank(self) -> float:
        """Shank length, KFE axis to foot centre [m]."""
        return float(-self.foot_in_shank[2])

    @property
    def lateral(self) -> float:
        """Signed offset of the foot's plane from the HAA axis along the hip's y axis [m]."""
        return float(self.hfe_in_hip[1] + self.kfe_in_thigh[1])

    @property
    def reach(self) -> tuple[float, float]:
        """Smallest and largest hip–foot span in the leg plane that the KFE limits allow [m]."""
        l1, l2 = self.thigh, self.shank
        fold = min(abs(self.lower[2]), abs(self.upper[2]))
        shortest = float(np.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(fold)))
        return shortest, l1 + l2


class _Rows(Mapping[str, np.ndarray]):
    """Names → rows of one array, looked up when asked for (the poses of
    :meth:`Robot.kinematics`, thousands of times per compile)."""

    def __init__(self, array: np.ndarray, rows: dict[str, int]) -> None:
        self._array = array
        self._rows = rows

    def __getitem__(self, name: str) -> np.ndarray:
        return self._array[self._rows[name]]

    def __iter__(self) -> Iterator[str]:
        return iter(self._rows)

    def __len__(self) -> int:
        return len(self._rows)


@dataclass(frozen=True)
class Kinematics:
    """Poses of every link for N samples, all in the world frame.

    Attributes:
        positions: link name → (N, 3) origin of the link frame [m].
        rotations: link name → (N, 3, 3) orientation of the link frame.
        axes: joint name → (N, 3) unit joint axis.
    """

    positions: Mapping[str, np.ndarray]
    rotations: Mapping[str, np.ndarray]
    axes: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: The arrays :func:`_chain_poses` returned (link positions, rotations, joint axes), which
    #: the mappings are views of, when these poses came from :meth:`Robot.kinematics`.
    chain: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, compare=False, repr=False
    )

    def feet(self) -> np.ndarray:
        """Foot centres (N, 4, 3), legs in :data:`LEGS` order [m]."""
        return np.stack([self.positions[f"{leg}_FOOT"] for leg in LEGS], axis=1)

    def knees(self) -> np.ndarray:
        """Knee (KFE axis) points (N, 4, 3) [m]."""
        return np.stack([self.positions[f"{leg}_SHANK"] for leg in LEGS], axis=1)

    def wheels(self) -> np.ndarray:
        """Wheel centres (N, 4, 3) [m]."""
        return np.stack([self.positions[f"{leg}_WHEEL"] for leg in LEGS], axis=1)


class Robot:
    """THU-QUAD II: the Pinocchio model and quadc's views of it.

    Args:
        urdf: path of the URDF; the packaged THU-QUAD II model when None.

    Raises:
        RobotModelError: the file is missing, does not parse, or does not have the joints,
            links and structure quadc drives (three revolute joints per leg about x, y, y).
    """

    def __init__(self, urdf: str | Path | None = None) -> None:
        path = Path(urdf) if urdf is not None else default_urdf()
        if not path.is_file():
            raise RobotModelError(path, "no such robot file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise RobotModelError(path, f"cannot read the URDF: {err}") from err
        self.urdf_path = path
        self.urdf_text = text
        self.urdf_sha256 = hashlib.sha256(text.encode("utf-8")).hexdigest()
        try:
            self.model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            self.collision_model = pin.buildGeomFromUrdf(
                self.model, str(path), pin.GeometryType.COLLISION
            )
        except (RuntimeError, ValueError) as err:
            raise RobotModelError(path, f"Pinocchio cannot load it: {err}") from err
        self.name = self.model.name
        self.data = self.model.createData()
        self.gravity = float(-self.model.gravity.linear[2])
        self.mass = float(pin.computeTotalMass(self.model))
        self._read_joints(path)
        self._read_geometry(path)

    # -- model structure ------------------------------------------------------------------
    def _joint_id(self, path: Path, name: str) -> int:
        if not self.model.existJointName(name):
            raise RobotModelError(path, f"joint {name} is missing (quadc needs {JOINT_NAMES})")
        return int(self.model.getJointId(name))

    def _frame_id(self, path: Path, name: str) -> int:
        if not self.model.existFrame(name):
            raise RobotModelError(path, f"link {name} is missing")
        return int(self.model.getFrameId(name))

    def _read_joints(self, path: Path) -> None:
        model = self.model
        ids = [self._joint_id(path, name) for name in JOINT_NAMES]
        self.joint_ids = np.array(ids)
        self.q_index = np.array([model.joints[i].idx_q for i in ids])
        self.v_index = np.array([model.joints[i].idx_v for i in ids])
        self.lower = np.array([model.lowerPositionLimit[k] for k in self.q_index])
        self.upper = np.array([model.upperPositionLimit[k] for k in self.q_index])
        self.velocity_limit = np.array([model.velocityLimit[k] for k in self.v_index])
        self.effort_limit = np.array([model.effortLimit[k] for k in self.v_index])
        self.joint_names = JOINT_NAMES
        self._axes: dict[str, np.ndarray] = {}
        expected = {"HAA": 0, "HFE": 1, "KFE": 1}
        for name, jid in zip(JOINT_NAMES, ids, strict=True):
            joint = model.joints[jid]
            short = joint.shortname()
            axis = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}.get(short)
            if axis is None or axis != expected[name.split("_")[1]]:
                raise RobotModelError(
                    path,
                    f"joint {name} must be revolute about {'xyy'[expected[name[3:]]]} "
                    f"(got {short})",
                )
            unit = np.zeros(3)
            unit[axis] = 1.0
            self._axes[name] = unit
            if not np.allclose(model.jointPlacements[jid].rotation, np.eye(3), atol=1e-12):
                raise RobotModelError(path, f"joint {name} must have a zero rpy origin")
        legs = {}
        for leg in LEGS:
            haa, hfe, kfe = (self._joint_id(path, f"{leg}_{k}") for k in JOINT_KINDS)
            if model.parents[hfe] != haa or model.parents[kfe] != hfe or model.parents[haa] != 1:
                raise RobotModelError(path, f"leg {leg} must be a chain base-HAA-HFE-KFE")
            foot = model.frames[self._frame_id(path, f"{leg}_FOOT")]
            if foot.parentJoint != kfe:
                raise RobotModelError(path, f"{leg}_FOOT must be fixed to {leg}_SHANK")
            hfe_in_hip = np.array(model.jointPlacements[hfe].translation)
            kfe_in_thigh = np.array(model.jointPlacements[kfe].translation)
            foot_in_shank = np.array(foot.placement.translation)
            if abs(hfe_in_hip[0]) > 1e-12 or abs(hfe_in_hip[2]) > 1e-12:
                raise RobotModelError(path, f"{leg}_HFE must sit on the HAA axis's normal (y)")
            if abs(kfe_in_thigh[0]) > 1e-12 or kfe_in_thigh[2] >= 0:
                raise RobotModelError(path, f"{leg}_KFE must lie straight below {leg}_HFE")
            if np.abs(foot_in_shank[:2]).max() > 1e-12 or foot_in_shank[2] >= 0:
                raise RobotModelError(path, f"{leg}_FOOT must lie straight below {leg}_KFE")
            k = [JOINT_NAMES.index(f"{leg}_{j}") for j in JOINT_KINDS]
            legs[leg] = Leg(
                name=leg,
                side=1 if leg[0] == "L" else -1,
                end=1 if leg[1] == "F" else -1,
                joints=(f"{leg}_HAA", f"{leg}_HFE", f"{leg}_KFE"),
                hip_in_base=np.array(model.jointPlacements[haa].translation),
                hfe_in_hip=hfe_in_hip,
                kfe_in_thigh=kfe_in_thigh,
                foot_in_shank=foot_in_shank,
                lower=self.lower[k],
                upper=self.upper[k],
            )
        self.legs: dict[str, Leg] = legs
        # Inertias of the moving bodies (fixed children merged in by Pinocchio).
        self._body_mass: dict[str, float] = {}
        self._body_com: dict[str, np.ndarray] = {}
        self._body_mass["base"] = float(model.inertias[1].mass)
        self._body_com["base"] = np.array(model.inertias[1].lever)
        for leg in LEGS:
            for kind, joint in zip(("HIP", "THIGH", "SHANK"), JOINT_KINDS, strict=True):
                inertia = model.inertias[self._joint_id(path, f"{leg}_{joint}")]
                self._body_mass[f"{leg}_{kind}"] = float(inertia.mass)
                self._body_com[f"{leg}_{kind}"] = np.array(inertia.lever)

    def _read_geometry(self, path: Path) -> None:
        radii = set()
        wheels = []
        for obj in self.collision_model.geometryObjects:
            frame = self.model.frames[obj.parentFrame].name
            if frame.endswith("_FOOT"):
                if not hasattr(obj.geometry, "radius") or type(obj.geometry).__name__ != "Sphere":
                    raise RobotModelError(path, f"{frame} must have a sphere collision geometry")
                radii.add(round(float(obj.geometry.radius), 12))
            if frame.endswith("_WHEEL"):
                wheels.append(frame)
        if len(radii) != 1:
            raise RobotModelError(
                path, f"the four feet must be spheres of one radius (got {radii})"
            )
        self.foot_radius = radii.pop()
        self.wheel_in_base = np.zeros((4, 3))
        self.wheel_radius = 0.0
        for i, leg in enumerate(LEGS):
            name = f"{leg}_WHEEL"
            frame = self.model.frames[self._frame_id(path, name)]
            if frame.parentJoint != 1:
                raise RobotModelError(path, f"{name} must be fixed to the base")
            self.wheel_in_base[i] = frame.placement.translation
            geoms = [
                o
                for o in self.collision_model.geometryObjects
                if self.model.frames[o.parentFrame].name == name
            ]
            if len(geoms) != 1 or type(geoms[0].geometry).__name__ != "Cylinder":
                raise RobotModelError(path, f"{name} must have one cylinder collision geometry")
            self.wheel_radius = float(geoms[0].geometry.radius)
            self.wheel_width = float(2 * geoms[0].geometry.halfLength)
        base = [
            o
            for o in self.collision_model.geometryObjects
            if self.model.frames[o.parentFrame].name == "base"
        ]
        if len(base) != 1 or type(base[0].geometry).__name__ != "Box":
            raise RobotModelError(path, "base must have one box collision geometry")
        self.body_size = np.array(2 * base[0].geometry.halfSide)

    # -- conversions ----------------------------------------------------------------------
    def q_pin(
        self, base_in_world: np.ndarray, quat_base_to_world: np.ndarray, joints: np.ndarray
    ) -> np.ndarray:
        """Pinocchio configuration vectors (N, nq) from base poses and canonical joints."""
        base = np.atleast_2d(base_in_world)
        quat = np.atleast_2d(quat_base_to_world)
        joints = np.atleast_2d(joints)
        q = np.zeros((joints.shape[0], self.model.nq))
        q[:, :3] = base
        q[:, 3:7] = quat
        q[:, self.q_index] = joints
        return q

    def joints_from_pin(self, q: np.ndarray) -> np.ndarray:
        """Canonical joint angles (N, 12) from Pinocchio configurations (N, nq)."""
        return np.atleast_2d(q)[:, self.q_index]

    @cached_property
    def standing_mass_fraction(self) -> dict[str, float]:
        """Mass of each body as a fraction of the total (used in the docs and tests)."""
        return {name: m / self.mass for name, m in self._body_mass.items()}

    # -- vectorised kinematics ------------------------------------------------------------
    def kinematics(
        self, base_in_world: np.ndarray, quat_base_to_world: np.ndarray, joints: np.ndarray
    ) -> Kinematics:
        """Poses of every link for N samples (see :class:`Kinematics`), compiled along the legs
        (:func:`_chain_poses`)."""
        base = np.atleast_2d(np.asarray(base_in_world, dtype=float))
        quat = np.atleast_2d(np.asarray(quat_base_to_world, dtype=float))
        joints = np.atleast_2d(np.asarray(joints, dtype=float))
        n = max(base.shape[0], quat.shape[0], joints.shape[0])  # one row stands for all
        base = np.broadcast_to(base, (n, 3))
        quat = np.broadcast_to(quat, (n, 4))
        joints = np.broadcast_to(joints, (n, 12))
        pos, rot, world_axes = _chain_poses(
            np.ascontiguousarray(base),
            np.ascontiguousarray(quat),
            np.ascontiguousarray(joints),
            *self._chain,
        )
        positions, rotations, axes = self._chain_rows
        return Kinematics(
            _Rows(pos, positions),
            _Rows(rot, rotations),
            _Rows(world_axes, axes),
            chain=(pos, rot, world_axes),
        )

    @cached_property
    def _chain_rows(self) -> tuple[dict[str, int], dict[str, int], dict[str, int]]:
        """Which row of :func:`_chain_poses`'s positions, rotations and axes each link's or
        joint's is."""
        positions = {"base": 0}
        rotations = {"base": 0}
        axes = {}
        for i, leg in enumerate(LEGS):
            positions[f"{leg}_WHEEL"] = 1 + 5 * i
            rotations[f"{leg}_WHEEL"] = 0
            for j, kind in enumerate(LINK_KINDS[:3]):
                positions[f"{leg}_{kind}"] = 2 + 5 * i + j
                rotations[f"{leg}_{kind}"] = 1 + 3 * i + j
                axes[self.legs[leg].joints[j]] = 3 * i + j
            positions[f"{leg}_FOOT"] = 5 + 5 * i
            rotations[f"{leg}_FOOT"] = 3 + 3 * i
        return positions, rotations, axes

    @property
    def chain(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The legs as the compiled kinematics (:func:`_chain_poses`) take them: per leg the
        offsets (4, 4, 3), the wheels in the base (4, 3), each joint's axis (12,)."""
        return self._chain

    @cached_property
    def _chain(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The legs as :func:`_chain_poses` takes them."""
        offsets = np.array(
            [
                [g.hip_in_base, g.hfe_in_hip, g.kfe_in_thigh, g.foot_in_shank]
                for g in (self.legs[leg] for leg in LEGS)
            ],
            dtype=float,
        )
        axes = np.array(
            [int(np.argmax(self._axes[name])) for leg in LEGS for name in self.legs[leg].joints]
        )
        return offsets, np.ascontiguousarray(self.wheel_in_base, dtype=float), axes

    def shank_rotations(self, quat_base_to_world: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """World orientation of each leg's shank (and foot) (N, 4, 3, 3)."""
        quat = np.ascontiguousarray(np.atleast_2d(quat_base_to_world), dtype=float)
        joints = np.ascontiguousarray(np.atleast_2d(joints), dtype=float)
        return _shank_rotations(quat, joints, self._chain[2])

    def com(self, kin: Kinematics) -> np.ndarray:
        """Centre of mass (N, 3) of the whole robot [m], compiled (:func:`_com`)."""
        masses, levers, pos_rows, rot_rows = self._com_bodies
        if kin.chain is not None:
            pos, rot, _ = kin.chain
        else:
            names = list(self._body_mass)
            pos = np.stack([kin.positions[name] for name in names])
            rot = np.stack([kin.rotations[name] for name in names])
            pos_rows = rot_rows = np.arange(len(names))
        return _com(pos, rot, pos_rows, rot_rows, masses, levers, self.mass)

    @property
    def com_bodies(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the compiled CoM (:func:`_com`) takes: the moving bodies' masses (B,), their
        centres in their frames (B, 3), and their frames' rows in :func:`_chain_poses`'
        positions and rotations (B,)."""
        return self._com_bodies

    @cached_property
    def _com_bodies(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The moving bodies' masses (B,) and centres in their frames (B, 3), and the rows of
        their frames in :func:`_chain_poses`' positions and rotations (B,), body order."""
        pos_rows, rot_rows = [0], [0]
        for i in range(len(LEGS)):
            pos_rows += [2 + 5 * i + j for j in range(3)]
            rot_rows += [1 + 3 * i + j for j in range(3)]
        names = [f"{leg}_{kind}" for leg in LEGS for kind in LINK_KINDS[:3]]
        assert list(self._body_mass) == ["base", *names]  # the rows above are in this order
        return (
            np.array(list(self._body_mass.values())),
            np.array(list(self._body_com.values())),
            np.array(pos_rows),
            np.array(rot_rows),
        )

    def body_coms(self, kin: Kinematics) -> dict[str, tuple[float, np.ndarray]]:
        """Mass [kg] and world centre of mass (N, 3) of each moving body."""
        return {
            name: (mass, kin.positions[name] + _apply(kin.rotations[name], self._body_com[name]))
            for name, mass in self._body_mass.items()
        }

    def gravity_torques(self, kin: Kinematics) -> np.ndarray:
        """Generalised gravity on the 12 joints (N, 12), canonical order [Nm].

        The torque each joint must supply to hold the robot still with no contact forces:
        g_j = sum over bodies i below j of m_i g0 ez . (a_j x (c_i - p_j)), Pinocchio's g(q).
        """
        bodies = self.body_coms(kin)
        n = kin.positions["base"].shape[0]
        out = np.zeros((n, 12))
        for i, leg in enumerate(LEGS):
            chain = [f"{leg}_HIP", f"{leg}_THIGH", f"{leg}_SHANK"]
            for j, name in enumerate(self.legs[leg].joints):
                axis = kin.axes[name]
                origin = kin.positions[chain[j]]
                for body in chain[j:]:
                    mass, com = bodies[body]
                    arm = com - origin  # only the vertical part of a_j × arm counts
                    moment = axis[:, 0] * arm[:, 1] - axis[:, 1] * arm[:, 0]
                    out[:, 3 * i + j] += mass * self.gravity * moment
        return out

    def foot_jacobians(self, kin: Kinematics) -> np.ndarray:
        """d(foot centre in world)/d(leg joints): (N, 4, 3, 3), [sample, leg, xyz, joint]."""
        n = kin.positions["base"].shape[0]
        out = np.zeros((n, 4, 3, 3))
        for i, leg in enumerate(LEGS):
            foot = kin.positions[f"{leg}_FOOT"]
            for j, (kind, name) in enumerate(
                zip(LINK_KINDS[:3], self.legs[leg].joints, strict=True)
            ):
                out[:, i, :, j] = cross(kin.axes[name], foot - kin.positions[f"{leg}_{kind}"])
        return out

    def wheel_contacts(self, kin: Kinematics) -> np.ndarray:
        """Lowest point of each wheel's rim (N, 4, 3): where a wheel touches level ground [m]."""
        centres = kin.wheels()
        axis = kin.rotations["base"][:, :, 1]  # wheel axles are along the base's y
        down = np.array([0.0, 0.0, -1.0])
        radial = down - (axis @ down)[:, None] * axis
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        return centres + self.wheel_radius * radial[:, None, :]

    # -- Pinocchio, one sample at a time --------------------------------------------------
    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of a frame for one Pinocchio configuration (reference path)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.model.getFrameId(frame)].translation)

    def pin_gravity(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's generalised gravity on the 12 joints, canonical order [Nm]."""
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        return np.array(g)[self.v_index]

    def pin_com(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's centre of mass [m]."""
        return np.array(pin.centerOfMass(self.model, self.data, q))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, {self.urdf_path})"


__all__ = [
    "JOINT_KINDS",
    "JOINT_NAMES",
    "LEGS",
    "LINK_NAMES",
    "Kinematics",
    "Leg",
    "Robot",
    "default_urdf",
    "pitch_quat",
    "quat_to_matrix",
]
