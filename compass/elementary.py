"""sin and cos of one angle together, in plain arithmetic: a formula that compiled loops vectorise.

libm's sin and cos are calls: a compiled loop over ships that calls them runs one ship after another.
:func:`sin_cos_reduced` is arithmetic and selects only (no branch, no call, no conversion to an
integer, which AVX2 has no vector instruction for), so a loop of it runs four ships an instruction; the
compass's formulas call :func:`sin_cos` (the same arithmetic), so cosines and sines computed beforehand
in such a loop give the compass's bits. The method of Cody & Waite (1980, "Software Manual for the
Elementary Functions"): the argument reduced by the nearest multiple n of pi / 2, subtracted in three
parts of pi / 2 (the first two of 33 significant bits, so that n times them is exact for
abs(n) < 2**20; fdlibm's split, Sun Microsystems 1993), then the Taylor polynomials of sin and cos on
[-pi/4, pi/4] (to the terms in r**17 and r**18, whose remainder is below 1e-19 of the value) and the
quadrant's signs and swap as selects. Within 1 ulp of libm's below 1e4 rad, 2 ulp below 1e6 rad
(tests/envs/test_elementary.py checks it against math.sin and math.cos; benchmarks/vector_math.py
measures it); :func:`sin_cos` gives larger and non-finite arguments to libm.
"""

from __future__ import annotations

import math

from .compiled import formula

__all__ = ["SIN_COS_LIMIT", "sin_cos", "sin_cos_reduced"]

_TWO_OVER_PI = 2.0 / math.pi
# pi / 2 = _P1 + _P2 + _P3 (to 118 bits); _P1 and _P2 have 33 significant bits.
_P1 = 1.57079632673412561417e+00
_P2 = 6.07710050630396597660e-11
_P3 = 2.02226624879595063154e-21
_ROUND = 6755399441055744.0  # 1.5 * 2**52: v + _ROUND - _ROUND is v rounded to the nearest integer
SIN_COS_LIMIT = 1.0e6
"""rad: :func:`sin_cos_reduced` holds for abs(x) below it (the reduction's n below 2**20)."""
# Taylor coefficients (-1)^k / (2k + 1)! for k = 1..8 and (-1)^k / (2k)! for k = 1..9
_S1, _S2, _S3, _S4, _S5, _S6, _S7, _S8 = ((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9))
_C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8, _C9 = ((-1.0) ** k / math.factorial(2 * k) for k in range(1, 10))


@formula
def sin_cos(x: float) -> tuple:
    """(sin x, cos x) of an angle x, rad (within 2 ulp of libm's, 1 ulp below 1000 rad).

    Parameters
    ----------
    x : float
        rad.

    Returns
    -------
    tuple of two floats
        sin x and cos x (libm's for abs(x) >= SIN_COS_LIMIT, infinities and nan).
    """
    if not abs(x) < SIN_COS_LIMIT:
        return math.sin(x), math.cos(x)
    return sin_cos_reduced(x)


@formula
def sin_cos_reduced(x: float) -> tuple:
    """:func:`sin_cos` of abs(x) < 1e6 rad without libm's fallback: arithmetic and selects only, so that
    a compiled loop of it vectorises (the quadrant is kept as a float: AVX2 has no vector conversion of
    doubles to 64-bit integers).

    Parameters
    ----------
    x : float
        rad, abs(x) < 1e6 (beyond it the reduction loses bits).

    Returns
    -------
    tuple of two floats
        sin x and cos x (sin(-0.0) is +0.0).
    """
    n = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    r = ((x - n * _P1) - n * _P2) - n * _P3
    s = r * r
    ps = _S1 + s * (_S2 + s * (_S3 + s * (_S4 + s * (_S5 + s * (_S6 + s * (_S7 + s * _S8))))))
    pc = _C1 + s * (_C2 + s * (_C3 + s * (_C4 + s * (_C5 + s * (_C6 + s * (_C7 + s * (_C8 + s * _C9)))))))
    sr = r + r * s * ps
    cr = 1.0 + s * pc
    # the quadrant n mod 4 as q = n - 4 round(n / 4) in {-2, -1, 0, 1, 2} (-2 and 2 the same quadrant)
    q = n - 4.0 * ((0.25 * n + _ROUND) - _ROUND)
    odd = q == 1.0 or q == -1.0
    sv = cr if odd else sr
    cv = sr if odd else cr
    sv = -sv if (q == 2.0 or q == -2.0 or q == -1.0) else sv
    cv = -cv if (q == 2.0 or q == -2.0 or q == 1.0) else cv
    return sv, cv
