"""MCAP tables: bit-exact round trips, the ROS 2 content as two independent readers see it,
determinism, and refusals of damaged files."""

from __future__ import annotations

import io
import itertools
import json
import struct
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.interfaces import ConnectionExtRosbag2, QosDurability

from quadc.exceptions import OutputExistsError, TableError
from quadc.io.csv import csv_bytes, parse_csv
from quadc.io.mcap import (
    EPOCH_NS,
    _CdrWriter,
    _moving_transforms,
    _state_json,
    _state_texts,
    _string_messages,
    _trajectory_message,
    mcap_bytes,
    parse_mcap,
    read_mcap,
    write_mcap,
)
from quadc.io.mcap_file import McapFile
from quadc.robot import JOINT_NAMES, LEGS, Robot, quat_to_matrix
from quadc.trajectory import Trajectory
from tests.tables import body_shift_table, packaged_robot, trajectories


@pytest.fixture(scope="module")
def robot() -> Robot:
    return packaged_robot()


@pytest.fixture(scope="module")
def table() -> Trajectory:
    return body_shift_table(move_s=0.4, hold_s=0.1)


@pytest.fixture(scope="module")
def data(table: Trajectory, robot: Robot) -> bytes:
    return mcap_bytes(table, robot)


@pytest.fixture(scope="module")
def path(data: bytes, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mcap") / "table.mcap"
    out.write_bytes(data)
    return out


def stamp_ns(t: float) -> int:
    return EPOCH_NS + round(t * 1e9)


def decoded(path: Path) -> dict[str, list[tuple[Any, Any, Any]]]:
    """topic → [(channel, message record, decoded ROS message)] by mcap + mcap_ros2."""
    out: dict[str, list[tuple[Any, Any, Any]]] = defaultdict(list)
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, ros in reader.iter_decoded_messages():
            out[channel.topic].append((channel, message, ros))
    return out


# ---- round trips --------------------------------------------------------------------------
def test_round_trip_is_bit_exact(table: Trajectory, path: Path) -> None:
    assert read_mcap(path) == table


def test_csv_mcap_csv_is_byte_identical(table: Trajectory, robot: Robot) -> None:
    csv = csv_bytes(table)
    assert csv_bytes(parse_mcap(mcap_bytes(parse_csv(csv), robot))) == csv


@settings(max_examples=25)
@given(trajectories())
def test_round_trip_of_any_table(traj: Trajectory) -> None:
    robot = packaged_robot()
    back = parse_mcap(mcap_bytes(traj, robot))
    assert back == traj
    assert csv_bytes(back) == csv_bytes(traj)


def test_same_table_gives_same_bytes(table: Trajectory, robot: Robot, data: bytes) -> None:
    assert mcap_bytes(table, robot) == data


@pytest.mark.parametrize("block", [1, 7])
def test_samples_encoded_by_blocks_give_the_same_bytes(
    block: int, table: Trajectory, robot: Robot, data: bytes, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert (table.n > block and table.n % block != 0) or block == 1
    monkeypatch.setattr("quadc.io.mcap.BLOCK_SAMPLES", block)
    assert mcap_bytes(table, robot) == data


def test_write_is_atomic_and_refuses_to_overwrite(
    table: Trajectory, robot: Robot, data: bytes, tmp_path: Path
) -> None:
    out = tmp_path / "t.mcap"
    write_mcap(table, robot, out)
    assert out.read_bytes() == data
    with pytest.raises(OutputExistsError):
        write_mcap(table, robot, out)
    write_mcap(table, robot, out, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == ["t.mcap"]


def test_refuses_another_robot(table: Trajectory, robot: Robot) -> None:
    other = table.with_meta(urdf_sha256="f" * 64)
    with pytest.raises(TableError, match="--robot"):
        mcap_bytes(other, robot)


# ---- the bulk writer against mcap's Writer ------------------------------------------------
@pytest.mark.parametrize("chunk_size", [1, 700, 5000, 1024 * 1024])
def test_bulk_writer_writes_the_bytes_of_mcaps_writer(chunk_size: int) -> None:
    """Same calls, same file: chunks closing after the message that takes them past their
    size (not at it; the schema records alone, with chunk_size 1), times out of order, counts
    across batches."""
    rng = np.random.default_rng(chunk_size)
    batches = []
    for n in (5, 300):
        channels = rng.integers(1, 4, n).tolist()
        times = (EPOCH_NS + rng.integers(0, 10**9, n)).tolist()
        data = [rng.bytes(int(rng.integers(0, 90))) for _ in range(n)]
        sequences = rng.integers(0, 2**32, n).tolist()
        batches.append((channels, times, data, sequences))
    # Records of 100 bytes: chunks of 700 and 5000 bytes fill exactly, and must not close yet.
    batches.append(([2] * 120, [EPOCH_NS + k for k in range(120)], [bytes(69)] * 120, [0] * 120))
    schemas = [("a/msg/A", b"int32 x\n"), ("b/msg/B", b"string s\n" * 50)]
    channels = [("/one", 1, {"k": "v"}), ("/two", 2, {}), ("/three", 1, {"q": "os"})]
    meta = {"mission": "m", "rate_hz": "100"}

    out = io.BytesIO()
    writer = Writer(
        out,
        chunk_size=chunk_size,
        compression=CompressionType.ZSTD,
        index_types=IndexType.ALL,
        repeat_channels=True,
        repeat_schemas=True,
        use_chunking=True,
        use_statistics=True,
        use_summary_offsets=True,
        enable_crcs=True,
    )
    writer.start(profile="ros2", library="lib")
    # mcap's writer compresses at zstandard's default level (3); quadc's files at ZSTD_LEVEL.
    bulk = McapFile(profile="ros2", library="lib", chunk_size=chunk_size, zstd_level=3)
    for name, text in schemas:
        assert writer.register_schema(name, "ros2msg", text) == bulk.schema(name, "ros2msg", text)
    for topic, schema, metadata in channels:
        assert writer.register_channel(topic, "cdr", schema, metadata) == bulk.channel(
            topic, "cdr", schema, metadata
        )
    writer.add_metadata("quadc", meta)
    bulk.metadata("quadc", meta)
    for batch in batches:
        for channel, ns, payload, sequence in zip(*batch, strict=True):
            writer.add_message(channel, ns, payload, ns, sequence)
        bulk.messages(*batch)
    writer.finish()
    assert bulk.finish() == out.getvalue()


@settings(max_examples=25)
@given(trajectories())
def test_batched_encodings_are_the_per_sample_ones(traj: Trajectory) -> None:
    stamps = [stamp_ns(t) for t in traj.time.tolist()]
    velocity = np.gradient(traj.joints, axis=0)
    assert _state_texts(traj) == [_state_json(traj, k) for k in range(traj.n)]
    texts = ["", "é", "abc"]
    encoded = []
    for text in texts:  # as ROS 2 encodes a std_msgs/String
        cdr = _CdrWriter()
        cdr.string(text)
        encoded.append(cdr.bytes())
    assert _string_messages(texts) == encoded
    # The JointTrajectory point by point, as ROS 2 encodes it.
    cdr = _CdrWriter()
    cdr.header(0, "")
    cdr.strings(JOINT_NAMES)
    cdr.uint32(traj.n)
    for k in range(traj.n):
        cdr.float64_sequence(traj.joints[k])
        cdr.float64_sequence(velocity[k])
        cdr.float64_sequence(np.empty(0))
        cdr.float64_sequence(np.empty(0))
        cdr.stamp(stamps[k] - EPOCH_NS)
    assert _trajectory_message(stamps, traj.joints, velocity) == cdr.bytes()


# ---- the file as mcap + mcap_ros2 see it --------------------------------------------------
def test_profile_schemas_summary(path: Path, table: Trajectory) -> None:
    with path.open("rb") as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert summary is not None and summary.statistics is not None
    stats = summary.statistics
    topics = {c.id: c.topic for c in summary.channels.values()}
    counts = {topics[i]: n for i, n in stats.channel_message_counts.items()}
    assert counts == {
        "/robot_description": 1,
        "/tf_static": 1,
        "/joint_trajectory": 1,
        "/joint_states": table.n,
        "/tf": table.n,
        "/quadc/state": table.n,
    }
    assert stats.message_start_time == EPOCH_NS
    assert stats.message_end_time == stamp_ns(table.duration)
    assert stats.metadata_count == 1 and stats.chunk_count >= 1
    assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
    assert all(c.message_encoding == "cdr" for c in summary.channels.values())
    assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    assert [(m.name, m.metadata) for m in metadata] == [("quadc", table.meta.fields())]


def test_schema_concatenates_dependencies_the_ros2_way(path: Path) -> None:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    schemas = {s.name: s.data.decode() for s in summary.schemas.values()}
    tf = schemas["tf2_msgs/msg/TFMessage"]
    separator = "\n" + "=" * 80 + "\n"
    parts = tf.split(separator)
    assert parts[0] == "geometry_msgs/TransformStamped[] transforms\n"
    assert [p.split("\n", 1)[0] for p in parts[1:]] == [
        "MSG: geometry_msgs/TransformStamped",
        "MSG: geometry_msgs/Transform",
        "MSG: geometry_msgs/Quaternion",
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert (
        "MSG: trajectory_msgs/JointTrajectoryPoint"
        in schemas["trajectory_msgs/msg/JointTrajectory"]
    )


def test_qos_metadata(path: Path) -> None:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    qos = {c.topic: c.metadata["offered_qos_profiles"] for c in summary.channels.values()}
    for topic in ("/tf_static", "/robot_description"):
        assert "durability: transient_local" in qos[topic]
        assert "reliability: reliable" in qos[topic]
    for topic in ("/tf", "/joint_states"):
        assert "durability: volatile" in qos[topic]


def test_joint_states_by_mcap_ros2(path: Path, table: Trajectory) -> None:
    messages = decoded(path)["/joint_states"]
    assert len(messages) == table.n
    velocity = np.gradient(table.joints, table.dt, axis=0)
    for k, (_, record, msg) in enumerate(messages):
        ns = stamp_ns(table.time[k])
        assert record.log_time == record.publish_time == ns
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == ns
        assert msg.name == list(JOINT_NAMES)
        assert msg.position == table.joints[k].tolist()
        np.testing.assert_allclose(msg.velocity, velocity[k], rtol=0, atol=1e-12)
        assert msg.effort == []


def test_tf_by_mcap_ros2_matches_kinematics(path: Path, table: Trajectory, robot: Robot) -> None:
    messages = decoded(path)["/tf"]
    kin = robot.kinematics(table.base_position, table.base_quat, table.joints)
    assert len(messages) == table.n
    for k in (0, table.n // 2, table.n - 1):
        _, record, msg = messages[k]
        poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for tf in msg.transforms:
            assert tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec == record.log_time
            t, q = tf.transform.translation, tf.transform.rotation
            local = (np.array([t.x, t.y, t.z]), quat_to_matrix(np.array([[q.x, q.y, q.z, q.w]]))[0])
            if tf.header.frame_id == "odom":
                assert tf.child_frame_id == "base"
                assert [t.x, t.y, t.z] == table.base_position[k].tolist()
                assert [q.x, q.y, q.z, q.w] == table.base_quat[k].tolist()
                poses["base"] = local
            else:
                p_parent, r_parent = poses[tf.header.frame_id]
                poses[tf.child_frame_id] = (p_parent + r_parent @ local[0], r_parent @ local[1])
        assert len(msg.transforms) == 13
        for leg in LEGS:
            for link in ("HIP", "THIGH", "SHANK"):
                name = f"{leg}_{link}"
                np.testing.assert_allclose(poses[name][0], kin.positions[name][k], atol=1e-12)
                np.testing.assert_allclose(poses[name][1], kin.rotations[name][k], atol=1e-12)


def test_moving_transforms_compose_to_the_kinematics_for_any_angles(robot: Robot) -> None:
    # Angles past ±π too (a table from any CSV can be exported): the same rotation, w >= 0.
    joints = np.random.default_rng(7).uniform(-4.0, 4.0, (200, 12))
    joints[:3] = [[np.pi] * 12, [-np.pi] * 12, [0.0] * 12]
    n = joints.shape[0]
    kin = robot.kinematics(np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), joints)
    poses = {"base": (np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1)))}
    for parent, child, pose in _moving_transforms(robot, joints):
        assert np.all(pose[:, 6] >= 0.0)
        np.testing.assert_allclose(np.linalg.norm(pose[:, 3:], axis=1), 1.0, atol=1e-15)
        p_parent, r_parent = poses[parent]
        local = quat_to_matrix(pose[:, 3:])
        poses[child] = (
            p_parent + np.einsum("nij,nj->ni", r_parent, pose[:, :3]),
            r_parent @ local,
        )
        np.testing.assert_allclose(poses[child][0], kin.positions[child], atol=1e-12)
        np.testing.assert_allclose(poses[child][1], kin.rotations[child], atol=1e-12)
    assert len(poses) == 13


def test_latched_topics_by_mcap_ros2(path: Path, robot: Robot) -> None:
    messages = decoded(path)
    ((_, record, description),) = messages["/robot_description"]
    assert description.data == robot.urdf_text and record.log_time == EPOCH_NS
    ((_, _, static),) = messages["/tf_static"]
    pairs = {(tf.header.frame_id, tf.child_frame_id) for tf in static.transforms}
    assert pairs == {(f"{leg}_SHANK", f"{leg}_FOOT") for leg in LEGS} | {
        ("base", f"{leg}_WHEEL") for leg in LEGS
    }
    for tf in static.transforms:
        if tf.child_frame_id == "RH_WHEEL":
            t = tf.transform.translation
            assert [t.x, t.y, t.z] == robot.wheel_in_base[3].tolist()


def test_joint_trajectory_for_ros2_control(path: Path, table: Trajectory) -> None:
    ((_, record, msg),) = decoded(path)["/joint_trajectory"]
    assert record.log_time == EPOCH_NS
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    assert msg.joint_names == list(JOINT_NAMES)
    assert len(msg.points) == table.n
    times = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in msg.points]
    assert times == [round(t * 1e9) for t in table.time.tolist()]
    assert all(b > a for a, b in itertools.pairwise(times))
    for k, point in enumerate(msg.points):
        assert point.positions == table.joints[k].tolist()
        assert len(point.velocities) == 12
        assert point.accelerations == [] and point.effort == []
    assert msg.points[-1].velocities == [0.0] * 12
    assert msg.points[0].velocities == [0.0] * 12


def test_state_topic(path: Path, table: Trajectory) -> None:
    messages = decoded(path)["/quadc/state"]
    for k, (_, _, msg) in enumerate(messages):
        state = json.loads(msg.data)
        assert state["time"] == table.time[k]
        assert state["contacts"] == [1, 1, 1, 1] and state["body_contact"] == 0
        assert (state["configuration"], state["gait"]) == ("backward_standing", "stand")


# ---- the file as rosbags sees it ----------------------------------------------------------
def test_rosbags_reads_it(path: Path, table: Trajectory) -> None:
    with AnyReader([path]) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert connections["/joint_states"].msgtype == "sensor_msgs/msg/JointState"
        assert connections["/joint_states"].msgcount == table.n
        for topic in ("/tf_static", "/robot_description"):
            ext = connections[topic].ext
            assert isinstance(ext, ConnectionExtRosbag2)
            (qos,) = ext.offered_qos_profiles
            assert qos.durability == QosDurability.TRANSIENT_LOCAL
        states, bases, times = [], [], []
        for connection, timestamp, raw in reader.messages():
            msg: Any = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/joint_states":
                assert list(msg.name) == list(JOINT_NAMES)
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                assert stamp == timestamp
                states.append(np.asarray(msg.position))
                times.append(timestamp)
            elif connection.topic == "/tf":
                odom = msg.transforms[0]
                assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base")
                t, q = odom.transform.translation, odom.transform.rotation
                bases.append([t.x, t.y, t.z, q.x, q.y, q.z, q.w])
            elif connection.topic == "/joint_trajectory":
                assert len(msg.points) == table.n
    assert np.array_equal(np.array(states), table.joints)
    assert np.array_equal(np.array(bases), np.hstack([table.base_position, table.base_quat]))
    assert times == [stamp_ns(t) for t in table.time.tolist()]


# ---- damaged files ------------------------------------------------------------------------
Mutate = Callable[[str, int, bytes], bytes | None]


def rewrite(
    data: bytes,
    mutate: Mutate | None = None,
    *,
    metadata: dict[str, str] | bool | None = True,
    drop_topics: tuple[str, ...] = (),
) -> bytes:
    """Copy an MCAP, changing messages (``mutate`` → new payload, or None to drop) and the
    ``quadc`` metadata (True: keep, None/False: drop, a dict: replace); ``drop_topics`` are
    left out with their channels."""
    out = io.BytesIO()
    writer = Writer(out, compression=CompressionType.NONE)
    writer.start(profile="ros2")
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    schema_ids = {
        s.id: writer.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()
    }
    channel_ids = {
        c.id: writer.register_channel(
            c.topic, c.message_encoding, schema_ids[c.schema_id], c.metadata
        )
        for c in summary.channels.values()
        if c.topic not in drop_topics
    }
    if metadata is True:
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
    elif isinstance(metadata, dict):
        writer.add_metadata("quadc", metadata)
    index: dict[str, int] = defaultdict(int)
    for _, channel, message in reader.iter_messages():
        k = index[channel.topic]
        index[channel.topic] += 1
        payload = mutate(channel.topic, k, message.data) if mutate else message.data
        if payload is not None and channel.id in channel_ids:
            writer.add_message(
                channel_ids[channel.id], message.log_time, payload, message.publish_time
            )
    writer.finish()
    return out.getvalue()


def string_payload(text: str) -> bytes:
    raw = text.encode()
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(raw) + 1) + raw + b"\x00"


