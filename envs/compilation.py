"""Where numba keeps the environments' compiled step: the cache decision, made before compiling.

envs/kernel.py compiles its functions (and compass/'s rotation and Poisson formulas) with numba and
asks numba to cache the machine code (``cache=True``), so that a later process loads it in a
fraction of a second instead of compiling for some 15 s. numba looks for a writable place with its
own locators, in order: ``NUMBA_CACHE_DIR`` (``numba.config.CACHE_DIR``) if set, the ``__pycache__``
beside the source file, the user's cache directory (``~/.cache/numba``, or ``$XDG_CACHE_HOME``), and
raises ``RuntimeError: cannot cache function ...: no locator available`` at decoration (so at
``import envs``) when none is writable: a package installed read-only in a container or a CI
sandbox whose home directory is read-only.

:func:`njit` is the decorator factory the kernel uses. Before each function is decorated it asks
numba's own locators (by building the function's cache object, which runs their search without
compiling anything) whether the function can be cached where numba would put it; if so, the
function is decorated with ``cache=True`` and numba does everything as usual. If not, the function
is cached in a directory of this user's under the system's temporary directory
(``tempfile.gettempdir()``, so ``TMPDIR`` chooses it; it is kept between processes, so the next
process loads instead of compiling); if that cannot be written either, the function is compiled
without a cache (each process compiles again). Either fallback emits ONE
:class:`CompilationCacheWarning` per process, naming the place chosen and the environment
variable that would give a lasting cache (``NUMBA_CACHE_DIR``). :func:`cache_status` says what was
decided for each source file.

What a cached function depends on. numba checks a cached function against a hash of its own source
file only, but the kernel inlines functions of plant/, compass/ and other envs/ modules (the wave
gains, the rotations, the random streams): after an edit of one of those (a developer's editable
install) numba would load the old machine code without a word. So every function decorated here is
cached under the hash of its own file AND of every Python file of the packages plant, compass and
envs (:func:`source_hash`): a change anywhere in them compiles again.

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
import tempfile
import types
import warnings
from collections.abc import Callable
from typing import Any

import numba
from numba.core.caching import FunctionCache

__all__ = ["CompilationCacheWarning", "cache_status", "njit"]


class CompilationCacheWarning(UserWarning):
    """numba's cache could not be written where numba keeps it: a fallback (or no cache) is used."""


# source file -> "numba" (numba's own locators), a fallback directory, or "none" (no cache).
_decisions: dict[str, str] = {}
_fallback_dir: str | None = None
_fallback_tried = False
_warned = False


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


def _numba_can_cache(func: Callable[..., Any]) -> bool:
    """Whether numba's own locators find a writable cache place for ``func`` (nothing is compiled)."""
    try:
        FunctionCache(func)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return False
    return True


def _decide(func: Callable[..., Any]) -> str:
    """The cache decision for the source file of ``func`` (made once per file, warned once per process)."""
    global _fallback_dir, _fallback_tried, _warned
    source = inspect.getfile(func)
    if source in _decisions:
        return _decisions[source]
    if _numba_can_cache(func):
        decision = "numba"
    else:
        if not _fallback_tried:
            _fallback_tried = True
            _fallback_dir = _make_fallback_dir()
        decision = "none" if _fallback_dir is None else _fallback_dir
        if not _warned:
            _warned = True
            where = ("no cache: every process compiles the environments' step again (about 15 s)"
                     if decision == "none" else f"a cache in the temporary directory {decision}")
            warnings.warn(
                f"numba cannot cache the compiled environments beside {os.path.dirname(source)} nor in the "
                f"user's cache directory (both read-only); using {where}. Set NUMBA_CACHE_DIR to a writable "
                "directory for a lasting cache.", CompilationCacheWarning, stacklevel=4)
    _decisions[source] = decision
    return decision


def njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """A ``numba.njit`` decorator with ``options`` that caches where it can (see the module docstring).

    Parameters
    ----------
    **options
        numba.njit's options (``nogil``, ``error_model``, ``inline``, ``parallel``, ...); not
        ``cache``, which this factory decides per function.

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
        decision = _decide(func)
        if decision == "numba":
            return _stamp_with_sources(numba.njit(cache=True, **options)(func))
        if decision == "none":
            return numba.njit(cache=False, **options)(func)
        # numba's first locator is NUMBA_CACHE_DIR's; pointed at the fallback only while this
        # function's cache is set up (the locator keeps its path), so other libraries' numba
        # functions keep numba's own choice.
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = decision
        try:
            return _stamp_with_sources(numba.njit(cache=True, **options)(func))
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


def _stamp_with_sources(dispatcher: Any) -> Any:
    """Make ``dispatcher``'s cache index check :func:`source_hash` besides its own file's hash."""
    cache_file = dispatcher._cache._cache_file  # numba's IndexDataCacheFile (numba >= 0.59)
    cache_file._source_stamp = (cache_file._source_stamp, source_hash())
    return dispatcher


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
        Source file path -> ``"numba"`` (numba's own cache place), the fallback directory's path,
        or ``"none"`` (compiled without a cache).
    """
    return dict(_decisions)
