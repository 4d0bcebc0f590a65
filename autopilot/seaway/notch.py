"""A notch filter at the encounter frequency: the simplest wave filter, for comparison with the observer.

The notch removes a band around the wave frequency w0 from both signals the PD uses, the compass
course error and the measured rate of turn::

    N(s) = (s^2 + w0^2) / (s^2 + 2 zeta w0 s + w0^2)

zero gain at w0, unit gain far from it, the width set by zeta (the -3 dB band is about
2 zeta w0 wide). It is the continuous notch discretised by python-control's Tustin transform
with the frequency prewarped to w0 (``control.c2d(..., "tustin", prewarp_frequency=w0)``), so
the discrete zero lies exactly on the unit circle at exp(j w0 dt); this is the same filter as
``scipy.signal.iirnotch(w0 / (2 pi), Q, fs=1/dt)`` with Q = 1 / (2 zeta) up to the bandwidth's
prewarping (iirnotch prewarps the centre only too). A notch has no model of the ship: it cannot
tell the waves' yaw from a course change's at the same frequency, and it delays the signals
below w0 (phase lag about 2 zeta omega / w0 at omega << w0), which the observer does not.

Source: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, Wiley (2011),
ch. 11 (wave filtering by notch and low-pass filters); J. van Amerongen, "Adaptive steering of
ships", PhD thesis, Delft (1982), ch. 6.

The equations, their sources and the tests that check them: the theory page 'The heading observer and
the seaway cost' (docs/theory/observer.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

import plant

from .._checks import real_array, real_scalar
from .forcing import encounter_frequency
from .wave_filter import FilterMatrices

FloatArray = NDArray[np.float64]

DEFAULT_NOTCH_DAMPING = 0.5
"""zeta of the notch's poles by default: a band about w0 wide, as wide as a JONSWAP sea's yaw band."""


@dataclass(frozen=True, eq=False)
class NotchFilter:
    """A notch at the encounter frequency on the course error and the rate of turn (module docstring).

    Parameters
    ----------
    ship : plant.Ship
        The ship (its speed sets the encounter frequency).
    sea_state : plant.SeaState
        The sea (> 0 significant wave height).
    dt : float
        Control period, s (> 0).
    course : float, optional
        The course kept, rad (true). Default 0.
    damping : float, optional
        zeta of the notch's poles, in (0, 1]. Default 0.5.
    peak_frequency : float, optional
        w0, rad/s (> 0, below pi / dt). Default: abs(omega_e) of the sea's peak frequency on ``course``.

    Raises
    ------
    ValueError
        A sea without waves, damping outside (0, 1], w0 at or above the Nyquist frequency.
    """

    ship: plant.Ship
    sea_state: plant.SeaState
    dt: float
    course: float = 0.0
    damping: float = DEFAULT_NOTCH_DAMPING
    peak_frequency: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.ship, plant.Ship):
            raise TypeError(f"ship must be a plant.Ship, got {type(self.ship).__name__}")
        if not isinstance(self.sea_state, plant.SeaState):
            raise TypeError(f"sea_state must be a plant.SeaState, got {type(self.sea_state).__name__}")
        if self.sea_state.significant_height == 0.0:
            raise ValueError(
                "sea_state has no waves (significant_height 0): a notch at the wave frequency needs "
                "a sea; use the plain PD in calm water"
            )
        object.__setattr__(self, "dt", real_scalar("dt", self.dt, positive=True))
        object.__setattr__(self, "course", real_scalar("course", self.course))
        zeta = real_scalar("damping", self.damping, positive=True)
        if zeta > 1.0:
            raise ValueError(f"damping must lie in (0, 1], got {self.damping!r}")
        object.__setattr__(self, "damping", zeta)
        if self.peak_frequency is not None:
            object.__setattr__(
                self, "peak_frequency", real_scalar("peak_frequency", self.peak_frequency, positive=True)
            )
        w0 = self.wave_frequency
        if not w0 > 0.0:
            raise ValueError(
                f"the encounter frequency of the sea's peak is {w0!r} rad/s on course {self.course!r} "
                "rad: give peak_frequency"
            )
        if w0 >= math.pi / self.dt:
            raise ValueError(
                f"dt={self.dt!r} s samples the notch frequency w0 = {w0:.4g} rad/s at or above the "
                "Nyquist frequency pi/dt: a shorter dt is needed"
            )

    @property
    def wave_frequency(self) -> float:
        """w0, rad/s."""
        if self.peak_frequency is not None:
            return self.peak_frequency
        return abs(float(encounter_frequency(self.ship, self.sea_state, self.course)))

    def for_course(self, course: float) -> NotchFilter:
        """The same notch designed for another course (rad)."""
        return dataclasses.replace(self, course=course)

    @functools.cached_property
    def continuous(self) -> control.TransferFunction:
        """The continuous notch N(s) of one signal (module docstring), rad/rad."""
        w0 = self.wave_frequency
        return control.tf([1.0, 0.0, w0 * w0], [1.0, 2.0 * self.damping * w0, w0 * w0], name="notch")

    @functools.cached_property
    def discrete(self) -> control.StateSpace:
        """The discrete notch (one signal), a python-control state space with sample time dt."""
        w0 = self.wave_frequency
        return control.ss(control.c2d(self.continuous, self.dt, method="tustin", prewarp_frequency=w0))

    def to_control(self) -> control.StateSpace:
        """Both notches as one discrete python-control system with named signals (sample time dt).

        Inputs ``course_error``, ``rate_of_turn``, ``rudder`` (the last unused), outputs
        ``course_error_filtered``, ``rate_of_turn_filtered``; states ``course_error_notch0``, ...,
        ``rate_of_turn_notch1``: the ``matrices`` the policy and the seaway cost run.

        Returns
        -------
        control.StateSpace
        """
        n = self.discrete.nstates
        states = [f"{signal}_notch{i}" for signal in ("course_error", "rate_of_turn") for i in range(n)]
        return self.matrices.to_control(self.dt, states, name="notch")

    @functools.cached_property
    def matrices(self) -> FilterMatrices:
        """Two notches, on the course error and on the rate, as FilterMatrices (wave_filter.py).

        python-control's discrete state space is ``q_{k+1} = F q_k + G x_k, y_k = H q_k + J x_k``;
        with s_{k-1} = q_k (the state before sample k) that is ``y_k = H s_{k-1} + J x_k``,
        ``s_k = F s_{k-1} + G x_k``: the FilterMatrices form directly.
        """
        d = self.discrete
        f, g, h, j = (np.asarray(x, dtype=np.float64) for x in (d.A, d.B, d.C, d.D))
        n = f.shape[0]
        a = np.zeros((2 * n, 2 * n))
        b = np.zeros((2 * n, 3))
        c = np.zeros((2, 2 * n))
        dd = np.zeros((2, 3))
        for i in (0, 1):  # signal i: course error (m[0]), rate (m[1])
            sl = slice(i * n, (i + 1) * n)
            a[sl, sl] = f
            b[sl, i] = g[:, 0]
            c[i, sl] = h[0]
            dd[i, i] = j[0, 0]
        return FilterMatrices(a, b, c, dd)

    def initial_state(self, measurement: ArrayLike) -> FloatArray:
        """Notch states at rest on the first measurements (constant inputs in, the same out), (N, 2 n).

        Parameters
        ----------
        measurement : array_like, shape (N, 3) or (3,)
            [course error rad, rate of turn rad/s, rudder angle rad].

        Returns
        -------
        ndarray
        """
        m = np.atleast_2d(real_array("measurement", measurement))
        if m.shape[-1] != 3 or m.ndim != 2:
            raise ValueError(f"measurement must have shape (N, 3) or (3,), got {np.shape(measurement)}")
        mat = self.matrices
        # s = A s + B m at rest: s = (I - A)^-1 B m
        steady = np.linalg.solve(np.eye(mat.n_states) - mat.a, mat.b)
        return m @ steady.T
