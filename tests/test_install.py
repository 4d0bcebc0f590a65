"""The installed packages are lubberline's, as its distribution describes them.

Run against a checkout (an editable install) or against an installed wheel (.ci/run does both): the
four import packages carry the distribution's version and their PEP 561 marker; no other installed
distribution owns a module of theirs (PyPI's unrelated ``envs`` writes its own ``envs/__init__.py``
over lubberline's), and the files of an installed wheel are the ones its RECORD lists.
"""

from __future__ import annotations

import base64
import hashlib
import importlib
import importlib.metadata
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PACKAGES = ("plant", "compass", "envs", "autopilot")
DISTRIBUTION = "lubberline"


def _normalised(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def foreign_owners(path: list[str] | None = None) -> dict[str, list[str]]:
    """Installed distributions other than lubberline that own a file of one of its four packages.

    Parameters
    ----------
    path : list of str, optional
        Where to look for distributions (default: ``sys.path``).

    Returns
    -------
    dict
        Distribution name -> the files of lubberline's packages it lists in its RECORD.
    """
    owners: dict[str, list[str]] = {}
    for dist in importlib.metadata.distributions(**({"path": path} if path is not None else {})):
        name = dist.metadata["Name"] or "?"
        if _normalised(name) == DISTRIBUTION:
            continue
        files = [str(f) for f in dist.files or () if f.parts and f.parts[0] in PACKAGES]
        if files:
            owners[name] = files
    return owners


def check_packages(path: list[str] | None = None) -> list[str]:
    """What is wrong with the installed packages: one sentence per problem (empty if none).

    Parameters
    ----------
    path : list of str, optional
        Where to look for distributions (default: ``sys.path``).

    Returns
    -------
    list of str
        The problems found.
    """
    problems = [f"{', '.join(files)} of lubberline's packages belong to the distribution {name!r} too: it "
                f"overwrites or shadows lubberline's (pip uninstall {name}; then pip install "
                "--force-reinstall lubberline)" for name, files in foreign_owners(path).items()]
    homes = {name: Path(importlib.import_module(name).__file__).resolve().parent.parent for name in PACKAGES}
    if len(set(homes.values())) != 1:
        problems.append("the four packages are imported from different places: "
                        + ", ".join(f"{n} from {h}" for n, h in homes.items()))
    dist = importlib.metadata.distribution(DISTRIBUTION)
    for f in dist.files or ():
        if f.parts and f.parts[0] in PACKAGES and f.hash is not None and f.hash.mode == "sha256":
            actual = base64.urlsafe_b64encode(hashlib.sha256(f.read_binary()).digest()).rstrip(b"=").decode()
            if actual != f.hash.value:
                problems.append(f"{f} differs from the file lubberline's wheel installed (another "
                                "distribution wrote over it)")
    return problems


def test_the_installed_packages_are_lubberlines():
    problems = check_packages()
    assert not problems, "\n".join(problems)


def test_another_distribution_owning_envs_is_found(tmp_path):
    # PyPI's "envs" as pip would install it beside lubberline: its own envs/__init__.py in its RECORD.
    (tmp_path / "envs").mkdir()
    (tmp_path / "envs" / "__init__.py").write_text("class Env:\n    pass\n")
    info = tmp_path / "envs-1.4.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: envs\nVersion: 1.4\n")
    (info / "RECORD").write_text("envs/__init__.py,,\nenvs-1.4.dist-info/METADATA,,\n"
                                 "envs-1.4.dist-info/RECORD,,\n")
    assert foreign_owners([str(tmp_path)]) == {"envs": ["envs/__init__.py"]}
    problems = check_packages([str(tmp_path)])
    assert len(problems) == 1 and "'envs'" in problems[0] and "pip uninstall envs" in problems[0]


@pytest.mark.parametrize("name", PACKAGES)
def test_each_package_is_typed(name):
    # PEP 561: the marker is package data of the wheel, beside the modules
    assert (Path(importlib.import_module(name).__file__).parent / "py.typed").is_file()


@pytest.mark.parametrize("name", PACKAGES)
def test_each_package_has_the_distributions_version(name):
    version = importlib.import_module(name).__version__
    assert version == importlib.metadata.version(DISTRIBUTION)
    assert version.count(".") >= 2 and version[0].isdigit()


def test_the_distribution_declares_its_licence():
    metadata = importlib.metadata.metadata(DISTRIBUTION)
    assert metadata["License-Expression"] == "MIT"
    assert "LICENSE" in (metadata.get_all("License-File") or [])


def test_the_sb3_names_are_attributes_that_need_sb3_when_called():
    # Without stable-baselines3 (here: made unimportable) envs.make_sb3_vec_env, envs.sb3_policy and
    # envs.SB3VecEnv exist (hasattr raises nothing) and say what is missing when called.
    code = textwrap.dedent("""
        import sys
        sys.modules["stable_baselines3"] = None  # import stable_baselines3 raises ImportError
        import envs
        print([hasattr(envs, n) for n in ("SB3VecEnv", "make_sb3_vec_env", "sb3_policy", "no_such_name")])
        calls = (lambda: envs.make_sb3_vec_env(4), lambda: envs.sb3_policy(0), lambda: envs.SB3VecEnv(0))
        for call in calls:
            try:
                call()
            except ImportError as exc:
                print("ImportError:", exc)
        print(isinstance(object(), envs.SB3VecEnv))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0] == "[True, True, True, False]"
    assert len(lines) == 5 and all(line.startswith("ImportError: envs.") and "stable-baselines3" in line
                                   and 'pip install "lubberline[rl]"' in line for line in lines[1:4])
    assert lines[4] == "False"
