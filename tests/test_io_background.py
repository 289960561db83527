"""Files encoded in a forked process: the bytes come back in order, errors come back as
themselves, a cancelled encoding leaves nothing behind, and without fork it still works."""

from __future__ import annotations

import multiprocessing
import os
import pickle
import time

import pytest

from quadc.exceptions import TableError
from quadc.io.background import Encoding


def test_the_bytes_come_back_in_the_encoders_order():
    big = bytes(range(256)) * 100_000  # 25.6 MB through the pipe
    encoding = Encoding(
        {"b": lambda: b"second", "a": lambda: big, "pid": lambda: b"%d" % os.getpid()}
    )
    files = encoding.result()
    assert list(files) == ["b", "a", "pid"]
    assert files["a"] == big and files["b"] == b"second"
    assert int(files["pid"]) != os.getpid()  # encoded in another process


def test_every_encoder_runs_before_the_parent_reads(tmp_path):
    # The parent reads the pipe only once its check is done: a first file larger than the
    # pipe's buffer must not hold back the encoding of the next.
    done = tmp_path / "done"

    def second() -> bytes:
        done.write_bytes(b"")
        return b"second"

    encoding = Encoding({"big": lambda: b"x" * (4 << 20), "second": second})
    deadline = time.monotonic() + 20
    while not done.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert done.exists()
    assert encoding.result()["second"] == b"second"


def test_an_encoders_error_is_raised_here_as_itself():
    def bad() -> bytes:
        raise TableError("t.csv", "no such table")

    encoding = Encoding({"ok": lambda: b"x", "bad": bad})
    with pytest.raises(TableError, match="no such table"):
        encoding.result()


def test_a_cancelled_encoding_stops_its_process():
    encoding = Encoding({"slow": lambda: time.sleep(30) or b""})
    started = time.monotonic()
    encoding.cancel()
    assert time.monotonic() - started < 10
    assert encoding._process is not None and not encoding._process.is_alive()


def test_without_fork_the_encoders_run_when_asked(monkeypatch):
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    encoding = Encoding({"pid": lambda: b"%d" % os.getpid()})
    assert encoding._process is None
    assert encoding.result() == {"pid": b"%d" % os.getpid()}


class _Unpicklable(Exception):
    def __init__(self, a: int, b: int) -> None:
        super().__init__(f"{a}+{b}")


def test_an_error_that_does_not_pickle_still_comes_back_named():
    def bad() -> bytes:
        raise _Unpicklable(1, 2)

    with pytest.raises(RuntimeError, match="_Unpicklable: 1\\+2"):
        Encoding({"bad": bad}).result()


def test_quadc_errors_pickle_with_their_fields():
    err = TableError("t.csv", "not a number", row=3, column="time", value="x")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is TableError
    assert str(back) == str(err) and back.__dict__ == err.__dict__
