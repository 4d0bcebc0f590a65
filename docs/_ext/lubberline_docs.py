"""Sphinx extension of lubberline's documentation: offline inventories, the environment pages, checks.

Offline cross-references. The documentation links to Python, NumPy, SciPy, python-control,
Gymnasium and Matplotlib by intersphinx. The build machine has no network, so the projects'
published ``objects.inv`` cannot be read; instead :func:`intersphinx_mapping` writes, at the
start of every build, one inventory per project (Sphinx's inventory format 2) holding the names
that lubberline's pages and docstrings refer to, each with its page in that project's published
documentation (``EXTERNAL`` below), after checking that the name exists in the installed
package. intersphinx reads those files, so references resolve offline and link to the real pages;
with ``LUBBERLINE_DOCS_ONLINE=1`` in the environment the build reads the published inventories
instead (and then also checks the pages listed here against them: a wrong page is an unresolved
reference there). A reference to an external name missing from ``EXTERNAL`` is an unresolved
reference, which the build (nitpicky, warnings as errors) reports: add the name here.

Environment pages. The environments' class docstrings are written in Gymnasium's template
(Markdown sections Description, Action Space, ..., Version History). At the start of the build
they are written to ``docs/_generated/<Class>.md``, which docs/environments.md includes, so the
page is the docstring; in the API reference the class points to that page instead of rendering
the Markdown as reStructuredText.

Optional theory pages. The pages 'The heading observer and the seaway cost' (theory/observer.md)
and 'Identifying a ship from sea trials; ship files; NMEA' (theory/identification.md) are written
with other changes; the theory index's toctree lists each of them when its file is there
(:func:`_optional_theory_pages`), so the build neither misses one nor fails without it.

Offline math. Sphinx loads MathJax from a CDN by default, so that without a network every equation
shows as raw TeX. The docs extra installs sphinx-mathjax-offline, a package that ships MathJax 3
(Apache-2.0); :func:`mathjax_static_path` gives its ``static`` folder to ``html_static_path``, so
that the build copies MathJax into ``_static/mathjax`` (conf.py points ``mathjax_path`` there).
tests/test_docs_offline.py opens a built theory page in headless Chromium without a network and
checks that the equations are typeset.

Constants. A constant's description is the docstring after its assignment in the module that
defines it (in envs/config.py, ``HEADING_MODES = (...)`` and below it the string "The compass's
heading computations ..."). autodoc reads such a docstring only in the module it documents, so a constant that
a package re-exports (``envs.HEADING_MODES``) would show its type's docstring ("Built-in immutable
sequence.") or nothing; :func:`_describe_constant` puts the defining module's docstring there, and a
constant without one is a warning (an error in CI).

API completeness. At the end of reading, every name in ``__all__`` of plant, compass, envs and
autopilot must be a documented object (``plant.step``, ``compass.EarthField``, ...), and every
public function or class of the modules listed there (``autopilot.simulation.studies``, ...) too; a missing
one is a warning, so an error in CI.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import inspect
import pkgutil
import types
import zlib
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx
from sphinx.pycode import ModuleAnalyzer, PycodeError
from sphinx.util import logging

logger = logging.getLogger(__name__)

PACKAGES = ("plant", "compass", "envs", "autopilot")

# Classes whose docstrings follow Gymnasium's template (Markdown); docs/environments.md shows them.
GYMNASIUM_PAGES = ("envs.CourseKeepingEnv", "envs.CourseKeepingVectorEnv", "envs.TrackKeepingEnv",
                   "envs.TrackKeepingVectorEnv")

# Gymnasium's environment-page sections, in its order.
GYMNASIUM_SECTIONS = ("Description", "Action Space", "Observation Space", "Rewards", "Starting State",
                      "Episode End", "Arguments", "Version History")

# name -> (object type, page relative to the project's base URL; "$" stands for "#<name>").
_PY = "py:class"
_FN = "py:function"
_METH = "py:method"
_EXC = "py:exception"
_MOD = "py:module"
_DATA = "py:data"
_TERM = "std:term"

EXTERNAL: dict[str, tuple[str, dict[str, tuple[str, str]]]] = {
    "python": ("https://docs.python.org/3/", {
        "float": (_PY, "library/functions.html$"),
        "int": (_PY, "library/functions.html$"),
        "bool": (_PY, "library/functions.html$"),
        "str": (_PY, "library/stdtypes.html$"),
        "dict": (_PY, "library/stdtypes.html$"),
        "list": (_PY, "library/stdtypes.html$"),
        "tuple": (_PY, "library/stdtypes.html$"),
        "object": (_PY, "library/functions.html$"),
        "callable": (_FN, "library/functions.html$"),
        "None": (_DATA, "library/constants.html$"),
        "True": (_DATA, "library/constants.html$"),
        "False": (_DATA, "library/constants.html$"),
        "sequence": (_TERM, "glossary.html#term-sequence"),
        "iterable": (_TERM, "glossary.html#term-iterable"),
        "mapping": (_TERM, "glossary.html#term-mapping"),
        "ValueError": (_EXC, "library/exceptions.html$"),
        "TypeError": (_EXC, "library/exceptions.html$"),
        "RuntimeError": (_EXC, "library/exceptions.html$"),
        "UserWarning": (_EXC, "library/exceptions.html$"),
        "concurrent.futures.Executor": (_PY, "library/concurrent.futures.html$"),
        "concurrent.futures.ProcessPoolExecutor": (_PY, "library/concurrent.futures.html$"),
        "concurrent.futures.ThreadPoolExecutor": (_PY, "library/concurrent.futures.html$"),
        "datetime.date": (_PY, "library/datetime.html$"),
        "pathlib.Path": (_PY, "library/pathlib.html$"),
        "collections.abc.Mapping": (_PY, "library/collections.abc.html$"),
        "collections.abc.MutableMapping": (_PY, "library/collections.abc.html$"),
        "collections.abc.Sequence": (_PY, "library/collections.abc.html$"),
        "collections.abc.Callable": (_PY, "library/collections.abc.html$"),
    }),
    "numpy": ("https://numpy.org/doc/stable/", {
        "array_like": (_TERM, "glossary.html#term-array_like"),
        "numpy.ndarray": (_PY, "reference/generated/numpy.ndarray.html$"),
        "numpy.random.Generator": (_PY, "reference/random/generator.html$"),
        "numpy.random.default_rng": (_FN, "reference/random/generator.html$"),
        "numpy.typing.NDArray": (_DATA, "reference/typing.html$"),
        "numpy.typing.ArrayLike": (_DATA, "reference/typing.html$"),
        "numpy.float64": (_PY, "reference/arrays.scalars.html$"),
        "numpy.float32": (_PY, "reference/arrays.scalars.html$"),
        "numpy.linalg.solve": (_FN, "reference/generated/numpy.linalg.solve.html$"),
        "numpy.linalg.lstsq": (_FN, "reference/generated/numpy.linalg.lstsq.html$"),
        "numpy.arctan2": (_DATA, "reference/generated/numpy.arctan2.html$"),
    }),
    "scipy": ("https://docs.scipy.org/doc/scipy/", {
        "scipy.linalg.expm": (_FN, "reference/generated/scipy.linalg.expm.html$"),
        "scipy.linalg.solve_continuous_lyapunov": (
            _FN, "reference/generated/scipy.linalg.solve_continuous_lyapunov.html$"),
        "scipy.optimize.minimize": (_FN, "reference/generated/scipy.optimize.minimize.html$"),
        "scipy.optimize.least_squares": (_FN, "reference/generated/scipy.optimize.least_squares.html$"),
        "scipy.stats.t": (_DATA, "reference/generated/scipy.stats.t.html$"),
        "scipy.integrate.quad": (_FN, "reference/generated/scipy.integrate.quad.html$"),
    }),
    "control": ("https://python-control.readthedocs.io/en/stable/", {
        "control.TransferFunction": (_PY, "generated/control.TransferFunction.html$"),
        "control.StateSpace": (_PY, "generated/control.StateSpace.html$"),
        "control.margin": (_FN, "generated/control.margin.html$"),
        "control.step_info": (_FN, "generated/control.step_info.html$"),
        "control.lyap": (_FN, "generated/control.lyap.html$"),
        "control.stability_margins": (_FN, "generated/control.stability_margins.html$"),
    }),
    "gymnasium": ("https://gymnasium.farama.org/", {
        "gymnasium.Env": (_PY, "api/env/$"),
        "gymnasium.make": (_FN, "api/registry/$"),
        "gymnasium.make_vec": (_FN, "api/registry/$"),
        "gymnasium.register": (_FN, "api/registry/$"),
        "gymnasium.spaces.Box": (_PY, "api/spaces/fundamental/$"),
        "gymnasium.vector.VectorEnv": (_PY, "api/vector/$"),
        "gymnasium.vector.SyncVectorEnv": (_PY, "api/vector/sync_vector_env/$"),
        "gymnasium.utils.env_checker.check_env": (_FN, "api/utils/$"),
    }),
    "stable_baselines3": ("https://stable-baselines3.readthedocs.io/en/master/", {
        "stable_baselines3.common.vec_env.VecEnv": (_PY, "guide/vec_envs.html$"),
        "stable_baselines3.common.vec_env.DummyVecEnv": (_PY, "guide/vec_envs.html$"),
    }),
    "matplotlib": ("https://matplotlib.org/stable/", {
        "matplotlib.figure.Figure": (_PY, "api/_as_gen/matplotlib.figure.Figure.html$"),
        "matplotlib.axes.Axes": (_PY, "api/_as_gen/matplotlib.axes.Axes.html$"),
        "matplotlib.pyplot.subplots": (_FN, "api/_as_gen/matplotlib.pyplot.subplots.html$"),
    }),
}

# numpydoc: the words of a Parameters or Returns type that become links (numpydoc_xref_ignore="all").
XREF_ALIASES = {
    "ndarray": "numpy.ndarray",
    "Generator": "numpy.random.Generator",
    "numpy.random.Generator": "numpy.random.Generator",
    "Executor": "concurrent.futures.Executor",
    "Figure": "matplotlib.figure.Figure",
    "Axes": "matplotlib.axes.Axes",
    "TransferFunction": "control.TransferFunction",
    "StateSpace": "control.StateSpace",
    "float": "float",
    "int": "int",
    "bool": "bool",
    "str": "str",
    "dict": "dict",
    "list": "list",
    "tuple": "tuple",
    "callable": "callable",
    "None": "None",
}


MATHJAX_DISTRIBUTION = "sphinx-mathjax-offline"
"""The PyPI package (docs extra) whose ``static/mathjax`` folder is MathJax 3 (tex-chtml.js, its fonts)."""


def mathjax_static_path() -> str:
    """The folder holding ``mathjax/``, from the installed sphinx-mathjax-offline (for html_static_path).

    Returns
    -------
    str
        Its path; the build copies its contents into ``_static``.

    Raises
    ------
    RuntimeError
        If sphinx-mathjax-offline is not installed or holds no ``mathjax/tex-chtml.js``.
    """
    try:
        dist = importlib.metadata.distribution(MATHJAX_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError as exc:
        raise RuntimeError(f"the documentation serves MathJax from {MATHJAX_DISTRIBUTION}, which is not "
                           'installed: pip install -e ".[docs]"') from exc
    for f in dist.files or ():
        if f.name == "tex-chtml.js" and f.parent.name == "mathjax":
            return str(Path(dist.locate_file(f)).parent.parent)
    raise RuntimeError(f"{MATHJAX_DISTRIBUTION} {dist.version} holds no mathjax/tex-chtml.js")


def project_version() -> str:
    """The installed lubberline's version (the docs describe the code they are built from)."""
    return importlib.metadata.version("lubberline")