def on(topic: str, k: int, change: Callable[[bytes], bytes | None]) -> Mutate:
    return lambda t, i, payload: change(payload) if (t, i) == (topic, k) else payload


def test_rewrite_helper_keeps_a_good_file(data: bytes, table: Trajectory) -> None:
    assert parse_mcap(rewrite(data)) == table


def bad_state(**changes: Any) -> Callable[[bytes], bytes]:
    def change(payload: bytes) -> bytes:
        text = payload[8:-1].decode()
        state = {**json.loads(text), **changes}
        return string_payload(json.dumps(state))

    return change


CASES: dict[str, tuple[Callable[[bytes], bytes], int | None, str]] = {
    "empty": (lambda d: b"", None, "empty"),
    "not MCAP": (lambda d: b"time,base_x\n0.0,1.0\n", None, "not a readable MCAP"),
    "truncated": (lambda d: d[: len(d) // 2], None, "not a readable MCAP"),
    "no metadata": (lambda d: rewrite(d, metadata=None), None, "metadata record 'quadc'"),
    "bad metadata": (
        lambda d: rewrite(d, metadata={"quadc_table": "7"}),
        None,
        "missing header field",
    ),
    "missing topic": (
        lambda d: rewrite(d, drop_topics=("/quadc/state",)),
        None,
        "no channel /quadc/state",
    ),
    "empty topic": (
        lambda d: rewrite(d, lambda t, k, p: None if t == "/tf" else p),
        None,
        "one message per sample (got 61, 0 and 61)",
    ),
    "dropped sample": (
        lambda d: rewrite(d, lambda t, k, p: None if (t, k) == ("/tf", 7) else p),
        None,
        "one message per sample",
    ),
    "undecodable joint state": (
        lambda d: rewrite(d, on("/joint_states", 3, lambda p: p[:20])),
        3,
        "undecodable",
    ),
    "state not JSON": (
        lambda d: rewrite(d, on("/quadc/state", 4, lambda p: string_payload("{oops"))),
        4,
        "not JSON",
    ),
    "state flag 2": (
        lambda d: rewrite(d, on("/quadc/state", 5, bad_state(contacts=[1, 2, 1, 1]))),
        5,
        "0/1 flags",
    ),
    "unknown gait": (
        lambda d: rewrite(d, on("/quadc/state", 6, bad_state(gait="running"))),
        6,
        "unknown gait",
    ),
    "time off the grid": (
        lambda d: rewrite(d, on("/quadc/state", 9, bad_state(time=0.5))),
        9,
        "log_time",
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_refuses_damaged_file(case: str, data: bytes, tmp_path: Path) -> None:
    damage, row, fragment = CASES[case]
    path = tmp_path / "damaged.mcap"
    path.write_bytes(damage(data))
    with pytest.raises(TableError) as info:
        read_mcap(path)
    assert info.value.file == str(path)
    assert info.value.row == row, str(info.value)
    assert fragment in str(info.value)


def test_refuses_missing_file(tmp_path: Path) -> None:
    with pytest.raises(TableError, match="no such table file"):
        read_mcap(tmp_path / "nope.mcap")
