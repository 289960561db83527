"""Atomic, non-clobbering output (DESIGN §5).

Every file quadc writes goes to a temporary file in the target's folder first and is renamed
over the target only when complete, so a failed command leaves no partial file. An existing
target is never replaced unless the caller passes ``overwrite=True``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from quadc.exceptions import InputError, OutputExistsError


def refuse_existing(paths: Iterable[str | Path], overwrite: bool) -> None:
    """Raise :class:`OutputExistsError` for the first path that exists, unless ``overwrite``."""
    if overwrite:
        return
    for path in paths:
        if Path(path).exists():
            raise OutputExistsError(path)


@contextlib.contextmanager
def atomic_open(path: str | Path, *, overwrite: bool = False) -> Iterator[BinaryIO]:
    """Open a temporary binary file that replaces ``path`` when the block ends cleanly.

    Raises:
        OutputExistsError: ``path`` exists and ``overwrite`` is False.
        InputError: the folder does not exist or cannot be written.
    """
    target = Path(path)
    refuse_existing([target], overwrite)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{target}: folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as err:
        raise InputError(f"{target}: cannot write in {folder}: {err.strerror}") from err
    # mkstemp makes the file 0600; give it the mode an ordinary open() would (umask applied).
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        if not overwrite and target.exists():
            raise OutputExistsError(target)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_atomic(path: str | Path, data: bytes, *, overwrite: bool = False) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, overwrite=overwrite) as handle:
        handle.write(data)


__all__ = ["atomic_open", "refuse_existing", "write_atomic"]
