"""Where numba keeps the environments' compiled step: the cache directory, chosen before compiling.

envs/kernel.py compiles its functions (and compass/'s rotation and Poisson formulas) with numba and
asks numba to cache the machine code (``cache=True``), so that a later process loads it in a
fraction of a second instead of compiling for one to two minutes (benchmarks/compile_time.py).
Left to itself numba looks for a writable place with its cache locators, in the order its
documentation gives: ``NUMBA_CACHE_DIR`` if set, the ``__pycache__`` beside the source file, the
user's cache directory (``~/.cache/numba``, or ``$XDG_CACHE_HOME``); it raises ``RuntimeError:
cannot cache function ...: no locator available`` at decoration (so at ``import envs``) when none
is writable: a package installed read-only in a container or a CI sandbox whose home directory is
read-only.

What a cached function depends on. numba checks a cached function against its own source file
only (numba's documentation, "Notes on caching": a change in another file that the function
calls is not seen), but the kernel inlines functions of plant/, compass/ and other envs/ modules
(the wave gains, the rotations, the random streams): after an edit of one of those (a developer's
editable install) numba would load the old machine code without a word. So the functions decorated
here are cached in a directory named for numba's version and a hash of every Python file of the
packages plant, compass and envs (:func:`source_hash`): after a change anywhere in them the
directory is a new one, and the step is compiled again.

:func:`njit` is the decorator factory the kernel uses. The first time it decorates a function it
chooses that directory, once per process, in numba's order: under ``NUMBA_CACHE_DIR`` if set, in the
``__pycache__`` of this package, in the user's cache directory; the first that can be written (made,
and a file written in it, as numba's locators check) is used. If none can, the functions are cached
in a directory of this user's under the system's temporary directory (``tempfile.gettempdir()``, so
``TMPDIR`` chooses it; it is kept between processes, so the next process loads instead of
compiling); if that cannot be written either, they are compiled without a cache (each process
compiles again). Either fallback emits ONE :class:`CompilationCacheWarning` per process, naming the
place chosen and the environment variable that would give a lasting cache (``NUMBA_CACHE_DIR``).
Each function is decorated with numba's public ``numba.njit(cache=True)`` while ``numba.config.CACHE_DIR``
(the setting ``NUMBA_CACHE_DIR`` gives, which numba's first locator reads when the function is
decorated) names the chosen directory, and the setting is restored at once, so that other
libraries' numba functions keep numba's own choice. :func:`cache_status` says what was decided for
each source file.

The fallback directory is used only if it is this user's and writable by nobody else (a directory
that someone else could write could hold machine code that this process would load); otherwise a
fresh private directory is made (``tempfile.mkdtemp()``) for this process.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import stat
import sys
import tempfile
import types
import warnings
from collections.abc import Callable
from typing import Any

import numba

__all__ = ["CompilationCacheWarning", "cache_status", "njit"]


class CompilationCacheWarning(UserWarning):
    """numba's cache could not be written where numba keeps it: a fallback (or no cache) is used."""


# source file -> the cache directory its functions were decorated with, or "none" (no cache).
_decisions: dict[str, str] = {}
_chosen: str | None = None  # the cache directory of this process, or "none"; None: not chosen yet


def _private_dir(path: str) -> bool:
    """True when ``path`` is a real directory (no symlink) owned by this user and writable only by it."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode) or st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return False
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return False
    return os.access(path, os.W_OK | os.X_OK)


def _make_fallback_dir() -> str | None:
    """A private, writable directory under the system's temporary directory, or None if there is none."""
    try:
        base = tempfile.gettempdir()  # raises FileNotFoundError when no candidate is usable
        user = os.getuid() if hasattr(os, "getuid") else os.getlogin()
        shared = os.path.join(base, f"lubberline-numba-cache-{user}")
        try:
            os.mkdir(shared, 0o700)
        except FileExistsError:
            pass
        if _private_dir(shared):
            tempfile.TemporaryFile(dir=shared).close()  # writable, as numba's locators check
            return shared
        return tempfile.mkdtemp(prefix="lubberline-numba-cache-")
    except OSError:
        return None


