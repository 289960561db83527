"""Files encoded in a forked process: the bytes come back in order, errors come back as
themselves, a cancelled encoding leaves nothing behind, and without fork it still works."""

from __future__ import annotations

import multiprocessing
import os
import pickle
import time
from pathlib import Path

import numpy as np
import pytest

from quadc.exceptions import TableError
from quadc.io.background import Encoding, Stream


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


def test_an_encoding_whose_process_dies_says_so_with_its_exit_code():
    encoding = Encoding({"csv": lambda: b"a", "mcap": lambda: os._exit(4)})
    with pytest.raises(RuntimeError, match="ended without a result \\(exit code 4\\)"):
        encoding.result()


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


class _Collect:
    """A Stream consumer: the items it got, where it ran, and pairs naming the items."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.items: list[object] = []
        self.fail_at = fail_at

    def add(self, item: object) -> None:
        if len(self.items) == self.fail_at:
            raise TableError("t.csv", f"item {len(self.items)} is bad")
        self.items.append(item)

    def finish(self) -> tuple[int, list[tuple[object, int]], bytes]:
        return os.getpid(), [(item, k) for k, item in enumerate(self.items)], b"x" * (1 << 20)


@pytest.mark.parametrize("fork", [True, False])
def test_a_stream_returns_the_parents_own_items(fork):
    items = [{"piece": k, "data": list(range(k))} for k in range(50)]
    stream = Stream(_Collect(), fork=fork)
    for item in items:
        stream.add(item)
    pid, pairs, big = stream.result()
    assert (pid != os.getpid()) == fork  # consumed in another process, or here
    assert [k for _, k in pairs] == list(range(50)) and len(big) == 1 << 20
    assert all(got is item for (got, _), item in zip(pairs, items, strict=True))


class _Warmed(_Collect):
    """A consumer with a warm-up: it records that it ran (or fails, with ``fail``)."""

    def __init__(self, fail: bool = False) -> None:
        super().__init__()
        self.fail = fail
        self.warmed_in: int | None = None

    def warm(self) -> None:
        if self.fail:
            raise TableError("t.csv", "the warm-up fails")
        self.warmed_in = os.getpid()

    def finish(self) -> tuple[int, list[tuple[object, int]], bytes]:
        return self.warmed_in or 0, [(item, k) for k, item in enumerate(self.items)], b""


@pytest.mark.parametrize("fail", [False, True])
def test_a_streams_child_warms_up_before_the_items_and_a_failed_warm_up_changes_nothing(fail):
    stream = Stream(_Warmed(fail))
    for k in range(5):
        stream.add(k)
    warmed_in, pairs, _ = stream.result()
    assert [item for item, _ in pairs] == list(range(5))
    assert (warmed_in == 0) if fail else (warmed_in not in (0, os.getpid()))


def test_a_streams_error_is_raised_here_as_itself():
    stream = Stream(_Collect(fail_at=3))
    for k in range(10):
        stream.add(k)
    with pytest.raises(TableError, match="item 3 is bad"):
        stream.result()


def test_a_cancelled_stream_stops_its_process():
    stream = Stream(_Collect())
    stream.add(1)
    stream.cancel()
    assert stream._process is not None and not stream._process.is_alive()


@pytest.mark.parametrize("memory", [True, False])
def test_a_streams_result_comes_through_memory_or_the_pipe_and_leaves_nothing(
    memory, tmp_path, monkeypatch
):
    from quadc.io import background

    folder = tmp_path / "shm"
    if memory:
        folder.mkdir()
    monkeypatch.setattr(background, "_MEMORY_DIR", str(folder))
    stream = Stream(_Collect())
    assert (stream._spill is not None) == memory
    for k in range(3):
        stream.add(k)
    pid, pairs, big = stream.result()
    assert pid != os.getpid() and [k for _, k in pairs] == [0, 1, 2] and len(big) == 1 << 20
    assert not folder.exists() or list(folder.iterdir()) == []
    cancelled = Stream(_Collect())
    cancelled.cancel()
    assert not folder.exists() or list(folder.iterdir()) == []


class _Arrays:
    """A Stream consumer whose result holds arrays, large and small, C- and F-ordered."""

    def add(self, item: object) -> None:
        pass

    def finish(self) -> dict[str, np.ndarray]:
        big = np.arange(3 * (1 << 15), dtype=float).reshape(-1, 3)
        return {
            "big": big,
            "fortran": np.asfortranarray(big[:, ::-1]),
            "small": np.arange(7, dtype=np.int8),
            "flags": big[:, 0] > 5.0,
            "labels": np.array(["walking", "stand"] * 5000, dtype=object),
        }


@pytest.mark.parametrize("memory", [True, False])
def test_a_streams_arrays_arrive_equal_and_writable(memory, tmp_path, monkeypatch):
    from quadc.io import background

    folder = tmp_path / "shm"
    if memory:
        folder.mkdir()
    monkeypatch.setattr(background, "_MEMORY_DIR", str(folder))
    stream = Stream(_Arrays())
    stream.add(0)
    got = stream.result()
    want = _Arrays().finish()
    for name, value in want.items():
        assert got[name].dtype == value.dtype and got[name].shape == value.shape, name
        assert np.array_equal(got[name], value), name
        assert got[name].flags.writeable and got[name].flags.aligned, name
    assert got["fortran"].flags.f_contiguous
    # Each large array has memory of its own: nothing of the frame (a mapping of the spill
    # file) is kept, no descriptor of the file stays open, and one array's memory is freed
    # when that array is, not when the last of them is.
    base = got["big"]
    while isinstance(base, np.ndarray):
        base = base.base
    assert isinstance(base, memoryview) and isinstance(base.obj, bytearray)
    fds = Path("/proc/self/fd")
    if fds.is_dir():
        held = [os.readlink(fd) for fd in fds.iterdir() if fd.is_symlink()]
        assert not [link for link in held if str(folder) in link]
    got["big"][0, 0] = -1.0
    assert got["big"][0, 0] == -1.0 and got["fortran"][0, 2] == 0.0
    assert not folder.exists() or list(folder.iterdir()) == []


def test_an_item_that_does_not_pickle_is_refused_when_added_and_nothing_is_left_running():
    stream = Stream(_Collect())
    stream.add(1)
    with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
        stream.add(lambda: 0)  # pickled here, on the caller's thread, not later
    stream.cancel()
    assert stream._process is not None and not stream._process.is_alive()
    assert not stream._sender.is_alive()


class _DieAt(_Collect):
    """A Stream consumer whose process dies (as if killed) at one item, or at the end."""

    def add(self, item: object) -> None:
        if len(self.items) == self.fail_at:
            os._exit(3)
        self.items.append(item)

    def finish(self) -> tuple[int, list[tuple[object, int]], bytes]:
        os._exit(3)


@pytest.mark.parametrize(
    ("fail_at", "size", "message"),
    [
        # Every item was read, then the child died: no result comes.
        (None, 16, "ended without a result \\(exit code 3\\)"),
        # It died at the third item: the next, larger than the pipe holds, cannot be
        # written, and the sender thread's failure is raised.
        (2, 1 << 18, "could not be handed to the background process: .*Broken pipe"),
    ],
)
def test_a_stream_whose_process_dies_raises_and_leaves_nothing(
    fail_at, size, message, tmp_path, monkeypatch
):
    from quadc.io import background

    monkeypatch.setattr(background, "_MEMORY_DIR", str(tmp_path))
    stream = Stream(_DieAt(fail_at=fail_at))
    for k in range(20):
        stream.add(bytes([k]) * size)
    with pytest.raises(RuntimeError, match=message):
        stream.result()
    assert stream._process is not None and not stream._process.is_alive()
    assert stream._process.exitcode == 3
    assert not stream._sender.is_alive()
    assert list(tmp_path.iterdir()) == []


def _pid_and_size(result: tuple[int, list[tuple[object, int]], bytes]) -> tuple[int, int, bytes]:
    """A Stream's work after its result: where it ran, what it was given, 25.6 MB."""
    return os.getpid(), len(result[1]), bytes(range(256)) * 100_000


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_work_after_its_result_is_done_there_on_that_result(fork):
    stream = Stream(_Collect(), fork=fork, after=_pid_and_size)
    for k in range(7):
        stream.add(k)
    pid, _, _ = stream.result()
    # The result comes first; the work after it is still going on, in the same process.
    later_pid, count, big = stream.later()
    assert later_pid == pid and (pid != os.getpid()) == fork
    assert count == 7 and big == bytes(range(256)) * 100_000
    if fork:
        assert stream._process is not None and not stream._process.is_alive()


