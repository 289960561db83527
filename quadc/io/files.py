"""Atomic, non-clobbering output (DESIGN §5).

Every file quadc writes goes to a temporary file in the target's folder first and is renamed
over the target only when complete, so a failed command leaves no partial file. An existing
target is never replaced unless the caller passes ``overwrite=True``.

:func:`atomic_open` writes one file from this process. :class:`Staging` is for files that
other processes write (``quadc compile`` encodes its CSV and MCAP in processes of their own
while it checks the table): each target's temporary file is made here, beforehand, so that
this process knows every name and can remove them whatever becomes of the writers; a writer
fills its file (:func:`fill`), and only :meth:`Staging.commit` puts them in place.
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
    folder = _folder(target)
    if not folder.is_dir():
        raise InputError(f"{target}: folder {folder} does not exist")
    fd, tmp = _temporary(target)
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


def _folder(target: Path) -> Path:
    return target.parent if str(target.parent) else Path(".")


def _temporary(target: Path) -> tuple[int, str]:
    """A new empty file beside ``target`` (its descriptor and path), with the mode an
    ordinary open() would give it.

    Raises:
        InputError: the folder cannot be written.
    """
    folder = _folder(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as err:
        raise InputError(f"{target}: cannot write in {folder}: {err.strerror}") from err
    # mkstemp makes the file 0600; give it the mode an ordinary open() would (umask applied).
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    return fd, tmp


class Staging:
    """Files that other processes write, put in place together only when all are complete.

    As a context manager: on entering, each target's folder is made if it is missing and an
    empty temporary file is made beside each target (:attr:`temporary`), to be filled with
    :func:`fill` by whoever makes its contents; :meth:`commit` renames each over its target.
    Leaving the block without committing (an error, a failed check, Ctrl-C) removes the
    temporary files and the folders made for them: nothing is written.

    Raises (on entering):
        OutputExistsError: a target exists and ``overwrite`` is False.
        InputError: a folder cannot be made or written.
    """

    def __init__(self, targets: Iterable[str | Path], *, overwrite: bool = False) -> None:
        self.targets = [Path(p) for p in targets]
        self.temporary: dict[Path, Path] = {}
        self._overwrite = overwrite
        self._made: list[Path] = []  # the folders made, each before those inside it
        self._committed = False

    def __enter__(self) -> Staging:
        refuse_existing(self.targets, self._overwrite)
        try:
            for target in self.targets:
                self._make_folder(target)
                fd, tmp = _temporary(target)
                os.close(fd)
                self.temporary[target] = Path(tmp)
        except BaseException:
            self._discard()
            raise
        return self

    def _make_folder(self, target: Path) -> None:
        folder = _folder(target)
        missing = [f for f in (folder, *folder.parents) if not f.exists()][::-1]
        try:
            for f in missing:
                try:
                    f.mkdir()
                except FileExistsError:
                    if not f.is_dir():
                        raise
                    continue  # made meanwhile by another process: it is not ours to remove
                self._made.append(f)
        except OSError as err:
            raise InputError(f"{target}: cannot make folder {f}: {err.strerror}") from err

    def commit(self) -> None:
        """Put every filled file in place.

        Raises:
            OutputExistsError: a target has appeared meanwhile and ``overwrite`` is False.
        """
        refuse_existing(self.targets, self._overwrite)
        for target, tmp in self.temporary.items():
            os.replace(tmp, target)
        self._committed = True

    def _discard(self) -> None:
        for tmp in self.temporary.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        for folder in reversed(self._made):
            with contextlib.suppress(OSError):  # something else is in it now: it stays
                folder.rmdir()

    def __exit__(self, *exc: object) -> None:
        if not self._committed:
            self._discard()


def fill(path: str | Path, data: bytes) -> int:
    """Write ``data`` into the temporary file ``path`` of a :class:`Staging`, to the disk;
    returns its length."""
    with open(path, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())
    return len(data)


def write_atomic(path: str | Path, data: bytes, *, overwrite: bool = False) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, overwrite=overwrite) as handle:
        handle.write(data)


__all__ = ["Staging", "atomic_open", "fill", "refuse_existing", "write_atomic"]
