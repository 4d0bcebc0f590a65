"""numba compilation of plant's scalar formulas, on first use.

plant's per-ship formulas of a step (the gear's end point in plant.gear, the wave increment and the
nonlinear accelerations in plant.seaway, the substep in plant.dynamics) are plain Python on floats
and arrays. :func:`inlined` compiles one of them together with every plant function it calls by a
global name (each compiled with the same decorator, e.g. numba's ``inline="always"``), so compiled
code elsewhere (the environments' step) can call them; :func:`cached_loop` compiles a loop over
ships for plant.step. numba is imported only here, inside the functions: ``import plant`` does not
load it.

Caching. numba checks a cached function against its own source file only; a loop that inlines
functions of other files is therefore cached under a name that carries a hash of all the source
files it inlines, so an edit of any of them compiles anew. Where numba finds no writable cache
place (numba's own search: ``NUMBA_CACHE_DIR``, beside the source, the user's cache directory),
the loop is compiled without a cache, with a :class:`RuntimeWarning`.
"""

from __future__ import annotations

import hashlib
import inspect
import types
import warnings
from collections.abc import Callable
from typing import Any

_OPTIONS = {"nogil": True, "error_model": "numpy"}
"""numba options of every compiled plant function (error_model numpy: a float division by zero gives
inf or nan, as numpy does, instead of a Python check)."""


def _callees(func: types.FunctionType) -> dict[str, types.FunctionType]:
    """The plant functions that ``func`` names among its globals (by global name)."""
    out = {}
    for name in func.__code__.co_names:
        value = func.__globals__.get(name)
        if (isinstance(value, types.FunctionType) and value is not func
                and (value.__module__ or "").split(".")[0] == "plant"):
            out[name] = value
    return out


def _tree(func: types.FunctionType, seen: dict | None = None) -> dict:
    """``func`` and every plant function it calls, directly or not: function -> its callees."""
    seen = {} if seen is None else seen
    if func not in seen:
        seen[func] = _callees(func)
        for callee in seen[func].values():
            _tree(callee, seen)
    return seen


def _clone(func: types.FunctionType, globals_: dict[str, Any], suffix: str = "") -> types.FunctionType:
    """``func``'s code with some globals bound to other objects (and its name extended by ``suffix``)."""
    clone = types.FunctionType(func.__code__, {**func.__globals__, **globals_}, func.__name__ + suffix,
                               func.__defaults__, func.__closure__)
    clone.__qualname__ = func.__qualname__ + suffix
    clone.__doc__ = func.__doc__
    clone.__module__ = func.__module__
    return clone


def inlined(func: Callable[..., Any], decorate: Callable[[Callable[..., Any]], Any],
            _memo: dict | None = None) -> Any:
    """``decorate(func)`` with every plant function ``func`` calls replaced by its ``decorate``-d self.

    Parameters
    ----------
    func : function
        A plant function written for numbers (a scalar formula).
    decorate : callable
        A numba decorator, e.g. ``numba.njit(inline="always")``; applied to ``func`` and to each plant
        function it calls by a global name, recursively.

    Returns
    -------
    numba dispatcher
        What ``decorate`` returns for ``func``.
    """
    memo = {} if _memo is None else _memo
    if func not in memo:
        bound = {name: inlined(callee, decorate, memo) for name, callee in _callees(func).items()}
        memo[func] = decorate(_clone(func, bound) if bound else func)
    return memo[func]


def sources_hash(func: Callable[..., Any]) -> str:
    """SHA-256 (hex, 16 digits) of the source files of ``func`` and of every plant function it calls.

    Parameters
    ----------
    func : function

    Returns
    -------
    str
    """
    digest = hashlib.sha256()
    for path in sorted({inspect.getfile(f) for f in _tree(func)}):
        with open(path, "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()[:16]


def cached_loop(func: Callable[..., Any]) -> Any:
    """``func`` compiled with numba (the plant functions it calls inlined), cached where numba can.

    Parameters
    ----------
    func : function
        A loop over ships.

    Returns
    -------
    numba dispatcher
    """
    import numba

    inline = numba.njit(inline="always", **_OPTIONS)
    bound = {name: inlined(callee, inline) for name, callee in _callees(func).items()}
    loop = _clone(func, bound, "_" + sources_hash(func))
    try:
        return numba.njit(cache=True, **_OPTIONS)(loop)
    except RuntimeError as error:  # numba: "cannot cache function ...: no locator available"
        warnings.warn(f"numba cannot cache plant's compiled {func.__name__} ({error}); every process "
                      "compiles it again. Set NUMBA_CACHE_DIR to a writable directory for a cache.",
                      RuntimeWarning, stacklevel=3)
        return numba.njit(**_OPTIONS)(loop)
