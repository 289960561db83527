"""Regenerate the golden files of the table writers: ``python -m tests.regen_golden``.

Run it from the repository root after a deliberate change to the CSV or MCAP output (or to the
robot model or IK that the golden table is made with), then review the diff of
``tests/golden/`` like code: a regeneration is a reviewed change (tests/golden/README.md).

This module also holds what the golden test and the regeneration share: the golden table, the
decoded content of an MCAP file, and the tolerant comparison.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import math
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from quadc.io.csv import csv_bytes, write_csv
from quadc.io.files import write_atomic
from quadc.io.mcap import mcap_bytes
from quadc.trajectory import Trajectory
from tests.tables import body_shift_table, packaged_robot

GOLDEN = Path(__file__).resolve().parent / "golden"
CSV_GOLDEN = GOLDEN / "body_shift.csv"
MCAP_GOLDEN = GOLDEN / "body_shift.mcap.json"
#: Floats of a fresh output may differ from the golden by this much [m, rad, rad/s].
ABS_TOLERANCE = 1e-9


def golden_table() -> Trajectory:
    """The table the goldens are made from: the default body shift at 100 Hz (2 s)."""
    return body_shift_table()


def _sampled(n: int) -> list[int]:
    return sorted({*range(0, n, 25), n // 2, n - 1})


def _stamp(msg_time: Any) -> int:
    return int(msg_time.sec) * 1_000_000_000 + int(msg_time.nanosec)


def _pose(transform: Any) -> list[float]:
    t, q = transform.translation, transform.rotation
    return [t.x, t.y, t.z, q.x, q.y, q.z, q.w]


def mcap_content(data: bytes) -> dict[str, Any]:
    """What an MCAP table says, decoded with mcap and mcap_ros2 (not quadc's reader).

    Everything but the bytes: the profile, channels, schemas (by hash), QoS, message counts,
    the metadata (without quadc_version, which a release changes), the latched topics, and
    the per-sample topics at a few sample indices.
    """
    reader = make_reader(io.BytesIO(data), decoder_factories=[DecoderFactory()])
    summary = reader.get_summary()
    if summary is None:
        raise ValueError("the MCAP has no summary")
    channels = []
    for channel in sorted(summary.channels.values(), key=lambda c: c.topic):
        schema = summary.schemas[channel.schema_id]
        channels.append(
            {
                "topic": channel.topic,
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "schema_sha256": hashlib.sha256(schema.data).hexdigest(),
                "message_encoding": channel.message_encoding,
                "metadata": dict(channel.metadata),
            }
        )
    metadata = {
        m.name: {k: v for k, v in m.metadata.items() if k != "quadc_version"}
        for m in reader.iter_metadata()
    }
    by_topic: dict[str, list[tuple[int, Any]]] = {}
    for _, channel, message, ros in reader.iter_decoded_messages():
        by_topic.setdefault(channel.topic, []).append((message.log_time, ros))
    n = len(by_topic["/joint_states"])
    samples = {}
    for k in _sampled(n):
        log_time, state = by_topic["/joint_states"][k]
        _, tf = by_topic["/tf"][k]
        _, extra = by_topic["/quadc/state"][k]
        samples[str(k)] = {
            "log_time_ns": log_time,
            "joint_states": {
                "stamp_ns": _stamp(state.header.stamp),
                "name": list(state.name),
                "position": list(state.position),
                "velocity": list(state.velocity),
            },
            "tf": [
                [t.header.frame_id, t.child_frame_id, _stamp(t.header.stamp), _pose(t.transform)]
                for t in tf.transforms
            ],
            "state": json.loads(extra.data),
        }
    ((_, trajectory),) = by_topic["/joint_trajectory"]
    ((_, static),) = by_topic["/tf_static"]
    ((_, description),) = by_topic["/robot_description"]
    return {
        "profile": reader.get_header().profile,
        "channels": channels,
        "message_counts": {topic: len(messages) for topic, messages in sorted(by_topic.items())},
        "metadata": metadata,
        "robot_description_sha256": hashlib.sha256(description.data.encode()).hexdigest(),
        "tf_static": [
            [t.header.frame_id, t.child_frame_id, _pose(t.transform)] for t in static.transforms
        ],
        "joint_trajectory": {
            "stamp_ns": _stamp(trajectory.header.stamp),
            "joint_names": list(trajectory.joint_names),
            "points": len(trajectory.points),
            "sampled": {
                str(k): {
                    "time_from_start_ns": _stamp(trajectory.points[k].time_from_start),
                    "positions": list(trajectory.points[k].positions),
                    "velocities": list(trajectory.points[k].velocities),
                }
                for k in _sampled(len(trajectory.points))
            },
        },
        "samples": samples,
    }


def differences(expected: Any, actual: Any, where: str = "") -> list[str]:
    """Where ``actual`` departs from ``expected``: floats by more than :data:`ABS_TOLERANCE`
    or not finite, anything else (strings, ints, flags, keys, lengths, types) at all."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        if set(expected) != set(actual):
            return [f"{where}: keys {sorted(expected)} != {sorted(actual)}"]
        return [
            d for key in expected for d in differences(expected[key], actual[key], f"{where}/{key}")
        ]
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [f"{where}: length {len(expected)} != {len(actual)}"]
        return [
            d
            for i, (e, a) in enumerate(zip(expected, actual, strict=True))
            for d in differences(e, a, f"{where}[{i}]")
        ]
    if type(expected) is float and type(actual) is float:
        if not (math.isfinite(expected) and math.isfinite(actual)):
            return [f"{where}: not finite ({expected!r}, {actual!r})"]
        if abs(expected - actual) > ABS_TOLERANCE:
            return [f"{where}: {actual!r} differs from {expected!r} by {abs(expected - actual):g}"]
        return []
    if type(expected) is not type(actual) or expected != actual:
        return [f"{where}: {actual!r} != {expected!r}"]
    return []


#: Every MISSION_STRIDE-th row of a compiled mission's 100 Hz table is kept in its golden file
#: (20 Hz): the whole table is ~10 MB, its thinned copy ~0.5 MB gzipped.
MISSION_STRIDE = 5
#: Floats of a freshly compiled table may differ from its golden by this much [m, rad]: the
#: planner iterates (fixed points, searches), so bits beyond a micrometre may move with the
#: numpy or libm build; a real change moves them by millimetres.
MISSION_TOLERANCE = 1e-6


def mission_golden_path(name: str) -> Path:
    return GOLDEN / f"{name}.csv.gz"


def thinned(table: Trajectory) -> bytes:
    """The golden content of a compiled table: its CSV with every MISSION_STRIDE-th row (and
    the last), preceded by a comment with the full row count."""
    lines = csv_bytes(table).decode("utf-8").splitlines(keepends=True)
    comments = [line for line in lines if line.startswith("#")]
    header, rows = lines[len(comments)], lines[len(comments) + 1 :]
    keep = sorted({*range(0, len(rows), MISSION_STRIDE), len(rows) - 1})
    body = [rows[k] for k in keep]
    meta = f"# golden: every {MISSION_STRIDE}th row of {len(rows)}\n"
    return "".join([*comments, meta, header, *body]).encode("utf-8")


def write_mission_goldens(names: tuple[str, ...]) -> list[Path]:
    """Compile the missions and write their thinned tables, gzipped without a timestamp."""
    from tests.missions import compiled

    paths = []
    for name in names:
        data = gzip.compress(thinned(compiled(name).trajectory), mtime=0)
        path = mission_golden_path(name)
        write_atomic(path, data, overwrite=True)
        paths.append(path)
    return paths


def main() -> None:
    """Write the golden CSV and the decoded content of its MCAP, and the missions' tables."""
    from tests.missions import PAPER_TASKS

    table = golden_table()
    GOLDEN.mkdir(exist_ok=True)
    write_csv(table, CSV_GOLDEN, overwrite=True)
    content = mcap_content(mcap_bytes(table, packaged_robot()))
    text = json.dumps(content, indent=1) + "\n"
    write_atomic(MCAP_GOLDEN, text.encode("utf-8"), overwrite=True)
    missions = write_mission_goldens(PAPER_TASKS)
    names = ", ".join(str(p) for p in [CSV_GOLDEN, MCAP_GOLDEN, *missions])
    print(f"wrote {names}; review the diff before committing")


if __name__ == "__main__":
    main()
