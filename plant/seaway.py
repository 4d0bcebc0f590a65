"""The ship's exact response to the sea's sinusoids over a step: wave phasors and step gains.

The wave forcing of plant.waves is a sum of M sinusoids per ship, component j with encounter
frequency omega_j and phase theta_j(t) = omega_j t + eps_j::

    f(t) = sum_j Re(c_j z_j(t)),   z_j(t) = exp(i theta_j(t)),
    c_j = (w_yaw,j, -i w_roll,j, -i w_pitch,j)       (yaw ~ cos theta, roll and pitch ~ sin theta)

with the weights w of plant.waves (the directional factors taken at the reference course). The
ship's linear part x' = A x + b delta + B_f f (dynamics.continuous_model) is linear, so its
response to each component can be written down exactly. Let X_j be the steady-state complex
amplitude of the forced oscillation (the ship's frequency response at omega_j),

    (i omega_j I - A) X_j = B_f c_j,

computed here block by block for the states r, x3 (yaw), phi, p (roll, driven by the wave slope
and by the yaw rate through the turn's heel) and theta, q (pitch). The forced oscillation
x_j(t) = Re(X_j z_j(t)) solves the equations of motion; any other solution differs from it by
a free motion, which the transition matrix Phi(h) = exp(A h) advances. So over a step of length
h the component adds to the state, exactly,

    x(t + h) - [Phi x(t) + rudder terms] = Re(G_j z_j(t)),   G_j = e^{i omega_j h} X_j - Phi X_j.

The heading is the integral of r and has no steady amplitude at omega = 0 (a constant yaw moment
turns the ship for ever), so its row is written as that integral instead:
G_psi,j = E1(omega_j h) X_r,j - Phi[psi, :] X_j with E1 = integral_0^h e^{i omega s} ds =
(sin(omega h) + i (1 - cos(omega h))) / omega (h at omega = 0), regular at every frequency,
following seas' encounter frequencies near zero included. No term is evaluated at sample
times, so nothing aliases: a component above the step's Nyquist frequency adds exactly the
(small) motion it causes in continuous time, whatever dt is.

Over each substep a ship's state gains Re(sum_j G_j z_j) (:func:`wave_increment`, for a span of
ships at once) and each phasor advances by its rotation e^{i omega_j h}. The gains are stored in
float32 (``GAIN_DTYPE``), the phasors and rotations in float64, and the sums run in float64: at 16
components a ship's substep reads 1.4 kB, of which the gains 0.9 kB (2.3 and 1.8 kB in float64),
the traffic that bounds a large batch's step, and their rounding (a relative 6e-8) moves the motion
by far less than the tests' tolerances (benchmarks/float32_gains.py: the RMS and maxima of the
heading, yaw rate and roll under the tuned PD over 600 s within 2.4e-7 of their values a ship). The
phasors stay float64: a rotation rounded to float32 would let abs(z_j) drift over an episode. The
nonlinear accelerations of the hull (the Norrbin term, the quadratic roll damping) are here too.
These formulas are plain Python on numbers or arrays; numba compiles them for plant.step and the
environments' step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .state import Forcing

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

N_STATES = 7
"""States [psi, r, x3, phi, p, theta, q] (dynamics.continuous_model's order)."""

GAIN_DTYPE = np.float32
"""The storage type of the step gains (:class:`WaveResponse`'s gain_re and gain_im; module docstring)."""


def yaw_block(a: FloatArray, b: FloatArray) -> tuple[float, float, float, float, float, float]:
    """The yaw block of a ship's continuous model for :func:`state_phasors`.

    Parameters
    ----------
    a : (7, 7) array
        A of dynamics.continuous_model.
    b : (7,) array
        Its rudder column (a yaw moment enters as an equivalent rudder angle).

    Returns
    -------
    tuple of 6 floats
        (y11, y12, y21, y22, b_r, b_3): the 2 x 2 block of A on (r, x3) and the input's r and x3
        entries, 1/s, 1/s^2 (or s^-2, s^-3 in the second-order rows). For a first-order ship,
        whose x3 is identically zero, y22 = -1 and b_3 = 0 stand in for its empty row, which
        keeps the 2 x 2 solve regular and gives X_x3 = 0.
    """
    y11, y12, y21, y22 = float(a[1, 1]), float(a[1, 2]), float(a[2, 1]), float(a[2, 2])
    b_r, b_3 = float(b[1]), float(b[2])
    if y12 == 0.0 and y21 == 0.0 and y22 == 0.0 and b_3 == 0.0:
        y22 = -1.0
    return y11, y12, y21, y22, b_r, b_3


def response_blocks(a: FloatArray, b: FloatArray, bf: FloatArray) -> tuple[tuple, tuple, tuple]:
    """The blocks of a ship's continuous model that :func:`state_phasors` takes.

    Parameters
    ----------
    a, b, bf : arrays (7, 7), (7,), (7, 3)
        The ship's continuous model (plant.continuous_model; ShipBatch.continuous per ship).

    Returns
    -------
    yaw : tuple of 6 floats
        :func:`yaw_block`.
    roll : tuple of 4 floats
        (a_pphi, a_pp, a_pr, omega_phi^2), 1/s^2, 1/s, 1/s, 1/s^2.
    pitch : tuple of 3 floats
        (a_qtheta, a_qq, omega_theta^2), 1/s^2, 1/s, 1/s^2.
    """
    roll = (float(a[4, 3]), float(a[4, 4]), float(a[4, 1]), float(bf[4, 1]))
    pitch = (float(a[6, 5]), float(a[6, 6]), float(bf[6, 2]))
    return yaw_block(a, b), roll, pitch


def state_phasors(omega, w_yaw, w_roll, w_pitch, yaw, roll, pitch):
    """Steady-state complex amplitudes of [r, x3, phi, p, theta, q] forced by one wave component.

    Parameters
    ----------
    omega : float or array
        Encounter frequency omega_j, rad/s (any sign).
    w_yaw, w_roll, w_pitch : float or array
        The component's forcing weights (plant.waves: equivalent rudder for yaw, equivalent
        static angles for roll and pitch, rad), at phase z = exp(i theta): yaw w_yaw cos theta,
        roll w_roll sin theta, pitch w_pitch sin theta.
    yaw : tuple of 6 floats
        :func:`yaw_block` of the ship.
    roll : tuple of 4 floats
        (a_pphi, a_pp, a_pr, w2): the roll row of A (p' = a_pphi phi + a_pp p + a_pr r + ...) and
        the forcing's gain omega_phi^2, in 1/s^2, 1/s, 1/s, 1/s^2.
    pitch : tuple of 3 floats
        (a_qtheta, a_qq, v2): the pitch row of A and omega_theta^2.

    Returns
    -------
    tuple of 6 complex (or complex arrays)
        X_r (rad/s), X_x3 (rad/s^2), X_phi (rad), X_p (rad/s), X_theta (rad), X_q (rad/s) per unit
        phasor: the forced motion is Re(X z(t)).
    """
    y11, y12, y21, y22, b_r, b_3 = yaw
    a_pphi, a_pp, a_pr, w2 = roll
    a_qth, a_qq, v2 = pitch
    iw = 1j * omega
    # yaw: (i w I - Y) [X_r, X_3] = [b_r, b_3] w_yaw, by Cramer's rule
    m11 = iw - y11
    m22 = iw - y22
    det = m11 * m22 - y12 * y21
    x_r = (m22 * b_r + y12 * b_3) * w_yaw / det
    x_3 = (m11 * b_3 + y21 * b_r) * w_yaw / det
    # roll: (-w^2 - i w a_pp - a_pphi) X_phi = w2 c_roll + a_pr X_r, c_roll = -i w_roll
    w_sq = omega * omega
    x_phi = (w2 * (-1j * w_roll) + a_pr * x_r) / (-w_sq - iw * a_pp - a_pphi)
    x_p = iw * x_phi
    x_th = v2 * (-1j * w_pitch) / (-w_sq - iw * a_qq - a_qth)
    x_q = iw * x_th
    return x_r, x_3, x_phi, x_p, x_th, x_q


def rotation_and_integral(omega, h):
    """e^{i omega h} and E1 = integral_0^h e^{i omega s} ds for encounter frequencies ``omega``.

    Parameters
    ----------
    omega : float or array
        rad/s.
    h : float
        Step, s.

    Returns
    -------
    rotation : complex or complex array
        e^{i omega h}, dimensionless.
    e1 : complex or complex array
        (sin(omega h) + i (1 - cos(omega h))) / omega, s, written with sinc so that it is
        accurate for small omega h and equals h at omega = 0.
    """
    x = omega * h
    rotation = np.cos(x) + 1j * np.sin(x)
    # sin(x) / omega = h sinc(x); (1 - cos x) / omega = 2 sin(x/2)^2 / omega = h (x/2) sinc(x/2)^2
    half = np.sinc(x / (2.0 * np.pi))  # numpy's sinc(u) = sin(pi u) / (pi u)
    e1 = h * (np.sinc(x / np.pi) + 0.5j * x * half * half)
    return rotation, e1


def step_gains(phasors, rotation, e1, phi):
    """Complex gains G of the seven states over one step of a component with phasors X.

    Parameters
    ----------
    phasors : tuple of 6
        :func:`state_phasors`: X of [r, x3, phi, p, theta, q].
    rotation, e1 : complex or complex arrays
        :func:`rotation_and_integral` of the component for the step h.
    phi : (7, 7) array
        The ship's transition matrix exp(A h) for the same h.

    Returns
    -------
    tuple of 7
        G of [psi, r, x3, phi, p, theta, q]: the component adds Re(G z(t)) to the state over the
        step from t to t + h (module docstring), in the states' units per unit phasor.
    """
    x_r, x_3, x_phi, x_p, x_th, x_q = phasors
    f = phi  # the free motion of the forced oscillation's initial value: Phi X (column 0, psi, unused)

    def free(s):  # row s of Phi X (a function, not a list: numba keeps its values in registers)
        return (f[s, 1] * x_r + f[s, 2] * x_3 + f[s, 3] * x_phi + f[s, 4] * x_p + f[s, 5] * x_th
                + f[s, 6] * x_q)

    return (e1 * x_r - free(0), rotation * x_r - free(1), rotation * x_3 - free(2),
            rotation * x_phi - free(3), rotation * x_p - free(4), rotation * x_th - free(5),
            rotation * x_q - free(6))


_FEW = 4  # ships: narrower spans are summed ship by ship (wave_increment)


def wave_increment(lo, hi, z_re, z_im, rot_re, rot_im, gain_re, gain_im, w):
    """Ships lo..hi - 1's waves over one substep: Re(sum_j G_j z_j) for the seven states, then z_j advanced.

    The arrays hold the ships last (structure of arrays), so the innermost loops run over the ships
    on contiguous numbers (LLVM's vectoriser runs them four ships an instruction); each ship's sum runs
    over the components in the order j = 0, 1, ..., M - 1, so its numbers are the same in a span of any
    length (a span of one is plant.step's ship).

    Parameters
    ----------
    lo, hi : int
        The ships' columns, lo <= i < hi.
    z_re, z_im : (M, N) arrays
        cos and sin of the components' phases at the substep's start; overwritten with those at its
        end, z_j e^{i omega_j h} (columns outside [lo, hi) untouched).
    rot_re, rot_im : (M, N) arrays
        cos and sin of omega_j h (WaveResponse.rotation_re, rotation_im, transposed).
    gain_re, gain_im : (7, M, N) arrays
        The gains G of [psi, r, x3, phi, p, theta, q] (WaveResponse.gain_re, gain_im, ships last).
    w : (7, >= hi - lo) array
        Receives the increments: w[s, i - lo] of state s of ship i over the substep, in the states'
        units.
    """
    m = hi - lo
    if m < _FEW:  # the same sums in the same order, indexed: a slice is a view whose reference count the
        # compiled code updates, which for a span of one ship (a single environment) costs more than its sum
        for c in range(m):
            i = lo + c
            for s in range(N_STATES):
                w[s, c] = 0.0
            for k in range(z_re.shape[0]):
                a, b = z_re[k, i], z_im[k, i]
                for s in range(N_STATES):
                    w[s, c] += gain_re[s, k, i] * a - gain_im[s, k, i] * b
                rr, ri = rot_re[k, i], rot_im[k, i]
                z_re[k, i] = a * rr - b * ri
                z_im[k, i] = a * ri + b * rr
        return
    for s in range(N_STATES):
        ws = w[s]
        for c in range(m):
            ws[c] = 0.0
    for k in range(z_re.shape[0]):
        zr, zi, rr, ri = z_re[k, lo:hi], z_im[k, lo:hi], rot_re[k, lo:hi], rot_im[k, lo:hi]
        for s in range(N_STATES):
            gr, gi, ws = gain_re[s, k, lo:hi], gain_im[s, k, lo:hi], w[s]
            for c in range(m):  # vectorised across the ships
                ws[c] += gr[c] * zr[c] - gi[c] * zi[c]
        for c in range(m):  # the phasor's rotation (after its use: component k is not read again)
            a, b = zr[c], zi[c]
            zr[c] = a * rr[c] - b * ri[c]
            zi[c] = a * ri[c] + b * rr[c]


def roll_quadratic_acceleration(roll_rate, coefficient):
    """Roll acceleration of the quadratic damping, -b_phi abs(p) p, rad/s^2.

    Parameters
    ----------
    roll_rate : float or array
        p, rad/s.
    coefficient : float or array
        b_phi, 1/rad (plant.ShipMotions.roll_damping_quadratic).

    Returns
    -------
    float or array
        rad/s^2.
    """
    return -coefficient * (abs(roll_rate) * roll_rate)


def norrbin_acceleration(yaw_rate, bech, cubic, quintic):
    """Yaw acceleration of the steering characteristic's nonlinear terms, -(c2 abs(r) r + c3 r^3 + c5 r^5).

    Parameters
    ----------
    yaw_rate : float or array
        r, rad/s.
    bech, cubic, quintic : float or array
        c2 = n2 / T (1), c3 = n3 / T (s) and c5 = n5 / T (s^3) of a first-order model
        (plant.NomotoFirstOrder); for a second-order model n2, n3 and n5 over T1 T2, and the result is
        the third yaw state's
        derivative (plant.dynamics.nonlinear_coefficients).

    Returns
    -------
    float or array
        rad/s^2 (rad/s^3 for the second order's third state).
    """
    r2 = yaw_rate * yaw_rate
    return -yaw_rate * (bech * abs(yaw_rate) + r2 * (cubic + quintic * r2))


def phasor_at(frequency: FloatArray, phase: FloatArray, time) -> ComplexArray:
    """z = exp(i (omega t + eps)) of every component at time ``time``.

    Parameters
    ----------
    frequency : (N, M) array
        omega, the components' encounter frequencies, rad/s.
    phase : (N, M) array
        eps, the components' phases at t = 0, rad.
    time : float or (N, 1) array
        t, s (one time per ship as a column).

    Returns
    -------
    (N, M) complex array
        The unit phasors z, dimensionless.
    """
    theta = frequency * time + phase
    return np.cos(theta) + 1j * np.sin(theta)


def max_substep(roll_period: float) -> float:
    """Longest substep of a ship with a nonlinear term (quadratic roll damping or Norrbin), s.

    The linear part is exact for any step; the nonlinear accelerations are integrated by the
    exponential trapezoidal rule with one corrector (second order), whose error on the roll
    damping is of order (omega_phi h)^2 / 12 relative to the damping itself: T_phi / 12 keeps
    omega_phi h below 0.53, where it stays under 2.5 % of the (small) damping term, and the roll's
    RMS and maxima within a few tenths of a per cent of a fine integration (tests).

    Parameters
    ----------
    roll_period : float
        T_phi, s.

    Returns
    -------
    float
        s.
    """
    return roll_period / SUBSTEPS_PER_ROLL_PERIOD


SUBSTEPS_PER_ROLL_PERIOD = 12
"""Substeps per natural roll period for ships with a nonlinear term (see :func:`max_substep`)."""


def substeps(dt: float, nonlinear: bool, roll_period: float) -> int:
    """Number of equal substeps of a step dt: 1 for a linear ship, else ceil(dt / max_substep).

    Parameters
    ----------
    dt : float
        The step, s.
    nonlinear : bool
        Whether the ship has a nonlinear term (quadratic roll damping or a Norrbin coefficient).
    roll_period : float
        T_phi, s (sets :func:`max_substep`).

    Returns
    -------
    int
        The number of substeps, at least 1.
    """
    if not nonlinear:
        return 1
    return max(1, math.ceil(dt / max_substep(roll_period) - 1e-9))


@dataclass(frozen=True, eq=False)
class WaveResponse:
    """The exact response of a batch's ships to their sampled waves, per substep (plant.seaway).

    Build with :func:`plant.wave_response`; give it to :func:`plant.step` as ``waves``. Arrays have the
    ships on the leading axis (N) and the components on the last (M).

    Parameters
    ----------
    frequency : (N, M) array
        Encounter frequencies omega_e, rad/s.
    phase : (N, M) array
        Phases eps at t = 0, rad.
    weights : (N, 3, M) array
        Forcing weights at the reference course: yaw (equivalent rudder, with cos theta), roll and
        pitch (equivalent static angles, with sin theta), rad.
    weather_helm : (N,) array
        Constant yaw forcing, rad.
    substep : (N,) array
        The substep h of each ship's batch, s.
    gain_re, gain_im : (N, 7, M) arrays
        Real and imaginary parts of the gains G (plant.seaway.step_gains) of the states
        [psi, r, x3, phi, p, theta, q] over one substep, per unit phasor: float32
        (``plant.seaway.GAIN_DTYPE``, as plant.wave_response builds them) or float64 (the unrounded gains, for
        checks of the formulas); arrays of other types are converted to float32.
    rotation_re, rotation_im : (N, M) arrays
        cos and sin of omega_e h: a phasor advances by one substep as z * e^{i omega_e h}.
    """

    frequency: FloatArray
    phase: FloatArray
    weights: FloatArray
    weather_helm: FloatArray
    substep: FloatArray
    gain_re: FloatArray
    gain_im: FloatArray
    rotation_re: FloatArray
    rotation_im: FloatArray

    def __post_init__(self) -> None:
        for name in ("gain_re", "gain_im"):  # (float32 and float64 arrays are kept: views stay views)
            value = getattr(self, name)
            if not (isinstance(value, np.ndarray) and value.dtype in (np.float32, np.float64)):
                object.__setattr__(self, name, np.asarray(value, dtype=GAIN_DTYPE))

    def forcing(self, t: ArrayLike) -> Forcing:
        """The wave forcing (and the weather helm) at time ``t``.

        Parameters
        ----------
        t : float or (N,) array
            Time, s.

        Returns
        -------
        Forcing
            yaw (equivalent rudder angle, rad), roll and pitch (equivalent static angles, rad).
        """
        tt = np.asarray(t, dtype=np.float64)
        z = phasor_at(self.frequency, self.phase, tt[:, None] if tt.ndim == 1 else tt)
        w = self.weights
        return Forcing(np.vecdot(w[:, 0], z.real) + self.weather_helm, np.vecdot(w[:, 1], z.imag),
                       np.vecdot(w[:, 2], z.imag))

    def assign(self, rows: ArrayLike, other: WaveResponse) -> None:
        """Overwrite the ships ``rows`` with those of ``other`` (its ships in order), in place.

        Parameters
        ----------
        rows : sequence of int
            Ship indices.
        other : WaveResponse
            One ship per entry of ``rows``, the same number of components.
        """
        idx = np.asarray(rows, dtype=np.intp)
        if not isinstance(other, WaveResponse):
            raise TypeError(f"other must be a WaveResponse, got {type(other).__name__}")
        if other.frequency.shape != (idx.size, self.frequency.shape[1]):
            raise ValueError(f"other must hold {idx.size} ships of {self.frequency.shape[1]} components, got "
                             f"shape {other.frequency.shape}")
        for name in self.__dataclass_fields__:
            getattr(self, name)[idx] = getattr(other, name)
