"""Files written whole or not at all: a temporary file beside the target, moved into place when complete.

A file opened with :func:`atomic_open` is a temporary file in the target's folder (so that the
final ``os.replace`` is a rename within one file system, which POSIX and Windows make atomic);
on leaving the ``with`` block normally it is flushed, fsynced and renamed over the target, on
any exception (KeyboardInterrupt and other BaseExceptions included) it is removed and the
target is left as it was. A reader therefore sees the old file or the new one, never a partial
one, whatever happens during the write: an interrupt, a full disk, a crash of the writer.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["TEMPORARY_SUFFIX", "atomic_open"]

TEMPORARY_SUFFIX = ".partial"
"""Suffix of the temporary file (``.NAME.XXXXXXXX.partial`` beside the target) while it is written."""


def _mode_for(target: Path) -> int:
    """Permission bits of the new file: the old file's, else what ``open`` would give (0o666 less umask)."""
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **open_keywords: Any) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it is replaced only when the write is complete.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (created or replaced).
    mode : {"w", "wb"}, optional
        Text or binary. Default "w".
    **open_keywords
        Passed to ``open`` (``encoding``, ``newline``).

    Yields
    ------
    file object
        The temporary file, to write to.

    Raises
    ------
    ValueError
        If ``mode`` is not "w" or "wb".
    OSError
        If the folder is missing or not writable, or the write, fsync or rename fails (the
        target then is untouched and the temporary file removed).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    folder = target.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TEMPORARY_SUFFIX, dir=folder)
    try:
        with open(fd, mode, **open_keywords) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(target))
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _sync_folder(folder)


def _sync_folder(folder: Path) -> None:
    """fsync the folder so that the rename itself survives a crash (where the system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # not every file system (nor Windows) syncs a directory
        pass
    finally:
        os.close(fd)
