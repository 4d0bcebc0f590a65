"""Where a ship-step of the compiled step goes: ns per ship-step by stage, against the machine's peak.

Times the compiled drivers of envs/kernel.py on one thread (the serial build) for a vector env of
``--ships`` ships: the whole step (:data:`envs.kernel.step`), and its three stages run alone, the gear
and hull (:data:`envs.kernel.step_hull`), the readings' normals (:data:`envs.kernel.draw`) and the
sensing (:data:`envs.kernel.sense`). Each figure is the best of ``--repeats`` batches of CPU time of
this thread (``time.thread_time``: on a shared machine the time the scheduler gives to others is not
counted; caches shared with them still are, so compare figures of one run). The sensing is then
split into its parts by timing it cumulatively up to each (:func:`_sensing_upto`): the angles' sines and
cosines, the compass chain's components, the headings, the outputs (rate, cost, observation, info), and
their sum beside the sensing's own time (compiled apart, the restated parts' code differs a little
from the kernel's: the parts are a guide, the stages' figures the measure).

The fraction of peak counts the floating-point operations of a ship-step once, by hand, from the
formulas (:func:`flops`: additions, multiplications, divisions and square roots of doubles, each one;
comparisons and selects not counted; atan2 and hypot as 40 and 10), and divides by the
machine's peak double-precision rate: ``--lanes`` doubles an instruction (4 with AVX2), ``--fma``
fused multiply-add units a core (2 on Zen 3 and most x86 cores since Haswell), 2 operations an FMA, at
the clock ``--ghz`` (default: the highest ``cpu MHz`` of /proc/cpuinfo, else 3.0), one core.

Usage: ``python benchmarks/kernel_stages.py [--ships 1024] [--waves 16] [--repeats 15] [--ghz G]``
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
from envs.layout import row_width


def flops(waves: int, substeps: int = 1, nonlinear: bool = True) -> dict[str, int]:
    """Floating-point operations of one ship-step by stage, counted from the formulas.

    Parameters
    ----------
    waves : int
        Wave components M.
    substeps : int
        Substeps per step.
    nonlinear : bool
        The predictor and corrector of a nonlinear hull run.

    Returns
    -------
    dict
        ``hull``, ``draw``, ``sense`` and ``total``.
    """
    # a substep: 7 rows of 13 products and 12 sums, the wave increment added; the nonlinear terms
    # (Norrbin's and the roll's, 8 each, twice) and the corrector (7 rows of 2 products and 2 sums)
    row = 7 * (13 + 12 + 1) + ((2 * 16 + 7 * 4 + 14) if nonlinear else 0)
    # the waves: per component 7 gains times a complex phasor's real part (2 products, 2 sums), and the
    # phasor's rotation (4 products, 2 sums)
    sea = waves * (7 * 4 + 6)
    gear = 12  # the command's clip and scale, the gear's end point
    hull = substeps * (row + sea) + gear
    # Box-Muller of 3 pairs: log (30), sqrt and 2 products, sin_cos (reduction 7, polynomials 36,
    # quadrant 4), 2 products
    draw = 3 * (30 + 3 + 47 + 2)
    # the sensing: 7 sin_cos (47 each), the field in body axes and Poisson's equations (about 60), the
    # levelling of 3 readings (12 each), 3 atan2 (arithmetic, about 40 each), the heading's wraps (6 of 6),
    # hypot (10) and 4 divisions and products of the heading's sin and cos, the cost's Hermite integral (20),
    # the observation's 6 products and sums
    sense = 7 * 47 + 60 + 3 * 12 + 3 * 40 + 6 * 6 + 10 + 8 + 20 + 6
    return {"hull": hull, "draw": draw, "sense": sense, "total": hull + draw + sense}


def _ghz() -> float:
    try:
        with open("/proc/cpuinfo") as f:
            mhz = [float(line.split(":")[1]) for line in f if line.startswith("cpu MHz")]
        return max(mhz) / 1000.0 if mhz else 3.0
    except OSError:
        return 3.0


def _ns_per_ship(f, args: tuple, n: int, repeats: int) -> float:
    f(*args)  # compile or load
    calls = max(1, 50_000 // n)
    best = float("inf")
    for _ in range(repeats):
        start = time.thread_time()
        for _ in range(calls):
            f(*args)
        best = min(best, (time.thread_time() - start) / calls)
    return 1e9 * best / n


@numba.njit(nogil=True, error_model="numpy")
def _sensing_upto(part, work, rows, obs, info):
    """The sensing of all ships as envs.kernel._sense_span runs it (tile after tile, _sense_tile's stages,
    restated here: a change of the tile must be made here too; tests/envs/test_kernel.py checks that all
    four stages give the kernel's sensing bit for bit) up to and including its ``part``-th stage,
    0: the angles' sines and cosines (_levelling), 1: the readings' components (the compass chain, its
    inputs gathered), 2: the three headings (and the look for non-finite components), 3: the rate, cost,
    observation and info (_outputs). Returns a sum of the results, so that none of the work is dropped as
    unused."""
    w, n, k = work, rows.shape[0], kernel
    state, noise, poisson, given, p, f = w.state, w.noise, w.poisson, w.given, w.sensing, w.switches
    chain = np.empty((k._C_ROWS, k._SENSE_WIDTH))
    used = 0.0
    for lo in range(0, n, k._SENSE_TILE):
        m = min(lo + k._SENSE_TILE, n) - lo
        k._levelling(lo, lo + m, rows, state, noise, given, p, f, chain)
        used += chain[k._C_ANGLE, m - 1] + chain[k._C_SIN, m - 1] + chain[k._C_COS + 6, m - 1]
        if part == 0:
            continue
        for t in range(m):
            i, j = rows[lo + t], lo + t
            for r in range(3):
                chain[k._C_NOISE + r, t] = noise[j, r]
            for r in range(12):
                chain[k._C_POISSON + r, t] = poisson[i, r]
        for t in range(m):
            c = k._components_at(t, chain, p, f)
            chain[k._C_XY, t], chain[k._C_XY + 1, t], chain[k._C_XY + 2, t] = c[0], c[1], c[2]
            chain[k._C_XY + 3, t], chain[k._C_XY + 4, t], chain[k._C_XY + 5, t] = c[3], c[4], c[5]
        used += chain[k._C_XY, 0] + chain[k._C_XY + 5, m - 1]
        if part == 1:
            continue
        for r in range(3):
            for t in range(m):
                chain[k._C_HEADING + r, t] = k._heading_of_finite(chain[k._C_XY + 2 * r, t],
                                                                  chain[k._C_XY + 2 * r + 1, t])
        finite = True
        for r in range(6):
            for t in range(m):
                finite &= abs(chain[k._C_XY + r, t]) < math.inf
        used += chain[k._C_HEADING, 0] + chain[k._C_HEADING + 2, m - 1] + finite
        if part == 2:
            continue
        k._outputs(lo, lo + m, rows, chain, state, noise, w.ref, w.time, True, p, f, obs, info, w.memory)
        used += obs[lo, 0]
    return used


def measure(ships: int, waves: int, repeats: int) -> dict[str, float]:
    """ns per ship-step of the whole step and of its stages (one thread), for ``ships`` ships."""
    env = gym.make_vec(envs.ENV_ID, num_envs=ships, wave_components=waves,
                       vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    sim = env.unwrapped._sim  # the co-simulation's arrays, as the compiled step sees them
    work, rows = sim._work, sim._all
    action = np.random.default_rng(0).uniform(-1.0, 1.0, ships)
    obs = np.empty((ships, 6), dtype=np.float32)
    # the info matrix as the co-simulation lays it out (rows row_width(n) long: a power-of-two
    # stride would map a ship's rows onto the same cache sets)
    info = np.empty((len(kernel.INFO_FIELDS), row_width(ships)))
    out = {
        "step": _ns_per_ship(kernel.step, (1, work, action, obs, info), ships, repeats),
        "hull": _ns_per_ship(kernel.step_hull, (1, work, action), ships, repeats),
        "draw": _ns_per_ship(kernel.draw, (1, rows, sim._keys, sim._episodes, sim._readings, sim._noise),
                             ships, repeats),
        "sense": _ns_per_ship(kernel.sense, (1, work, rows, True, obs, info), ships, repeats),
    }
    upto = [_ns_per_ship(_sensing_upto, (part, work, rows, obs, info), ships, repeats) for part in range(4)]
    out["levelling"], out["components"], out["headings"] = upto[0], upto[1] - upto[0], upto[2] - upto[1]
    out["outputs"], out["parts"] = upto[3] - upto[2], upto[3]
    out["substeps"] = int(sim._hull.substeps)
    env.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ships", type=int, default=1024)
    parser.add_argument("--waves", type=int, default=16, help="wave components M")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--ghz", type=float, default=None, help="clock for the peak, GHz")
    parser.add_argument("--lanes", type=int, default=4, help="doubles a vector instruction")
    parser.add_argument("--fma", type=int, default=2, help="FMA units a core")
    args = parser.parse_args()
    for name in ("ships", "waves", "repeats", "lanes", "fma"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    ghz = args.ghz or _ghz()
    peak = ghz * args.lanes * args.fma * 2.0  # flops per ns, one core
    t = measure(args.ships, args.waves, args.repeats)
    count = flops(args.waves, t["substeps"])
    print(f"{args.ships} ships, M = {args.waves}, {t['substeps']} substep(s), one thread "
          f"(LUBBERLINE_THREADS={os.environ.get('LUBBERLINE_THREADS', 'auto')} does not matter here); "
          f"peak {peak:.0f} flop/ns ({ghz:.2f} GHz x {args.lanes} lanes x {args.fma} FMA x 2)")
    print(f"{'stage':6s} {'ns/ship-step':>13s} {'share':>6s} {'flops':>6s} {'of peak':>8s}")
    for name, key in (("hull", "hull"), ("draw", "draw"), ("sense", "sense"), ("step", "total")):
        ns = t[name]
        print(f"{name:6s} {ns:13.1f} {ns / t['step']:6.0%} {count[key]:6d} {count[key] / ns / peak:8.1%}")
    print("the sensing by part (differences of cumulative runs: within the noise of the times):")
    for name in ("levelling", "components", "headings", "outputs"):
        print(f"  {name:10s} {t[name]:8.1f} ns {t[name] / t['sense']:6.0%}")
    print(f"  (the restated parts in all {t['parts']:.1f} ns, the sensing {t['sense']:.1f} ns: "
          "compiled apart, their code differs a little)")


if __name__ == "__main__":
    main()
