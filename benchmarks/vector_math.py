"""What the vectorisable transcendental functions give the compiled step: speed and accuracy on this CPU.

numba vectorises a loop over ships only if it calls no scalar function, and its vector libm (Intel's
SVML, which ``intel-cmplr-lib-rt`` provides) needs an SVML-patched LLVM in llvmlite, which the llvmlite
wheels on PyPI do not have (``numba -s``: "llvmlite Using SVML Patched LLVM: False"; llvmlite's
``binding.has_svml`` is False): installing it changes nothing. envs.elementary's log and
compass.elementary's sin_cos and atan2 are plain arithmetic instead; this script measures them beside
libm's scalar calls in the same loop shape:

- ns per value in a loop of ``--ships`` numbers, and whether the loop's machine code uses the
  256-bit registers (``ymm``, 4 doubles);
- the largest error in units in the last place against libm (glibc's sin, cos and log, within an ulp
  of the truth) over ``--samples`` arguments: sin and cos of uniform angles in [-4 pi, 4 pi) (the
  compass's and Box-Muller's range), log of 1 - u of uniform u (Box-Muller's), atan2 of normal
  components (a compass heading's).

The same for the random streams' Philox4x64-10 (envs.streams): ns per ship for a reading's two
blocks, in a loop over ``--ships`` ships whose counters and keys are rows, with the 128-bit products as
one machine multiply (``streams.philox``, scalar) and as four products of 32-bit halves
(``streams.philox_lanes``, which the loop vectorises: the count of ``vpmuludq`` on ymm registers).

Usage: ``python benchmarks/vector_math.py [--samples 1000000] [--ships 1024]``
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from compass import compiled
from compass.elementary import atan2_finite
from envs import elementary, streams

_jit = numba.njit(nogil=True, error_model="numpy")
_atan2 = compiled.jit(atan2_finite, numba.njit(nogil=True, error_model="numpy", inline="always"))
# the counter's words as uint64 (numba types a mix of uint64 and int64 as float64)
_READING, _ZERO, _ONE = np.uint64(streams.READING), np.uint64(0), np.uint64(1)


@_jit
def libm_sin_cos(x, s, c):
    for i in range(x.shape[0]):
        s[i] = math.sin(x[i])
        c[i] = math.cos(x[i])


@_jit
def vector_sin_cos(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = elementary.sin_cos(x[i])


@_jit
def libm_log(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log(x[i])


@_jit
def libm_log1p(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log1p(x[i] - 1.0)


@_jit
def vector_log(x, out):
    for i in range(x.shape[0]):
        out[i] = elementary.log(x[i])


@_jit
def libm_atan2(y, x, out):
    for i in range(x.shape[0]):
        out[i] = math.atan2(y[i], x[i])


@_jit
def vector_atan2(y, x, out):
    for i in range(x.shape[0]):
        out[i] = _atan2(y[i], x[i])


def _reading_blocks(philox):
    """A loop over ships of a reading's two Philox blocks by ``philox``: counters, keys and words as rows."""
    def blocks(ships, out):
        for t in range(ships.shape[1]):
            k0, k1, episode, reading = ships[0, t], ships[1, t], ships[2, t], ships[3, t]
            out[0, t], out[1, t], out[2, t], out[3, t] = philox(reading, episode, _READING,
                                                                _ZERO, k0, k1)
            out[4, t], out[5, t], _, _ = philox(reading, episode, _READING, _ONE, k0, k1)
    return blocks


philox_128 = _jit(_reading_blocks(streams.philox))
philox_halves = _jit(_reading_blocks(streams.philox_lanes))


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in units in the last place of b."""
    return np.abs(a - b) / np.spacing(np.abs(b))


def _time(f, args, n: int, repeats: int = 7) -> float:
    f(*args)
    best = math.inf
    loops = max(1, 2_000_000 // n)
    for _ in range(repeats):
        start = time.thread_time()
        for _ in range(loops):
            f(*args)
        best = min(best, (time.thread_time() - start) / loops)
    return 1e9 * best / n


def _ymm(f, instruction: str = "") -> int | str:
    """Instructions on ymm registers in f's machine code, of ``instruction`` only if given ("cached" when
    numba loaded it from its cache, whose code it does not show: set NUMBA_CACHE_DIR to an empty
    directory to see it)."""
    if any(f.stats.cache_hits.values()):
        return "cached"
    return sum("ymm" in line and instruction in line for asm in f.inspect_asm().values()
               for line in asm.splitlines())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000, help="arguments of the accuracy check")
    parser.add_argument("--ships", type=int, default=1024, help="length of the timed loops")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    x = rng.uniform(-4 * math.pi, 4 * math.pi, args.samples)
    u = 1.0 - rng.integers(0, 2**53, args.samples) * 2.0**-53  # Box-Muller's 1 - u, in (0, 1]
    s0, c0, s1, c1 = (np.empty_like(x) for _ in range(4))
    libm_sin_cos(x, s0, c0)
    vector_sin_cos(x, s1, c1)
    l0, l1 = np.empty_like(u), np.empty_like(u)
    libm_log(u, l0)
    vector_log(u, l1)
    py, px = rng.normal(size=args.samples), rng.normal(size=args.samples)
    a0, a1 = np.empty_like(py), np.empty_like(py)
    libm_atan2(py, px, a0)
    vector_atan2(py, px, a1)
    print(f"accuracy against libm over {args.samples:,} arguments (max ulp, mean ulp):")
    for name, a, b in (("sin", s1, s0), ("cos", c1, c0), ("log", l1, l0), ("atan2", a1, a0)):
        e = ulps(a, b)
        print(f"  {name}: {e.max():.2f} ulp max, {e.mean():.3f} mean, {np.mean(a != b):.1%} differ")
    n = args.ships
    xs, us, ys, zs = x[:n].copy(), u[:n].copy(), py[:n].copy(), px[:n].copy()
    o1, o2 = np.empty(n), np.empty(n)
    print(f"ns per value in a loop of {n}, CPU time of this thread (compare within the run):")
    for name, f, fargs in (("libm sin + cos", libm_sin_cos, (xs, o1, o2)),
                           ("vector sin_cos", vector_sin_cos, (xs, o1, o2)),
                           ("libm log", libm_log, (us, o1)), ("libm log1p", libm_log1p, (us, o1)),
                           ("vector log", vector_log, (us, o1)), ("libm atan2", libm_atan2, (ys, zs, o1)),
                           ("vector atan2", vector_atan2, (ys, zs, o1))):
        print(f"  {name:15s} {_time(f, fargs, n):6.2f} ns   ymm in the machine code: {_ymm(f)}")
    ships = np.stack([rng.integers(0, 2**63, n, dtype=np.uint64) for _ in range(4)])
    words, check = np.empty((6, n), dtype=np.uint64), np.empty((6, n), dtype=np.uint64)
    philox_128(ships, words)
    philox_halves(ships, check)
    if not np.array_equal(words, check):
        raise RuntimeError("streams.philox and streams.philox_lanes differ")
    print(f"ns per ship for a reading's two Philox blocks in a loop of {n} ships:")
    for name, f in (("128-bit products", philox_128), ("32-bit halves", philox_halves)):
        print(f"  {name:17s} {_time(f, (ships, words), n):6.2f} ns   vpmuludq on ymm: {_ymm(f, 'vpmuludq')}")


if __name__ == "__main__":
    main()
