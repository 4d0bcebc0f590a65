"""sin and cos of one angle together, and atan2, in plain arithmetic: formulas that compiled loops vectorise.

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

:func:`atan2_finite` is fdlibm's atan and atan2 (Sun Microsystems 1993, s_atan.c and e_atan2.c) with
its branches made selects: t = abs(y) / abs(x) reduced to abs(u) < 7/16 in one of five intervals
(u = t, (2t - 1) / (2 + t), (t - 1) / (t + 1), (t - 1.5) / (1 + 1.5 t), -abs(x) / abs(y), to which
atan(0.5), atan(1), atan(1.5) and pi / 2 are added in two parts), fdlibm's odd polynomial of degree
23 on it, then the quadrant (pi - r for x < 0, in two parts) and y's sign. Within 1 ulp of libm's for finite
arguments (signed zeros as libm's); :func:`atan2` gives infinities and nan to libm.

:func:`hypot_finite` is the algorithm of glibc's hypot (sysdeps/ieee754/dbl-64/e_hypot.c since glibc
2.35, by A. Zanella, after Borges 2019, "An Improved Algorithm for hypot(a, b)", its correction step
without a fused multiply-add) with its branches made selects: both arguments scaled by 2**-600 above
2**511 and by 2**600 below 2**-459, h = sqrt(ax**2 + ay**2) corrected by one step of its rounding
error, and ax + ay where ay <= 2**-54 ax. It gives glibc's bits (tests/compass/test_hypot.py compares
the two on millions of arguments of every size where the platform's libm is glibc's; within 1 ulp of
the true value elsewhere); :func:`hypot` gives infinities and nan to libm.
"""

from __future__ import annotations

import math

from .compiled import formula

__all__ = ["SIN_COS_LIMIT", "atan2", "atan2_finite", "hypot", "hypot_finite", "sin_cos", "sin_cos_reduced"]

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
# fdlibm's s_atan.c: atan(0.5), atan(1), atan(1.5), atan(inf) = pi / 2 in a high and a low part, and its
# polynomial's coefficients aT[0..10]; e_atan2.c's pi in two parts.
_ATAN_HI = (4.63647609000806093515e-01, 7.85398163397448278999e-01, 9.82793723247329054082e-01,
            1.57079632679489655800e+00)
_ATAN_LO = (2.26987774529616870924e-17, 3.06161699786838301793e-17, 1.39033110312309984516e-17,
            6.12323399573676603587e-17)
_T0, _T1, _T2, _T3, _T4, _T5, _T6, _T7, _T8, _T9, _T10 = (
    3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01,
    -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02,
    6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02,
    -3.65315727442169155270e-02, 1.62858201153657823623e-02)
_INV_39_16 = 16.0 / 39.0
_PI_HI = 3.14159265358979311600e+00
_PI_LO = 1.22464679914735317720e-16
# glibc's e_hypot.c: the scale and the bounds beyond which the arguments are scaled, and the ratio below
# which the smaller one does not change the sum's rounding.
_HYPOT_SCALE = 2.0 ** -600
_HYPOT_LARGE = 2.0 ** 511
_HYPOT_TINY = 2.0 ** -459
_HYPOT_EPS = 2.0 ** -54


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


@formula
def atan2(y: float, x: float) -> float:
    """The angle of the point (x, y), rad in [-pi, pi] (within 1 ulp of libm's atan2).

    Parameters
    ----------
    y, x : float
        The point's coordinates (any common unit).

    Returns
    -------
    float
        :func:`atan2_finite` for finite arguments; libm's for infinities and nan.
    """
    if not (abs(x) < math.inf and abs(y) < math.inf):
        return math.atan2(y, x)
    return atan2_finite(y, x)