def test_a_streams_error_after_its_result_is_raised_by_later_as_itself():
    def bad(result: object) -> bytes:
        raise TableError("t.mcap", "cannot encode")

    stream = Stream(_Collect(), after=bad)
    stream.add(0)
    assert stream.result()[1] == [(0, 0)]
    with pytest.raises(TableError, match="cannot encode"):
        stream.later()
    assert stream._process is not None and not stream._process.is_alive()


def test_a_stream_whose_result_fails_does_not_do_the_work_after_it(tmp_path):
    ran = tmp_path / "ran"
    stream = Stream(_Collect(fail_at=1), after=lambda result: ran.write_bytes(b""))
    for k in range(3):
        stream.add(k)
    # The child fails at item 1 and hands over its error at once, without waiting for the
    # end: given time, it would have done the work after it by now.
    time.sleep(1.0)
    assert not ran.exists()
    with pytest.raises(TableError, match="item 1 is bad"):
        stream.result()
    assert stream._process is not None and not stream._process.is_alive()
    assert not ran.exists()


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_work_after_its_result_is_taken_once_and_only_after_it(fork):
    stream = Stream(_Collect(), fork=fork, after=lambda result: b"later")
    stream.add(0)
    with pytest.raises(RuntimeError, match="result is not taken yet"):
        stream.later()
    stream.result()
    with pytest.raises(RuntimeError, match="result was taken already"):
        stream.result()
    assert stream.later() == b"later"
    with pytest.raises(RuntimeError, match="work after its result was taken already"):
        stream.later()
    stream.cancel()


