"""The test session: the environments' compiled step is made ready once, in the background.

envs/kernel.py compiles its functions with numba on first use (about two minutes of one core on a cold
cache; numba then caches the machine code beside the module, and a later process loads it in a few
seconds). Left alone, the first environment test of every test process would compile, and two
pytest-xdist workers would both compile the same functions at the same time. Instead:

- the tests of plant/ and compass/, which never touch the environments (neither package may import
  envs), run first (then the few long tests of LONG_RUNS, then the many short ones, which even out
  the workers' shares at the end);
- when a session has collected any other test, ONE background process per run (across xdist's
  workers) compiles, or on a warm cache loads, every build of the step the suite uses: serial,
  with an accelerometer inclinometer, and on numba's threads; numba's cache files are written
  whole and then renamed into place, so the workers read complete files;
- a test outside plant/ and compass/ waits, once per process, until that process has finished
  (a lock it holds while it runs). If it failed, the tests compile for themselves and report the
  error as usual.

Without ``fcntl`` (not a POSIX system), or with ``LUBBERLINE_TESTS_COMPILE_AHEAD=0``, nothing of this
happens and each process compiles as it would: .ci/run sets it for its part of the suite against the
wheel, whose tests step an environment only in an interpreter of their own (one build, which that
interpreter compiles while the other tests run), so that no test waits for the three builds.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import pytest

try:
    import fcntl
except ImportError:  # not POSIX: no background compilation
    fcntl = None

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
NO_ENVIRONMENTS = (TESTS / "plant", TESTS / "compass")
"""Test directories whose tests never step an environment (plant and compass import no envs)."""

LONG_RUNS = (TESTS / "test_examples.py", TESTS / "test_rl_examples.py", TESTS / "envs" / "test_threads.py",
             TESTS / "envs" / "test_compilation.py")
"""Files of few long tests (the examples, fresh interpreters): run before the many short ones."""

WAIT_LIMIT = 900.0
"""The longest a test waits for the background compilation, s; then it goes on (and compiles)."""

_COMPILE_EVERY_BUILD = """
import os
import sys
import numpy as np
import compass, envs
from envs import threads

def one_step(n, **keywords):
    env = envs.CourseKeepingVectorEnv(num_envs=n, episode_steps=2, **keywords)
    env.reset(seed=0)
    env.step(np.zeros((n, 1), dtype=np.float32))

os.environ["LUBBERLINE_THREADS"] = "serial"
one_step(2)
one_step(2, inclinometer=compass.Inclinometer(lever_arm=(20.0, 2.0, -15.0)))
os.environ["LUBBERLINE_THREADS"] = "parallel"
one_step(threads.PARALLEL_MIN)
lock, done = sys.argv[1:]
if os.path.exists(lock):  # (the session has not ended meanwhile)
    open(done, "w").close()
"""

def _site() -> Path:
    """The directory holding the envs package under test (a checkout, or site-packages of a wheel), found
    without importing it: the background process starts there, so that it compiles the same files."""
    spec = importlib.util.find_spec("envs")
    if spec is None or spec.origin is None:
        return ROOT
    return Path(spec.origin).resolve().parents[1]


_lock_path: Path | None = None
_ready = False

# Stable-Baselines3's learn() makes a log directory of its own in the temporary directory at every call
# (SB3-<date and time>, empty unless it logs) unless SB3_LOGDIR names one: the suite's go into one
# directory of this process (its subprocesses inherit it), removed when the process ends.
_sb3_logs: str | None = None
if "SB3_LOGDIR" not in os.environ:
    _sb3_logs = tempfile.mkdtemp(prefix="lubberline-tests-sb3-")
    os.environ["SB3_LOGDIR"] = _sb3_logs


def _needs_environments(item: pytest.Item) -> bool:
    path = item.path.resolve()
    return not any(path.is_relative_to(d) for d in NO_ENVIRONMENTS)


def _order(item: pytest.Item) -> int:
    """0: plant and compass; 1: LONG_RUNS; 2: the rest."""
    if not _needs_environments(item):
        return 0
    return 1 if item.path.resolve() in LONG_RUNS else 2


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config,
                                  items: list[pytest.Item]) -> None:
    """Plant and compass tests first, then LONG_RUNS, then the rest; start the background compilation
    if any test outside plant and compass is to run."""
    items.sort(key=_order)  # stable: the order within each part is kept
    if (fcntl is None or os.environ.get("LUBBERLINE_TESTS_COMPILE_AHEAD") == "0"
            or not any(_needs_environments(item) for item in items)):
        return
    worker = getattr(config, "workerinput", None)
    if worker is None and _needs_environments(items[0]):
        return  # one process and nothing to run meanwhile: the first test compiles as it would
    global _lock_path
    run = worker["testrunuid"] if worker else uuid.uuid4().hex
    _lock_path = Path(tempfile.gettempdir()) / f"lubberline-tests-compile-{run}.lock"
    done = _lock_path.with_suffix(".done")
    fd = os.open(_lock_path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        if done.exists():
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return  # another worker of this run has started it
        # The child inherits the locked descriptor and holds the lock until it exits.
        subprocess.Popen([sys.executable, "-c", _COMPILE_EVERY_BUILD, str(_lock_path), str(done)],
                         cwd=_site(), pass_fds=(fd,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    finally:
        os.close(fd)


@pytest.fixture(autouse=True)
def _compiled_step_ready(request: pytest.FixtureRequest) -> None:
    """Wait (once per process) for the background compilation before a test that may step an environment."""
    global _ready
    if _ready or _lock_path is None or not _needs_environments(request.node):
        return
    fd = os.open(_lock_path, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        give_up = time.monotonic() + WAIT_LIMIT
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > give_up:
                    break
                time.sleep(0.2)
    finally:
        os.close(fd)  # closing releases the shared lock
    _ready = True


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove this run's lock and marker files (whichever process of the run leaves first), and this
    process's directory of Stable-Baselines3's logs.

    A process that opens the lock's path after that finds a new, unlocked file and does not wait.
    """
    if _lock_path is not None:
        for path in (_lock_path, _lock_path.with_suffix(".done")):
            path.unlink(missing_ok=True)
    if _sb3_logs is not None:
        shutil.rmtree(_sb3_logs, ignore_errors=True)
