"""numba's cache on an install that cannot write (envs.compilation, plant.compiled); what ``import envs``
loads.

Each case runs in a fresh interpreter (subprocess) on a read-only copy of the four packages, with
HOME, XDG_CACHE_HOME (and for one case TMPDIR) read-only and NUMBA_CACHE_DIR unset. As root,
permissions do not bind (CAP_DAC_OVERRIDE), so the child runs under ``setpriv`` with the
capabilities that bypass file permissions removed from its bounding set; where that is not
possible the cases are skipped.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import envs.compilation as compilation

PACKAGES = ("plant", "compass", "envs", "autopilot")
SITE = Path(compilation.__file__).resolve().parents[1]
"""Where the packages under test are: a checkout, or site-packages of an installed wheel."""
DROP = "-dac_override,-dac_read_search,-fowner"

# The child: import envs (and autopilot, when its first argument says so), compile and call one of the
# kernel's cached functions (the angle wrap compiled from compass.frames: small, so that the test compiles
# in a second or two, not the whole step; every cached function of the kernel is decorated by the same
# envs.compilation.njit, whose decision is made per source file before anything compiles), and report the
# warnings, the cache decisions and numba's cache statistics.
CHILD = r"""
import json, sys, tempfile, warnings
what, *only = sys.argv[1:]
if only:  # the only temporary directory there is (else tempfile would find a writable /tmp)
    tempfile.tempdir = only[0]
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import envs
    if what == "autopilot":  # (matplotlib, which autopilot loads, itself needs a writable directory)
        import autopilot
    from envs import compilation, kernel
    x, y, z = kernel._wrap(7.0), kernel._wrap(-4.0), kernel._wrap(0.5)
stats = kernel._wrap.stats
print(json.dumps({
    "file": envs.__file__,
    "warnings": [[w.category.__name__, str(w.message)] for w in caught
                 if issubclass(w.category, compilation.CompilationCacheWarning)],
    "status": compilation.cache_status(),
    "hits": stats.cache_hits and sum(stats.cache_hits.values()),
    "misses": stats.cache_misses and sum(stats.cache_misses.values()),
    "xyz": [x, y, z],
}))
"""


# The child for plant.step: import plant (numba must not load), step a ship (which compiles plant's loop),
# report the warnings, the loop's cache statistics and the result.
PLANT_CHILD = r"""
import json, sys, warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import plant
    numba_at_import = "numba" in sys.modules
    batch = plant.ShipBatch.from_ship(plant.presets.get("frigate-9"), 2, 1.0)
    state = plant.step(batch, plant.initial_state(batch), [0.1, -0.3])
