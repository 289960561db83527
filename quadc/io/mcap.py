"""Trajectory tables as MCAP for ROS 2 (DESIGN §4): the writer and a strict reader.

The file follows the MCAP ``ros2`` profile — schemas ``ros2msg``, messages ``cdr``, zstd
chunks, a summary with statistics, chunk and message indexes — so that ``ros2 bag play -s mcap
FILE`` and Foxglove open it. Topics:

* ``/joint_states`` sensor_msgs/msg/JointState, one per sample: the 12 joints by name in
  canonical order; ``position`` is the table; ``velocity`` is estimated from it by central
  differences (one-sided at the two ends, ``numpy.gradient``); ``effort`` is empty.
* ``/tf`` tf2_msgs/msg/TFMessage, one per sample: ``odom``→``base`` from the table's base
  pose, then for each leg ``base``→``<leg>_HIP``→``<leg>_THIGH``→``<leg>_SHANK``: each
  joint's offset in its parent link and its turn about its axis (the kinematics of
  :meth:`~quadc.robot.Robot.kinematics`, link by link), so a URDF layer animates in
  "transforms" mode.
* ``/tf_static`` tf2_msgs/msg/TFMessage, once: the fixed joints ``<leg>_SHANK``→``<leg>_FOOT``
  and ``base``→``<leg>_WHEEL``, as the URDF places them.
* ``/robot_description`` std_msgs/msg/String, once: the URDF text.
* ``/joint_trajectory`` trajectory_msgs/msg/JointTrajectory, once: the whole table for
  ros2_control's joint_trajectory_controller — header stamp 0 ("start now"), time_from_start
  strictly increasing from 0 (the first point is the start pose, where the robot must already
  stand), positions, and velocities by central differences with the first and the last set to
  zero (the table starts and ends at rest, and the controller refuses a non-zero final velocity
  by default); accelerations and effort empty, so the controller interpolates cubic splines.
* ``/quadc/state`` std_msgs/msg/String, one per sample: compact JSON with the exact sample
  time, the contacts, body_contact, configuration and gait, so that the file reads back to the
  same Trajectory bit for bit (the stamps are whole nanoseconds; the JSON keeps the table's
  float time, written with ``repr``).

Every stamp — log_time, publish_time and header.stamp — is :data:`EPOCH_NS` (2020-01-01T00:00Z)
plus the sample time rounded to the nanosecond; nothing reads the wall clock, so the same table
always gives the same bytes (for one version of the mcap and zstandard libraries).
``/tf_static`` and ``/robot_description`` offer transient-local durability in the channel
metadata ``offered_qos_profiles``, written the way rosbag2 ≥ Jazzy writes it (metadata
version 9, policy names as strings); rosbag2 on Humble reads integers there, so to play these
files on Humble pass ``--qos-profile-overrides-path``. A metadata record ``quadc`` holds the
CSV's header fields.

The CDR encoding (XCDR1, little endian, as ROS 2 writes it) is done here by hand for the few
fixed message types; the tests read the files back with two decoders quadc does not use to
write, mcap_ros2's and rosbags'.
"""

from __future__ import annotations

import io
import itertools
import json
import math
import re
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import LIBRARY_IDENTIFIER

from quadc import __version__
from quadc.exceptions import TableError
from quadc.io.files import write_atomic
from quadc.io.mcap_file import McapFile
from quadc.robot import JOINT_NAMES, LEGS, Robot
from quadc.trajectory import TableMeta, Trajectory

#: 2020-01-01T00:00:00Z in nanoseconds since the Unix epoch: time 0 of every table [ns].
EPOCH_NS = 1_577_836_800 * 1_000_000_000
#: Name of the metadata record holding the table's header fields.
METADATA_NAME = "quadc"
#: World frame of ``/tf``: the robot's odometry frame, the table's world frame.
ODOM_FRAME = "odom"
BASE_FRAME = "base"

TOPIC_JOINT_STATES = "/joint_states"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_ROBOT_DESCRIPTION = "/robot_description"
TOPIC_JOINT_TRAJECTORY = "/joint_trajectory"
TOPIC_STATE = "/quadc/state"

# --- message definitions -------------------------------------------------------------------
# The ROS 2 .msg definitions (comments dropped) of every type written, keyed as the .msg files
# name their field types.
_MSG_TEXT: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "builtin_interfaces/Duration": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/String": "string data\n",
    "sensor_msgs/JointState": (
        "std_msgs/Header header\n"
        "string[] name\n"
        "float64[] position\n"
        "float64[] velocity\n"
        "float64[] effort\n"
    ),
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Transform": "Vector3 translation\nQuaternion rotation\n",
    "geometry_msgs/TransformStamped": (
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
    ),
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    "trajectory_msgs/JointTrajectoryPoint": (
        "float64[] positions\n"
        "float64[] velocities\n"
        "float64[] accelerations\n"
        "float64[] effort\n"
        "builtin_interfaces/Duration time_from_start\n"
    ),
    "trajectory_msgs/JointTrajectory": (
        "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n"
    ),
}
_PRIMITIVES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16"}
    | {"int32", "uint32", "int64", "uint64", "string", "wstring"}
)
# The first word of each line of a .msg: its field type (rosbag2's MSG_FIELD_TYPE_REGEX).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_DELIMITER = "=" * 80 + "\n"


