"""What float32 wave gains would give: the wave sum's time, and the error of the statistics.

The waves' gains (plant.WaveResponse.gain_re, gain_im: 7 states x M components a ship, 1.8 kB of
the 2.3 kB of wave data a ship reads every substep at 16 components) are float64. Stored as
float32 (and widened to float64 where plant.seaway.wave_increment multiplies them with the phasors,
which stay float64: their rotation must keep |z| = 1 over an episode), a ship's substep would read
1.4 kB. This script measures both sides of that choice on this machine, without changing the
package:

- **Speed.** plant.seaway.wave_increment, compiled here as the kernel inlines it, run tile by tile
  (512 ships, as envs.kernel's hull) over 1024, 4096 and 65,536 ships of random phasors and gains,
  the gains float64 and float32, on one thread and on two (numba's prange, half the ships each):
  the best ns per ship of ``--repeats`` batches.
- **Error.** The tuned PD of each registered sea (envs.ENV_ID, envs.ROUGH_ENV_ID) over ``--seeds``
  episodes of 600 s in one vector env, twice from the same seeds: with the gains as built and with
  the gains rounded to float32 after the reset (through the co-simulation's views of the compiled
  step's gains, a private attribute: the rounded values are exactly what float32 storage would feed
  the float64 sums). It prints the largest relative difference over the ships of J, the RMS and
  maximum of the true course error, the compass error's RMS, and the roll's RMS and maximum (the
  statistics the physics tests check), and of the mean of each over the ships.

Usage: ``python benchmarks/float32_gains.py [--repeats 5] [--seeds 64]``
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import autopilot
import envs
from envs import kernel
from plant import seaway

_TILE = kernel._TILE  # ships a tile of the compiled step's hull
_wave_increment = numba.njit(seaway.wave_increment)


@numba.njit
def _serial(z_re, z_im, rot_re, rot_im, gain_re, gain_im, count):
    n = z_re.shape[1]
    w = np.empty((7, _TILE))
    for _ in range(count):
        for lo in range(0, n, _TILE):
            _wave_increment(lo, min(lo + _TILE, n), z_re, z_im, rot_re, rot_im, gain_re, gain_im, w)


@numba.njit(parallel=True)
def _two_threads(z_re, z_im, rot_re, rot_im, gain_re, gain_im, count):
    n = z_re.shape[1]
    for half in numba.prange(2):
        w = np.empty((7, _TILE))
        first, end = half * n // 2, (half + 1) * n // 2
        for _ in range(count):
            for lo in range(first, end, _TILE):
                _wave_increment(lo, min(lo + _TILE, end), z_re, z_im, rot_re, rot_im, gain_re, gain_im, w)


def time_wave_sum(ships: int, components: int = 16, repeats: int = 5) -> dict[tuple[str, str], float]:
    """Best ns per ship of the wave sum, by (gains' dtype, "one thread" or "two threads")."""
    rng = np.random.default_rng(0)
    phase = rng.uniform(0.0, 2.0 * np.pi, (components, ships))
    turn = rng.uniform(0.02, 0.1, (components, ships))  # omega_e h, rad
    z_re, z_im, rot_re, rot_im = np.cos(phase), np.sin(phase), np.cos(turn), np.sin(turn)
    gains = rng.normal(size=(2, 7, components, ships))
    count = max(1, 2_000_000 // ships)  # substeps a batch
    out = {}
    for dtype in (np.float64, np.float32):
        gain_re, gain_im = gains[0].astype(dtype), gains[1].astype(dtype)
        for name, run in (("one thread", _serial), ("two threads", _two_threads)):
            run(z_re, z_im, rot_re, rot_im, gain_re, gain_im, 1)  # compiled for these types
            best = np.inf
            for _ in range(repeats):
                start = time.perf_counter()
                run(z_re, z_im, rot_re, rot_im, gain_re, gain_im, count)
                best = min(best, (time.perf_counter() - start) / (count * ships))
            out[(np.dtype(dtype).name, name)] = best * 1e9
    return out


def _statistics(seeds: list[int], round_gains: bool, **keywords) -> dict[str, np.ndarray]:
    """Per seed: J, RMS and max of the true course error, compass error RMS, roll RMS and max."""
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    tuned = autopilot.tune(config.ship, weight=config.weight)
    policy = tuned.controller.policy(rudder_limit=config.rudder_limit)
    env = envs.CourseKeepingVectorEnv(num_envs=len(seeds), **keywords)
    try:
        policy.reset()
        obs, info = env.reset(seed=seeds)
        if round_gains:
            response = env._sim.response  # (private) views of the compiled step's gains
            for gains in (response.gain_re, response.gain_im):
                gains[...] = gains.astype(np.float32)
        sums = {k: np.zeros(len(seeds)) for k in ("J", "e2", "c2", "roll2")}
        peaks = {k: np.zeros(len(seeds)) for k in ("e", "roll")}
        steps = env.max_episode_steps
        for _ in range(steps):
            obs, reward, _, _, info = env.step(np.asarray(policy(obs)).reshape(-1, 1))
            sums["J"] -= reward
            sums["e2"] += info["true_error"] ** 2
            sums["c2"] += info["compass_error"] ** 2
            sums["roll2"] += info["roll"] ** 2
            peaks["e"] = np.maximum(peaks["e"], np.abs(info["true_error"]))
            peaks["roll"] = np.maximum(peaks["roll"], np.abs(info["roll"]))
    finally:
        env.close()
    return {"J": sums["J"], "true error RMS": np.sqrt(sums["e2"] / steps), "true error max": peaks["e"],
            "compass error RMS": np.sqrt(sums["c2"] / steps), "roll RMS": np.sqrt(sums["roll2"] / steps),
            "roll max": peaks["roll"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed batches a figure (the best is kept)")
    parser.add_argument("--seeds", type=int, default=64, help="episodes a sea for the statistics")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    if args.seeds < 1:
        parser.error(f"--seeds must be at least 1, got {args.seeds}")
    print(f"wave sum, 16 components, tiles of {_TILE} ships: ns per ship a substep (numba threads: "
          f"{numba.get_num_threads()})")
    print(f"{'ships':>6} {'threads':>12} {'float64':>8} {'float32':>8} {'ratio':>6}")
    for ships in (1024, 4096, 65536):
        t = time_wave_sum(ships, repeats=args.repeats)
        for name in ("one thread", "two threads"):
            a, b = t[("float64", name)], t[("float32", name)]
            print(f"{ships:6d} {name:>12} {a:8.1f} {b:8.1f} {b / a:6.2f}")
    seeds = list(range(200_000, 200_000 + args.seeds))
    for env_id, keywords in ((envs.ENV_ID, {}), (envs.ROUGH_ENV_ID, {"sea_state": envs.ROUGH_SEA_STATE})):
        exact = _statistics(seeds, False, **keywords)
        rounded = _statistics(seeds, True, **keywords)
        if all(np.array_equal(exact[k], rounded[k]) for k in exact):
            raise RuntimeError("the rounded gains did not reach the compiled step (the co-simulation's "
                               "response no longer views its arrays?)")
        print(f"{env_id}, {len(seeds)} episodes: the gains rounded to float32 against float64")
        print(f"  {'statistic':<18} {'mean (float64)':>15} {'largest rel. diff. a ship':>26} "
              f"{'rel. diff. of the mean':>23}")
        for key, values in exact.items():
            other = rounded[key]
            ship = np.max(np.abs(other - values) / np.abs(values))
            mean = abs(other.mean() - values.mean()) / abs(values.mean())
            print(f"  {key:<18} {values.mean():15.6g} {ship:26.2e} {mean:23.2e}")


if __name__ == "__main__":
    main()
