"""Work done in a forked process while this one goes on (``quadc compile``, the checker).

Encoding a long table takes seconds (the CSV prints a million floats, the MCAP builds three
messages per sample), and so does checking it; they do not depend on each other. ``quadc
compile`` starts encoding each file in a process of its own as soon as the samples exist (the
time law's process hands them over first: :meth:`Stream.head`), and checks the table
meanwhile; only if the check passes are the files put in place. A failed check cancels the
encoding, so nothing is written. The checker runs some of its checks in the same way, on
the other core (:func:`quadc.check.report`). Where ``fork`` is not available the work is done
when its results are asked for.
"""

from __future__ import annotations

import contextlib
import io
import mmap
import multiprocessing
import os
import pickle
import queue
import signal
import struct
import tempfile
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any, Generic, NoReturn, Protocol, TypeVar


def _portable(err: Exception) -> Exception:
    """The exception itself if it survives pickling, else a RuntimeError naming it."""
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        return RuntimeError(f"{type(err).__name__}: {err}")
    return err


T = TypeVar("T")


def _exit_code(process: Any) -> object:
    """The exit code of a child whose pipe has ended."""
    process.join(timeout=5.0)  # its pipe closes as it exits: its exit code comes a moment later
    return process.exitcode


def _ended_without_result(process: Any) -> str:
    """What to say of a child whose pipe ended before its result came."""
    return f"the background process ended without a result (exit code {_exit_code(process)})"


def _run(send: Connection, jobs: dict[str, Callable[[], object]]) -> None:
    """The child: each job's result, or the exception it raised, in order."""
    # Ctrl-C reaches the whole process group: the parent stops this process itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Everything is done before anything is sent: a send blocks until the parent, still
    # checking the table, reads the pipe.
    results: list[tuple[str, bool, object]] = []
    for name, job in jobs.items():
        try:
            results.append((name, True, job()))
        except Exception as err:  # handed to the parent, which raises it
            results.append((name, False, _portable(err)))
            break
    for result in results:
        send.send(result)
    send.close()


class Background(Generic[T]):
    """Work being done in a forked process: ``jobs`` maps a name to a function returning its
    result (which must pickle)."""

    def __init__(self, jobs: dict[str, Callable[[], T]]) -> None:
        self._jobs = jobs
        self._process = None
        if jobs and "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._receive, send = context.Pipe(duplex=False)
            self._process = context.Process(target=_run, args=(send, jobs), daemon=True)
            self._process.start()
            send.close()

    def result(self) -> dict[str, T]:
        """The result of every job, in the jobs' order.

        Raises:
            whatever a job raised; RuntimeError if the child process died.
        """
        if self._process is None:
            return {name: job() for name, job in self._jobs.items()}
        out: dict[str, T] = {}
        try:
            while len(out) < len(self._jobs):
                try:
                    name, ok, value = self._receive.recv()
                except EOFError:
                    raise RuntimeError(_ended_without_result(self._process)) from None
                if not ok:
                    raise value
                out[name] = value
        finally:
            self._receive.close()
            self._process.join()
        return out

    def cancel(self) -> None:
        """Stop the work; its results are not wanted."""
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
            self._process.join()
            self._receive.close()


class _Consumer(Protocol):
    def add(self, item: Any) -> None: ...

    def finish(self, hand_over: Callable[[Any], None] | None = None) -> Any: ...


class _ByItem(pickle.Pickler):
    """Pickles the items a :class:`Stream` sent by their number: the parent has them."""

    def __init__(
        self, file: io.BytesIO, numbers: dict[int, int], buffer_callback: Any = None
    ) -> None:
        super().__init__(file, pickle.HIGHEST_PROTOCOL, buffer_callback=buffer_callback)
        self._numbers = numbers

    def persistent_id(self, obj: Any) -> int | None:
        return self._numbers.get(id(obj))


class _ToItem(pickle.Unpickler):
    def __init__(self, file: io.BytesIO, items: list[Any], buffers: Any = None) -> None:
        super().__init__(file, buffers=buffers)
        self._items = items

    def persistent_load(self, pid: Any) -> Any:
        return self._items[pid]


