"""The arrays plant.step takes and gives: the state of N ships and their external forcing over a step.

State per ship: heading psi, rate of turn r, the second-order Nomoto model's third state x3, the
rudder angle delta, roll phi (starboard down +) and its rate p, pitch theta (bow up +) and its rate
q, and the accelerations r', p', q' at that state. SI units, radians.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class ShipState(NamedTuple):
    """State of N ships; each field a float64 array of shape (N,).

    States returned by plant.step are rows of one (11, N) array; build states by hand or with
    ``_replace`` freely.

    Parameters
    ----------
    heading : (N,) array
        psi, rad, continuous (not wrapped).
    yaw_rate : (N,) array
        r, rad/s.
    yaw_aux : (N,) array
        Third state of the second-order Nomoto model, x3 = r' - K T3/(T1 T2) delta, rad/s^2
        (0 for first-order ships).
    rudder : (N,) array
        Actual rudder angle delta, rad.
    roll : (N,) array
        phi (starboard down +), rad.
    roll_rate : (N,) array
        p, rad/s.
    pitch : (N,) array
        theta (bow up +), rad.
    pitch_rate : (N,) array
        q, rad/s.
    yaw_acceleration : (N,) array
        r', rad/s^2.
    roll_acceleration : (N,) array
        p', rad/s^2.
    pitch_acceleration : (N,) array
        q', rad/s^2.
    """

    heading: FloatArray
    yaw_rate: FloatArray
    yaw_aux: FloatArray
    rudder: FloatArray
    roll: FloatArray
    roll_rate: FloatArray
    pitch: FloatArray
    pitch_rate: FloatArray
    yaw_acceleration: FloatArray
    roll_acceleration: FloatArray
    pitch_acceleration: FloatArray


class Forcing(NamedTuple):
    """External forcing of N ships over one step; each field a float64 array (N,).

    Parameters
    ----------
    yaw : (N,) array
        Equivalent rudder angle of the yaw moment (waves, wind, weather helm), rad.
    roll : (N,) array
        Equivalent static roll angle (wave slope), rad.
    pitch : (N,) array
        Equivalent static pitch angle, rad.
    """

    yaw: FloatArray
    roll: FloatArray
    pitch: FloatArray

    @classmethod
    def zeros(cls, n: int) -> Forcing:
        """No forcing for ``n`` ships."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))

    def __add__(self, other: object) -> Forcing:  # type: ignore[override]
        """Sum of two forcings (e.g. waves plus weather helm), field by field."""
        if not isinstance(other, Forcing):
            return NotImplemented
        return Forcing(self.yaw + other.yaw, self.roll + other.roll, self.pitch + other.pitch)
