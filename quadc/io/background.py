"""Encode table files in a forked process while this one goes on (``quadc compile``).

Encoding a long table takes seconds (the CSV prints a million floats, the MCAP builds three
messages per sample), and so does checking it; they do not depend on each other. ``quadc
compile`` starts the encoding as soon as the table exists and checks it meanwhile; only if the
check passes are the bytes taken and written. A failed check cancels the encoding, so nothing
is written. Where ``fork`` is not available the encoders run when the bytes are asked for.
"""

from __future__ import annotations

import multiprocessing
import pickle
import signal
from collections.abc import Callable
from multiprocessing.connection import Connection


def _portable(err: Exception) -> Exception:
    """The exception itself if it survives pickling, else a RuntimeError naming it."""
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        return RuntimeError(f"{type(err).__name__}: {err}")
    return err


def _encode(send: Connection, encoders: dict[str, Callable[[], bytes]]) -> None:
    """The child: each encoder's bytes, or the exception it raised, in order."""
    # Ctrl-C reaches the whole process group: the parent stops this process itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Everything is encoded before anything is sent: a send blocks until the parent, still
    # checking the table, reads the pipe.
    results: list[tuple[str, bool, object]] = []
    for name, encode in encoders.items():
        try:
            results.append((name, True, encode()))
        except Exception as err:  # handed to the parent, which raises it
            results.append((name, False, _portable(err)))
            break
    for result in results:
        send.send(result)
    send.close()


class Encoding:
    """Files being encoded: ``encoders`` maps a name to a function returning its bytes."""

    def __init__(self, encoders: dict[str, Callable[[], bytes]]) -> None:
        self._encoders = encoders
        self._process = None
        if "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._receive, send = context.Pipe(duplex=False)
            self._process = context.Process(target=_encode, args=(send, encoders), daemon=True)
            self._process.start()
            send.close()

    def result(self) -> dict[str, bytes]:
        """The bytes of every file, in the encoders' order.

        Raises:
            whatever an encoder raised; RuntimeError if the child process died.
        """
        if self._process is None:
            return {name: encode() for name, encode in self._encoders.items()}
        out: dict[str, bytes] = {}
        try:
            while len(out) < len(self._encoders):
                try:
                    name, ok, value = self._receive.recv()
                except EOFError:
                    raise RuntimeError(
                        f"the encoding process ended without a result "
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
        """Stop the encoding; its bytes are not wanted."""
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
            self._process.join()
            self._receive.close()


__all__ = ["Encoding"]
