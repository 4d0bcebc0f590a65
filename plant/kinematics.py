"""The ship's position: north and east from its speed through the water, its heading and the current.

Over a step of dt from heading psi0 to psi1 at a constant rate of turn r = (psi1 - psi0) / dt and
speed U, the ship sails an arc of a circle of radius U / r; its displacement is the chord,

    d_north = U dt sinc(dpsi / 2) cos(psi0 + dpsi / 2),  d_east = U dt sinc(dpsi / 2) sin(psi0 + dpsi / 2),

with dpsi = psi1 - psi0 and sinc(x) = sin(x) / x (the chord 2 (U / r) sin(dpsi / 2) along the mean
heading). It is exact for any step length when the rate is constant over the step, so the path does not
depend on dt beyond the heading's own dependence. A current adds its velocity times dt (the water
moves the ship with it). The ship's sway in a turn (the drift angle between heading and course through
the water) is not modelled: the velocity through the water is along the heading.

Directions, NED: north = 0, east = pi / 2. A current's direction in oceanography is where it sets
TOWARDS; a current "from" D (the meteorological habit the command line's ``--current-from-deg``
follows) sets towards D + pi.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed. (2021),
2.2 (the kinematic equations of a surface vessel) and 10.3 (ocean currents, the relative velocity).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar

__all__ = ["chord", "current_velocity", "position_increment"]


def _sinc_half(dpsi: NDArray[np.float64]) -> NDArray[np.float64]:
    """sin(dpsi / 2) / (dpsi / 2), 1 at 0 (numpy's sinc is of pi x)."""
    return np.sinc(dpsi / (2.0 * np.pi))


def chord(psi0: float, psi1: float, dt: float, speed: float) -> tuple[float, float]:
    """:func:`position_increment` of numbers, unchecked (the form envs/ compiles with numba).

    Parameters
    ----------
    psi0, psi1 : float
        Heading at the start and the end of the step, rad (continuous).
    dt : float
        The step, s.
    speed : float
        Speed through the water, m/s.

    Returns
    -------
    (d_north, d_east) : tuple of float
        m.
    """
    half = 0.5 * (psi1 - psi0)
    factor = 1.0 if half == 0.0 else math.sin(half) / half
    length = speed * dt * factor
    mid = psi0 + half
    return length * math.cos(mid), length * math.sin(mid)


def position_increment(psi0: ArrayLike, psi1: ArrayLike, dt: float, speed: ArrayLike
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The displacement through the water over a step at a constant rate of turn.

    Parameters
    ----------
    psi0, psi1 : float or array_like
        The heading at the start and the end of the step, rad (continuous: psi1 - psi0 is the turn
        made, not wrapped).
    dt : float
        The step, s (> 0).
    speed : float or array_like
        The speed through the water, m/s (>= 0).

    Returns
    -------
    (d_north, d_east) : tuple of ndarray
        The displacement north and east, m (the broadcast shape of the inputs).

    Raises
    ------
    ValueError, TypeError
        A non-finite heading or speed, a negative speed, a dt that is not positive.

    Examples
    --------
    A quarter circle of radius 100 m at 1 m/s: the chord from (0, 0) to (100, 100).

    >>> import math
    >>> dn, de = position_increment(0.0, math.pi / 2, 50 * math.pi, 1.0)
    >>> round(float(dn), 9), round(float(de), 9)
    (100.0, 100.0)
    """
    a = finite_array("psi0", psi0)
    b = finite_array("psi1", psi1)
    step = real_scalar("dt", dt, positive=True)
    u = finite_array("speed", speed)
    if np.any(u < 0.0):
        raise ValueError(f"speed must be >= 0 m/s (through the water), got {speed!r}")
    dpsi = b - a
    mid = a + 0.5 * dpsi
    chord = u * step * _sinc_half(dpsi)
    return chord * np.cos(mid), chord * np.sin(mid)


def current_velocity(speed_m_s: ArrayLike, from_direction_rad: ArrayLike
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The velocity of a current that comes FROM a direction, north and east, m/s.

    Oceanography names a current by the direction it sets TOWARDS; this function takes the direction
    it comes FROM (as the command line's ``--current-from-deg``), so the water moves towards
    ``from_direction_rad + pi``: a current from 090 deg (east) sets west, velocity (0, -speed).

    Parameters
    ----------
    speed_m_s : float or array_like
        The current's speed, m/s (>= 0).
    from_direction_rad : float or array_like
        The direction it comes from, rad (NED: north 0, east pi / 2).

    Returns
    -------
    (v_north, v_east) : tuple of ndarray
        m/s.

    Raises
    ------
    ValueError, TypeError
        A non-finite or negative speed, a non-finite direction.
    """
    s = finite_array("speed_m_s", speed_m_s)
    if np.any(s < 0.0):
        raise ValueError(f"speed_m_s must be >= 0 m/s, got {speed_m_s!r}")
    d = finite_array("from_direction_rad", from_direction_rad)
    return -s * np.cos(d), -s * np.sin(d)
