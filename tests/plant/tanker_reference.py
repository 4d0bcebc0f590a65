"""The nonlinear Esso 190 000 dwt tanker in surge, sway and yaw (deep water): a reference for tests.

A translation of ``tanker.m`` of Fossen's MSS toolbox (github.com/cybergalactic/MSS,
CRAFT/SHIP/models/tanker.m; T. Lauvdal 1994) of W. B. van Berlekom and T. A. Goddard (1972),
"Maneuvering of large tankers", Trans. SNAME 80, 264-298 (appendix A): L = 304.8 m, design
speed 8.23 m/s at 80 rpm, in deep water (its shallow-water terms vanish). Used only to check
plant's tanker preset against (never by the package). The rudder is given the package's way:
positive turning the ship to starboard (r > 0); tanker.m's angle is its negative (its N_delta
coefficient Nccd is negative, so its positive rudder turns to port).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

L = 304.8
"""Length, m."""
SPEED = 8.23
"""Design speed, m/s (tanker.m's comment), at the nominal shaft speed."""
SHAFT = 80.0 / 60.0
"""Nominal shaft speed, rev/s."""

_T, _CUN, _CNN = 0.22, 0.605, 38.2
_TUU, _TUN, _TNN = -0.00695, -0.00063, 0.0000354
_M11, _M22, _M33 = 1.050, 2.020, 0.1232
_D11, _D22, _D33 = 2.020, -0.752, -0.231
_XUU, _XVV, _XCCDD, _XCCBD = -0.0377, 0.3, -0.093, 0.152
_YT, _YUV, _YVV, _YCCD, _YCCBBD = 0.04, -1.205, -2.400, 0.208, -2.16
_NT, _NUV, _NVR, _NCCD, _NCCBBD = -0.02, -0.451, -0.300, -0.098, 0.688


def hull(u: float, v: float, r: float, rudder: float, shaft: float = SHAFT) -> tuple[float, float, float]:
    """u', v' (m/s^2) and r' (rad/s^2) of tanker.m in deep water, the package's rudder sign (rad)."""
    d = -rudder
    beta = math.atan(v / u)
    g_t = 1.0 / L * _TUU * u**2 + _TUN * u * shaft + L * _TNN * abs(shaft) * shaft
    c = math.sqrt(_CUN * u * shaft + _CNN * shaft**2)
    gx = 1.0 / L * (_XUU * u**2 + L * _D11 * v * r + _XVV * v**2 + _XCCDD * abs(c) * c * d**2
                    + _XCCBD * abs(c) * c * beta * d + L * g_t * (1.0 - _T))
    gy = 1.0 / L * (_YUV * u * v + _YVV * abs(v) * v + _YCCD * abs(c) * c * d + L * _D22 * u * r
                    + _YCCBBD * abs(c) * c * abs(beta) * beta * abs(d) + _YT * g_t * L)
    gn = (_NUV * u * v + L * _NVR * abs(v) * r + _NCCD * abs(c) * c * d + L * _D33 * u * r
          + _NCCBBD * abs(c) * c * abs(beta) * beta * abs(d) + L * _NT * g_t)
    return gx / _M11, gy / _M22, gn / (L**2 * _M33)


def approach_speed() -> float:
    """Straight-running speed (m/s) at the nominal shaft speed, rudder amidships."""
    return float(scipy.optimize.brentq(lambda u: hull(u, 0.0, 0.0, 0.0)[0], 1.0, 15.0, xtol=1e-13))


def spiral_rudder(rate: float, guess: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
    """The steady turn of rate ``rate`` (rad/s): (rudder rad, u m/s, v m/s), the reverse spiral's point.

    The rudder as a function of the rate is single valued where the rate as a function of the rudder
    is not (a directionally unstable ship's loop): solved for (u, v, rudder) at the given rate.
    """
    u0 = approach_speed()
    start = (0.0, u0, 0.0) if guess is None else guess
    root, _info, ok, msg = scipy.optimize.fsolve(lambda s: hull(s[1], s[2], rate, s[0]), start, xtol=1e-13,
                                                 full_output=True)
    if ok != 1:
        raise RuntimeError(f"no steady turn of rate {rate}: {msg}")
    return float(root[0]), float(root[1]), float(root[2])


def spiral(rates: np.ndarray) -> np.ndarray:
    """The reverse spiral: rows (rate rad/s, rudder rad, speed m/s) for increasing ``rates`` from 0,
    each solved from the one before (continuation along the curve)."""
    out = []
    guess = None
    for r in rates:
        d, u, v = spiral_rudder(float(r), guess)
        guess = (d, u, v)
        out.append((float(r), d, math.hypot(u, v)))
    return np.array(out)