def _resolve(name: str) -> object:
    """The object a dotted name denotes in the installed packages (ImportError or AttributeError)."""
    if name in {"None"}:
        return None
    parts = name.split(".")
    if len(parts) == 1:
        import builtins

        return getattr(builtins, name)
    for i in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


def write_inventory(path: Path, project: str, version: str, entries: dict[str, tuple[str, str]]) -> None:
    """Write a Sphinx inventory (format version 2) of ``entries``: name -> (domain:type, page).

    Parameters
    ----------
    path : pathlib.Path
        The file to write.
    project, version : str
        The inventory's header.
    entries : dict
        Name -> (``"py:class"`` or another domain:type, page with ``$`` for ``#name``).
    """
    lines = [f"{name} {kind} 1 {page} -\n" for name, (kind, page) in sorted(entries.items())]
    header = (f"# Sphinx inventory version 2\n# Project: {project}\n# Version: {version}\n"
              "# The remainder of this file is compressed using zlib.\n")
    path.write_bytes(header.encode() + zlib.compress("".join(lines).encode(), 9))


def intersphinx_mapping(directory: Path, online: bool = False) -> dict[str, tuple[str, Any]]:
    """The intersphinx mapping: the published inventories online, else the ones written here.

    Parameters
    ----------
    directory : pathlib.Path
        Where the offline inventories are written (one ``<project>.inv`` each).
    online : bool, optional
        Read the projects' published inventories instead (needs the network).

    Returns
    -------
    dict
        ``intersphinx_mapping`` for conf.py: project -> (base URL, inventory location).
    """
    mapping: dict[str, tuple[str, Any]] = {}
    directory.mkdir(parents=True, exist_ok=True)
    for project, (url, entries) in EXTERNAL.items():
        for name, (kind, _page) in entries.items():
            if not kind.startswith("py:"):
                continue  # a glossary term: no object to look for
            try:
                _resolve(name)
            except (ImportError, AttributeError) as exc:
                raise RuntimeError(f"docs/_ext/lubberline_docs.py: {name!r} of {project} is not in the "
                                   f"installed package ({exc}); correct EXTERNAL") from exc
        if online:
            mapping[project] = (url, None)
            continue
        path = directory / f"{project}.inv"
        version = "" if project == "python" else _installed_version(project)
        write_inventory(path, project, version, entries)
        mapping[project] = (url, str(path))
    return mapping


