"""Float32 wave gains against float64: the wave sum's time, and how far the motion moves.

The waves' gains (plant.WaveResponse.gain_re, gain_im: 7 states x M components a ship) are stored as
float32 (plant.seaway.GAIN_DTYPE) and widened to float64 where plant.seaway.wave_increment multiplies
them with the phasors, which stay float64 (their rotation must keep |z| = 1 over an episode): a
ship's substep reads 1.4 kB of wave data at 16 components instead of the 2.3 kB of float64 gains.
This script measures both sides of that choice on this machine:

- **Speed.** plant.seaway.wave_increment, compiled here as the kernel inlines it, run tile by tile
  (envs.kernel's hull tile) over 1024, 4096 and 65,536 ships of random phasors and gains, the gains
  float64 and float32, on one thread and on two (numba's prange, half the ships each): the best ns
  per ship of ``--repeats`` batches.
- **The floor.** Main memory's read rate on this machine (a compiled sum of a 256 MB float32 array,
  one thread and two) and the least time a ship's substep of the wave sum takes when its data
  (:func:`wave_bytes`) streams from main memory at that rate, as at 65,536 ships: the part of a large
  batch's step that no arithmetic saves.
- **Error.** ``--seeds`` ships of each registered sea (envs.ENV_ID's and envs.ROUGH_ENV_ID's ship,
  sea and step) for 600 s under the sea's tuned PD on the true heading (plant.step, the command
  sampled each step), twice from the same waves: with the gains float64
  (``plant.wave_response(..., gain_dtype=numpy.float64)``) and float32 (the default). It prints the
  largest relative difference over the ships of the heading's RMS and maximum, the yaw rate's RMS
  and the roll's RMS and maximum (the statistics the physics tests check), and of their means.

Usage: ``python benchmarks/float32_gains.py [--repeats 5] [--seeds 64]``
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import autopilot
import envs
import plant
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
    gains = rng.normal(size=(2, seaway.N_STATES, components, ships))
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


@numba.njit(fastmath=True)  # fastmath: the sum may be reordered, so it runs in vector lanes
def _sum(values):
    total = 0.0
    for i in range(values.size):
        total += values[i]
    return total


@numba.njit(parallel=True)
def _read_two_threads(values):
    half = values.size // 2
    totals = np.zeros(2)
    for k in numba.prange(2):
        totals[k] = _sum(values[k * half:(k + 1) * half])
    return totals.sum()


def time_memory_read(megabytes: int = 256, repeats: int = 5) -> dict[str, float]:
    """Main memory's read rate, GB/s: the best of ``repeats`` sums of a float32 array of ``megabytes``
    (far beyond the caches), on one thread and on two."""
    values = np.ones(megabytes * 2**20 // 4, dtype=np.float32)
    out = {}
    for name, run in (("one thread", _sum), ("two threads", _read_two_threads)):
        run(values)
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            run(values)
            best = min(best, time.perf_counter() - start)
        out[name] = values.nbytes / best / 1e9
    return out


def wave_bytes(components: int = 16, gain_itemsize: int = 4) -> int:
    """Bytes of memory traffic a ship's substep of the wave sum makes: the 7 states' complex gains read,
    the phasors (float64) read and written, the rotations (float64) read."""
    return components * (2 * seaway.N_STATES * gain_itemsize + 2 * 2 * 8 + 2 * 8)


def _statistics(seeds: int, gain_dtype: type, **keywords) -> dict[str, np.ndarray]:
    """Per ship: the heading's RMS and maximum, the yaw rate's RMS, the roll's RMS and maximum."""
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    pd = autopilot.tune(config.ship, weight=config.weight).controller  # (its rudder limit: the config's)
    batch = plant.ShipBatch.from_ship(config.ship, seeds, config.dt)
    waves = plant.sample_waves(config.sea_state, batch, np.random.default_rng(0), config.wave_components)
    response = plant.wave_response(batch, waves, gain_dtype=gain_dtype)
    state = plant.initial_state(batch)
    steps = round(600.0 / config.dt)
    heading, rate, roll = (np.empty((steps, seeds)) for _ in range(3))
    for k in range(steps):
        command = pd.command(state.heading, state.yaw_rate)  # (the ordered course 0)
        state = plant.step(batch, state, command, waves=response, time=k * config.dt)
        heading[k], rate[k], roll[k] = state.heading, state.yaw_rate, state.roll
    return {"heading RMS": _rms(heading), "heading max": np.abs(heading).max(axis=0),
            "yaw rate RMS": _rms(rate), "roll RMS": _rms(roll), "roll max": np.abs(roll).max(axis=0)}


def _rms(values: np.ndarray) -> np.ndarray:
    return np.sqrt((values**2).mean(axis=0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed batches a figure (the best is kept)")
    parser.add_argument("--seeds", type=int, default=64, help="ships a sea for the statistics")
    args = parser.parse_args()
    for name in ("repeats", "seeds"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    print(f"wave sum, 16 components, tiles of {_TILE} ships: ns per ship a substep (numba threads: "
          f"{numba.get_num_threads()})")
    print(f"{'ships':>6} {'threads':>12} {'float64':>8} {'float32':>8} {'ratio':>6}")
    for ships in (1024, 4096, 65536):
        t = time_wave_sum(ships, repeats=args.repeats)
        for name in ("one thread", "two threads"):
            a, b = t[("float64", name)], t[("float32", name)]
            print(f"{ships:6d} {name:>12} {a:8.1f} {b:8.1f} {b / a:6.2f}")
    rate = time_memory_read(repeats=args.repeats)
    print(f"main memory's read rate (a 256 MB array summed): {rate['one thread']:.1f} GB/s on one thread, "
          f"{rate['two threads']:.1f} on two")
    for dtype in (np.float64, np.float32):
        size = wave_bytes(gain_itemsize=np.dtype(dtype).itemsize)
        print(f"  {np.dtype(dtype).name} gains: {size} bytes a ship-substep read or written; streamed "
              f"from main memory (65,536 ships) at that rate, at least {size / rate['one thread']:.0f} ns a "
              f"ship on one thread, {size / rate['two threads']:.0f} on two")
    for env_id, keywords in ((envs.ENV_ID, {}), (envs.ROUGH_ENV_ID, {"sea_state": envs.ROUGH_SEA_STATE})):
        exact = _statistics(args.seeds, np.float64, **keywords)
        rounded = _statistics(args.seeds, np.float32, **keywords)
        print(f"{env_id}'s ship and sea, {args.seeds} ships of 600 s: float32 gains against float64")
        print(f"  {'statistic':<18} {'mean (float64)':>15} {'largest rel. diff. a ship':>26} "
              f"{'rel. diff. of the mean':>23}")
        for key, values in exact.items():
            other = rounded[key]
            ship = np.max(np.abs(other - values) / np.abs(values))
            mean = abs(other.mean() - values.mean()) / abs(values.mean())
            print(f"  {key:<18} {values.mean():15.6g} {ship:26.2e} {mean:23.2e}")


if __name__ == "__main__":
    main()