#: Arrays in a :class:`Stream`'s result at least this large [bytes] travel as they lie in
#: memory, beside the pickle (protocol 5's out-of-band buffers), not copied into it.
_OUT_OF_BAND_BYTES = 1 << 16
_HEADER = struct.Struct("<QQ")  # the pickle's length, the number of buffers
_SIZE = struct.Struct("<Q")


def _frame(value: Any, numbers: dict[int, int]) -> list[memoryview | bytes]:
    """A Stream's result as the parts of one frame, to be written one after another: a
    header, the pickle (the items by their number, small arrays in it) and each large
    array's bytes, the arrays themselves rather than copies."""
    buffers: list[memoryview] = []

    def out_of_band(buffer: pickle.PickleBuffer) -> bool:
        raw = buffer.raw()
        if raw.nbytes < _OUT_OF_BAND_BYTES:
            return True  # in the pickle
        buffers.append(raw)
        return False

    data = io.BytesIO()
    _ByItem(data, numbers, out_of_band).dump(value)
    return [
        _HEADER.pack(data.tell(), len(buffers)),
        b"".join(_SIZE.pack(b.nbytes) for b in buffers),
        data.getbuffer(),
        *buffers,
    ]


def _unframe(frame: memoryview) -> tuple[bytes, list[bytearray]]:
    """A frame's pickle and its large arrays' bytes (:func:`_frame`), each copied out of it:
    the frame (a mapping of the spill file) is let go at once, and each array has memory of
    its own, freed when that array is (the checks' quantities soon, the table's later)."""
    length, count = _HEADER.unpack_from(frame)
    at = _HEADER.size
    sizes = [_SIZE.unpack_from(frame, at + k * _SIZE.size)[0] for k in range(count)]
    at += count * _SIZE.size
    data = bytes(frame[at : at + length])
    at += length
    buffers = []
    for size in sizes:
        buffers.append(bytearray(frame[at : at + size]))
        at += size
    return data, buffers


def _stream(
    receive: Connection,
    send: Connection,
    consumer: _Consumer,
    spill: str | None,
    parent_ends: tuple[Connection, Connection],
    head: bool,
) -> None:
    """The child of a :class:`Stream`: each item to the consumer; with ``head``, what the
    consumer hands over before it finishes, through the pipe; then its result, through the
    file ``spill`` where it can be written (a large result moves faster through memory than
    through the pipe), else through the pipe."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for end in parent_ends:  # the parent's ends, inherited: else a pipe never ends here
        end.close()
    items: list[Any] = []
    handed = False

    def hand_over(value: Any) -> None:
        nonlocal handed
        if handed:
            raise RuntimeError("a Stream's consumer hands over one head only")
        numbers = {id(item): k for k, item in enumerate(items)}
        send.send_bytes(b"".join(_frame((True, value), numbers)))
        handed = True
        items.append(value)  # the result stands for it by its number, as for the items

    try:
        warm = getattr(consumer, "warm", None)
        if warm is not None:  # before the first item comes; if it fails, the items will
            with contextlib.suppress(Exception):
                warm()
        idle = getattr(consumer, "idle", None)
        while True:
            message = pickle.loads(receive.recv_bytes())
            if isinstance(message, _End):
                break
            items.append(message)
            consumer.add(message)
            while idle is not None and not receive.poll() and idle():
                pass
        ok, value = True, consumer.finish(hand_over) if head else consumer.finish()
        if head and not handed:
            hand_over(None)
    except EOFError:  # the parent went away
        return
    except Exception as err:  # handed to the parent, which raises it
        ok, value = False, _portable(err)
        if head and not handed:  # the parent waits for the head: the error comes as it
            with contextlib.suppress(OSError):
                send.send_bytes(b"".join(_frame((False, value), {})))
            send.close()
            return
    numbers = {id(item): k for k, item in enumerate(items)}
    try:
        parts = _frame((ok, value), numbers)
    except Exception as err:
        parts = _frame((False, _portable(err)), {})
    spilled = False
    if spill is not None:
        try:
            with open(spill, "wb") as file:
                for part in parts:
                    file.write(part)
            spilled = True
        except OSError:  # no room there: through the pipe
            pass
    send.send(spilled)
    if not spilled:
        send.send_bytes(b"".join(parts))
    send.close()


#: Where a :class:`Stream`'s child leaves its result for the parent, if it exists: memory.
_MEMORY_DIR = "/dev/shm"


class _End:
    """What tells a :class:`Stream`'s child that no more items come."""


