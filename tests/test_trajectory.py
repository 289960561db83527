"""The Trajectory type: construction, validation (one damaged field per case), views."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadc.exceptions import TableError
from quadc.robot import JOINT_NAMES
from quadc.trajectory import (
    CONFIG_LABELS,
    GAITS,
    TABLE_COLUMNS,
    TableMeta,
    Trajectory,
    read_table,
)
from tests.tables import body_shift_table

SHA = "0123456789abcdef" * 4


def good_meta(**changes: object) -> TableMeta:
    fields = {"mission": "demo", "robot": "thu_quad2", "urdf_sha256": SHA, "rate_hz": 100}
    fields.update(changes)
    return TableMeta(**fields)  # type: ignore[arg-type]


def good_arrays(n: int = 6, rate_hz: int = 100) -> dict[str, object]:
    rng = np.random.default_rng(1)
    quat = rng.normal(size=(n, 4))
    return {
        "time": np.arange(n) / rate_hz,
        "base_position": rng.normal(size=(n, 3)),
        "base_quat": quat / np.linalg.norm(quat, axis=1, keepdims=True),
        "joints": rng.normal(size=(n, 12)),
        "contacts": np.ones((n, 4), dtype=bool),
        "body_contact": np.zeros(n, dtype=bool),
        "configuration": ["backward_standing"] * n,
        "gait": ["stand"] * n,
        "meta": good_meta(rate_hz=rate_hz),
    }


def damaged(**changes: object) -> TableError:
    arrays = good_arrays()
    for key, value in changes.items():
        arrays[key] = value
    with pytest.raises(TableError) as info:
        Trajectory(**arrays)  # type: ignore[arg-type]
    return info.value


def test_constants_match_design() -> None:
    assert GAITS == ("stand", "walking", "climbing", "crawling", "transition")
    assert CONFIG_LABELS[-1] == "switching" and len(CONFIG_LABELS) == 6
    assert TABLE_COLUMNS[:8] == (
        "time",
        "base_x",
        "base_y",
        "base_z",
        "base_qx",
        "base_qy",
        "base_qz",
        "base_qw",
    )
    assert TABLE_COLUMNS[8:20] == JOINT_NAMES
    assert TABLE_COLUMNS[20:] == (
        "LF_contact",
        "RF_contact",
        "LH_contact",
        "RH_contact",
        "body_contact",
        "configuration",
        "gait",
    )


def test_arrays_are_read_only_copies() -> None:
    arrays = good_arrays()
    traj = Trajectory(**arrays)  # type: ignore[arg-type]
    for name in ("time", "base_position", "base_quat", "joints", "contacts", "body_contact"):
        arr = getattr(traj, name)
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 0
    original = traj.joints.copy()
    arrays["joints"][0, 0] += 1.0  # type: ignore[index]
    np.testing.assert_array_equal(traj.joints, original)
    assert traj.contacts.dtype == np.bool_ and traj.body_contact.dtype == np.bool_
    with pytest.raises(dataclasses.FrozenInstanceError):
        traj.joints = original  # type: ignore[misc]


def test_from_samples_makes_exact_time_and_broadcasts_labels() -> None:
    n = 7
    traj = Trajectory.from_samples(
        good_meta(rate_hz=30),
        base_position=np.zeros((n, 3)),
        base_quat=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        joints=np.zeros((n, 12)),
        configuration="sprawling",
        gait="crawling",
        body_contact=True,
    )
    assert traj.time.tolist() == [k / 30 for k in range(n)]
    assert traj.configuration.tolist() == ["sprawling"] * n
    assert traj.body_contact.all() and traj.contacts.all()


def test_views() -> None:
    traj = body_shift_table()
    assert traj.n == 201 and traj.rate_hz == 100
    assert traj.dt == 0.01
    assert traj.duration == 2.0
    np.testing.assert_array_equal(traj.joint("RH_KFE"), traj.joints[:, 11])
    with pytest.raises(KeyError, match="RH_KFE"):
        traj.joint("RH_KNEE")
    assert "n=201" in repr(traj)


def test_slice_restarts_time_at_zero() -> None:
    traj = body_shift_table()
    part = traj.slice(50, 60)
    assert part.n == 10
    assert part.time.tolist() == [k / 100 for k in range(10)]
    np.testing.assert_array_equal(part.joints, traj.joints[50:60])
    assert traj.slice(-5).n == 5
    with pytest.raises(TableError, match="at least 2"):
        traj.slice(10, 11)


def test_with_meta() -> None:
    traj = body_shift_table()
    renamed = traj.with_meta(mission="other")
    assert renamed.meta.mission == "other"
    assert renamed != traj
    assert renamed.with_meta(mission=traj.meta.mission) == traj


def test_equality_is_bit_exact() -> None:
    arrays = good_arrays()
    arrays["joints"][0, 0] = 0.0  # type: ignore[index]
    a = Trajectory(**arrays)  # type: ignore[arg-type]
    arrays["joints"][0, 0] = -0.0  # type: ignore[index]
    b = Trajectory(**arrays)  # type: ignore[arg-type]
    assert a == a and a != b
    assert a != "not a trajectory"


def test_at_rest_ends_reports() -> None:
    rest = body_shift_table().at_rest_ends()
    assert rest and rest.start and rest.end
    arrays = good_arrays()
    moving = Trajectory(**arrays).at_rest_ends()  # type: ignore[arg-type]
    assert not moving.start and not moving.end and not moving
    expected = np.abs(arrays["joints"][1] - arrays["joints"][0]).max() * 100  # type: ignore[index]
    assert moving.start_joint_speed == pytest.approx(expected)
    assert moving.start_base_speed > 0 and moving.start_base_turn_rate > 0


# ---- one damaged field per case ---------------------------------------------------------
def test_refuses_wrong_shape() -> None:
    err = damaged(joints=np.zeros((6, 11)))
    assert "joints" in str(err) and "(N, 12)" in str(err)


def test_refuses_length_mismatch() -> None:
    err = damaged(gait=["stand"] * 5)
    assert "gait has 5 samples but time has 6" in str(err)


def test_refuses_one_sample() -> None:
    arrays = good_arrays(n=1)
    with pytest.raises(TableError, match="at least 2 samples"):
        Trajectory(**arrays)  # type: ignore[arg-type]


def test_refuses_nan_naming_row_and_column() -> None:
    joints = good_arrays()["joints"]
    joints[3, 4] = np.nan  # type: ignore[index]
    err = damaged(joints=joints)
    assert (err.file, err.row, err.column) == ("<memory>", 3, "RF_HFE")
    assert "NaN" in str(err)


def test_refuses_inf_in_base() -> None:
    base = good_arrays()["base_position"]
    base[2, 1] = -np.inf  # type: ignore[index]
    err = damaged(base_position=base)
    assert (err.row, err.column) == (2, "base_y")


def test_refuses_time_not_starting_at_zero() -> None:
    err = damaged(time=np.arange(6) / 100 + 0.5)
    assert (err.row, err.column) == (0, "time") and "start at 0" in str(err)


def test_refuses_non_increasing_time() -> None:
    time = np.arange(6) / 100
    time[4] = time[3]
    err = damaged(time=time)
    assert (err.row, err.column) == (4, "time") and "increase strictly" in str(err)


def test_refuses_rate_disagreeing_with_meta() -> None:
    err = damaged(time=np.arange(6) / 50)
    assert (err.row, err.column) == (1, "time") and "disagrees with rate_hz 100" in str(err)


def test_refuses_non_uniform_time() -> None:
    time = np.arange(6) / 100
    time[3] += 1e-6
    err = damaged(time=time)
    assert (err.row, err.column) == (3, "time") and "not uniform" in str(err)


def test_accepts_time_within_tolerance_and_keeps_it() -> None:
    time = np.arange(6) / 100
    time[3] += 5e-10
    traj = Trajectory(**{**good_arrays(), "time": time})  # type: ignore[arg-type]
    assert traj.time[3] == time[3]


def test_refuses_non_unit_quaternion() -> None:
    quat = good_arrays()["base_quat"]
    quat[5] *= 1.0 + 1e-8  # type: ignore[index]
    err = damaged(base_quat=quat)
    assert err.row == 5 and "unit norm" in str(err)


def test_refuses_unknown_labels() -> None:
    err = damaged(configuration=["backward_standing"] * 5 + ["flying"])
    assert (err.row, err.column, err.value) == (5, "configuration", "flying")
    err = damaged(gait=["stand", "running"] + ["stand"] * 4)
    assert (err.row, err.column, err.value) == (1, "gait", "running")


def test_refuses_flags_other_than_0_1() -> None:
    contacts = np.ones((6, 4), dtype=int)
    contacts[2, 3] = 2
    err = damaged(contacts=contacts)
    assert (err.row, err.column) == (2, "RH_contact")
    err = damaged(body_contact=np.full(6, 0.5))
    assert "body_contact" in str(err)


def test_rows_are_offset_for_files() -> None:
    arrays = good_arrays()
    arrays["gait"] = ["stand"] * 5 + ["jog"]
    with pytest.raises(TableError) as info:
        Trajectory(**arrays, source="t.csv", first_row=8)  # type: ignore[arg-type]
    assert str(info.value).startswith("t.csv:13: column gait:")


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"urdf_sha256": "ABC"}, "urdf_sha256"),
        ({"rate_hz": 0}, "rate_hz"),
        ({"rate_hz": 100.0}, "rate_hz"),
        ({"rate_hz": True}, "rate_hz"),
        ({"mission": ""}, "mission"),
        ({"mission": "two\nlines"}, "mission"),
        ({"mission": " padded"}, "mission"),
        ({"robot": "thu quad"}, "robot"),
        ({"table_version": 2}, "table version"),
    ],
)
def test_meta_refuses(changes: dict[str, object], fragment: str) -> None:
    with pytest.raises(TableError, match=fragment):
        good_meta(**changes)


def test_meta_fields_round_trip() -> None:
    meta = good_meta(mission="doorsill stairs, v2")
    fields = meta.fields()
    assert list(fields) == [
        "quadc_table",
        "quadc_version",
        "mission",
        "robot",
        "rate_hz",
        "units",
    ]
    assert fields["robot"] == f"thu_quad2  urdf_sha256={SHA}"
    assert TableMeta.from_fields(fields, "x") == meta


def test_read_table_refuses_unknown_extension(tmp_path) -> None:
    path = tmp_path / "table.txt"
    path.write_text("x")
    with pytest.raises(TableError, match=r"unknown table format '\.txt'"):
        read_table(path)