def _dependencies(name: str) -> list[str]:
    package = name.split("/")[0]
    deps = set()
    for field_type in _FIELD_TYPE.findall(_MSG_TEXT[name]):
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def full_definition(type_name: str) -> str:
    """The ``ros2msg`` schema of a type: its .msg text followed by every dependency's.

    As rosbag2's MCAP storage builds it: dependencies depth first, in sorted order, each once,
    after a line of 80 ``=`` and a line ``MSG: pkg/Type``.

    Args:
        type_name: ``pkg/msg/Type`` or ``pkg/Type``.
    """
    package, *_, short = type_name.split("/")
    root = f"{package}/{short}"
    seen: set[str] = set()

    def append(name: str) -> str:
        text = _MSG_TEXT[name]
        for dep in _dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += "\n" + _DELIMITER + f"MSG: {dep}\n" + append(dep)
        return text

    return append(root)


def _qos_profile(depth: int, durability: str) -> str:
    """One offered QoS profile as rosbag2 (metadata version 9) serialises it (YAML)."""
    return (
        f"- history: keep_last\n"
        f"  depth: {depth}\n"
        f"  reliability: reliable\n"
        f"  durability: {durability}\n"
        f"  deadline:\n    sec: 0\n    nsec: 0\n"
        f"  lifespan:\n    sec: 0\n    nsec: 0\n"
        f"  liveliness: automatic\n"
        f"  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
        f"  avoid_ros_namespace_conventions: false"
    )


#: ``offered_qos_profiles`` of the latched topics (/tf_static, /robot_description).
QOS_TRANSIENT_LOCAL = _qos_profile(1, "transient_local")
#: ``offered_qos_profiles`` of the streamed topics.
QOS_VOLATILE = _qos_profile(10, "volatile")

# topic → (type, latched)
_CHANNELS: dict[str, tuple[str, bool]] = {
    TOPIC_ROBOT_DESCRIPTION: ("std_msgs/msg/String", True),
    TOPIC_TF_STATIC: ("tf2_msgs/msg/TFMessage", True),
    TOPIC_JOINT_TRAJECTORY: ("trajectory_msgs/msg/JointTrajectory", False),
    TOPIC_JOINT_STATES: ("sensor_msgs/msg/JointState", False),
    TOPIC_TF: ("tf2_msgs/msg/TFMessage", False),
    TOPIC_STATE: ("std_msgs/msg/String", False),
}


# --- CDR ---------------------------------------------------------------------------------
class _CdrWriter:
    """XCDR1 little-endian encoder: each primitive aligned to its size from the payload start."""

    def __init__(self) -> None:
        self.buf = bytearray(b"\x00\x01\x00\x00")  # encapsulation: CDR_LE

    def _align(self, size: int) -> None:
        pad = -(len(self.buf) - 4) % size
        if pad:
            self.buf += b"\x00" * pad

    def here(self, align: int) -> int:
        """Align to ``align`` bytes and return the offset the next field will be written at."""
        self._align(align)
        return len(self.buf)

    def int32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack("<i", value)

    def uint32(self, value: int) -> None:
        self._align(4)
        self.buf += struct.pack("<I", value)

    def float64s_fixed(self, values: np.ndarray) -> None:
        """Consecutive float64 fields (not a sequence: no length)."""
        self._align(8)
        self.buf += np.ascontiguousarray(values, dtype="<f8").tobytes()

    def string(self, value: str) -> None:
        data = value.encode("utf-8")
        self.uint32(len(data) + 1)
        self.buf += data + b"\x00"

    def strings(self, values: tuple[str, ...] | list[str]) -> None:
        self.uint32(len(values))
        for value in values:
            self.string(value)

    def float64_sequence(self, values: np.ndarray) -> None:
        self.uint32(len(values))
        if len(values):
            self.float64s_fixed(values)

    def stamp(self, ns: int) -> None:
        sec, nanosec = divmod(ns, 1_000_000_000)
        self.int32(sec)
        self.uint32(nanosec)

    def header(self, ns: int, frame_id: str) -> None:
        self.stamp(ns)
        self.string(frame_id)

    def bytes(self) -> bytes:
        return bytes(self.buf)


class _CdrError(Exception):
    """A CDR payload does not hold the expected message."""


