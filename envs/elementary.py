"""The logarithm, sine and cosine in plain arithmetic, for compiled loops that LLVM vectorises.

libm's functions are calls: a compiled loop over ships that calls one runs one ship after another,
and numba's vector libm (Intel's SVML) needs an SVML-patched LLVM, which llvmlite's wheels lack. The
functions here are branch-free arithmetic (selects, bit operations on the float's word, no integer
conversion, which AVX2 has no vector instruction for), inlined into the loop by numba, so that a loop
of them runs four ships an instruction:

- ``log``: fdlibm's arrangement (Sun Microsystems 1993, e_log.c): x = 2^k m with m in
  [sqrt(1/2), sqrt(2)), ln m = 2 atanh(f / (2 + f)) with f = m - 1, the series of atanh to its
  eleventh term (the remainder is below 1e-19 of the value), k ln 2 added in two parts;
- ``sin_cos``: compass.elementary.sin_cos_reduced compiled (the compass's formula: Cody & Waite's
  reduction, Taylor polynomials), so that the compass's cosines and sines computed here are its own.

Both are within 1 ulp of glibc's (tests/envs/test_elementary.py; benchmarks/vector_math.py measures
the accuracy and the speed). envs.streams draws its normals with them, envs.kernel the compass's
cosines and sines.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from compass import compiled
from compass.elementary import SIN_COS_LIMIT, sin_cos_reduced

from . import compilation

__all__ = ["SIN_COS_LIMIT", "log", "sin_cos"]

_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")
sin_cos = compiled.jit(sin_cos_reduced, _inline)
"""compass.elementary.sin_cos_reduced compiled for inlining: (sin x, cos x) for abs(x) < SIN_COS_LIMIT."""


@intrinsic
def _bits(typingctx, x):
    """The 64 bits of a float64 as an int64 (an LLVM bitcast, which a vectorised loop keeps in registers)."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _double(typingctx, n):
    """The float64 whose 64 bits are those of the int64 n."""
    def codegen(context, builder, sig, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


# ln 2 in two parts (the first with its low bits zero: k times it is exact), fdlibm's e_log.c
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_SQRT_TWO = math.sqrt(2.0)
_MANTISSA = 0x000FFFFFFFFFFFFF
_EXPONENT_ONE = 0x3FF0000000000000  # the exponent bits of 1.0
_EXPONENT_FLOAT = 0x4330000000000000  # of 2**52
_EXPONENT_BIAS = 4503599627370496.0 + 1023.0  # 2**52 + the exponent's bias
# 1 / (2k + 1) for k = 1..11: 2 atanh s = 2 s (1 + s^2 / 3 + s^4 / 5 + ...), abs(s) < 0.172 here
_A1, _A2, _A3, _A4, _A5, _A6, _A7, _A8, _A9, _A10, _A11 = (1.0 / (2 * k + 1) for k in range(1, 12))

@_inline
def log(x):
    """ln x of a positive normal float64 (no branch, no call).

    Parameters
    ----------
    x : float
        A positive normal number (envs.streams: 1 - u of a uniform u, at least 2**-53). Zero,
        subnormal, negative and non-finite numbers are outside its domain (no check: the hot path).

    Returns
    -------
    float
        ln x, within 1 ulp of libm's.
    """
    b = _bits(x)
    # the exponent as a float: the double whose bits are 2**52's followed by the 11 exponent bits is
    # 2**52 plus those bits
    k = _double(_EXPONENT_FLOAT | (b >> 52)) - _EXPONENT_BIAS
    m = _double((b & _MANTISSA) | _EXPONENT_ONE)  # in [1, 2)
    big = m > _SQRT_TWO
    m = 0.5 * m if big else m
    k = k + 1.0 if big else k
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    p = _A1 + z * (_A2 + z * (_A3 + z * (_A4 + z * (_A5 + z * (_A6 + z * (_A7 + z * (_A8 + z * (
        _A9 + z * (_A10 + z * _A11)))))))))
    # ln m = f - (f^2 / 2 - s (f^2 / 2 + R)) with R = 2 (s^2 / 3 + s^4 / 5 + ...) = 2 z p
    hf = 0.5 * f * f
    return k * _LN2_HI - ((hf - (s * (hf + 2.0 * z * p) + k * _LN2_LO)) - f)
