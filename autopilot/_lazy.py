"""Lazy attributes of a package (PEP 562): a name is imported from its module when first used."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def lazy_attributes(package: str, table: Mapping[str, str], namespace: dict[str, Any]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` whose names live in the modules of ``table``.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    table : mapping of str to str
        Public name -> the module (relative to ``package``, e.g. ".control.cost") holding it; a
        value ending in ":module" makes the module itself the attribute (a subpackage or module).
    namespace : dict
        The package's ``globals()``: each name is cached there once imported.

    Returns
    -------
    tuple of two callables
        The module's ``__getattr__(name)`` and ``__dir__()``.
    """

    def __getattr__(name: str) -> Any:
        try:
            where = table[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        path, _, kind = where.partition(":")
        module = importlib.import_module(path, package)
        value = module if kind == "module" else getattr(module, name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
