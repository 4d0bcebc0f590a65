"""How long the environments' step takes to compile on a cold cache, build by build.

envs/kernel.py is compiled by numba at its first use and cached (envs.compilation); a user pays the
compilation once, a test run on a clean checkout (CI) pays it every time. This script runs, in a fresh
interpreter whose numba cache is an empty temporary directory (``NUMBA_CACHE_DIR``), what the test
session's background compilation runs (tests/conftest.py): a reset and a step of a vector env on one
thread, the same with an accelerometer inclinometer (its split step: the hull, the noise and the
sensing compiled apart), then on numba's threads; and prints the seconds of each and in all (wall time:
run it on an idle machine), and numba's own timers of each compiled function that took a second or more
(which include the functions it compiled on the way), then the same once more on the cache just written
(what a later process pays).

Usage: ``python benchmarks/compile_time.py``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

CHILD = r"""
import os, time
start = time.perf_counter()
os.environ["LUBBERLINE_THREADS"] = "serial"
import numpy as np
import compass, envs
from envs import threads
print(f"import envs                        {time.perf_counter() - start:6.1f} s")

def timed(label, n, **keywords):
    env = envs.CourseKeepingVectorEnv(num_envs=n, episode_steps=2, **keywords)
    t = time.perf_counter()
    env.reset(seed=0)
    r = time.perf_counter() - t
    t = time.perf_counter()
    env.step(np.zeros((n, 1), dtype=np.float32))
    s = time.perf_counter() - t
    print(f"{label:34s} {r:6.1f} s reset, {s:6.1f} s step")

timed("one thread", 2)
timed("accelerometer inclinometer", 2, inclinometer=compass.Inclinometer(lever_arm=(20.0, 2.0, -15.0)))
os.environ["LUBBERLINE_THREADS"] = "parallel"
timed("numba's threads", threads.PARALLEL_MIN)
print(f"in all                             {time.perf_counter() - start:6.1f} s")

# numba's own timers of each compiled function (its overloads' metadata): the seconds under the compiler's
# lock, which include the functions it compiled on the way (its callees), and of those in LLVM
import sys
from numba.core.registry import CPUDispatcher
timers = set()
for name, module in list(sys.modules.items()):
    if name.split(".")[0] in ("plant", "compass", "envs"):
        for attribute, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                for result in value.overloads.values():
                    t = (result.metadata or {}).get("timers", {})
                    if t.get("compiler_lock", 0.0) >= 1.0:
                        timers.add((t["compiler_lock"], t.get("llvm_lock", 0.0), f"{name}.{attribute}"))
if timers:
    print("compiled functions over 1 s (with their callees; of which LLVM):")
    for total, llvm, name in sorted(timers, reverse=True):
        print(f"  {name:32s} {total:6.1f} s ({llvm:4.1f} s)")
"""


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="lubberline-compile-time-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for title in ("cold cache (compiling)", "warm cache (loading)"):
            print(title)
            subprocess.run([sys.executable, "-c", CHILD], env=env, check=True)


if __name__ == "__main__":
    main()
