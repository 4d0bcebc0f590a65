"""What every wave filter of the autopilot is: a discrete linear filter from measurements to the PD's inputs.

A wave filter sits between the environment's observation and the PD law (autopilot/seaway/filtered.py).
Each control period k it takes the measurement vector

    m_k = [e_k, r_k, delta_k]

(the compass course error, rad, unwrapped over time; the measured rate of turn, rad/s; the
rudder angle the gear reports, rad) and returns the course error and rate of turn the PD acts on,
``u_k = [e_hat_k, r_hat_k]``. Every filter here is linear and time-invariant::

    u_k = C s_{k-1} + D m_k,        s_k = A s_{k-1} + B m_k

with a filter state s (the Kalman filter's estimate and the previous rudder angle, or a notch's
delay line). ``FilterMatrices`` holds (A, B, C, D); the same matrices run the batched
policy and enter the seaway cost's closed loop (autopilot/seaway/cost.py), so the two cannot
disagree. The filters (:class:`autopilot.HeadingObserver`, :class:`autopilot.NotchFilter`) are
designed for one ship, sea state, control period and course; ``for_course`` gives the same
design for another course (the encounter frequency depends on it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

import plant

if TYPE_CHECKING:  # python-control is imported where a system is built
    import control

FloatArray = NDArray[np.float64]

MEASUREMENTS = ("course_error", "rate_of_turn", "rudder")
"""The entries of the measurement vector m, in order (rad, rad/s, rad)."""

OUTPUTS = ("course_error", "rate_of_turn")
"""The entries of the filter's output u, in order (rad, rad/s)."""

SYSTEM_OUTPUTS = ("course_error_filtered", "rate_of_turn_filtered")
"""The output names of a filter as a python-control system (:meth:`FilterMatrices.to_control`)."""


class FilterMatrices(NamedTuple):
    """(A, B, C, D) of a discrete wave filter: ``u_k = C s_{k-1} + D m_k``, ``s_k = A s_{k-1} + B m_k``.

    Attributes
    ----------
    a : ndarray, shape (n, n)
    b : ndarray, shape (n, 3)
        Columns: course error (rad), rate of turn (rad/s), rudder angle (rad).
    c : ndarray, shape (2, n)
    d : ndarray, shape (2, 3)
        Rows: the course error and rate of turn for the PD.
    """

    a: FloatArray
    b: FloatArray
    c: FloatArray
    d: FloatArray

    @property
    def n_states(self) -> int:
        """Number of filter states n."""
        return int(self.a.shape[0])

    def to_control(self, dt: float, states: list[str] | None = None, name: str = "wave_filter"
                   ) -> control.StateSpace:
        """The filter as a discrete python-control state space with sample time dt and named signals.

        python-control's ``q_{k+1} = A q_k + B m_k, u_k = C q_k + D m_k`` is this form with
        q_k = s_{k-1} (the filter state before sample k), so the matrices are the same.

        Parameters
        ----------
        dt : float
            Sample time, s.
        states : list of str, optional
            The state names (default python-control's).
        name : str, optional
            The system's name.

        Returns
        -------
        control.StateSpace
            Inputs :data:`MEASUREMENTS` (rad, rad/s, rad), outputs :data:`SYSTEM_OUTPUTS` (rad, rad/s).
        """
        import control

        return control.ss(self.a, self.b, self.c, self.d, dt, inputs=list(MEASUREMENTS),
                          outputs=list(SYSTEM_OUTPUTS), states=states, name=name)

    def frequency_response(self, omega: float, dt: float) -> NDArray[np.complex128]:
        """The (2, 3) transfer matrix ``D + C (z I - A)^-1 B`` at z = exp(j omega dt).

        Parameters
        ----------
        omega : float
            Frequency, rad/s.
        dt : float
            The filter's sample time, s.

        Returns
        -------
        ndarray of complex, shape (2, 3)
        """
        z = complex(math.cos(omega * dt), math.sin(omega * dt))
        n = self.n_states
        if n == 0:
            return self.d.astype(np.complex128)
        # u_k = C s_{k-1} + D m_k with s_{k-1} = z^-1 s_k: s = (I - A/z)^-1 B m, u = (C/z) s + D m
        return self.d + (self.c / z) @ np.linalg.solve(np.eye(n) - self.a / z, self.b)


class WaveFilter(Protocol):
    """What the policy and the seaway cost need of a wave filter (HeadingObserver, NotchFilter)."""

    ship: plant.Ship
    sea_state: plant.SeaState
    dt: float
    course: float

    @property
    def matrices(self) -> FilterMatrices:
        """The filter's (A, B, C, D)."""
        ...

    def for_course(self, course: float) -> WaveFilter:
        """The same design for another course (rad)."""
        ...

    def initial_state(self, measurement: FloatArray) -> FloatArray:
        """Filter states (N, n) at rest on the first measurements (N, 3)."""
        ...


def rate_response(matrices: FilterMatrices, omega: float, dt: float) -> complex:
    """Gain from a true yaw motion at ``omega`` to the filtered rate of turn, per unit of true rate.

    A heading oscillation psi = Re(p exp(j omega t)) is measured consistently by compass and gyro
    (e = psi, r = j omega psi; no rudder motion); the filtered rate's phasor divided by the true
    rate's, j omega p. 1 means the filter passes the motion; a wave filter makes it small at the
    wave frequency.

    Parameters
    ----------
    matrices : FilterMatrices
    omega : float
        rad/s (> 0).
    dt : float
        s.

    Returns
    -------
    complex
    """
    h = matrices.frequency_response(omega, dt)
    jw = 1j * omega
    return complex((h[1, 0] + jw * h[1, 1]) / jw)


def heading_response(matrices: FilterMatrices, omega: float, dt: float) -> complex:
    """Gain from a true heading oscillation at ``omega`` to the filtered course error (see rate_response)."""
    h = matrices.frequency_response(omega, dt)
    return complex(h[0, 0] + 1j * omega * h[0, 1])
