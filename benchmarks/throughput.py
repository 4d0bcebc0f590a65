"""Throughput of the course-keeping environments beside gymnasium's CartPole, measured in one run.

Prints steps per second (sub-environment steps: num_envs x vector steps) of

- the single environment through ``gymnasium.make("lubberline/CourseKeeping-v0")`` (with the
  wrappers make adds: OrderEnforcing, PassiveEnvChecker; the env ends its own episodes) beside
  ``gymnasium.make("CartPole-v1")``;
- the vector environment through ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``
  at 1, 64, 1024 and 4096 ships beside CartPole's ``CartPoleVectorEnv`` at the same sizes;

and the ratio ours / CartPole's, and our ns per ship-step (sub-environment step). Targets: >= 1.0 for
the single env; for the vector env at 1024 ships >= 0.4 on one thread (``LUBBERLINE_THREADS=serial``),
>= 0.6 on an idle machine with the timed thread choice, >= 0.35 beside one busy process.
benchmarks/kernel_stages.py splits a ship-step into its stages and compares it with the machine's peak.
Actions are drawn beforehand; episodes (and CartPole's terminations) autoreset as in training.

On a shared machine the rates drift while it runs; ``--repeats R`` measures each pair R times,
alternating ours and CartPole's, and prints the median of each (the ratio of the medians), so a
burst of load on one side does not decide the ratio.

``--sb3`` instead times the Stable-Baselines3 adapter (:func:`time_sb3_adapter`): one
``SB3VecEnv.step`` beside one step of the native vector env it wraps, at 1024 ships by default
(target: within 1.5 x), and the adapter's step with the per-step scan of the infos that SB3's
algorithms make (``info.get("episode")`` for every sub-environment).

``--large`` instead times large batches (:func:`time_large_batches`): a reset of all ships of a
vector env of 4,096 and of 65,536 ships (target: under 0.5 s at 65,536) beside CartPoleVectorEnv's,
and a step's cost per ship at both sizes (target: at most 1.1 x at 65,536 what it is at 4,096).

``--load K`` runs K CPU-bound busy processes during the measurement (each a spinning Python loop,
as a learner beside the environments keeps a core busy) and says so in the output.

Usage: ``python benchmarks/throughput.py [--seconds 1.0] [--repeats 1] [--load K]
[--sb3 [--ships 1024] | --large]``
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import time

import gymnasium as gym
import numpy as np

import envs
from envs import threads


def _rate_single(env: gym.Env, actions: list, seconds: float) -> float:
    env.reset(seed=0)
    n = 0
    k = len(actions)
    start = time.perf_counter()
    stop = start + seconds
    while True:
        for _ in range(200):
            _, _, terminated, truncated, _ = env.step(actions[n % k])
            n += 1
            if terminated or truncated:
                env.reset()
        if time.perf_counter() >= stop:
            break
    return n / (time.perf_counter() - start)


def _step_kind(env: gym.vector.VectorEnv) -> str:
    """How the vector env's step ran when the measurement ended: on "one" thread or on numba's "threads"
    (its envs.threads.ThreadChoice, a private attribute: read here to explain the figures)."""
    choice = env.unwrapped._sim._choice
    return "threads" if choice.possible and choice.parallel else "one"


def _time_steps(step, actions: list, seconds: float) -> float:
    """Mean seconds per call of ``step(action)``, cycling through ``actions`` for ``seconds``."""
    n = 0
    k = len(actions)
    start = time.perf_counter()
    stop = start + seconds
    while True:
        for _ in range(20):
            step(actions[n % k])
            n += 1
        if time.perf_counter() >= stop:
            break
    return (time.perf_counter() - start) / n


def _rate_vector(env: gym.vector.VectorEnv, actions: list, seconds: float) -> float:
    env.reset(seed=0)
    return env.num_envs / _time_steps(env.step, actions, seconds)


def time_sb3_adapter(num_envs: int = 1024, seconds: float = 1.0, repeats: int = 1) -> dict[str, float]:
    """Seconds per step of the native vector env, of ``envs.SB3VecEnv`` over it, and of the adapter
    plus SB3's per-step info scan, measured alternately ``repeats`` times (medians).

    Parameters
    ----------
    num_envs : int
        Ships (sub-environments).
    seconds : float
        Measuring time of each case in each repeat, s.
    repeats : int
        Alternating measurements; the medians are returned.

    Returns
    -------
    dict
        ``native``, ``sb3`` and ``sb3_scan``: seconds per step (medians).
    """
    from envs.sb3 import SB3VecEnv

    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (num_envs, 1)).astype(np.float32) for _ in range(20)]
    native = gym.make_vec(envs.ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point")
    adapter = SB3VecEnv(gym.make_vec(envs.ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point"))
    native.reset(seed=0)
    adapter.seed(0)
    adapter.reset()

    def scan(a):  # what SB3's _update_info_buffer does with every step's infos
        _, _, _, infos = adapter.step(a)
        for info in infos:
            info.get("episode")
            info.get("is_success")

    cases = {"native": lambda a: native.step(a), "sb3": adapter.step, "sb3_scan": scan}
    for step in cases.values():
        _time_steps(step, actions, 0.2)  # warm up (and compile)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, step in cases.items():
            times[name].append(_time_steps(step, actions, seconds))
    native.close()
    adapter.close()
    return {name: float(np.median(t)) for name, t in times.items()}


def time_large_batches(sizes: tuple[int, ...] = (4096, 65536), seconds: float = 1.0,
                       repeats: int = 3) -> list[dict[str, float]]:
    """Reset and step times of large vector environments beside CartPoleVectorEnv's.

    Parameters
    ----------
    sizes : tuple of int
        Numbers of ships.
    seconds : float
        Stepping time per size, s.
    repeats : int
        Resets timed per size (the median is kept).

    Returns
    -------
    list of dict
        Per size: ``ships``, ``reset`` and ``cart_reset`` (s, a reset of every sub-environment with
        a seed), ``step_per_ship`` and ``cart_step_per_ship`` (s).
    """
    rng = np.random.default_rng(0)
    out = []
    for n in sizes:
        ours = gym.make_vec(envs.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
        cart = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
        resets = {}
        for name, env in (("reset", ours), ("cart_reset", cart)):
            env.reset(seed=0)  # the first reset compiles or allocates
            times = []
            for k in range(repeats):
                start = time.perf_counter()
                env.reset(seed=k + 1)
                times.append(time.perf_counter() - start)
            resets[name] = float(np.median(times))
        a_ours = [rng.uniform(-1, 1, (n, 1)).astype(np.float32) for _ in range(4)]
        a_cart = [rng.integers(0, 2, n) for _ in range(4)]
        ours.reset(seed=0)
        for k in range(2 * threads.PROBE_STEPS + 1):  # warm up, past the thread choice's first try
            ours.step(a_ours[k % len(a_ours)])
        step = 1.0 / _rate_vector(ours, a_ours, seconds)
        cart_step = 1.0 / _rate_vector(cart, a_cart, seconds)
        out.append({"ships": n, **resets, "step_per_ship": step, "cart_step_per_ship": cart_step})
        ours.close()
        cart.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="measuring time per case, s")
    parser.add_argument("--repeats", type=int, default=1,
                        help="measurements of each pair, alternating; medians are printed")
    parser.add_argument("--sb3", action="store_true",
                        help="time envs.SB3VecEnv.step beside the native vector env's step (only)")
    parser.add_argument("--ships", type=int, default=1024, help="ships of the --sb3 measurement")
    parser.add_argument("--large", action="store_true",
                        help="time resets and steps of 4,096 and 65,536 ships (only)")
    parser.add_argument("--load", type=int, default=0, metavar="K",
                        help="run K CPU-bound busy processes during the measurement (a learner's load)")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    if args.load < 0:
        parser.error(f"--load must be >= 0, got {args.load}")
    with busy_processes(args.load):
        _measure(args, parser)


@contextlib.contextmanager
def busy_processes(k: int):
    """K processes that spin on the CPU (a pure Python loop) while the block runs, then stop.

    Each stops by itself after an hour at the latest, should this process die without ending it.
    """
    procs = [multiprocessing.get_context("spawn").Process(target=_spin, args=(3600.0,), daemon=True)
             for _ in range(k)]
    for p in procs:
        p.start()
    if k:
        time.sleep(0.5)  # let them reach the CPU
        print(f"load: {k} busy process{'es' if k > 1 else ''} running during the measurement")
    try:
        yield
    finally:
        for p in procs:
            p.terminate()
            p.join(5)


def _spin(seconds: float) -> None:
    stop = time.perf_counter() + seconds
    x = 0
    while time.perf_counter() < stop:
        for _ in range(100_000):
            x += 1


def _measure(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    if args.sb3:
        if args.ships < 1:
            parser.error(f"--ships must be >= 1, got {args.ships}")
        t = time_sb3_adapter(args.ships, args.seconds, args.repeats)
        print(f"N = {args.ships}: native vector env {1e3 * t['native']:.3f} ms/step; SB3VecEnv "
              f"{1e3 * t['sb3']:.3f} ms/step ({t['sb3'] / t['native']:.2f} x native; target <= 1.5 x); "
              f"with SB3's info scan {1e3 * t['sb3_scan']:.3f} ms/step ({t['sb3_scan'] / t['native']:.2f} x)")
        return
    if args.large:
        rows = time_large_batches(seconds=args.seconds, repeats=max(3, args.repeats))
        print(f"{'ships':>6s} {'reset s':>8s} {'Cart reset s':>12s} {'us/ship-step':>13s} {'Cart us':>8s}")
        for r in rows:
            print(f"{r['ships']:6d} {r['reset']:8.3f} {r['cart_reset']:12.4f} "
                  f"{1e6 * r['step_per_ship']:13.3f} {1e6 * r['cart_step_per_ship']:8.4f}")
        first, last = rows[0], rows[-1]
        ratio = last["step_per_ship"] / first["step_per_ship"]
        print(f"per-ship step cost at {last['ships']} / at {first['ships']}: {ratio:.2f} (target <= 1.1); "
              f"reset of {last['ships']}: {last['reset']:.3f} s (target < 0.5 s)")
        return

    def pair(rate, ours, a_ours, cart, a_cart):
        r = [(rate(ours, a_ours, args.seconds), rate(cart, a_cart, args.seconds))
             for _ in range(args.repeats)]
        return float(np.median([x for x, _ in r])), float(np.median([y for _, y in r]))

    rng = np.random.default_rng(0)
    rows = []

    ours = gym.make(envs.ENV_ID)
    cart = gym.make("CartPole-v1")
    a_ours = [rng.uniform(-1, 1, (1,)).astype(np.float32) for _ in range(1000)]
    a_cart = [int(x) for x in rng.integers(0, 2, 1000)]
    _rate_single(ours, a_ours, 0.2)  # warm up
    _rate_single(cart, a_cart, 0.2)
    r_ours, r_cart = pair(_rate_single, ours, a_ours, cart, a_cart)
    rows.append(("single env (gymnasium.make)", 1, r_ours, r_cart, "one"))

    for n in (1, 64, 1024, 4096):
        ours = gym.make_vec(envs.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
        cart = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
        a_ours = [rng.uniform(-1, 1, (n, 1)).astype(np.float32) for _ in range(20)]
        a_cart = [rng.integers(0, 2, n) for _ in range(20)]
        _rate_vector(ours, a_ours, 0.2)
        _rate_vector(cart, a_cart, 0.2)
        r_ours, r_cart = pair(_rate_vector, ours, a_ours, cart, a_cart)
        rows.append(("vector env (vector_entry_point)", n, r_ours, r_cart, _step_kind(ours)))
        ours.close()
        cart.close()

    print(f"{'case':34s} {'N':>5s} {'lubberline steps/s':>19s} {'CartPole steps/s':>17s} "
          f"{'us/step ours':>13s} {'us/step Cart':>13s} {'ns/ship-step':>13s} {'ratio':>6s}  "
          "threads at the end")
    for name, n, a, b, kind in rows:
        print(f"{name:34s} {n:5d} {a:19,.0f} {b:17,.0f} {1e6 * n / a:13.1f} {1e6 * n / b:13.1f} "
              f"{1e9 / a:13.1f} {a / b:6.3f}  {kind}")
    print("targets (issue 23): single env ratio >= 1.0; vector env at N = 1024 ratio >= 0.4 on one "
          "thread (LUBBERLINE_THREADS=serial), >= 0.6 idle with the timed thread choice, >= 0.35 with one "
          "busy process (--load 1)")


if __name__ == "__main__":
    main()
