"""Golden files of the table writers (tests/golden/README.md; regenerate with
``python -m tests.regen_golden``).

Fresh output is compared with the goldens with explicit tolerances — floats within
:data:`~tests.regen_golden.ABS_TOLERANCE`, checked finite separately; labels, flags, names,
counts and stamps exactly — so that a change of the last bit of the IK or of numpy's summation
order does not fail the test, while any change of the format does. MCAP files are compared by
their decoded content, not their bytes (zstd versions compress differently); the bytes are only
checked to be the same for two writes in one run.
"""

from __future__ import annotations

import hashlib
import io
import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from quadc.io.csv import csv_bytes, read_csv
from quadc.io.mcap import mcap_bytes
from quadc.trajectory import Trajectory
from tests.regen_golden import (
    ABS_TOLERANCE,
    CSV_GOLDEN,
    MCAP_GOLDEN,
    differences,
    golden_table,
    mcap_content,
)
from tests.tables import packaged_robot

REGEN = "regenerate with `python -m tests.regen_golden` if the change is intended"


@pytest.fixture(scope="module")
def fresh() -> Trajectory:
    return golden_table()


@pytest.fixture(scope="module")
def golden() -> Trajectory:
    return read_csv(CSV_GOLDEN)


@pytest.fixture(scope="module")
def fresh_mcap(fresh: Trajectory) -> bytes:
    return mcap_bytes(fresh, packaged_robot())


def test_tables_are_finite(fresh: Trajectory, golden: Trajectory) -> None:
    for traj in (fresh, golden):
        for name in ("time", "base_position", "base_quat", "joints"):
            assert np.isfinite(getattr(traj, name)).all(), name


def test_csv_matches_golden(fresh: Trajectory, golden: Trajectory) -> None:
    assert (fresh.meta.mission, fresh.meta.robot, fresh.meta.rate_hz) == (
        golden.meta.mission,
        golden.meta.robot,
        golden.meta.rate_hz,
    )
    assert fresh.meta.urdf_sha256 == golden.meta.urdf_sha256, f"the URDF changed; {REGEN}"
    assert fresh.n == golden.n
    for name in ("time", "base_position", "base_quat", "joints"):
        error = np.abs(getattr(fresh, name) - getattr(golden, name))
        worst = np.unravel_index(np.argmax(error), error.shape)
        assert error.max() <= ABS_TOLERANCE, f"{name} at {worst} off by {error.max():g}; {REGEN}"
    for name in ("contacts", "body_contact", "configuration", "gait"):
        np.testing.assert_array_equal(getattr(fresh, name), getattr(golden, name), err_msg=name)


def test_csv_writer_reproduces_golden_bytes(golden: Trajectory) -> None:
    # The golden was written by the CSV writer: reading and rewriting it is the identity.
    assert csv_bytes(golden) == CSV_GOLDEN.read_bytes()


def test_mcap_content_matches_golden(fresh_mcap: bytes) -> None:
    expected = json.loads(MCAP_GOLDEN.read_text(encoding="utf-8"))
    found = differences(expected, mcap_content(fresh_mcap))
    assert not found, "\n".join([*found[:20], REGEN])


def test_mcap_joints_and_base_match_golden_csv(fresh_mcap: bytes, golden: Trajectory) -> None:
    reader = make_reader(io.BytesIO(fresh_mcap), decoder_factories=[DecoderFactory()])
    joints, bases = [], []
    for _, channel, _, msg in reader.iter_decoded_messages(topics=["/joint_states", "/tf"]):
        if channel.topic == "/joint_states":
            joints.append(msg.position)
        else:
            t, q = msg.transforms[0].transform.translation, msg.transforms[0].transform.rotation
            bases.append([t.x, t.y, t.z, q.x, q.y, q.z, q.w])
    assert np.isfinite(joints).all() and np.isfinite(bases).all()
    np.testing.assert_allclose(joints, golden.joints, rtol=0, atol=ABS_TOLERANCE)
    pose = np.hstack([golden.base_position, golden.base_quat])
    np.testing.assert_allclose(bases, pose, rtol=0, atol=ABS_TOLERANCE)


def test_mcap_bytes_are_deterministic(fresh: Trajectory, fresh_mcap: bytes) -> None:
    again = mcap_bytes(golden_table(), packaged_robot())
    assert hashlib.sha256(again).hexdigest() == hashlib.sha256(fresh_mcap).hexdigest()


def test_differences_uses_the_tolerance() -> None:
    assert differences({"a": [1.0, "x", 3]}, {"a": [1.0 + 0.5e-9, "x", 3]}) == []
    assert differences([1.0], [1.0 + 2e-9]) != []
    assert differences([1.0], [float("nan")]) != []
    assert differences(["x"], ["y"]) != [] and differences([3], [3.0]) != []
    assert differences({"a": 1}, {"b": 1}) != [] and differences([1], [1, 2]) != []