class Stream:
    """Work fed item by item to a forked process while this one goes on making the items
    (``quadc compile`` times and samples the planner's pieces as it settles them).

    ``consumer.add(item)`` runs in the child for each item :meth:`add` sends (items must
    pickle; each is pickled when it is added, so later changes to it are not seen), and
    ``consumer.idle()``, if it has one, after an item while no other is waiting and for as
    long as it returns True (it has done some work); then
    :meth:`result` is ``consumer.finish()``'s. In the result the items stand for themselves:
    the parent's own objects, not copies. Where ``fork`` is not available, or with
    ``fork=False``, the consumer runs here, at each :meth:`add`.

    With ``head``, ``consumer.finish(hand_over)`` may hand a first part of its result over
    before it is done, by calling ``hand_over(value)`` once: :meth:`head` gives it as soon as
    it comes (``quadc compile`` takes the samples so, to start encoding them while the time
    law's process works out the rest). In the result that value stands for itself, as the
    items do: it is not sent twice.

    :meth:`cancel` stops the work if it is not wanted.
    """

    def __init__(
        self,
        consumer: _Consumer,
        *,
        fork: bool = True,
        head: bool = False,
    ) -> None:
        self._consumer = consumer
        self._head = head
        self._value: Any = None
        self._late_error: Exception | None = None
        #: Where the stream is: "open" (items go in), "head" (its head taken), "result"
        #: (its result taken).
        self._state = "open"
        self._items: list[Any] = []
        self._process = None
        self._spill: str | None = None
        self._failure: BaseException | None = None
        if not (fork and "fork" in multiprocessing.get_all_start_methods()):
            return
        context = multiprocessing.get_context("fork")
        child_receive, self._send = context.Pipe(duplex=False)
        self._receive, child_send = context.Pipe(duplex=False)
        try:
            if os.path.isdir(_MEMORY_DIR):
                descriptor, self._spill = tempfile.mkstemp(prefix="quadc-", dir=_MEMORY_DIR)
                os.close(descriptor)
            self._process = context.Process(
                target=_stream,
                args=(
                    child_receive,
                    child_send,
                    consumer,
                    self._spill,
                    (self._send, self._receive),
                    head,
                ),
                daemon=True,
            )
            self._process.start()
        except BaseException:
            self._process = None
            for end in (self._send, self._receive):
                end.close()
            self._remove_spill()
            raise
        finally:
            child_receive.close()
            child_send.close()
        # Items go through the pipe from a thread of their own: the child takes a while
        # over some of them, and the pipe's buffer holds a few, so a send from here would
        # wait for it.
        self._queue: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._sender = threading.Thread(target=self._feed, daemon=True)
        self._sender.start()

    def _feed(self) -> None:
        try:
            while (data := self._queue.get()) is not None:
                self._send.send_bytes(data)
        except BaseException as err:  # raised by result(); cancel() closes the pipe
            self._failure = err

    def add(self, item: Any) -> None:
        """Hand one item to the consumer."""
        if self._process is None:
            self._consumer.add(item)
            return
        self._items.append(item)
        self._queue.put(pickle.dumps(item, pickle.HIGHEST_PROTOCOL))

    def _no_more_items(self) -> None:
        """Tell the child that every item is in, once the sender has sent them."""
        self._queue.put(pickle.dumps(_End()))
        self._queue.put(None)
        self._sender.join()
        # Where an item could not be sent, the child has most likely failed on an earlier
        # one and gone: its error, if it sent it, is the one to raise.
        self._send.close()

    def _lost(self) -> NoReturn:
        """Raise what the child's pipe ending before what was asked came means."""
        if self._failure is not None:
            raise self._not_handed() from self._failure
        raise RuntimeError(_ended_without_result(self._process)) from None

    def head(self) -> Any:
        """What the consumer handed over before its result (``head``), once every item is in;
        None if it handed nothing over.

        Raises:
            whatever the consumer raised before; RuntimeError as :meth:`result`.
        """
        if not self._head:
            raise RuntimeError("this Stream has no head")
        if self._state != "open":
            raise RuntimeError("this Stream's head was taken already")
        self._state = "head"
        if self._process is None:
            kept: list[Any] = []
            try:
                self._value = self._consumer.finish(kept.append)
            except Exception as err:
                if not kept:
                    raise
                self._late_error = err  # after the head: result() raises it, as in a child
            return kept[0] if kept else None
        try:
            self._no_more_items()
            try:
                data, buffers = _unframe(memoryview(self._receive.recv_bytes()))
            except EOFError:
                self._lost()
            ok, value = _ToItem(io.BytesIO(data), self._items, buffers).load()
            if not ok:
                raise value
        except BaseException:
            self.cancel()
            raise
        self._items.append(value)  # as the child did: the result stands for it so
        return value

    def result(self) -> Any:
        """The consumer's result, once it has every item (with ``head``, after the head,
        which is taken here if it was not).

        Raises:
            whatever the consumer raised; RuntimeError if the child process died or an
            item could not be sent.
        """
        if self._head and self._state == "open":
            self.head()
        if self._state not in ("open", "head"):
            raise RuntimeError("this Stream's result was taken already")
        handed = self._state == "head"
        self._state = "result"
        if self._process is None:
            if not handed:
                self._value = self._consumer.finish()
            if self._late_error is not None:
                raise self._late_error
            return self._value
        try:
            if not handed:
                self._no_more_items()
            try:
                spilled = self._receive.recv()
                if spilled:
                    assert self._spill is not None
                    # Mapped, and each part copied once from the file's pages to where it
                    # stays: no unpickling of 60 MB of array bytes into a copy of a copy.
                    with (
                        open(self._spill, "rb") as file,
                        mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as mapped,
                    ):
                        data, buffers = _unframe(memoryview(mapped))
                else:
                    data, buffers = _unframe(memoryview(self._receive.recv_bytes()))
            except EOFError:
                self._lost()
        except BaseException:
            self.cancel()  # Ctrl-C or an error here: the child's work is not wanted
            raise
        self._remove_spill()
        try:
            ok, value = _ToItem(io.BytesIO(data), self._items, buffers).load()
        finally:
            self._end()
        if not ok:
            self.cancel()
            raise value
        if self._failure is not None:  # not seen: a child finishes only with every item
            self.cancel()
            raise self._not_handed() from self._failure
        return value

    def _not_handed(self) -> RuntimeError:
        return RuntimeError(
            f"an item could not be handed to the background process: {self._failure}"
        )

    def _end(self) -> None:
        """The child has sent all it had: let it go."""
        self._receive.close()
        assert self._process is not None
        self._process.join()

    def cancel(self) -> None:
        """Stop the work; its result is not wanted. Nothing of it is left running."""
        if self._process is not None:
            if self._process.is_alive():
                self._process.terminate()
            self._process.join()
            self._queue.put(None)  # the sender stops; a send to the ended child fails
            self._sender.join()
            self._receive.close()
            self._send.close()
        self._remove_spill()

    def _remove_spill(self) -> None:
        if self._spill is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self._spill)
            self._spill = None


class Encoding(Background[Any]):
    """Files being encoded: ``jobs`` maps a name to a function returning its bytes (or, having
    written them, what it says of them)."""


__all__ = ["Background", "Encoding", "Stream"]