class _CdrReader:
    """Strict XCDR1 decoder (either byte order) for the messages quadc reads back."""

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise _CdrError("not a CDR payload (bad encapsulation header)")
        self.data = data
        self.order = "<" if data[1] == 1 else ">"
        self.pos = 4

    def _take(self, size: int, align: int) -> int:
        self.pos += -(self.pos - 4) % align
        start = self.pos
        if start + size > len(self.data):
            raise _CdrError("truncated payload")
        self.pos = start + size
        return start

    def int32(self) -> int:
        return int(struct.unpack_from(self.order + "i", self.data, self._take(4, 4))[0])

    def uint32(self) -> int:
        return int(struct.unpack_from(self.order + "I", self.data, self._take(4, 4))[0])

    def float64s(self, count: int) -> np.ndarray:
        if count == 0:
            return np.empty(0)
        start = self._take(8 * count, 8)
        return np.frombuffer(self.data, dtype=self.order + "f8", count=count, offset=start).astype(
            np.float64
        )

    def string(self) -> str:
        length = self.uint32()
        start = self._take(length, 1)
        raw = self.data[start : start + length]
        if length and raw[-1] != 0:
            raise _CdrError("string without its NUL terminator")
        try:
            return raw[:-1].decode("utf-8") if length else ""
        except UnicodeDecodeError as err:
            raise _CdrError(f"string is not UTF-8: {err}") from None

    def count(self, element_size: int) -> int:
        n = self.uint32()
        if n * element_size > len(self.data) - self.pos:
            raise _CdrError(f"sequence length {n} exceeds the payload")
        return n

    def stamp_ns(self) -> int:
        sec = self.int32()
        nanosec = self.uint32()
        if nanosec >= 1_000_000_000:
            raise _CdrError(f"nanosec {nanosec} out of range")
        return sec * 1_000_000_000 + nanosec

    def end(self) -> None:
        # CDR payloads may be padded up to 3 bytes to a 4-byte boundary.
        if len(self.data) - self.pos > 3:
            raise _CdrError(f"{len(self.data) - self.pos} unexpected trailing bytes")


def _stamp_bytes(stamps_ns: np.ndarray) -> np.ndarray:
    """builtin_interfaces/Time (int32 sec, uint32 nanosec) of N stamps as (N, 8) bytes."""
    sec, nanosec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
    out = np.empty((sec.shape[0], 8), dtype=np.uint8)
    out[:, :4] = sec.astype("<i4").view(np.uint8).reshape(-1, 4)
    out[:, 4:] = nanosec.astype("<u4").view(np.uint8).reshape(-1, 4)
    return out


def _float_bytes(values: np.ndarray) -> np.ndarray:
    """Float64 rows (N, k) as little-endian (N, 8 k) bytes."""
    rows = np.ascontiguousarray(values, dtype="<f8")
    return rows.view(np.uint8).reshape(rows.shape[0], -1)


#: Samples whose per-sample messages are encoded together (:func:`mcap_bytes`): about
#: 2.5 MB of messages, two chunks' worth.
BLOCK_SAMPLES = 1024


def _copies(layout: np.ndarray, n: int) -> np.ndarray:
    """n copies (n, L) of a message's bytes (L,), to write each sample's fields into
    (broadcast into place: four to six times faster than ``np.tile``'s byte repeats)."""
    rows = np.empty((n, layout.shape[0]), dtype=np.uint8)
    rows[:] = layout
    return rows


# The per-sample messages have one layout for every sample (the same frame and joint names),
# so each is encoded once with zeros and the N samples' stamps and floats are written into
# copies at their byte offsets: the same bytes as encoding each message, at numpy speed.
def _tf_messages(
    stamps_ns: np.ndarray, frames: list[tuple[str, str]], poses: np.ndarray
) -> list[bytes]:
    """N TFMessages of the transforms ``frames`` (parent, child) with poses (N, T, 7)
    [x y z qx qy qz qw], all stamped with the sample's stamp."""
    cdr = _CdrWriter()
    cdr.uint32(len(frames))
    stamp_at, pose_at = [], []
    for parent, child in frames:
        stamp_at.append(cdr.here(4))
        cdr.stamp(0)
        cdr.string(parent)
        cdr.string(child)
        pose_at.append(cdr.here(8))
        cdr.float64s_fixed(np.zeros(7))
    rows = _copies(np.frombuffer(cdr.bytes(), dtype=np.uint8), len(stamps_ns))
    stamps = _stamp_bytes(stamps_ns)
    for j in range(len(frames)):
        rows[:, stamp_at[j] : stamp_at[j] + 8] = stamps
        rows[:, pose_at[j] : pose_at[j] + 56] = _float_bytes(poses[:, j])
    return [row.tobytes() for row in rows]


