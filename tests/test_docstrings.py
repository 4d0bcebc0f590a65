"""Every public callable of plant, compass, envs and autopilot has numpydoc Parameters and Returns.

Public: the names in each package's ``__all__``, and the public functions and classes of the modules
listed there (``plant.presets``, ``autopilot.simulation.simulated``, ``autopilot.simulation.studies``).
Each is validated
with numpydoc's own validator (``numpydoc.validate.validate``); the checks that fail the test are
those of missing or undescribed parameters and returns. A class is checked against its constructor's
signature, so a dataclass's or NamedTuple's fields must be in its Parameters section. The two
environment classes follow Gymnasium's template instead (their page in the documentation is their
docstring): their sections are checked, and every configuration keyword must be in Arguments.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
import types

import numpydoc.validate as numpydoc_validate
import pytest

PACKAGES = ("plant", "compass", "envs", "autopilot")

# numpydoc's codes that fail the test: no docstring; a parameter missing, unknown or undescribed; no
# Returns section, or a return value without a description.
REQUIRED = {"GL08", "PR01", "PR02", "PR07", "RT01", "RT03"}

GYMNASIUM_CLASSES = ("envs.CourseKeepingEnv", "envs.CourseKeepingVectorEnv", "envs.TrackKeepingEnv",
                     "envs.TrackKeepingVectorEnv")
GYMNASIUM_SECTIONS = ("Description", "Action Space", "Observation Space", "Rewards", "Starting State",
                      "Episode End", "Arguments", "Version History")


def _module_members(module: types.ModuleType) -> list[str]:
    if hasattr(module, "__all__"):
        return list(module.__all__)
    return [n for n, v in vars(module).items()
            if not n.startswith("_") and (inspect.isfunction(v) or inspect.isclass(v))
            and v.__module__ == module.__name__]


def public_callables() -> list[str]:
    names = []
    for package in PACKAGES:
        mod = importlib.import_module(package)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if isinstance(obj, types.ModuleType):
                names.extend(f"{obj.__name__}.{m}" for m in _module_members(obj))
            elif callable(obj):
                names.append(f"{package}.{name}")
    return names


def _resolve(dotted: str) -> object:
    module, _, name = dotted.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _failures(dotted: str) -> list[str]:
    result = numpydoc_validate.validate(dotted)
    return [f"{code} {message}" for code, message in result["errors"] if code in REQUIRED]


def _needs_missing_sb3(dotted: str) -> bool:
    """envs' Stable-Baselines3 adapter without stable-baselines3 (the rl extra): a stand-in to skip."""
    return (dotted.startswith("envs.sb3.") or dotted in {"envs.SB3VecEnv", "envs.make_sb3_vec_env",
                                                         "envs.sb3_policy"}) and \
        importlib.util.find_spec("stable_baselines3") is None


NAMES = [pytest.param(n, marks=pytest.mark.skipif(
    _needs_missing_sb3(n), reason=f"{n} needs stable-baselines3 (the rl extra), which is not installed"))
         for n in public_callables() if n not in GYMNASIUM_CLASSES]


def test_the_walk_finds_the_public_api():
    # The walk itself: a broken walk that found nothing would pass every test below.
    names = {p.values[0] for p in NAMES}
    assert len(names) > 100
    assert {"plant.step", "compass.EarthField", "envs.evaluate", "autopilot.tune",
            "autopilot.simulation.studies.deviation_impact", "plant.presets.get"} <= names


@pytest.mark.parametrize("dotted", NAMES)
def test_parameters_and_returns_documented(dotted):
    failures = _failures(dotted)
    assert not failures, f"{dotted}: " + "; ".join(failures)


def _sections(doc: str) -> list[str]:
    return re.findall(r"^## (.+?)\s*$", doc, flags=re.M)


@pytest.mark.parametrize("dotted", GYMNASIUM_CLASSES)
def test_environment_docstrings_follow_gymnasium_template(dotted):
    doc = inspect.getdoc(_resolve(dotted))
    assert tuple(_sections(doc)) == GYMNASIUM_SECTIONS
    history = doc.split("## Version History", 1)[1]
    assert re.search(r"^\* v0: ", history, flags=re.M), "Version History must list v0"


def test_every_configuration_keyword_is_an_argument_of_the_environment():
    import envs

    doc = inspect.getdoc(envs.CourseKeepingEnv)
    arguments = doc.split("## Arguments", 1)[1].split("## Version History", 1)[0]
    documented = set(re.findall(r"^\* `(\w+)`", arguments, flags=re.M))
    keywords = set(inspect.signature(envs.CourseKeepingConfig.from_keywords).parameters) | {"render_mode"}
    assert documented == keywords
    vector = inspect.getdoc(envs.CourseKeepingVectorEnv)
    vector_arguments = vector.split("## Arguments", 1)[1].split("## Version History", 1)[0]
    assert {"num_envs", "max_episode_steps", "render_mode"} <= set(
        re.findall(r"^\* `(\w+)`", vector_arguments, flags=re.M))
