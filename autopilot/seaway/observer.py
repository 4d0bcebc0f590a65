"""The heading observer: a Kalman filter that separates the ship's low-frequency heading from the wave motion.

The autopilot steers on the low-frequency course error and rate; the wave-frequency yaw at the
encounter frequency is filtered out. Model (continuous, then exact for the control period with the
rudder as plant.step moves it): the ship's linear Nomoto model driven by rudder, a random-walk bias
and white yaw noise; the classical second-order wave yaw moment at the sea's encounter frequency,
its gain set so that the model's wave-frequency yaw-rate variance is the sea's
(autopilot.seaway.yaw_forcing_spectrum); the wave yaw as the ship's own yaw-rate response to it.
Measurements: the compass course error and, with a rate gyro, the rate of turn, each with white
noise. The steady-state gain is python-control's ``control.dlqe``; without waves and noise the
output is the measurement and the observer-PD is the plain PD.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, Wiley (2011),
ch. 8 and 11; S. Saelid, N. A. Jenssen and J. G. Balchen, IEEE Trans. Automatic Control 28(3)
(1983) 331-339; C. F. Van Loan, IEEE Trans. Automatic Control 23(3) (1978) 395-404. Equations and
tests: the theory page 'The heading observer and the seaway cost' (docs/theory/observer.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

import plant

from .._checks import real_array, real_scalar
from .forcing import encounter_frequency, rate_transfer, yaw_forcing_spectrum
from .wave_filter import FilterMatrices

FloatArray = NDArray[np.float64]

DEFAULT_WAVE_DAMPING = 0.1
"""Relative damping zeta of the wave model (Fossen 2011, ch. 8: about 0.1 for a JONSWAP sea; a design
choice, not a fit: the heading observer's wave band is narrow on purpose)."""

DEFAULT_HEADING_NOISE = math.radians(0.3)
"""Standard deviation of the compass heading's white noise per sample, rad (the envs' default
compass: magnetometer 0.05 uT on a 20 uT horizontal field, and a tilt-compensation from an
inclinometer of 0.1 deg noise at a 66 deg dip; autopilot.simulation.sensing.sensor_noise computes it for a
configuration)."""

DEFAULT_RATE_NOISE = math.radians(0.02)
"""Standard deviation of the rate gyro's white noise per sample, rad/s (envs.RateGyro's default)."""

MIN_HEADING_NOISE = math.radians(0.01)
"""Smallest heading noise autopilot.heading_observer designs for, rad (a noise-free compass)."""

NO_HEELING_ERROR = 1e-6
"""A measured heeling error below this (rad) is the rounding of an exact compensation: no model of it."""

MIN_RATE_NOISE = math.radians(0.001)
"""Smallest rate-gyro noise autopilot.simulation.sensing.heading_observer designs for, rad/s."""

DEFAULT_BIAS_INTENSITY = math.radians(1.0) ** 2 / 600.0
"""Intensity of the bias's random walk, rad^2/s: its standard deviation grows by 1 deg of
equivalent rudder in 10 minutes (a slowly changing wind or a trim change)."""

DEFAULT_HEELING_DAMPING = 0.2
"""Relative damping of the heeling-error model: a band about 0.4 omega_phi wide around the roll frequency,
which holds a lightly damped ship's resonant roll and most of its forced roll near it."""

DEFAULT_YAW_NOISE_INTENSITY = math.radians(1.0) ** 2 * 10.0
"""Intensity of the white unmodelled yaw moment (equivalent rudder), rad^2 s: about 1 deg of rudder
that changes every 10 s (gusts, the Norrbin term, model error)."""


def _reflected_rate_model(
    steering: plant.NomotoFirstOrder | plant.NomotoSecondOrder,
) -> tuple[FloatArray, FloatArray]:
    """(A_r, B_r) of r / delta without the heading integrator, unstable poles reflected (module docstring)."""
    if isinstance(steering, plant.NomotoFirstOrder):
        rate = abs(steering.n1 / steering.T)
        return np.array([[-rate]]), np.array([[abs(steering.K / steering.T) * np.sign(steering.K)]])
    st = steering
    if st.directionally_stable:
        a, b = st.linear_coefficients
        return a[1:, 1:].copy(), b[1:].copy()
    stable = plant.NomotoSecondOrder(K=st.K, T1=abs(st.T1), T2=abs(st.T2), T3=st.T3)
    a, b = stable.linear_coefficients
    return a[1:, 1:].copy(), b[1:].copy()


def rudder_held(ship: plant.Ship) -> bool:
    """plant.step holds the command over the step for a gear without rate limit and lag, else ramps."""
    gear = ship.gear
    return math.isinf(gear.rate_limit) and gear.time_constant == 0.0


def discretise(
    a: FloatArray, b_rudder: FloatArray, g: FloatArray, intensity: FloatArray, dt: float, jumps: bool
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Exact discretisation of ``x' = A x + b delta(t) + G n`` over dt.

    delta(t) ramps from delta_k to delta_{k+1} (``jumps`` False) or is delta_{k+1} over the whole
    step (``jumps`` True: an ideal gear); n is white noise of intensity W.

    Parameters
    ----------
    a : (n, n), b_rudder : (n,), g : (n, q), intensity : (q, q)
    dt : float
    jumps : bool

    Returns
    -------
    phi : (n, n)
        exp(A dt).
    gamma0, gamma1 : (n,)
        x_{k+1} = phi x_k + gamma0 delta_k + gamma1 delta_{k+1} (+ noise).
    q_d : (n, n)
        Covariance of the noise accumulated over the step: int_0^dt e^(A t) G W G^T e^(A^T t) dt.
    """
    n = a.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a
    m[:n, n] = b_rudder
    m[n, n + 1] = 1.0
    e = scipy.linalg.expm(m * dt)
    phi, g_delta, g_slope = e[:n, :n], e[:n, n], e[:n, n + 1]
    if jumps:
        gamma0, gamma1 = np.zeros(n), g_delta
    else:  # delta(t) = delta_k + t (delta_{k+1} - delta_k) / dt
        gamma0, gamma1 = g_delta - g_slope / dt, g_slope / dt
    # Van Loan (1978): exp([[-A, G W G^T], [0, A^T]] dt) = [[., F12], [0, F22]], Q_d = F22^T F12.
    gwg = g @ intensity @ g.T
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -a
    big[:n, n:] = gwg
    big[n:, n:] = a.T
    f = scipy.linalg.expm(big * dt)
    q_d = f[n:, n:].T @ f[:n, n:]
    return phi, gamma0, gamma1, 0.5 * (q_d + q_d.T)


@dataclass(frozen=True, eq=False)
class ObserverModel:
    """The observer's discrete model and its steady-state Kalman filter (HeadingObserver.model).

    Parameters
    ----------
    labels : tuple of str
        State names, in order.
    phi, gamma0, gamma1 : ndarray
        ``x_{k+1} = phi x_k + gamma0 delta_k + gamma1 delta_{k+1} + w_k``.
    q_d : ndarray
        Covariance of w_k.
    c : ndarray, shape (p, n)
        Measured outputs: course error (and rate of turn).
    r : ndarray, shape (p, p)
        Measurement noise covariance.
    predictor_gain : ndarray, shape (n, p)
        control.dlqe's L (the one-step predictor's gain, L = phi K).
    gain : ndarray, shape (n, p)
        The filter gain K = P C^T (C P C^T + R)^-1.
    prior_covariance : ndarray, shape (n, n)
        control.dlqe's P: the stationary covariance of x_k - x_hat_{k|k-1}.
    posterior_covariance : ndarray, shape (n, n)
        (I - K C) P: that of x_k - x_hat_{k|k}.
    poles : ndarray
        Eigenvalues of the estimator, eig(phi - L C) (inside the unit circle).
    output : ndarray, shape (2, n)
        Rows picking the LF course error and rate of turn from the state.
    """

    labels: tuple[str, ...]
    phi: FloatArray
    gamma0: FloatArray
    gamma1: FloatArray
    q_d: FloatArray
    c: FloatArray
    r: FloatArray
    predictor_gain: FloatArray
    gain: FloatArray
    prior_covariance: FloatArray
    posterior_covariance: FloatArray
    poles: NDArray[np.complex128]
    output: FloatArray

    @property
    def n_states(self) -> int:
        """Number of model states."""
        return int(self.phi.shape[0])


@dataclass(frozen=True, eq=False)
class HeadingObserver:
    """Kalman filter of the ship's low-frequency heading and rate of turn in a seaway (module docstring).

    A frozen set of parameters; the design (discrete model, gains) is computed once on first use
    (``model``, ``matrices``). Pass it to :class:`autopilot.FilteredPD` to steer on it.

    Parameters
    ----------
    ship : plant.Ship
        The ship whose Nomoto model the filter uses (its gear decides how the rudder enters the
        discretisation: a ramp between the measured rudder angles, or a zero-order hold).
    sea_state : plant.SeaState
        The sea the filter is designed for (> 0 significant wave height, unless ``waves`` is False).
    dt : float
        Control period, s (> 0): the environment's.
    course : float, optional
        The course the ship keeps, rad (true): with the sea's direction it sets the encounter
        frequency. Default 0.
    rate_gyro : bool, optional
        True (default): the rate of turn is measured by a gyro and used; False: only the compass
        heading is (the rate of a "compass" rate source is the differenced heading, no new
        information).
    heading_noise : float, optional
        Standard deviation of the compass heading's noise per sample, rad (> 0). Default 0.3 deg.
    rate_noise : float, optional
        Standard deviation of the rate gyro's noise per sample, rad/s (> 0). Default 0.02 deg/s.
    wave_damping : float, optional
        Relative damping zeta of the wave model, in (0, 1]. Default 0.1.
    peak_frequency : float, optional
        w0, rad/s (> 0, below the Nyquist frequency pi / dt). Default: abs(omega_e) at the sea's peak
        frequency on ``course``.
    bias_intensity : float, optional
        Random-walk intensity of the bias, rad^2/s (>= 0). Default (1 deg)^2 / 600 s.
    yaw_noise_intensity : float, optional
        Intensity of the white unmodelled yaw moment, rad^2 s (>= 0). Default (1 deg)^2 x 10 s.
    waves : bool, optional
        True (default): with the wave model. False: LF model and bias only (for a calm sea).
    heeling_error : float, optional
        RMS of the compass's heeling error, rad (>= 0). Default 0: no heeling-error model. When
        positive, the filter carries a second-order model of it at the ship's roll frequency
        (seen by the compass, not by the gyro), with this stationary standard deviation.
    heeling_damping : float, optional
        Relative damping of the heeling-error model, in (0, 1]. Default 0.2 (a band about
        0.4 omega_phi wide around the roll frequency omega_phi).

    Raises
    ------
    ValueError
        A sea without waves while ``waves`` is True (a wave filter needs a sea), non-finite,
        negative or zero noise, a damping outside (0, 1], a peak frequency above the Nyquist
        frequency, or a non-positive dt. Each message names the parameter.
    TypeError
        ship or sea_state of the wrong type.
    """

    ship: plant.Ship
    sea_state: plant.SeaState
    dt: float
    course: float = 0.0
    rate_gyro: bool = True
    heading_noise: float = DEFAULT_HEADING_NOISE
    rate_noise: float = DEFAULT_RATE_NOISE
    wave_damping: float = DEFAULT_WAVE_DAMPING
    peak_frequency: float | None = None
    bias_intensity: float = DEFAULT_BIAS_INTENSITY
    yaw_noise_intensity: float = DEFAULT_YAW_NOISE_INTENSITY
    waves: bool = True
    heeling_error: float = 0.0
    heeling_damping: float = DEFAULT_HEELING_DAMPING

    def __post_init__(self) -> None:
        if not isinstance(self.ship, plant.Ship):
            raise TypeError(f"ship must be a plant.Ship, got {type(self.ship).__name__}")
        if not isinstance(self.sea_state, plant.SeaState):
            raise TypeError(f"sea_state must be a plant.SeaState, got {type(self.sea_state).__name__}")
        for name in ("rate_gyro", "waves"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be a bool, got {getattr(self, name)!r}")
        if self.waves and self.sea_state.significant_height == 0.0:
            raise ValueError(
                "sea_state has no waves (significant_height 0): a wave filter needs a sea; use the "
                "plain PD in calm water (or waves=False for the observer without its wave model)"
            )
        object.__setattr__(self, "dt", real_scalar("dt", self.dt, positive=True))
        object.__setattr__(self, "course", real_scalar("course", self.course))
        for name in ("heading_noise", "rate_noise"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name), positive=True))
        for name in ("bias_intensity", "yaw_noise_intensity", "heeling_error"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name), nonnegative=True))
        zeta = real_scalar("wave_damping", self.wave_damping, positive=True)
        if zeta > 1.0:
            raise ValueError(f"wave_damping must lie in (0, 1], got {self.wave_damping!r}")
        object.__setattr__(self, "wave_damping", zeta)
        zh = real_scalar("heeling_damping", self.heeling_damping, positive=True)
        if zh > 1.0:
            raise ValueError(f"heeling_damping must lie in (0, 1], got {self.heeling_damping!r}")
        object.__setattr__(self, "heeling_damping", zh)
        if self.peak_frequency is not None:
            object.__setattr__(
                self, "peak_frequency", real_scalar("peak_frequency", self.peak_frequency, positive=True)
            )
        if self.waves:
            w0 = self.wave_frequency
            if not w0 > 0.0:
                raise ValueError(
                    f"the encounter frequency of the sea's peak is {w0!r} rad/s on course "
                    f"{self.course!r} rad (the ship rides the waves): give peak_frequency"
                )
            if w0 >= math.pi / self.dt:
                raise ValueError(
                    f"dt={self.dt!r} s samples the wave frequency w0 = {w0:.4g} rad/s at or above "
                    f"the Nyquist frequency pi/dt: a shorter dt is needed to see the waves"
                )

    # ------------------------------------------------------------------ the design
    @property
    def wave_frequency(self) -> float:
        """w0, rad/s: ``peak_frequency`` or abs(omega_e) of the sea's peak frequency on the course."""
        if self.peak_frequency is not None:
            return self.peak_frequency
        return abs(float(encounter_frequency(self.ship, self.sea_state, self.course)))

    def for_course(self, course: float) -> HeadingObserver:
        """The same observer designed for another course (rad)."""
        return dataclasses.replace(self, course=course)

    @functools.cached_property
    def wave_gain(self) -> float:
        """K_w of the wave model (module docstring), rad s^-1/2 of equivalent rudder; 0 without waves."""
        if not self.waves:
            return 0.0
        w0 = self.wave_frequency
        spec = yaw_forcing_spectrum(self.ship, self.sea_state, self.course)
        target = spec.band_variance(0.5 * w0, weight=np.abs(rate_transfer(self.ship, spec.frequency)) ** 2)
        if not target > 0.0:
            return 0.0
        a_w, b_w, c_rate = self._wave_blocks(1.0)
        x = scipy.linalg.solve_continuous_lyapunov(a_w, -b_w @ b_w.T)
        unit = float(c_rate @ x @ c_rate)
        return math.sqrt(target / unit)

    def _wave_blocks(self, k_w: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(A, G, rate row) of the wave subsystem [z, z', x_W] driven by n_w, for gain k_w."""
        a_r, b_r = _reflected_rate_model(self.ship.steering)
        nr = a_r.shape[0]
        w0, zeta = self.wave_frequency, self.wave_damping
        n = 2 + nr
        a = np.zeros((n, n))
        a[0, 1] = 1.0
        a[1, 0] = -w0 * w0
        a[1, 1] = -2.0 * zeta * w0
        a[2:, 2:] = a_r
        a[2:, 0] = b_r[:, 0]
        g = np.zeros((n, 1))
        g[1, 0] = k_w
        rate = np.zeros(n)
        rate[2:] = a_r[0]  # r_W = psi_W' = A_r[0] x_W + B_r[0] z
        rate[0] = b_r[0, 0]
        return a, g, rate

    def _heeling_blocks(self) -> tuple[FloatArray, FloatArray]:
        """(A, G) of the heeling-error model d'' + 2 zeta w d' + w^2 d = K_h n_h, variance heeling_error^2.

        w the ship's roll frequency; K_h^2 = 4 zeta w^3 sigma^2 (the variance of K / (s^2 + 2 zeta w s + w^2)
        driven by unit white noise is K^2 / (4 zeta w^3)).
        """
        w, zeta = self.ship.motions.roll_frequency, self.heeling_damping
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
        g = np.array([0.0, math.sqrt(4.0 * zeta * w**3) * self.heeling_error])
        return a, g

    @functools.cached_property
    def model(self) -> ObserverModel:
        """The discrete model and the steady-state Kalman filter (control.dlqe)."""
        st = self.ship.steering
        a_l, b_l = st.linear_coefficients
        nl = a_l.shape[0]
        labels = ["e", "r"] + (["x3"] if nl == 3 else []) + ["bias"]
        noises = [self.yaw_noise_intensity, self.bias_intensity]
        nw = 0
        if self.waves:
            a_w, g_w, rate_w = self._wave_blocks(self.wave_gain)
            nw = a_w.shape[0]
            labels += ["wave_z", "wave_z_rate", "wave_heading"] + (["wave_x3"] if nw == 4 else [])
            noises.append(1.0)
        nh = 2 if self.heeling_error > 0.0 else 0
        if nh:
            labels += ["heeling", "heeling_rate"]
            noises.append(1.0)
        n = nl + 1 + nw + nh
        a = np.zeros((n, n))
        a[:nl, :nl] = a_l
        a[:nl, nl] = b_l[:, 0]  # the bias enters as rudder
        b = np.zeros(n)
        b[:nl] = b_l[:, 0]
        g = np.zeros((n, len(noises)))
        g[:nl, 0] = b_l[:, 0]  # unmodelled yaw moment, as rudder
        g[nl, 1] = 1.0
        c = np.zeros((2, n))
        c[0, 0] = 1.0
        c[1, 1] = 1.0
        if self.waves:
            w = slice(nl + 1, nl + 1 + nw)
            a[w, w] = a_w
            g[w, 2] = g_w[:, 0]
            c[0, nl + 3] = 1.0  # psi_W
            c[1, w] = rate_w  # r_W
        if nh:
            h = n - 2
            a_h, g_h = self._heeling_blocks()
            a[h:, h:] = a_h
            g[h:, -1] = g_h
            c[0, h] = 1.0  # the compass sees the heeling error, the gyro does not
        phi, gamma0, gamma1, q_d = discretise(a, b, g, np.diag(noises), self.dt, rudder_held(self.ship))
        if not self.rate_gyro:
            c = c[:1]
        r = np.diag([self.heading_noise**2, self.rate_noise**2][: c.shape[0]])
        lp, p, poles = control.dlqe(phi, np.eye(n), c, q_d, r)
        p = 0.5 * (p + p.T)
        k = p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
        posterior = (np.eye(n) - k @ c) @ p
        output = np.zeros((2, n))
        output[0, 0] = 1.0
        output[1, 1] = 1.0
        return ObserverModel(
            tuple(labels),
            phi,
            gamma0,
            gamma1,
            q_d,
            c,
            r,
            np.asarray(lp),
            k,
            p,
            0.5 * (posterior + posterior.T),
            np.asarray(poles),
            output,
        )

    @functools.cached_property
    def matrices(self) -> FilterMatrices:
        """The filter as a discrete linear system from m = [e, r, delta] to (e_hat, r_hat) (wave_filter.py).

        Filter state s = [x_hat_{k|k}, delta_k]; with y_k the measured rows of m_k::

            x_hat_{k|k-1} = phi x_hat_{k-1|k-1} + gamma0 delta_{k-1} + gamma1 delta_k
            x_hat_{k|k}   = x_hat_{k|k-1} + K (y_k - C x_hat_{k|k-1})
        """
        mdl = self.model
        n = mdl.n_states
        k, c = mdl.gain, mdl.c
        ikc = np.eye(n) - k @ c
        a = np.zeros((n + 1, n + 1))
        a[:n, :n] = ikc @ mdl.phi
        a[:n, n] = ikc @ mdl.gamma0
        b = np.zeros((n + 1, 3))
        b[:n, : c.shape[0]] = k  # the measured course error (and rate)
        b[:n, 2] = ikc @ mdl.gamma1
        b[n, 2] = 1.0
        out_c = mdl.output @ a[:n]
        out_d = mdl.output @ b[:n]
        return FilterMatrices(a, b, out_c, out_d)

    def to_control(self) -> control.StateSpace:
        """The observer as a discrete python-control system with named signals (sample time dt).

        Inputs ``course_error``, ``rate_of_turn`` (unused without a rate gyro), ``rudder`` (rad,
        rad/s, rad); outputs ``course_error_filtered``, ``rate_of_turn_filtered``: the low-frequency
        estimates. States: the estimates ``e_hat``, ``r_hat``, ... of ``model``'s states
        (``bias_hat``, ``wave_z_hat``, ...) and ``rudder_previous``: the ``matrices`` the
        policy and the seaway cost run.

        Returns
        -------
        control.StateSpace
        """
        states = [f"{label}_hat" for label in self.model.labels] + ["rudder_previous"]
        return self.matrices.to_control(self.dt, states, name="heading_observer")

    def initial_state(self, measurement: ArrayLike) -> FloatArray:
        """Filter states at rest on the first measurements, shape (N, n + 1).

        The LF course error and rate are the measured ones (rate 0 without a gyro); the
        second-order model's x3 is that of a steady turn, x3 = -K T3/(T1 T2) delta (the ship's
        state at rest or in a steady turn); bias and wave states zero; the previous rudder angle the
        measured one.

        Parameters
        ----------
        measurement : array_like, shape (N, 3) or (3,)
            [course error rad, rate of turn rad/s, rudder angle rad] per ship.

        Returns
        -------
        ndarray, shape (N, n + 1)
        """
        m = np.atleast_2d(real_array("measurement", measurement))
        if m.shape[-1] != 3 or m.ndim != 2:
            raise ValueError(f"measurement must have shape (N, 3) or (3,), got {np.shape(measurement)}")
        n = self.model.n_states
        s = np.zeros((m.shape[0], n + 1))
        s[:, 0] = m[:, 0]
        if self.rate_gyro:
            s[:, 1] = m[:, 1]
        st = self.ship.steering
        if isinstance(st, plant.NomotoSecondOrder):
            s[:, 2] = -st.K * st.T3 / (st.T1 * st.T2) * m[:, 2]
        s[:, n] = m[:, 2]
        return s