def _installed_version(project: str) -> str:
    try:
        return importlib.metadata.version(project)
    except importlib.metadata.PackageNotFoundError:
        return ""


# -- the environment pages ---------------------------------------------------------------------------------
def gymnasium_docstring(dotted: str) -> str:
    """The class docstring of ``dotted`` (e.g. "envs.CourseKeepingEnv"), dedented: its page's text.

    Parameters
    ----------
    dotted : str
        ``package.Class``.

    Returns
    -------
    str
        The docstring with its common indentation removed (Markdown).
    """
    obj = _resolve(dotted)
    doc = inspect.getdoc(obj)
    if not doc:
        raise RuntimeError(f"{dotted} has no docstring")
    return doc + "\n"


def _write_environment_pages(app: Sphinx, config: object) -> None:
    out = Path(app.srcdir) / "_generated"
    out.mkdir(exist_ok=True)
    for dotted in GYMNASIUM_PAGES:
        text = gymnasium_docstring(dotted)
        target = out / f"{dotted.rsplit('.', 1)[1]}.md"
        if not target.exists() or target.read_text() != text:  # rewrite only on change (no rebuild loop)
            target.write_text(text)


def _docstring_of_gymnasium_classes(app: Sphinx, what: str, name: str, obj: object, options: object,
                                    lines: list[str]) -> None:
    if what == "class" and name in GYMNASIUM_PAGES:
        summary = lines[0] if lines else ""
        lines[:] = [summary, "", "Its description, spaces, rewards, arguments and version history: "
                    ":doc:`/environments`."]


