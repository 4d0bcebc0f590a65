"""numba's compilation of the compass's scalar formulas, on first use.

The formulas of one compass reading (the earth's field in body axes, Poisson's equations, the
sensors' errors, the levelling of each heading mode, the heading, the angle wrap) are plain Python
functions on floats, marked with :func:`formula`: Python calls them as they are, and numba compiles
them. :func:`jit` compiles a formula together with the formulas it calls (the environments' compiled
step inlines them so); :func:`gufunc` makes a numpy generalised ufunc of a loop body that calls
formulas (the compass's numpy API runs its batches through those). numba is imported when the first
ufunc is built, never by ``import compass``. Its machine code is cached (numba's ``cache=True``:
beside the source or in the user's cache directory; without a cache where neither can be written)
under a name carrying a digest of the compass's source files, so that an edit of any formula
compiles again. Sources: numba's documentation (``numba.njit``, ``numba.guvectorize``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import tempfile
import threading
import types
from collections.abc import Callable
from typing import Any

__all__ = ["formula", "gufunc", "jit"]

_MARK = "compass_formula"


def formula(func: Callable[..., Any]) -> Callable[..., Any]:
    """Mark ``func`` as a scalar formula: :func:`jit` compiles it wherever a compiled function calls it.

    Parameters
    ----------
    func : callable
        A plain Python function of numbers and tuples of numbers that numba's nopython mode can compile
        (``math`` functions, no numpy), calling other formulas by their global names.

    Returns
    -------
    callable
        ``func`` itself, marked.
    """
    setattr(func, _MARK, True)
    return func


def jit(func: Callable[..., Any], decorate: Callable[[Callable[..., Any]], Any]) -> Any:
    """``func`` compiled by ``decorate``, with every formula it calls compiled alike (recursively).

    Parameters
    ----------
    func : callable
        A plain Python function; the formulas it calls are found among its global names.
    decorate : callable
        A numba decorator (e.g. ``numba.njit(inline="always")``), applied to ``func`` and to each
        formula it calls.

    Returns
    -------
    numba dispatcher
        What ``decorate`` returns for a copy of ``func`` whose global names of formulas stand for
        their compiled versions.
    """
    return _jit(func, decorate, {})


def _jit(func, decorate, done: dict) -> Any:
    key = id(func)
    if key not in done:
        names = {}
        for name in func.__code__.co_names:
            value = func.__globals__.get(name)
            if getattr(value, _MARK, False) and value is not func:
                names[name] = _jit(value, decorate, done)
        done[key] = decorate(_with_globals(func, names) if names else func)
    return done[key]


def _with_globals(func: Callable[..., Any], names: dict[str, Any], suffix: str = "") -> Callable[..., Any]:
    """A copy of ``func`` whose global ``names`` stand for other objects (and whose name has ``suffix``)."""
    clone = types.FunctionType(func.__code__, {**func.__globals__, **names}, func.__name__ + suffix,
                               func.__defaults__, func.__closure__)
    clone.__qualname__ = func.__qualname__ + suffix
    clone.__doc__ = func.__doc__
    clone.__module__ = func.__module__
    return clone


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """A digest of the contents of the compass package's Python files (12 hex digits).

    numba checks a cached function against its own source file only; the compass's loops call
    formulas of other files, so their cache names carry this digest.
    """
    digest = hashlib.sha256()
    folder = os.path.dirname(os.path.abspath(__file__))
    for name in sorted(os.listdir(folder)):
        if name.endswith(".py"):
            with open(os.path.join(folder, name), "rb") as f:
                digest.update(name.encode() + b"\0" + hashlib.sha256(f.read()).digest())
    return digest.hexdigest()[:12]


class gufunc:
    """A numpy generalised ufunc of a loop body, built with ``numba.guvectorize`` on its first call.

    Parameters
    ----------
    signatures : list of str
        numba's type signatures of the body (e.g. ``["void(f8, f8, f8[:])"]``).
    layout : str
        The gufunc's layout (e.g. ``"(),()->()"``).

    Notes
    -----
    Use as a decorator on the loop body: a plain Python function writing its results into its last
    arguments and calling formulas (compiled with it, see :func:`jit`). The object calls like the
    ufunc, positional arguments only (broadcasting and shapes as numpy's gufuncs).
    """

    def __init__(self, signatures: list[str], layout: str) -> None:
        self.signatures = signatures
        self.layout = layout
        self.body: Callable[..., Any] | None = None
        self._ufunc: Any = None
        self._lock = threading.Lock()

    def __call__(self, *args: Any) -> Any:
        ufunc = self._ufunc
        if ufunc is None:
            if self.body is None:  # the decoration
                (self.body,) = args
                functools.update_wrapper(self, self.body)
                return self
            ufunc = self.build()
        return ufunc(*args)

    def build(self) -> Any:
        """Compile (or load from numba's cache) the ufunc now; returns it."""
        with self._lock:
            if self._ufunc is None:
                import numba  # here, not at import: compass stays light to import

                suffix = "_" + source_digest()
                body = _with_globals(self.body, _called_formulas(self.body, numba), suffix)
                # Processes that compile the same gufunc into one cache at once can leave a cache
                # that crashes the next process to load it (seen with numba 0.68 and two pytest-xdist
                # workers on a cold cache): they take turns.
                with _machine_lock("lubberline-compass-" + source_digest()):
                    try:
                        self._ufunc = numba.guvectorize(self.signatures, self.layout, cache=True)(body)
                    except RuntimeError as exc:  # no writable cache place (a read-only install and home)
                        if "cannot cache" not in str(exc):
                            raise
                        self._ufunc = numba.guvectorize(self.signatures, self.layout, cache=False)(body)
        return self._ufunc


@contextlib.contextmanager
def _machine_lock(name: str):
    """An advisory lock that the processes of this machine hold in turn (``fcntl.flock`` on a file in
    the temporary directory); where that cannot be had (no ``fcntl``, no writable temporary directory)
    the block runs without it."""
    try:
        import fcntl
    except ImportError:  # Windows
        yield
        return
    try:
        fd = os.open(os.path.join(tempfile.gettempdir(), name + ".lock"), os.O_RDONLY | os.O_CREAT, 0o644)
    except OSError:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _called_formulas(func: Callable[..., Any], numba: Any) -> dict[str, Any]:
    """The formulas ``func`` calls by global name, each compiled by numba.njit (with its own callees)."""
    done: dict = {}
    out = {}
    for name in func.__code__.co_names:
        value = func.__globals__.get(name)
        if getattr(value, _MARK, False):
            out[name] = _jit(value, numba.njit, done)
    return out
