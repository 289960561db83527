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


class _Headed(_Collect):
    """A Stream consumer that hands over a head before its result: the items so far and
    25.6 MB; then, with ``wait_for``, it waits for that file before it finishes; with
    ``fail``, it fails before the head ("before") or after it ("after")."""

    def __init__(
        self, wait_for: Path | None = None, fail: str | None = None, hand: bool = True
    ) -> None:
        super().__init__()
        self.wait_for, self.fail, self.hand = wait_for, fail, hand

    def finish(self, hand_over=None):
        if self.fail == "before":
            raise TableError("t.csv", "fails before its head")
        head = (list(self.items), bytes(range(256)) * 100_000)
        if self.hand:
            hand_over(head)
        if self.fail == "after":
            raise TableError("t.csv", "fails after its head")
        if self.wait_for is not None:
            deadline = time.monotonic() + 20
            while not self.wait_for.exists() and time.monotonic() < deadline:
                time.sleep(0.01)
        return os.getpid(), head, self.wait_for is None or self.wait_for.exists()


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_head_holds_the_parents_items_and_stands_for_itself_in_the_result(fork):
    items = [{"piece": k} for k in range(12)]
    stream = Stream(_Headed(), fork=fork, head=True)
    for item in items:
        stream.add(item)
    head = stream.head()
    assert all(got is item for got, item in zip(head[0], items, strict=True))
    assert head[1] == bytes(range(256)) * 100_000
    pid, again, _ = stream.result()
    assert again is head  # not sent twice: the result refers to it
    assert (pid != os.getpid()) == fork


def test_a_streams_head_comes_while_its_consumer_is_still_at_work(tmp_path):
    go = tmp_path / "go"
    stream = Stream(_Headed(wait_for=go), head=True)
    stream.add(0)
    head = stream.head()  # the child is waiting for "go": only the head can have come
    assert head[0] == [0]
    go.write_bytes(b"")
    _, _, went = stream.result()
    assert went


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_error_before_its_head_comes_from_head_and_after_it_from_result(fork):
    before = Stream(_Headed(fail="before"), fork=fork, head=True)
    before.add(0)
    with pytest.raises(TableError, match="fails before its head"):
        before.head()
    before.cancel()
    after = Stream(_Headed(fail="after"), fork=fork, head=True)
    after.add(0)
    assert after.head()[0] == [0]
    with pytest.raises(TableError, match="fails after its head"):
        after.result()
    if fork:
        assert not before._process.is_alive() and not after._process.is_alive()


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_head_is_none_if_nothing_was_handed_over_and_taken_once(fork):
    stream = Stream(_Headed(hand=False), fork=fork, head=True)
    stream.add(0)
    assert stream.head() is None
    with pytest.raises(RuntimeError, match="head was taken already"):
        stream.head()
    assert stream.result()[1][0] == [0]
    with pytest.raises(RuntimeError, match="result was taken already"):
        stream.result()
    plain = Stream(_Collect(), fork=fork)
    with pytest.raises(RuntimeError, match="has no head"):
        plain.head()
    plain.cancel()


@pytest.mark.parametrize("fork", [True, False])
def test_a_streams_result_takes_its_head_first_when_nobody_did(fork):
    stream = Stream(_Headed(), fork=fork, head=True)
    for k in range(3):
        stream.add(k)
    pid, head, _ = stream.result()
    assert head[0] == [0, 1, 2] and (pid != os.getpid()) == fork


class _Idle(_Collect):
    """A Stream consumer that records how many items it had each time it was idle, takes
    ``pause`` [s] over each item, and has ``work`` idle calls' worth of work to do."""

    def __init__(self, pause: float = 0.0, work: int = 0) -> None:
        super().__init__()
        self.pause, self.work = pause, work
        self.idle_at: list[int] = []

    def add(self, item: object) -> None:
        time.sleep(self.pause)
        super().add(item)

    def idle(self) -> bool:
        self.idle_at.append(len(self.items))
        self.work -= 1
        return self.work >= 0

    def finish(self) -> list[int]:
        return self.idle_at


def test_a_streams_consumer_is_told_when_no_item_is_waiting_and_only_then():
    # Items that come one by one, each after the last was taken: idle after every one.
    slow = Stream(_Idle())
    for k in range(5):
        slow.add(k)
        time.sleep(0.1)
    assert slow.result() == [1, 2, 3, 4, 5]
    # With work to do, idle again and again while nothing waits, until it has none.
    working = Stream(_Idle(work=3))
    for k in range(2):
        working.add(k)
        time.sleep(0.1)
    assert working.result() == [1, 1, 1, 1, 2]
    # 100 items at once to a consumer that takes 20 ms over each: they wait in the pipe,
    # and it is idle only where it has caught up, if ever.
    busy = Stream(_Idle(pause=0.02))
    for k in range(100):
        busy.add(k)
    idle_at = busy.result()
    assert len(idle_at) < 10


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
