"""Work done in a forked process while this one goes on (``quadc compile``, the checker).

Encoding a long table takes seconds (the CSV prints a million floats, the MCAP builds three
messages per sample), and so does checking it; they do not depend on each other. ``quadc
compile`` starts the encoding as soon as the table exists and checks it meanwhile; only if the
check passes are the bytes taken and written. A failed check cancels the encoding, so nothing
is written. The checker runs some of its checks in the same way, on the other core
(:func:`quadc.check.report`). Where ``fork`` is not available the work is done when its results
are asked for.
"""

from __future__ import annotations

import multiprocessing
import pickle
import signal
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Generic, TypeVar


def _portable(err: Exception) -> Exception:
    """The exception itself if it survives pickling, else a RuntimeError naming it."""
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        return RuntimeError(f"{type(err).__name__}: {err}")
    return err


T = TypeVar("T")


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
                    raise RuntimeError(
                        f"the background process ended without a result "
                        f"(exit code {self._process.exitcode})"
                    ) from None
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


class Encoding(Background[bytes]):
    """Files being encoded: ``jobs`` maps a name to a function returning its bytes."""


__all__ = ["Background", "Encoding"]
