"""ns per ship-step of the compiled step alone, for comparing versions of the code on one machine.

Times ``envs.kernel.step`` called from a compiled loop (no Python, no dispatch) on one thread (the
serial build), for a vector env of ``--ships`` ships (a single env through ``gymnasium.make`` for 1),
no resets while timing: the least and the median of ``--repeats`` batches of CPU time of this thread
(``time.thread_time``). It uses nothing of the kernel but ``step(chunks, work, action, obs, info)``
and the co-simulation's ``_work``, which every version since the compiled step took one
``envs.kernel.Work`` has, so the same script times an older checkout::

    python benchmarks/compiled_step.py
    PYTHONPATH=/path/to/other/checkout python /path/to/this/benchmarks/compiled_step.py

(run the two in turn, a few times: on a shared machine the figures of one run move by a tenth).
``benchmarks/kernel_stages.py`` splits this version's step into its stages.

Usage: ``python benchmarks/compiled_step.py [--ships 1024] [--repeats 15]``
"""

from __future__ import annotations

import argparse
import os
import time

os.environ["LUBBERLINE_THREADS"] = "serial"  # before envs is imported: the co-simulation's choice

import gymnasium as gym
import numba
import numpy as np

import envs
from envs import kernel


@numba.njit
def steps(count, work, action, obs, info):
    """``count`` compiled steps of the work's ships with the same action, called from compiled code."""
    for _ in range(count):
        kernel.step(1, work, action, obs, info)


def stepping(ships: int) -> tuple:
    """A reset environment of ``ships`` ships (a single env for 1, else a vector env that never resets)
    and what :func:`steps` takes for it: its work, an action of 0.1 for every ship, and the outputs."""
    if ships == 1:
        env = gym.make(envs.ENV_ID).unwrapped
    else:
        env = gym.make_vec(envs.ENV_ID, num_envs=ships, vectorization_mode="vector_entry_point",
                           episode_steps=10**9).unwrapped
    env.reset(seed=0)
    sim = env._sim
    width = getattr(sim, "_width", ships)  # the info matrix's row (envs.layout.row_width) where it exists
    obs = np.empty((ships, 6), dtype=np.float32)
    return sim._work, np.full(ships, 0.1), obs, np.empty((len(kernel.INFO_FIELDS), width))


def measure(ships: int, repeats: int) -> tuple[float, float]:
    """The least and the median ns per ship-step of ``repeats`` batches of compiled steps."""
    work, action, obs, info = stepping(ships)
    steps(1, work, action, obs, info)  # compile the loop
    count = max(1, 200_000 // ships)  # steps a batch: about 200,000 ship-steps
    times = []
    for _ in range(repeats):
        start = time.thread_time()
        steps(count, work, action, obs, info)
        times.append((time.thread_time() - start) / (count * ships) * 1e9)
    return min(times), float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ships", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    if args.ships < 1:
        parser.error(f"--ships must be >= 1, got {args.ships}")
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    least, median = measure(args.ships, args.repeats)
    where = os.path.dirname(os.path.dirname(os.path.abspath(envs.__file__)))
    print(f"{where}: {args.ships} ships, one thread: the compiled step {least:.1f} ns a ship-step "
          f"(least of {args.repeats}; median {median:.1f})")


if __name__ == "__main__":
    main()
