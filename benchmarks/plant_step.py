"""Speed of plant.step and plant.wave_forcing beside gymnasium's CartPole, measured in one run.

Prints the time per call of

- ``plant.step`` (Mariner, second-order Nomoto, default gear) with and without input checks,
  calm water and with a wave forcing, at N = 1, 64, 1024 and 4096 ships;
- ``plant.wave_forcing`` (32 components) at the reference course (heading=None) and at the
  current heading;
- the Norrbin frigate (quadratic roll damping, lagged gear: substeps with the nonlinear corrector)
  at N = 1 and 1024;
- gymnasium's ``CartPoleEnv.step`` (unwrapped) and ``CartPoleVectorEnv.step`` at the same N;

and the ratio CartPole time / plant time (> 1: plant.step is faster than CartPole's step).

Usage: ``python benchmarks/plant_step.py [--seconds 0.5]``
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleEnv, CartPoleVectorEnv

import plant


def _per_call(fn: Callable[[], object], seconds: float) -> float:
    """Seconds per call of fn, the best of three runs of about seconds / 3 each."""
    fn()
    n = 1
    while True:  # calibrate
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt > 0.02:
            break
        n *= 4
    reps = max(1, int(n * seconds / 3 / dt))
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best = min(best, (time.perf_counter() - t0) / reps)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seconds", type=float, default=0.5, help="time per measurement, s")
    args = parser.parse_args()
    sec = args.seconds

    cart = CartPoleEnv()
    cart.reset(seed=0)

    def cart_step() -> None:
        _, _, term, trunc, _ = cart.step(1)
        if term or trunc:
            cart.reset()

    t_cart = _per_call(cart_step, sec)
    print(f"CartPoleEnv.step (unwrapped): {t_cart * 1e6:8.2f} us")
    print()
    print(f"{'N':>5} {'step us':>9} {'no check':>9} {'+forcing':>9} {'waves ref':>10} {'waves psi':>10}"
          f" {'CartPoleVec':>12} {'ratio':>7}")
    ship = plant.presets.get("mariner")
    for n in (1, 64, 1024, 4096):
        batch = plant.ShipBatch.from_ship(ship, n, 0.1)
        state = plant.step(batch, plant.initial_state(batch), 0.05)
        u = np.full(n, 0.1)
        waves = plant.sample_waves(plant.SeaState(3.0, 9.0, 1.0), batch, np.random.default_rng(0),
                                   n_components=32)
        forcing = plant.wave_forcing(batch, waves, 1.0)
        t_step = _per_call(lambda b=batch, s=state, u=u: plant.step(b, s, u), sec)
        t_nock = _per_call(lambda b=batch, s=state, u=u: plant.step(b, s, u, check=False), sec)
        t_forc = _per_call(lambda b=batch, s=state, u=u, f=forcing: plant.step(b, s, u, f, check=False), sec)
        t_wref = _per_call(lambda b=batch, w=waves: plant.wave_forcing(b, w, 1.0), sec)
        t_wpsi = _per_call(lambda b=batch, w=waves, s=state: plant.wave_forcing(b, w, 1.0, s.heading), sec)
        vec = CartPoleVectorEnv(num_envs=n)
        vec.reset(seed=0)
        a = np.ones(n, dtype=np.int64)
        t_vec = _per_call(lambda v=vec, a=a: v.step(a), sec)
        print(f"{n:>5} {t_step * 1e6:9.2f} {t_nock * 1e6:9.2f} {t_forc * 1e6:9.2f} {t_wref * 1e6:10.2f}"
              f" {t_wpsi * 1e6:10.2f} {t_vec * 1e6:12.2f} {t_vec / t_step:7.2f}")
    print()
    frig = plant.presets.get("frigate-9")
    for n in (1, 1024):
        batch = plant.ShipBatch.from_ship(frig, n, 0.1)
        state = plant.step(batch, plant.initial_state(batch), 0.05)
        t = _per_call(lambda b=batch, s=state: plant.step(b, s, 0.1), sec)
        print(f"frigate-9 (Norrbin, {int(batch.substeps[0])} substeps, lagged gear), N = {n}: "
              f"{t * 1e6:.2f} us")
    b1 = plant.ShipBatch.from_ship(ship, 1, 0.1)
    s1 = plant.step(b1, plant.initial_state(b1), 0.05)
    t1 = _per_call(lambda: plant.step(b1, s1, 0.1), sec)
    print()
    print(f"ratio CartPoleEnv.step / plant.step at N = 1: {t_cart / t1:.2f}")


if __name__ == "__main__":
    main()