stats = plant.dynamics._loop().stats
print(json.dumps({
    "file": plant.__file__,
    "warnings": [[w.category.__name__, str(w.message)] for w in caught],
    "numba_at_import": numba_at_import,
    "hits": stats.cache_hits and sum(stats.cache_hits.values()),
    "misses": stats.cache_misses and sum(stats.cache_misses.values()),
    "state": [list(map(float, field)) for field in state],
}))
"""


def _readonly(path: Path) -> None:
    for p in [path, *path.rglob("*")]:
        mode = p.stat().st_mode
        p.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def _writable(path: Path) -> None:
    for p in [path, *path.rglob("*")]:
        p.chmod(p.stat().st_mode | stat.S_IWUSR)


def _prefix() -> list[str]:
    """The command prefix under which file permissions bind for the child."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.skip("running as root and setpriv (util-linux) is missing: cannot drop CAP_DAC_OVERRIDE, so "
                    "no directory is unwritable for the child")
    probe = subprocess.run([setpriv, f"--bounding-set={DROP}", "--", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"setpriv cannot drop capabilities here: {probe.stderr.decode().strip()}")
    return [setpriv, f"--bounding-set={DROP}", "--"]


@pytest.fixture
def readonly_install(tmp_path: Path):
    """A read-only copy of the packages, a read-only home, and a writable and an unwritable TMPDIR."""
    site = tmp_path / "site"
    for name in PACKAGES:
        shutil.copytree(SITE / name, site / name, ignore=shutil.ignore_patterns("__pycache__"))
    home = tmp_path / "home"
    home.mkdir()
    tmp_ok = tmp_path / "tmp"
    tmp_ok.mkdir()
    tmp_ro = tmp_path / "tmp-readonly"
    tmp_ro.mkdir()
    for p in (site, home, tmp_ro):
        _readonly(p)
    prefix = _prefix()

    def run(tmpdir: Path, only: bool = False, autopilot: bool = True, child: str = CHILD,
            cache_home: Path | None = None) -> dict:
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
        env.update(HOME=str(home), XDG_CACHE_HOME=str(cache_home or home / ".cache"), TMPDIR=str(tmpdir),
                   PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1")
        args = [*prefix, sys.executable, "-c", child, "autopilot" if autopilot and not only else "envs",
                *([str(tmpdir)] if only else [])]
        proc = subprocess.run(args, cwd=site, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        out = json.loads(proc.stdout.strip().splitlines()[-1])
        package = "envs" if child == CHILD else "plant"
        assert out["file"] == str(site / package / "__init__.py")  # the read-only copy, not the checkout
        return out

    yield site, tmp_ok, tmp_ro, run
    for p in (site, home, tmp_ro):
        _writable(p)


def test_readonly_install_falls_back_to_a_temporary_cache(readonly_install):
    site, tmp_ok, _, run = readonly_install
    first = run(tmp_ok)
    # One warning, naming the fallback and the variable that gives a lasting cache.
    assert len(first["warnings"]) == 1, first["warnings"]
    category, message = first["warnings"][0]
    assert category == "CompilationCacheWarning"
    assert "temporary directory" in message and "NUMBA_CACHE_DIR" in message
    fallback = tmp_ok / f"lubberline-numba-cache-{os.getuid()}"
    assert message.count(str(fallback)) == 1
    kernel_source = str(site / "envs" / "kernel.py")
    directory = Path(first["status"][kernel_source])
    assert directory.parent == fallback and directory.name == compilation._cache_key()
    assert first["status"][str(site / "compass" / "frames.py")] == str(directory)
    assert first["misses"] == 1 and not first["hits"]
    assert any(directory.rglob("*.nbi")) and any(directory.rglob("*.nbc"))  # the cache was written there
    # The results are the wraps' (7 - 2 pi, -4 + 2 pi, 0.5).
    expected = [7.0 - 2.0 * math.pi, -4.0 + 2.0 * math.pi, 0.5]
    assert first["xyz"] == pytest.approx(expected, rel=1e-15, abs=0.0)
    # A second process loads the machine code from the fallback instead of compiling (autopilot, whose
    # import the first process showed to work, left out).
    second = run(tmp_ok, autopilot=False)
    assert len(second["warnings"]) == 1 and second["warnings"][0] == first["warnings"][0]
    assert second["hits"] == 1 and not second["misses"]
    assert second["xyz"] == first["xyz"]
    # numba checks a function against its own file only; the kernel inlines plant's, compass's and envs'
    # code, so an edit of any of those files must compile again (a new cache directory): here a file
    # the wrap does not even come from.
    seaway = site / "plant" / "seaway.py"
    _writable(seaway)
    seaway.write_text(seaway.read_text() + "\n# an edit\n")
    _readonly(seaway)
    third = run(tmp_ok, autopilot=False)
    assert third["misses"] == 1 and not third["hits"]
    assert third["status"][kernel_source] != first["status"][kernel_source]
    assert Path(third["status"][kernel_source]).parent == fallback


def test_readonly_install_without_any_writable_place_compiles_without_cache(readonly_install):
    _, _, tmp_ro, run = readonly_install
    out = run(tmp_ro, only=True)
    assert len(out["warnings"]) == 1, out["warnings"]
    assert "no cache" in out["warnings"][0][1]
    assert set(out["status"].values()) == {"none"}
    assert not out["hits"]  # compiled, nothing loaded (and below: nothing written)
    assert list(tmp_ro.iterdir()) == []


def test_plant_step_on_a_readonly_install_compiles_without_cache(readonly_install):
    _, _, tmp_ro, run = readonly_install
    out = run(tmp_ro, child=PLANT_CHILD)
    assert not out["numba_at_import"]  # import plant does not load numba
    assert len(out["warnings"]) == 1, out["warnings"]
    category, message = out["warnings"][0]
    assert category == "RuntimeWarning" and "cannot cache" in message and "NUMBA_CACHE_DIR" in message
    assert not out["hits"] and list(tmp_ro.iterdir()) == []  # compiled: nothing loaded, nothing written
    import plant

    batch = plant.ShipBatch.from_ship(plant.presets.get("frigate-9"), 2, 1.0)
    want = plant.step(batch, plant.initial_state(batch), [0.1, -0.3])
    assert out["state"] == [list(map(float, field)) for field in want]  # the same code, the same bits


def test_plant_step_on_a_readonly_install_caches_in_the_users_cache_directory(readonly_install, tmp_path):
    """numba finds the user's cache directory (XDG_CACHE_HOME) when the package's is read-only."""
    _, tmp_ok, _, run = readonly_install
    cache_home = tmp_path / "cache"
    cache_home.mkdir()
    first = run(tmp_ok, child=PLANT_CHILD, cache_home=cache_home)
    assert first["warnings"] == []
    assert first["misses"] == 1 and not first["hits"]
    assert any(cache_home.rglob("*.nbi"))
    second = run(tmp_ok, child=PLANT_CHILD, cache_home=cache_home)
    assert second["hits"] == 1 and not second["misses"] and second["state"] == first["state"]


def test_fallback_directory_of_another_user_is_not_trusted(tmp_path, monkeypatch):
    # A fallback directory that others may write could hold planted machine code: a private fresh one
    # is made instead.
    monkeypatch.setattr(compilation.tempfile, "tempdir", str(tmp_path))
    shared = tmp_path / f"lubberline-numba-cache-{os.getuid()}"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)
    made = compilation._make_fallback_dir()
    assert made is not None and Path(made) != shared and Path(made).parent == tmp_path
    assert compilation._private_dir(made)
    shared.chmod(0o700)
    assert compilation._make_fallback_dir() == str(shared)


def test_njit_refuses_a_cache_option():
    with pytest.raises(TypeError, match="cache"):
        compilation.njit(cache=False)


# xdist_group: under --dist loadgroup (.ci/run's wheel leg, where nothing is compiled ahead) the tests
# that compile the serial build in a fresh cache run on one worker, the second from the first's cache.
@pytest.mark.xdist_group("serial_build")
def test_import_envs_loads_neither_control_nor_matplotlib_nor_the_rl_libraries():
    # an environment worker needs none of them (nor scipy.signal, which only plant's identification
    # uses); the SB3 adapter loads its libraries on first use
    code = ("import sys, envs, envs.evaluation; import gymnasium as gym; "
            "env = gym.make('lubberline/CourseKeeping-v0'); env.reset(seed=0); "
            "env.step(env.action_space.sample()); "
            "print(sorted(m for m in ('control', 'matplotlib', 'scipy.signal', 'stable_baselines3', 'torch') "
            "if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=SITE, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_the_cache_directory_is_named_for_every_file_the_kernel_may_inline(tmp_path):
    """numba hashes a function's own file only; the kernel inlines plant's, compass's and envs' code, so
    the cache directory is named for numba's version and the hash of all of them, and an edit of any one
    changes it."""
    import numba

    from envs import kernel  # noqa: F401  (its functions are decorated: the directory is chosen)

    key = compilation._cache_key()
    assert key == f"numba-{numba.__version__}-{compilation.source_hash().hex()[:16]}"
    assert compilation.cache_status() and all(
        d == "none" or Path(d).name == key for d in compilation.cache_status().values())
    root = os.path.dirname(os.path.dirname(os.path.abspath(compilation.__file__)))
    for package in ("plant", "compass", "envs"):
        shutil.copytree(os.path.join(root, package), tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    before = compilation.tree_hash(str(tmp_path))
    assert before == compilation.source_hash()
    with open(tmp_path / "plant" / "seaway.py", "a") as f:
        f.write("\n# an edit\n")
    assert compilation.tree_hash(str(tmp_path)) != before