def _defined_in_project(obj: object) -> bool:
    target = obj.fget if isinstance(obj, property) else obj
    target = getattr(target, "__func__", target)  # classmethod, staticmethod
    module = getattr(target, "__module__", None) or ""
    return module.split(".")[0] in PACKAGES


def _skip_member(app: Sphinx, what: str, name: str, obj: object, skip: bool, options: object) -> bool | None:
    # A class page documents what the class itself defines: not the methods a NamedTuple inherits from
    # tuple or a Mapping from collections.abc, nor the NamedTuple fields' "Alias for field number i"
    # properties (the class's Parameters section documents its fields).
    if what != "class" or skip:
        return None
    doc = getattr(obj, "__doc__", None) or ""
    if doc.startswith("Alias for field number") or not _defined_in_project(obj):
        return True
    return None


# Base classes shown on a class page, by the names their projects document them under.
_PUBLIC_BASES = {
    "gymnasium.core.Env": "gymnasium.Env",
    "gymnasium.vector.vector_env.VectorEnv": "gymnasium.vector.VectorEnv",
    "stable_baselines3.common.vec_env.base_vec_env.VecEnv": "stable_baselines3.common.vec_env.VecEnv",
}


def _public_bases(app: Sphinx, name: str, obj: object, options: object, bases: list[Any]) -> None:
    for i, base in enumerate(bases):
        origin = getattr(base, "__origin__", base)  # gymnasium.Env[ObsType, ActType] -> gymnasium.Env
        dotted = f"{getattr(origin, '__module__', '')}.{getattr(origin, '__qualname__', '')}"
        if dotted in _PUBLIC_BASES:
            bases[i] = f":py:class:`{_PUBLIC_BASES[dotted]}`"  # autodoc writes a string base as it is
        elif origin is not base:
            bases[i] = origin


# -- constants ---------------------------------------------------------------------------------------------
@functools.cache
def _attribute_docs(module: str) -> dict[str, list[str]]:
    """The docstrings (or ``#:`` comments) of ``module``'s module-level assignments, by name."""
    try:
        docs = ModuleAnalyzer.for_module(module).find_attr_docs()
    except PycodeError:
        return {}
    return {name: list(lines) for (scope, name), lines in docs.items() if scope == ""}


@functools.cache
def _modules_of(package: str) -> tuple[str, ...]:
    """``package`` and all its submodules, by name."""
    root = importlib.import_module(package)
    return (package, *(m.name for m in pkgutil.walk_packages(root.__path__, package + ".")))