def _joint_state_messages(
    stamps_ns: np.ndarray, position: np.ndarray, velocity: np.ndarray
) -> list[bytes]:
    """N JointStates of the canonical joints: position and velocity (N, 12), no effort."""
    cdr = _CdrWriter()
    stamp_at = cdr.here(4)
    cdr.stamp(0)
    cdr.string("")
    cdr.strings(JOINT_NAMES)
    cdr.uint32(len(JOINT_NAMES))
    position_at = cdr.here(8)
    cdr.float64s_fixed(np.zeros(len(JOINT_NAMES)))
    cdr.uint32(len(JOINT_NAMES))
    velocity_at = cdr.here(8)
    cdr.float64s_fixed(np.zeros(len(JOINT_NAMES)))
    cdr.uint32(0)
    rows = _copies(np.frombuffer(cdr.bytes(), dtype=np.uint8), len(stamps_ns))
    width = 8 * len(JOINT_NAMES)
    rows[:, stamp_at : stamp_at + 8] = _stamp_bytes(stamps_ns)
    rows[:, position_at : position_at + width] = _float_bytes(position)
    rows[:, velocity_at : velocity_at + width] = _float_bytes(velocity)
    return [row.tobytes() for row in rows]


# --- geometry ------------------------------------------------------------------------------
def _matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) x, y, z, w with w >= 0 of rotation matrices (N, 3, 3).

    Shepperd's method: divide by the largest of the four candidates, so it is accurate for
    every rotation.
    """
    m = np.asarray(rot, dtype=np.float64)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    candidates = np.stack([m00 + m11 + m22, m00, m11, m22], axis=1)
    case = np.argmax(candidates, axis=1)
    q = np.empty((m.shape[0], 4))
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = 2.0 * np.sqrt(np.maximum(1.0 + m00 + m11 + m22, 0.0))
        s1 = 2.0 * np.sqrt(np.maximum(1.0 + m00 - m11 - m22, 0.0))
        s2 = 2.0 * np.sqrt(np.maximum(1.0 - m00 + m11 - m22, 0.0))
        s3 = 2.0 * np.sqrt(np.maximum(1.0 - m00 - m11 + m22, 0.0))
        options = [
            np.stack(
                [
                    (m[:, 2, 1] - m[:, 1, 2]) / s0,
                    (m[:, 0, 2] - m[:, 2, 0]) / s0,
                    (m[:, 1, 0] - m[:, 0, 1]) / s0,
                    0.25 * s0,
                ],
                axis=1,
            ),
            np.stack(
                [
                    0.25 * s1,
                    (m[:, 0, 1] + m[:, 1, 0]) / s1,
                    (m[:, 0, 2] + m[:, 2, 0]) / s1,
                    (m[:, 2, 1] - m[:, 1, 2]) / s1,
                ],
                axis=1,
            ),
            np.stack(
                [
                    (m[:, 0, 1] + m[:, 1, 0]) / s2,
                    0.25 * s2,
                    (m[:, 1, 2] + m[:, 2, 1]) / s2,
                    (m[:, 0, 2] - m[:, 2, 0]) / s2,
                ],
                axis=1,
            ),
            np.stack(
                [
                    (m[:, 0, 2] + m[:, 2, 0]) / s3,
                    (m[:, 1, 2] + m[:, 2, 1]) / s3,
                    0.25 * s3,
                    (m[:, 1, 0] - m[:, 0, 1]) / s3,
                ],
                axis=1,
            ),
        ]
    for index, option in enumerate(options):
        chosen = case == index
        q[chosen] = option[chosen]
    q[q[:, 3] < 0] *= -1.0
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _moving_transforms(robot: Robot, joints: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """Parent→child poses (N, 7) [x y z qx qy qz qw] of the moving links from the robot's
    kinematics, independent of the base pose.

    Each moving link sits at its joint's fixed offset in its parent and turns about the
    joint's coordinate axis (:attr:`~quadc.robot.Robot.chain`): by ``q`` about axis ``k`` the
    quaternion is sin(q/2) e_k, cos(q/2), signed so that w >= 0.
    """
    n = joints.shape[0]
    offsets, _, axes = robot.chain
    half = 0.5 * np.asarray(joints, dtype=float)
    sign = np.where(np.cos(half) < 0.0, -1.0, 1.0)
    moving = []
    for i, leg in enumerate(LEGS):
        chain = [BASE_FRAME, f"{leg}_HIP", f"{leg}_THIGH", f"{leg}_SHANK"]
        for j, (parent, child) in enumerate(itertools.pairwise(chain)):
            joint = 3 * i + j
            pose = np.zeros((n, 7))
            pose[:, :3] = offsets[i, j]
            pose[:, 3 + axes[joint]] = sign[:, joint] * np.sin(half[:, joint])
            pose[:, 6] = sign[:, joint] * np.cos(half[:, joint])
            moving.append((parent, child, pose))
    return moving


def _fixed_transforms(robot: Robot) -> list[tuple[str, str, np.ndarray]]:
    """Parent→child poses (7,) of the fixed joints as the URDF places them: Pinocchio's frame
    placements relative to the parent link (the SHANK for a foot, the base for a wheel),
    rotation included."""
    fixed = []
    for parent, child in [(f"{leg}_SHANK", f"{leg}_FOOT") for leg in LEGS] + [
        (BASE_FRAME, f"{leg}_WHEEL") for leg in LEGS
    ]:
        placement = robot.model.frames[robot.model.getFrameId(child)].placement
        quat = _matrix_to_quat(np.asarray(placement.rotation)[None])[0]
        fixed.append((parent, child, np.concatenate([placement.translation, quat])))
    return fixed


def sample_stamps_ns(traj: Trajectory) -> list[int]:
    """log_time of every sample: :data:`EPOCH_NS` plus the sample time rounded [ns]."""
    return [EPOCH_NS + round(t * 1e9) for t in traj.time.tolist()]


def _state_json(traj: Trajectory, k: int) -> str:
    return json.dumps(
        {
            "time": float(traj.time[k]),
            "contacts": [int(c) for c in traj.contacts[k]],
            "body_contact": int(traj.body_contact[k]),
            "configuration": str(traj.configuration[k]),
            "gait": str(traj.gait[k]),
        },
        separators=(",", ":"),
        allow_nan=False,
    )


def _state_texts(traj: Trajectory) -> list[str]:
    """The ``/quadc/state`` JSON of every sample: :func:`_state_json`'s text, built from one
    template per distinct set of flags and labels with only the time formatted per sample."""
    if not np.isfinite(traj.time).all():  # json refuses it, with its own message
        return [_state_json(traj, k) for k in range(traj.n)]
    flags = np.column_stack([traj.contacts, traj.body_contact]).astype(np.int64)
    # Each sample's set of flags and labels as one integer: flags bitwise, then the labels'
    # numbers in order of first appearance.
    configurations = traj.configuration.tolist()
    gaits = traj.gait.tolist()
    number_c = {c: k for k, c in enumerate(dict.fromkeys(configurations))}
    number_g = {g: k for k, g in enumerate(dict.fromkeys(gaits))}
    code = flags @ (1 << np.arange(flags.shape[1], dtype=np.int64))
    code = code + (1 << flags.shape[1]) * (
        np.fromiter(map(number_c.__getitem__, configurations), np.int64, traj.n)
        + len(number_c) * np.fromiter(map(number_g.__getitem__, gaits), np.int64, traj.n)
    )
    _, first, which = np.unique(code, return_index=True, return_inverse=True)
    tails = []
    for k in first.tolist():
        *contacts, body = flags[k].tolist()
        tail = json.dumps(
            {
                "contacts": contacts,
                "body_contact": body,
                "configuration": str(configurations[k]),
                "gait": str(gaits[k]),
            },
            separators=(",", ":"),
        )
        tails.append("," + tail[1:])
    return [
        '{"time":' + repr(t) + tail
        for t, tail in zip(traj.time.tolist(), map(tails.__getitem__, which.tolist()), strict=True)
    ]


def _string_messages(texts: list[str]) -> list[bytes]:
    """std_msgs/String messages of texts: the CDR string (length with its NUL, UTF-8, NUL)."""
    out = []
    for text in texts:
        data = text.encode("utf-8")
        out.append(b"\x00\x01\x00\x00" + struct.pack("<I", len(data) + 1) + data + b"\x00")
    return out


def _trajectory_message(stamps_ns: list[int], joints: np.ndarray, velocity: np.ndarray) -> bytes:
    """The JointTrajectory of the table: header stamp 0, points at their sample times.

    Every point after the first starts 8-byte aligned and so has one layout: it is encoded
    once with zeros and the rows' floats and stamps are written into copies of it.
    """
    command = _CdrWriter()
    command.header(0, "")
    command.strings(JOINT_NAMES)
    command.uint32(len(stamps_ns))

    def point(cdr: _CdrWriter, k: int) -> None:
        cdr.float64_sequence(joints[k])
        cdr.float64_sequence(velocity[k])
        cdr.float64_sequence(np.empty(0))
        cdr.float64_sequence(np.empty(0))
        cdr.stamp(stamps_ns[k] - EPOCH_NS)

    if stamps_ns:
        point(command, 0)
    if len(stamps_ns) <= 1:
        return command.bytes()
    assert (len(command.buf) - 4) % 8 == 0  # a point is a multiple of 8 bytes past a 4-byte start
    template = _CdrWriter()
    template.uint32(len(JOINT_NAMES))
    positions_at = template.here(8) - 4
    template.float64s_fixed(np.zeros(len(JOINT_NAMES)))
    template.uint32(len(JOINT_NAMES))
    velocities_at = template.here(8) - 4
    template.float64s_fixed(np.zeros(len(JOINT_NAMES)))
    template.uint32(0)
    template.uint32(0)
    stamp_at = template.here(4) - 4
    template.stamp(0)
    layout = np.frombuffer(template.bytes()[4:], dtype=np.uint8)
    rows = _copies(layout, len(stamps_ns) - 1)
    width = 8 * len(JOINT_NAMES)
    rows[:, positions_at : positions_at + width] = _float_bytes(joints[1:])
    rows[:, velocities_at : velocities_at + width] = _float_bytes(velocity[1:])
    rows[:, stamp_at : stamp_at + 8] = _stamp_bytes(np.array(stamps_ns[1:]) - EPOCH_NS)
    return command.bytes() + rows.tobytes()


# --- writer --------------------------------------------------------------------------------
def mcap_bytes(traj: Trajectory, robot: Robot) -> bytes:
    """The MCAP file of a table (see the module docstring for its content).

    Args:
        traj: the table.
        robot: the robot the table was made for; its URDF goes into ``/robot_description``
            and its kinematics into ``/tf``.

    Raises:
        TableError: the table's urdf_sha256 is not the robot's.
    """
    if traj.meta.urdf_sha256 != robot.urdf_sha256:
        raise TableError(
            "<memory>",
            f"the table was made for the robot with urdf_sha256={traj.meta.urdf_sha256}, but "
            f"{robot.urdf_path} has urdf_sha256={robot.urdf_sha256}; pass the table's robot "
            "(quadc export --robot URDF)",
        )
    stamps = sample_stamps_ns(traj)
    # Joint angles near the float range make differences overflow to Inf: a meaningless table
    # the checker refuses, not a reason to stop writing it.
    with np.errstate(over="ignore", invalid="ignore"):
        velocity = np.gradient(traj.joints, traj.dt, axis=0)
    command_velocity = velocity.copy()
    command_velocity[0] = 0.0
    command_velocity[-1] = 0.0
    odom_to_base = np.hstack([traj.base_position, traj.base_quat])

    file = McapFile(profile="ros2", library=f"quadc/{__version__} {LIBRARY_IDENTIFIER}")
    schema_ids: dict[str, int] = {}
    channel_ids: dict[str, int] = {}
    for topic, (type_name, latched) in _CHANNELS.items():
        if type_name not in schema_ids:
            schema_ids[type_name] = file.schema(
                name=type_name,
                encoding="ros2msg",
                data=full_definition(type_name).encode("utf-8"),
            )
        channel_ids[topic] = file.channel(
            topic=topic,
            message_encoding="cdr",
            schema_id=schema_ids[type_name],
            metadata={"offered_qos_profiles": QOS_TRANSIENT_LOCAL if latched else QOS_VOLATILE},
        )
    file.metadata(METADATA_NAME, traj.meta.fields())

    start = stamps[0]
    fixed = _fixed_transforms(robot)
    static = [(parent, child) for parent, child, _ in fixed]
    static_poses = np.stack([pose for _, _, pose in fixed])[None]
    once = [
        (TOPIC_ROBOT_DESCRIPTION, _string_messages([robot.urdf_text])[0]),
        (TOPIC_TF_STATIC, _tf_messages(np.array([start]), static, static_poses)[0]),
        (TOPIC_JOINT_TRAJECTORY, _trajectory_message(stamps, traj.joints, command_velocity)),
    ]
    file.messages(
        [channel_ids[topic] for topic, _ in once],
        [start] * len(once),
        [data for _, data in once],
        [0] * len(once),
    )

    stamp_array = np.array(stamps, dtype=np.int64)
    texts = _state_texts(traj)
    # Per sample: its joint state, its transforms, its state, in that order; encoded
    # BLOCK_SAMPLES at a time, so that what is made is compressed before more is (the same
    # bytes as all at once, in a fifth of the memory: each new page costs a page fault).
    per_sample = (TOPIC_JOINT_STATES, TOPIC_TF, TOPIC_STATE)
    ids = [channel_ids[topic] for topic in per_sample]
    for begin in range(0, traj.n, BLOCK_SAMPLES):
        block = slice(begin, begin + BLOCK_SAMPLES)
        joint_states = _joint_state_messages(
            stamp_array[block], traj.joints[block], velocity[block]
        )
        moving = _moving_transforms(robot, traj.joints[block])
        frames = [(ODOM_FRAME, BASE_FRAME)] + [(p, c) for p, c, _ in moving]
        poses = np.stack([odom_to_base[block]] + [pose for _, _, pose in moving], axis=1)
        tfs = _tf_messages(stamp_array[block], frames, poses)
        states = _string_messages(texts[block])
        file.messages(
            ids * len(states),
            [ns for ns in stamps[block] for _ in per_sample],
            [m for row in zip(joint_states, tfs, states, strict=True) for m in row],
            [k for k in range(begin, begin + len(states)) for _ in per_sample],
        )
    return file.finish()


def write_mcap(traj: Trajectory, robot: Robot, path: str | Path, overwrite: bool = False) -> None:
    """Write a table as MCAP, atomically (see :func:`mcap_bytes`).

    Raises:
        TableError: the table's urdf_sha256 is not the robot's.
        OutputExistsError: ``path`` exists and ``overwrite`` is False.
        InputError: the folder does not exist or cannot be written.
    """
    write_atomic(path, mcap_bytes(traj, robot), overwrite=overwrite)


# --- reader --------------------------------------------------------------------------------
def read_mcap(path: str | Path) -> Trajectory:
    """Read back a table from an MCAP file that quadc wrote.

    The table comes from the ``quadc`` metadata record, ``/joint_states`` (positions, matched
    by joint name), ``/tf`` (the ``odom``→``base`` transform) and ``/quadc/state``; the other
    topics are not needed. Rows in errors are sample indices.

    Raises:
        TableError: the file is missing, not a readable MCAP, or does not hold a valid table.
    """
    file = Path(path)
    if not file.is_file():
        raise TableError(file, "no such table file" if not file.exists() else "not a file")
    try:
        data = file.read_bytes()
    except OSError as err:
        raise TableError(file, f"cannot read the file: {err.strerror}") from err
    return parse_mcap(data, file)


@dataclass
class _Records:
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    metadata: list[Metadata]


def _records(data: bytes, file: str | Path) -> _Records:
    found = _Records({}, {}, [], [])
    try:
        for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            if isinstance(record, Schema):
                found.schemas[record.id] = record
            elif isinstance(record, Channel):
                found.channels[record.id] = record
            elif isinstance(record, Message):
                found.messages.append(record)
            elif isinstance(record, Metadata):
                found.metadata.append(record)
    # The parser reports a damaged file with many exception types — its own McapError, but
    # also struct.error, EOFError, zstandard.ZstdError, KeyError on an unknown compression —
    # and each of them means the same thing here.
    except Exception as err:
        raise TableError(file, f"not a readable MCAP file: {type(err).__name__}: {err}") from None
    return found


def _topic_messages(found: _Records, topic: str, type_name: str, file: str | Path) -> list[Message]:
    ids = [c.id for c in found.channels.values() if c.topic == topic]
    if not ids:
        raise TableError(file, f"no channel {topic}; is this an MCAP table written by quadc?")
    if len(ids) > 1:
        raise TableError(file, f"{len(ids)} channels for {topic}; expected one")
    channel = found.channels[ids[0]]
    schema = found.schemas.get(channel.schema_id)
    if channel.message_encoding != "cdr" or schema is None or schema.name != type_name:
        got = schema.name if schema is not None else "no schema"
        raise TableError(
            file,
            f"channel {topic} must carry {type_name} in cdr "
            f"(got {got} in {channel.message_encoding!r})",
        )
    messages = [m for m in found.messages if m.channel_id == channel.id]
    messages.sort(key=lambda m: m.log_time)  # stable: file order within equal times
    return messages


def _decode(
    messages: list[Message], file: str | Path, topic: str, parse: Any
) -> Iterator[tuple[int, Any]]:
    for k, message in enumerate(messages):
        try:
            yield message.log_time, parse(_CdrReader(message.data))
        except _CdrError as err:
            raise TableError(file, f"{topic}: undecodable message: {err}", row=k) from None


def _parse_joint_state(cdr: _CdrReader) -> tuple[int, list[str], np.ndarray]:
    stamp = cdr.stamp_ns()
    cdr.string()
    names = [cdr.string() for _ in range(cdr.count(4))]
    position = cdr.float64s(cdr.count(8))
    for _ in range(2):  # velocity, effort
        cdr.float64s(cdr.count(8))
    cdr.end()
    return stamp, names, position


def _parse_odom_to_base(cdr: _CdrReader) -> tuple[int, np.ndarray] | None:
    """Stamp and pose of the ``odom``→``base`` transform of a TFMessage, or None.

    quadc writes it first, and only that transform makes the table, so the search stops there
    (the link transforms that follow are for viewers).
    """
    for _ in range(cdr.count(8 + 4 + 4 + 56)):
        stamp = cdr.stamp_ns()
        parent = cdr.string()
        child = cdr.string()
        pose = cdr.float64s(7)
        if (parent, child) == (ODOM_FRAME, BASE_FRAME):
            return stamp, pose
    cdr.end()
    return None


def _parse_string(cdr: _CdrReader) -> str:
    text = cdr.string()
    cdr.end()
    return text


def _state_from_json(text: str, file: str | Path, k: int) -> dict[str, Any]:
    def bad(problem: str) -> TableError:
        return TableError(file, f"{TOPIC_STATE}: {problem}", row=k, value=text)

    try:
        state = json.loads(text)
    except json.JSONDecodeError as err:
        raise bad(f"not JSON: {err.msg}") from None
    keys = {"time", "contacts", "body_contact", "configuration", "gait"}
    if not isinstance(state, dict) or set(state) != keys:
        raise bad(f"must be a JSON object with the keys {', '.join(sorted(keys))}")
    time = state["time"]
    if isinstance(time, bool) or not isinstance(time, int | float) or not math.isfinite(time):
        raise bad("time must be a finite number [s]")
    contacts = state["contacts"]
    flags = [*contacts, state["body_contact"]] if isinstance(contacts, list) else []
    if len(flags) != 5 or any(type(f) is not int or f not in (0, 1) for f in flags):
        raise bad("contacts must be four 0/1 flags and body_contact one")
    if not isinstance(state["configuration"], str) or not isinstance(state["gait"], str):
        raise bad("configuration and gait must be strings")
    state["time"] = float(time)
    return state


def parse_mcap(data: bytes, file: str | Path = "<memory>") -> Trajectory:
    """Parse the bytes of an MCAP table (see :func:`read_mcap`); ``file`` names it in errors."""
    if not data:
        raise TableError(file, "the file is empty; expected an MCAP table")
    found = _records(data, file)

    fields = [m for m in found.metadata if m.name == METADATA_NAME]
    if len(fields) != 1:
        raise TableError(
            file,
            f"expected one metadata record {METADATA_NAME!r} (got {len(fields)}); "
            "is this an MCAP table written by quadc?",
        )
    meta = TableMeta.from_fields(dict(fields[0].metadata), file)

    joint_states = _topic_messages(found, TOPIC_JOINT_STATES, "sensor_msgs/msg/JointState", file)
    tfs = _topic_messages(found, TOPIC_TF, "tf2_msgs/msg/TFMessage", file)
    states = _topic_messages(found, TOPIC_STATE, "std_msgs/msg/String", file)
    n = len(joint_states)
    if len(tfs) != n or len(states) != n:
        raise TableError(
            file,
            f"{TOPIC_JOINT_STATES}, {TOPIC_TF} and {TOPIC_STATE} must have one message per "
            f"sample (got {n}, {len(tfs)} and {len(states)})",
        )
    if n < 2:
        raise TableError(file, f"a table needs at least 2 samples (got {n})")

    time = np.empty(n)
    joints = np.empty((n, 12))
    pose = np.empty((n, 7))
    contacts = np.empty((n, 4), dtype=np.bool_)
    body_contact = np.empty(n, dtype=np.bool_)
    configuration: list[str] = []
    gait: list[str] = []
    log_times = np.empty(n, dtype=np.int64)

    for k, (log_time, text) in enumerate(_decode(states, file, TOPIC_STATE, _parse_string)):
        state = _state_from_json(text, file, k)
        time[k] = state["time"]
        contacts[k] = [bool(c) for c in state["contacts"]]
        body_contact[k] = bool(state["body_contact"])
        configuration.append(state["configuration"])
        gait.append(state["gait"])
        log_times[k] = log_time

    order: list[int] | None = None
    decoded = _decode(joint_states, file, TOPIC_JOINT_STATES, _parse_joint_state)
    for k, (log_time, (stamp, names, position)) in enumerate(decoded):
        if order is None or names != list(JOINT_NAMES):
            if sorted(names) != sorted(JOINT_NAMES) or len(position) != len(names):
                raise TableError(
                    file,
                    f"{TOPIC_JOINT_STATES}: must name the 12 joints {', '.join(JOINT_NAMES)} "
                    "once each, with a position for each",
                    row=k,
                    value=names,
                )
            order = [names.index(name) for name in JOINT_NAMES]
        if log_time != log_times[k] or stamp != log_time:
            raise TableError(
                file,
                f"{TOPIC_JOINT_STATES}: stamp {stamp} ns and log_time {log_time} ns do not "
                f"match {TOPIC_STATE}'s log_time {log_times[k]} ns",
                row=k,
            )
        joints[k] = position[order]

    for k, (log_time, found_base) in enumerate(_decode(tfs, file, TOPIC_TF, _parse_odom_to_base)):
        if found_base is None:
            raise TableError(file, f"{TOPIC_TF}: no {ODOM_FRAME}→{BASE_FRAME} transform", row=k)
        stamp, values = found_base
        if log_time != log_times[k] or stamp != log_time:
            raise TableError(
                file,
                f"{TOPIC_TF}: stamp {stamp} ns and log_time {log_time} ns do not match "
                f"{TOPIC_STATE}'s log_time {log_times[k]} ns",
                row=k,
            )
        pose[k] = values

    expected = [EPOCH_NS + round(t * 1e9) for t in time.tolist()] if np.isfinite(time).all() else []
    mismatch = [k for k in range(len(expected)) if expected[k] != log_times[k]]
    if mismatch:
        k = mismatch[0]
        raise TableError(
            file,
            f"log_time {int(log_times[k])} ns is not the epoch {EPOCH_NS} ns plus the sample "
            f"time {time[k]!r} s",
            row=k,
        )

    return Trajectory(
        time=time,
        base_position=pose[:, :3],
        base_quat=pose[:, 3:],
        joints=joints,
        contacts=contacts,
        body_contact=body_contact,
        configuration=np.asarray(configuration),
        gait=np.asarray(gait),
        meta=meta,
        source=file,
        first_row=0,
    )


__all__ = [
    "EPOCH_NS",
    "METADATA_NAME",
    "QOS_TRANSIENT_LOCAL",
    "QOS_VOLATILE",
    "full_definition",
    "mcap_bytes",
    "parse_mcap",
    "read_mcap",
    "sample_stamps_ns",
    "write_mcap",
]