def _writable(path: str) -> bool:
    """Whether ``path`` can be made and written in: numba's own check of a cache directory."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _user_cache_dir() -> str:
    """The user's cache directory, where numba's user-wide locator puts its ``numba`` folder."""
    if sys.platform == "win32":
        return os.environ.get("LOCALAPPDATA") or os.path.expanduser("~")
    if sys.platform == "darwin":
        return os.path.expanduser("~/Library/Caches")
    return os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache")


def _cache_key() -> str:
    """The name of the cache directory: numba's version and :func:`source_hash` (16 hex digits).

    Returns
    -------
    str
        ``numba-<version>-<hash>``; it changes with numba and with any Python file of plant, compass
        and envs.
    """
    return f"numba-{numba.__version__}-{source_hash().hex()[:16]}"


def _choose() -> str:
    """The cache directory of this process (chosen once, warned once), or "none"."""
    global _chosen
    if _chosen is not None:
        return _chosen
    key = _cache_key()
    candidates = []
    if numba.config.CACHE_DIR:  # NUMBA_CACHE_DIR, the user's choice
        candidates.append(os.path.join(numba.config.CACHE_DIR, "lubberline", key))
    candidates += [os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__", key),
                   os.path.join(_user_cache_dir(), "numba", "lubberline", key)]
    for path in candidates:
        if _writable(path):
            _chosen = path
            return path
    fallback = _make_fallback_dir()
    _chosen = "none" if fallback is None or not _writable(os.path.join(fallback, key)) else \
        os.path.join(fallback, key)
    where = ("no cache: every process compiles the environments' step again (about 15 s)"
             if _chosen == "none" else f"a cache in the temporary directory {_chosen}")
    warnings.warn(
        f"numba cannot cache the compiled environments in {candidates[-2]} nor in the user's cache "
        f"directory {candidates[-1]} (read-only); using {where}. Set NUMBA_CACHE_DIR to a writable "
        "directory for a lasting cache.", CompilationCacheWarning, stacklevel=4)
    return _chosen


def njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """A ``numba.njit`` decorator with ``options`` that caches where it can (see the module docstring).

    Parameters
    ----------
    **options
        numba.njit's options (``nogil``, ``error_model``, ``inline``, ``parallel``, ...); not
        ``cache``, which this factory decides.

    Returns
    -------
    callable
        A decorator: ``decorator(func)`` returns numba's dispatcher for ``func``.

    Raises
    ------
    TypeError
        If ``options`` holds ``cache``.
    """
    if "cache" in options:
        raise TypeError(f"njit decides cache itself; do not pass cache={options['cache']!r}")

    def decorate(func: Callable[..., Any]) -> Any:
        source = inspect.getfile(func)
        directory = _choose()
        _decisions.setdefault(source, directory)
        if directory == "none":
            return numba.njit(cache=False, **options)(func)
        # numba's first locator reads CACHE_DIR when the function is decorated (its path is kept):
        # pointed at the chosen directory only meanwhile, so other numba functions keep numba's choice.
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = directory
        try:
            return numba.njit(cache=True, **options)(func)
        finally:
            numba.config.CACHE_DIR = saved

    return decorate


_PACKAGES = ("plant", "compass", "envs")
"""The packages whose source the compiled functions may inline."""


@functools.lru_cache(maxsize=1)
def source_hash() -> bytes:
    """SHA-256 of the contents of every Python file of the packages in _PACKAGES (once per process).

    Returns
    -------
    bytes
        The digest; it changes when any of those files changes.
    """
    return tree_hash(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def tree_hash(root: str) -> bytes:
    """SHA-256 of the names and contents of the Python files of the packages in _PACKAGES under ``root``.

    Parameters
    ----------
    root : str
        The directory holding the packages.

    Returns
    -------
    bytes
        The digest.
    """
    digest = hashlib.sha256()
    for package in _PACKAGES:
        for folder, dirs, files in sorted(os.walk(os.path.join(root, package))):
            dirs.sort()
            for name in sorted(files):
                if name.endswith(".py"):
                    path = os.path.join(folder, name)
                    digest.update(os.path.relpath(path, root).encode())
                    with open(path, "rb") as f:
                        digest.update(hashlib.sha256(f.read()).digest())
    return digest.digest()


def with_globals(func: Callable[..., Any], **names: Any) -> Callable[..., Any]:
    """``func`` with some of the global names its code reads bound to other objects.

    numba compiles a function's calls of the functions it finds among its globals; a formula
    written for numpy and numbers alike that calls another such formula is compiled from its own
    source by binding that name to the other formula's compiled dispatcher.

    Parameters
    ----------
    func : callable
        A plain Python function.
    **names
        Global name -> the object it stands for in the copy.

    Returns
    -------
    callable
        A new function with ``func``'s code, name, defaults and documentation.
    """
    clone = types.FunctionType(func.__code__, {**func.__globals__, **names}, func.__name__, func.__defaults__,
                               func.__closure__)
    clone.__qualname__ = func.__qualname__
    clone.__doc__ = func.__doc__
    clone.__module__ = func.__module__
    return clone


def renamed(func: Callable[..., Any], suffix: str) -> Callable[..., Any]:
    """``func`` under another name: numba caches a compiled function by its qualified name, so a
    second build of one function (the parallel build of a driver) needs a name of its own.

    Parameters
    ----------
    func : callable
        A plain Python function.
    suffix : str
        Appended to its name and qualified name.

    Returns
    -------
    callable
        A new function with ``func``'s code, globals, defaults and documentation.
    """
    clone = types.FunctionType(func.__code__, func.__globals__, func.__name__ + suffix, func.__defaults__,
                               func.__closure__)
    clone.__qualname__ = func.__qualname__ + suffix
    clone.__doc__ = func.__doc__
    return clone


def cache_status() -> dict[str, str]:
    """What was decided for each source file compiled so far.

    Returns
    -------
    dict
        Source file path -> the cache directory its functions were compiled for (under
        ``NUMBA_CACHE_DIR``, this package's ``__pycache__``, the user's cache directory or the
        temporary fallback), or ``"none"`` (compiled without a cache).
    """
    return dict(_decisions)
