"""The autopilot's output files: checked before the work, written whole or not at all.

Every file the autopilot writes (NMEA logs, study tables, figures, and through plant the ship
files) goes through :func:`plant.atomic.atomic_open`: a temporary file beside the target,
flushed, fsynced and moved into place with ``os.replace`` only when complete, removed on any
error or interrupt, so the old file stays whole. :func:`check_outputs` refuses, before any
work, an output that is the same file as an input (the same path, or the same inode through a
link), two outputs that are one file, a folder that does not exist or cannot be written, and a
target that is a folder.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from plant.atomic import TEMPORARY_SUFFIX, atomic_open

__all__ = ["STDOUT", "TEMPORARY_SUFFIX", "atomic_open", "check_outputs", "same_file"]

STDOUT = "-"
"""The name that means standard output (or standard input, for an input) on the command line."""


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """True when ``a`` and ``b`` name one file: the same resolved path, or the same inode (a hard link)."""
    pa, pb = Path(a), Path(b)
    if pa.resolve() == pb.resolve():
        return True
    try:
        return os.path.samefile(pa, pb)
    except OSError:  # one of them does not exist (yet): only the paths could tell
        return False


def check_outputs(outputs: Mapping[str, str | os.PathLike[str] | None],
                  inputs: Mapping[str, str | os.PathLike[str] | None] | None = None) -> None:
    """Refuse outputs that cannot be written or would destroy an input, before any work.

    Parameters
    ----------
    outputs : mapping of str to path or None
        What names each output (an option such as ``--nmea``) to its path; None (not asked for)
        and :data:`STDOUT` are skipped.
    inputs : mapping of str to path or None, optional
        What names each input file to its path; None and :data:`STDOUT` are skipped, as are
        names that are not files (a preset's name).

    Raises
    ------
    ValueError
        Naming the output and why: the same file as an input or as another output, a folder,
        a folder that does not exist, is not a folder, or is not writable.
    """
    files = {k: v for k, v in (inputs or {}).items()
             if v is not None and str(v) != STDOUT and Path(v).exists()}
    seen: dict[str, str | os.PathLike[str]] = {}
    for name, path in outputs.items():
        if path is None or str(path) == STDOUT:
            continue
        target = Path(path)
        for other, source in files.items():
            if same_file(target, source):
                raise ValueError(f"{name} {str(path)!r} is the same file as {other} {str(source)!r}: "
                                 "refusing to overwrite an input; give another file name")
        for other, earlier in seen.items():
            if same_file(target, earlier):
                raise ValueError(f"{name} {str(path)!r} and {other} {str(earlier)!r} are the same file: give "
                                 "each output its own file name")
        seen[name] = path
        if target.is_dir():
            raise ValueError(f"{name} {str(path)!r} is a folder: give a file name")
        folder = target.parent
        if not folder.exists():
            raise ValueError(f"{name} {str(path)!r}: the folder {str(folder)!r} does not exist")
        if not folder.is_dir():
            raise ValueError(f"{name} {str(path)!r}: {str(folder)!r} is not a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise ValueError(f"{name} {str(path)!r}: the folder {str(folder)!r} is not writable")