@formula
def atan2_finite(y: float, x: float) -> float:
    """:func:`atan2` of finite arguments without libm's fallback: arithmetic and selects only, so that a
    compiled loop of it vectorises.

    Parameters
    ----------
    y, x : float
        Finite coordinates (any common unit).

    Returns
    -------
    float
        The angle, rad in [-pi, pi]: atan2(+-0, +0) = +-0, atan2(+-0, -0) = +-pi as libm's.
    """
    ax, ay = abs(x), abs(y)
    # The interval of t = ay / ax (fdlibm's breakpoints 7/16, 11/16, 19/16, 39/16), with no division that
    # overflows or divides by zero: a compiled loop computes both sides of each select, and a numpy
    # ufunc warns of the flags they raise. Beyond 39/16 (and on the y axis) u = -ax / ay, fdlibm's -1 / t.
    i3 = ay > 0.0 and ay * _INV_39_16 >= ax
    t = (ax if i3 else ay) / (ax if ax > 0.0 else 1.0)  # y = 0: t = 0, the angle 0 (or pi below)
    reduced = i3 or t >= 0.4375
    i1, i2 = t >= 0.6875, t >= 1.1875
    num = -ax if i3 else ((t - 1.5) if i2 else ((t - 1.0) if i1 else (2.0 * t - 1.0)))
    den = ay if i3 else ((1.0 + 1.5 * t) if i2 else ((t + 1.0) if i1 else (2.0 + t)))
    u = num / den if reduced else t
    z = u * u
    w = z * z
    s1 = z * (_T0 + w * (_T2 + w * (_T4 + w * (_T6 + w * (_T8 + w * _T10)))))
    s2 = w * (_T1 + w * (_T3 + w * (_T5 + w * (_T7 + w * _T9))))
    hi = _ATAN_HI[3] if i3 else (_ATAN_HI[2] if i2 else (_ATAN_HI[1] if i1 else _ATAN_HI[0]))
    lo = _ATAN_LO[3] if i3 else (_ATAN_LO[2] if i2 else (_ATAN_LO[1] if i1 else _ATAN_LO[0]))
    r = (hi - ((u * (s1 + s2) - lo) - u)) if reduced else (u - u * (s1 + s2))
    # x < 0, or x = -0 on the x axis (atan2(+-0, -0) = +-pi); on the y axis +-pi / 2 whatever x's sign
    below = math.copysign(1.0, x) < 0.0 and not (ax == 0.0 and ay > 0.0)
    r = (_PI_HI - (r - _PI_LO)) if below else r
    return math.copysign(r, y)


@formula
def hypot(x: float, y: float) -> float:
    """sqrt(x**2 + y**2) without overflow or underflow on the way (glibc's hypot's bits).

    Parameters
    ----------
    x, y : float
        The legs (any common unit).

    Returns
    -------
    float
        :func:`hypot_finite` for finite arguments; libm's for infinities (inf) and nan.
    """
    if not (abs(x) < math.inf and abs(y) < math.inf):
        return math.hypot(x, y)
    return hypot_finite(x, y)


@formula
def hypot_finite(x: float, y: float) -> float:
    """:func:`hypot` of finite arguments without libm's fallback: arithmetic and selects only, so that a
    compiled loop of it vectorises.

    Parameters
    ----------
    x, y : float
        Finite legs (any common unit).

    Returns
    -------
    float
        sqrt(x**2 + y**2), >= 0 (inf where it overflows).
    """
    x, y = abs(x), abs(y)
    ax, ay = (y, x) if x < y else (x, y)
    tiny = ay < _HYPOT_TINY
    scale = _HYPOT_SCALE if ax > _HYPOT_LARGE else ((1.0 / _HYPOT_SCALE) if tiny else 1.0)  # (powers of 2)
    a, b = ax * scale, ay * scale
    h = math.sqrt(a * a + b * b)
    # one step of Newton's iteration on h**2 = a**2 + b**2, its error terms grouped as glibc's kernel does
    # for the two cases (h > 2 b: h is nearer a, else nearer b)
    near_b = h <= 2.0 * b
    delta = (h - b) if near_b else (h - a)
    t1 = (a * (2.0 * delta - a)) if near_b else (2.0 * delta * (a - 2.0 * b))
    t2 = ((delta - 2.0 * (a - b)) * delta) if near_b else ((4.0 * delta - b) * b + delta * delta)
    h = (h - (t1 + t2) / (2.0 * h if h > 0.0 else 1.0)) / scale  # (h = 0: both legs 0, the sum below)
    # ay too small against ax to change the sum (glibc: ay <= ax eps, or ax >= ay / eps when ay is tiny)
    negligible = (ax >= ay / _HYPOT_EPS) if tiny else (ay <= ax * _HYPOT_EPS)
    return (ax + ay) if negligible else h
