"""Where a single environment's step spends its time: each layer timed alone, beside CartPole-v1's step.

Prints the CPU time (user + sys of this process, so that other processes on a shared machine count
less than in wall-clock time) per call of

- ``gymnasium.make("lubberline/CourseKeeping-v0").step`` (with the wrappers make adds);
- ``CourseKeepingEnv.step`` (the environment without the wrappers);
- ``envs.cosim.CoSim.step`` (the co-simulation of one ship: what remains is the environment's checks
  of the action and its info dict);
- the compiled ``envs.kernel.step`` called from Python (numba's dispatch: typing and unboxing the
  arguments, then the step);
- the same compiled step called from compiled code (the step alone, without the dispatch);

and ``gymnasium.make("CartPole-v1").step`` for scale (the throughput target is a single env at
1.0 x CartPole-v1's rate, ``benchmarks/throughput.py``). The differences between the rows are the
layers' own costs. Each figure is the median of ``--repeats`` timings of ``--calls`` calls; on a
loaded machine a layer of a fraction of a microsecond (gymnasium's wrappers) can come out slightly
negative, the difference of two medians that each moved by more.

With ``--ships N`` (N > 1) the same layers of a vector env of N ships instead, each timing
max(100, calls / N) steps, the layers in turn round after round and the least of each layer's
rounds printed (``CourseKeepingVectorEnv.step``: its checks of the actions, its
autoreset bookkeeping and its infos with their masks; then the co-simulation, the dispatch and the
step), without CartPole; run it with ``LUBBERLINE_THREADS=serial`` to keep the co-simulation's step
on one thread, as the compiled rows are.

Usage: ``python benchmarks/step_layers.py [--calls 20000] [--repeats 5] [--ships 1]``
"""

from __future__ import annotations

import argparse
import math
import os
import time

import gymnasium as gym
import numba
import numpy as np

import envs
from envs import kernel


@numba.njit
def _compiled_loop(count, work, action, obs, info):  # the compiled step called from compiled code
    for _ in range(count):
        kernel.step(1, work, action, obs, info)


def _per_call(call, calls: int, repeats: int) -> float:
    """Median CPU seconds per call of ``call()`` over ``repeats`` timings of ``calls`` calls."""
    call()
    times = []
    for _ in range(repeats):
        start = time.process_time()
        for _ in range(calls):
            call()
        times.append((time.process_time() - start) / calls)
    return float(np.median(times))


def _print_layers(rows: list[tuple[str, float]], calls: int, repeats: int, what: str = "median") -> None:
    print(f"CPU time per call, {what} of {repeats} x {calls} calls (load average {os.getloadavg()[0]:.2f}):")
    for (name, t), below in zip(rows, [*rows[1:], (None, 0.0)], strict=True):
        print(f"  {name:32s} {1e6 * t:7.2f} us   (this layer alone {1e6 * (t - below[1]):6.2f} us)")


def _vector_layers(ships: int, n: int, k: int) -> None:
    """The layers of a vector env's step of ``ships`` ships (no reset while timing)."""
    env = envs.CourseKeepingVectorEnv(num_envs=ships, episode_steps=10**9)
    env.reset(seed=0)
    sim = env._sim
    actions = np.full((ships, 1), 0.1, dtype=np.float32)
    command = actions.astype(np.float64).ravel()
    obs = np.empty((ships, 6), dtype=np.float32)
    info = np.empty((len(kernel.INFO_FIELDS), ships))
    _compiled_loop(1, sim._work, command, obs, info)
    calls = max(100, n // ships)  # steps a timing: --calls ship-steps, at least 100 steps
    layers = [
        ("CourseKeepingVectorEnv.step", lambda: env.step(actions), calls, 1),
        ("CoSim.step", lambda: sim.step(command), calls, 1),
        ("kernel.step from Python", lambda: kernel.step(1, sim._work, command, obs, info), calls, 1),
        ("kernel.step from compiled code", lambda: _compiled_loop(10, sim._work, command, obs, info),
         max(1, calls // 10), 10),
    ]
    # A step of a thousand ships takes long enough for the machine's other work to move a timing by
    # more than a layer costs: the layers are timed in turn, round after round, and the least of each
    # layer's rounds is kept (what the layer costs when nothing else intervenes).
    best = [math.inf] * len(layers)
    for _ in range(k):
        for i, (_, call, count, per) in enumerate(layers):
            best[i] = min(best[i], _per_call(call, count, 1) / per)
    print(f"{ships} ships, LUBBERLINE_THREADS={os.environ.get('LUBBERLINE_THREADS', 'auto')}, the layers "
          "timed in turn")
    _print_layers([(name, t) for (name, *_), t in zip(layers, best, strict=True)], calls, k, "least")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000, help="calls per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings per layer (the median is printed)")
    parser.add_argument("--ships", type=int, default=1, help="1: the single env; more: a vector env")
    args = parser.parse_args()
    if args.ships < 1:
        parser.error(f"--ships must be >= 1, got {args.ships}")
    if args.calls < 1:
        parser.error(f"--calls must be >= 1, got {args.calls}")
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    n, k = args.calls, args.repeats
    if args.ships > 1:
        _vector_layers(args.ships, n, k)
        return

    env = gym.make(envs.ENV_ID, episode_steps=10**9, max_episode_steps=10**9)  # no reset while timing
    env.reset(seed=0)
    raw = env.unwrapped
    sim = raw._sim
    action = np.array([0.1], dtype=np.float32)
    command = action.astype(np.float64)
    obs = np.empty((1, 6), dtype=np.float32)
    info = np.empty((len(kernel.INFO_FIELDS), 1))
    cart = gym.make("CartPole-v1")
    cart.reset(seed=0)
    pushes = iter(np.random.default_rng(0).integers(0, 2, 10**7).tolist())  # as benchmarks/throughput.py

    def cart_step():
        _, _, terminated, truncated, _ = cart.step(next(pushes))
        if terminated or truncated:
            cart.reset()

    _compiled_loop(1, sim._work, command, obs, info)  # compile the loop (the step itself is cached)
    rows = [
        ("gymnasium.make(...).step", _per_call(lambda: env.step(action), n, k)),
        ("CourseKeepingEnv.step", _per_call(lambda: raw.step(action), n, k)),
        ("CoSim.step", _per_call(lambda: sim.step(command), n, k)),
        ("kernel.step from Python", _per_call(lambda: kernel.step(1, sim._work, command, obs, info), n, k)),
        ("kernel.step from compiled code",
         _per_call(lambda: _compiled_loop(100, sim._work, command, obs, info), max(1, n // 100), k) / 100),
    ]
    cart_time = _per_call(cart_step, n, k)
    _print_layers(rows, n, k)
    print(f"  {'CartPole-v1 step (make)':32s} {1e6 * cart_time:7.2f} us")
    print(f"ratio CartPole-v1 / ours (as the throughput ratio, whose target is >= 1.0; CartPole's time here "
          f"includes its resets): {cart_time / rows[0][1]:.3f}")


if __name__ == "__main__":
    main()