def test_a_stream_whose_process_dies_after_its_result_says_so():
    stream = Stream(_Collect(), after=lambda result: os._exit(5))
    stream.add(0)
    assert stream.result()[1] == [(0, 0)]  # the result came
    with pytest.raises(RuntimeError, match=r"ended after handing over its result.*exit code 5"):
        stream.later()
    assert stream._process is not None and not stream._process.is_alive()


def test_a_streams_work_after_its_result_stops_when_cancelled():
    stream = Stream(_Collect(), after=lambda result: time.sleep(30))
    stream.add(0)
    stream.result()
    started = time.monotonic()
    stream.cancel()
    assert time.monotonic() - started < 10
    assert stream._process is not None and not stream._process.is_alive()


def test_a_stream_without_work_after_its_result_has_no_later():
    stream = Stream(_Collect())
    stream.result()
    with pytest.raises(RuntimeError, match="no work after its result"):
        stream.later()


def test_a_streams_error_is_raised_even_when_the_items_after_it_could_not_be_sent():
    # The child fails at item 2 and goes; the next items, larger than the pipe holds, cannot
    # be written. Its error is the cause, and it is what comes back.
    stream = Stream(_Collect(fail_at=2))
    for k in range(20):
        stream.add(bytes([k]) * (1 << 18))
    time.sleep(0.5)
    with pytest.raises(TableError, match="item 2 is bad"):
        stream.result()
    assert stream._failure is not None  # the sender did fail
    assert stream._process is not None and not stream._process.is_alive()