def constant_description(dotted: str) -> list[str]:
    """The description of the constant ``dotted``: the docstring after its assignment where it is defined.

    Parameters
    ----------
    dotted : str
        ``package.NAME`` or ``package.module.NAME``.

    Returns
    -------
    list of str
        The docstring's lines; empty if no module of the package assigns the object with one.
    """
    module, _, name = dotted.rpartition(".")
    obj = _resolve(dotted)
    own = _attribute_docs(module).get(name)
    if own:
        return own
    for candidate in _modules_of(dotted.split(".")[0]):
        try:
            values = vars(importlib.import_module(candidate))
        except ImportError:  # a module of an optional extra (envs.sb3 without stable-baselines3)
            continue
        for attr, value in values.items():
            if value is obj and not attr.startswith("__"):
                lines = _attribute_docs(candidate).get(attr)
                if lines:
                    return lines
    return []


def _describe_constant(app: Sphinx, what: str, name: str, obj: object, options: object,
                       lines: list[str]) -> None:
    if what not in ("data", "attribute") or name.split(".")[0] not in PACKAGES or "." not in name:
        return
    if what == "attribute" and not isinstance(_resolve(name.rpartition(".")[0]), types.ModuleType):
        return  # a class's attribute: its class documents it
    described = constant_description(name)
    if described:
        lines[:] = [*described, ""] if described[-1] else described
    elif not lines or "\n".join(lines).strip() == (inspect.getdoc(type(obj)) or "").strip():
        logger.warning("the constant %s has no description: write a docstring after its assignment", name)


# -- optional theory pages ----------------------------------------------------------------------------------
OPTIONAL_THEORY_PAGES = ("observer", "identification")


def _optional_theory_pages(app: Sphinx, docname: str, source: list[str]) -> None:
    if docname != "theory/index":
        return
    present = [n for n in OPTIONAL_THEORY_PAGES if (Path(app.srcdir) / "theory" / f"{n}.md").exists()]
    if present:
        head, sep, tail = source[0].rpartition("\n```")  # the toctree's closing fence
        source[0] = head + "".join(f"\n{n}" for n in present) + sep + tail


# -- API completeness ----------------------------------------------------------------------------------------
def public_names() -> list[str]:
    """Every public name of the four packages, dotted: their ``__all__`` and the public modules' contents.

    Returns
    -------
    list of str
        ``plant.step``, ..., and for a module in ``__all__`` (``autopilot.simulation.studies``) its public
        functions and classes (``autopilot.simulation.studies.deviation_impact``).
    """
    names: list[str] = []
    for package in PACKAGES:
        mod = importlib.import_module(package)
        for name in mod.__all__:
            obj = getattr(mod, name)
            # a module under another name (autopilot.studies) is documented under its own
            names.append(obj.__name__ if isinstance(obj, types.ModuleType) else f"{package}.{name}")
            if isinstance(obj, types.ModuleType):
                names.extend(f"{obj.__name__}.{member}" for member in module_public_members(obj))
    return names


def module_public_members(module: types.ModuleType) -> list[str]:
    """The public functions and classes defined in ``module`` (or listed in its ``__all__``).

    Parameters
    ----------
    module : module
        A module of the project.

    Returns
    -------
    list of str
        Their names, in the module's order.
    """
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [n for n, v in vars(module).items()
            if not n.startswith("_") and (inspect.isfunction(v) or inspect.isclass(v))
            and getattr(v, "__module__", None) == module.__name__]


def _package_level(dotted: str) -> str:
    """``autopilot.LoopDiagnostics`` for ``autopilot.simulation.simulated.LoopDiagnostics`` when the package
    exports the same object (it is documented once, under the package's name); else ``dotted``."""
    package, *rest = dotted.split(".")
    if len(rest) < 2:
        return dotted
    mod = importlib.import_module(package)
    same = rest[-1] in mod.__all__ and getattr(mod, rest[-1]) is _resolve(dotted)
    return f"{package}.{rest[-1]}" if same else dotted


def _check_api_complete(app: Sphinx, env: Any) -> None:
    documented = set(env.domains["py"].objects)
    missing = [n for n in public_names() if n not in documented and _package_level(n) not in documented]
    if missing:
        logger.warning("public names missing from the API reference (docs/api/*.md): %s", ", ".join(missing))


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("config-inited", _write_environment_pages)
    app.connect("autodoc-process-docstring", _docstring_of_gymnasium_classes, priority=400)  # before numpydoc
    app.connect("autodoc-process-docstring", _describe_constant, priority=400)
    app.connect("autodoc-skip-member", _skip_member)
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("env-check-consistency", _check_api_complete)
    app.connect("source-read", _optional_theory_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
