"""What vectorised transcendental functions would give the compiled step: speed and accuracy on this CPU.

Half of a ship-step is libm (benchmarks/kernel_stages.py): the Box-Muller normals (envs.streams: log1p,
cos, sin) and the compass's angles (compass.readings.three_headings: cos and sin of the heading, roll and
pitch; atan2 of three headings). numba vectorises a loop over ships only if it calls no scalar
function, and its vector libm (Intel's SVML) needs an SVML-patched LLVM in llvmlite, which the
llvmlite wheels on PyPI do not have (``numba -s``: "llvmlite Using SVML Patched LLVM: False"), so
``intel-cmplr-lib-rt`` changes nothing. This script measures the alternative: sin, cos and log written
branch-free in numba's subset (Cody-Waite reduction by pi/2 in three parts, the Taylor polynomials on
[-pi/4, pi/4]; the exponent split off the argument's bits and 2 atanh of the mantissa's (m - 1) / (m + 1)),
so that LLVM vectorises the loop, beside libm's scalar calls in the same loop shape:

- ns per value, libm and the vectorisable version, and whether the loop's machine code uses the
  256-bit registers (``ymm``, 4 doubles);
- the largest error in units in the last place against libm (glibc's correctly rounded-in-practice
  sin, cos, log: within 1 ulp of the truth) over ``--samples`` arguments: sin and cos of uniform angles
  in [-4 pi, 4 pi) (the compass's and Box-Muller's range), log of uniform numbers in (0, 1].

The functions here are a measurement, not the kernel's: adopting them changes every noisy trajectory in
the last bits (issue 23: "The numbers change, once, knowingly").

Usage: ``python benchmarks/vector_math.py [--samples 1000000] [--ships 1024]``
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_jit = numba.njit(nogil=True, error_model="numpy")
_inline = numba.njit(nogil=True, error_model="numpy", inline="always")

# pi / 2 in three parts: the first two with 33 significant bits (n * part exact for |n| < 2**20).
_TWO_OVER_PI = 2.0 / math.pi
_P1, _P2, _P3 = 1.5707963267341256, 6.077100506303966e-11, 2.0222662487959506e-21
_SIN = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9))  # x^3 .. x^17
_COS = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(1, 10))  # x^2 .. x^18
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm's split of ln 2
_ATANH = tuple(1.0 / (2 * k + 1) for k in range(1, 12))  # s^3 .. s^23
_SQRT_HALF = math.sqrt(0.5)


@intrinsic
def _bits(typingctx, x):
    """The 64 bits of a float64 as an int64 (a bitcast LLVM vectorises)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _double(typingctx, n):
    """The float64 whose 64 bits are the int64 n."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@_inline
def _reduced(x):
    """x - n pi / 2 in [-pi/4, pi/4] and the quadrant n (Cody-Waite, three parts)."""
    n = np.rint(x * _TWO_OVER_PI)
    r = ((x - n * _P1) - n * _P2) - n * _P3
    return r, np.int64(n)


@_inline
def _kernels(r):
    """sin r and cos r on [-pi/4, pi/4] (Taylor polynomials, Horner)."""
    s = r * r
    a = _SIN
    c = _COS
    ps = a[0] + s * (a[1] + s * (a[2] + s * (a[3] + s * (a[4] + s * (a[5] + s * (a[6] + s * a[7]))))))
    pc = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * (c[5] + s * (c[6] + s * (c[7]
                                                                                             + s * c[8])))))))
    return r + r * s * ps, 1.0 + s * pc


@_inline
def sin_cos(x):
    """(sin x, cos x), branch-free (selects by the quadrant)."""
    r, n = _reduced(x)
    s, c = _kernels(r)
    q = n & 3
    sv = c if (q & 1) else s
    cv = s if (q & 1) else c
    sv = -sv if (q & 2) else sv
    cv = -cv if ((q + 1) & 2) else cv
    return sv, cv


@_inline
def log(x):
    """ln x for finite x > 0 (normal numbers), branch-free."""
    b = _bits(x)
    e = (b >> 52) - 1023
    m = _double((b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # in [1, 2)
    big = m > 2.0 * _SQRT_HALF
    m = m * 0.5 if big else m
    e = e + 1 if big else e
    f = m - 1.0
    s = f / (m + 1.0)
    z = s * s
    a = _ATANH
    p = a[0] + z * (a[1] + z * (a[2] + z * (a[3] + z * (a[4] + z * (a[5] + z * (a[6] + z * (a[7] + z * (
        a[8] + z * (a[9] + z * a[10])))))))))
    k = float(e)
    # ln m = 2 atanh s = f - (f^2 / 2 - s (f^2 / 2 + R)), R = 2 (s^2 / 3 + s^4 / 5 + ...) (fdlibm's e_log.c)
    hf = 0.5 * f * f
    r = 2.0 * z * p
    return k * _LN2_HI - ((hf - (s * (hf + r) + k * _LN2_LO)) - f)


@_jit
def libm_sin_cos(x, s, c):
    for i in range(x.shape[0]):
        s[i] = math.sin(x[i])
        c[i] = math.cos(x[i])


@_jit
def vector_sin_cos(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sin_cos(x[i])


@_jit
def libm_log(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log(x[i])


@_jit
def vector_log(x, out):
    for i in range(x.shape[0]):
        out[i] = log(x[i])


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in units in the last place of b."""
    return np.abs(a - b) / np.spacing(np.abs(b))


def _time(f, args, n: int, repeats: int = 7) -> float:
    f(*args)
    best = math.inf
    loops = max(1, 2_000_000 // n)
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(loops):
            f(*args)
        best = min(best, (time.perf_counter() - start) / loops)
    return 1e9 * best / n


def _ymm(f) -> int:
    return sum(asm.count("ymm") for asm in f.inspect_asm().values())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000, help="arguments of the accuracy check")
    parser.add_argument("--ships", type=int, default=1024, help="length of the timed loops")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    x = rng.uniform(-4 * math.pi, 4 * math.pi, args.samples)
    u = 1.0 - rng.random(args.samples)  # (0, 1], as Box-Muller's 1 - u
    s0, c0, s1, c1 = (np.empty_like(x) for _ in range(4))
    libm_sin_cos(x, s0, c0)
    vector_sin_cos(x, s1, c1)
    l0, l1 = np.empty_like(u), np.empty_like(u)
    libm_log(u, l0)
    vector_log(u, l1)
    print(f"accuracy against libm over {args.samples:,} arguments (max ulp, mean ulp):")
    for name, a, b in (("sin", s1, s0), ("cos", c1, c0), ("log", l1, l0)):
        e = ulps(a, b)
        print(f"  {name}: {e.max():.2f} ulp max, {e.mean():.3f} mean, {np.mean(a != b):.1%} differ")
    n = args.ships
    xs, us = x[:n].copy(), u[:n].copy()
    o1, o2 = np.empty(n), np.empty(n)
    print(f"ns per value in a loop of {n} (this machine, shared: compare within the run):")
    for name, f, fargs in (("libm sin + cos", libm_sin_cos, (xs, o1, o2)),
                           ("vector sin_cos", vector_sin_cos, (xs, o1, o2)),
                           ("libm log", libm_log, (us, o1)), ("vector log", vector_log, (us, o1))):
        print(f"  {name:15s} {_time(f, fargs, n):6.2f} ns   ymm in the machine code: {_ymm(f)}")


if __name__ == "__main__":
    main()
