"""The seaway as the autopilot sees it: the wave yaw moment's spectrum at the encounter frequency.

The waves of plant's wave model (``plant.waves``) turn the ship by a yaw moment that plant expresses as an
equivalent rudder angle (the rudder angle whose moment equals it). For a long-crested sea of
spectrum S(omega) (m^2 s/rad) meeting a ship of speed U on course chi, component omega (rad/s,
wavenumber k = omega^2 / g) gives the equivalent rudder (Froude-Krylov yaw moment of a box hull
of length L, beam B, draught d, divided by the rudder's moment (rho/2) L^3 U^2 N'_delta;
plant.waves, after Faltinsen, Sea Loads on Ships and Offshore Structures (1990), ch. 3; A the hull's
sectional area, B d in plant's box model)::

    delta_w = c(omega, mu) a cos(omega_e t + eps),
    c(omega, mu) = g A D(k d) k^2 sin(mu) cos(mu) F(k L cos(mu) / 2) / (6 U^2 N'_delta)

with mu = (direction the waves travel) - chi, D(kd) = (1 - exp(-k d)) / (k d), F(X) =
3 (sin X - X cos X) / X^3 (plant.waves.box_factor), met at the encounter frequency
omega_e = omega - k U cos(mu). The one-sided spectrum of delta_w in abs(omega_e) is therefore

    S_w(W) = sum over omega with abs(omega_e(omega)) = W of c^2 S(omega) / abs(d omega_e / d omega)

at W = abs(omega_e) (several omega meet the ship at one abs(omega_e) in following and quartering seas, where
d omega_e / d omega = 1 - 2 omega U cos(mu) / g changes sign at omega = g / (2 U cos mu): the
spectrum "folds" and has an integrable singularity there). :func:`autopilot.seaway.yaw_forcing_spectrum`
computes it by quadrature: the energy c^2 S(omega) d omega of a fine grid over the frequency band
plant samples (``SeaState.frequency_range``, renormalised to m0 = Hs^2 / 16 as plant's
components are) is collected into bins of abs(omega_e), which handles the folding and the singularity
without a Jacobian.

:func:`autopilot.seaway.fit_shaping_filter` fits a rational spectrum ``|H(j omega)|^2 / pi`` of chosen
even order
(a strictly proper H(s), stable by construction: a product of second-order denominators with
positive frequency and damping) to it by nonlinear least squares on the spectrum itself (linear
scale: the energy, which is what the steering cost integrates), so that the yaw forcing is the
output of a linear filter driven by unit-intensity white noise, as in Fossen's linear wave
response approximation (T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control,
Wiley (2011), ch. 8, the linear state-space approximations of wave spectra; the seaway's steering cost of
autopilot/seaway/cost.py uses it). The fit reports its relative L2 error and its variance error.

Units: rad/s for frequencies, rad for the equivalent rudder angle, spectra in rad^2 s/rad
(variance = integral of the spectrum over omega from 0 to infinity).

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
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

import plant
from compass.frames import wrap_angle
from plant.motions import GRAVITY
from plant.waves import box_factor

from .._checks import real_array, real_scalar

FloatArray = NDArray[np.float64]

DEFAULT_RESONANCES = 4
"""Band-pass resonances of the shaping filter fitted to the yaw-forcing spectrum by default."""

_QUADRATURE_POINTS = 20001
"""Frequencies of the quadrature grid over the sampled band (spacing 1.75e-4 omega_p; the spectra vary on
0.01 omega_p)."""

_DEFAULT_BINS = 800
"""Bins of abs(omega_e) for the folded spectrum."""

NO_YAW_TOLERANCE = 1e-12
"""abs(sin 2 mu) below which the seas are head, following or beam seas: no wave yaw moment (plant's
forcing there is rounding, 1e-16 of a quartering sea's)."""


def _check_ship(ship: object) -> plant.Ship:
    if not isinstance(ship, plant.Ship):
        raise TypeError(
            f"ship must be a plant.Ship (the yaw forcing needs its hull and speed), got {type(ship).__name__}"
        )
    return ship


def _check_sea(sea_state: object) -> plant.SeaState:
    if not isinstance(sea_state, plant.SeaState):
        raise TypeError(f"sea_state must be a plant.SeaState, got {type(sea_state).__name__}")
    return sea_state


def relative_wave_direction(sea_state: plant.SeaState, course: float) -> float:
    """mu = (direction the waves travel towards) - course, rad, wrapped to [-pi, pi).

    mu = 0: following seas, pi: head seas, -pi/2: waves from starboard (plant.waves' convention).

    Parameters
    ----------
    sea_state : plant.SeaState
        Its ``direction`` is where the waves come FROM (rad, NED).
    course : float
        The ship's course, rad (true, clockwise from north).

    Returns
    -------
    float
        mu, rad.
    """
    sea = _check_sea(sea_state)
    chi = real_scalar("course", course)
    return float(wrap_angle(sea.direction + math.pi - chi))


def encounter_frequency(
    ship: plant.Ship, sea_state: plant.SeaState, course: float, omega: ArrayLike | None = None
) -> float | FloatArray:
    """omega_e = omega - (omega^2 / g) U cos(mu): the frequency at which the ship meets the waves.

    Parameters
    ----------
    ship : plant.Ship
        The ship; its speed U, m/s, enters the Doppler shift.
    sea_state : plant.SeaState
        The sea: its peak period and direction (the waves' direction of travel, rad).
    course : float
        The ship's course, rad.
    omega : float or array_like, optional
        Wave frequencies, rad/s (> 0). Default: the sea's peak frequency 2 pi / Tp.

    Returns
    -------
    float or ndarray
        omega_e, rad/s (negative where the ship overtakes the waves; the ship then meets them at
        abs(omega_e)).
    """
    s = _check_ship(ship)
    sea = _check_sea(sea_state)
    mu = relative_wave_direction(sea, course)
    w = sea.peak_frequency if omega is None else real_array("omega", omega, positive=True)
    out = w - w * w / GRAVITY * s.speed * math.cos(mu)
    return float(out) if np.ndim(out) == 0 else out


def _yaw_shape(ship: plant.Ship, omega: FloatArray, mu: float) -> FloatArray:
    """k^2 D(k d) sin(mu) cos(mu) F(k L cos(mu) / 2): the yaw moment's frequency and direction dependence."""
    k = omega * omega / GRAVITY
    kd = k * ship.motions.draught
    depth = -np.expm1(-kd) / kd
    return k * k * depth * math.sin(mu) * math.cos(mu) * box_factor(k * ship.length * math.cos(mu) / 2.0)


@functools.lru_cache(maxsize=64)
def _yaw_constant(ship: plant.Ship) -> float:
    """The ship's constant of the wave yaw moment as equivalent rudder, rad m (c = constant x _yaw_shape).

    Read from plant itself: one wave component of a long, quartering sea (mu = 45 deg, Tp 30 s, where
    the box factor is near 1) sampled by plant.sample_waves, its forcing per unit cos(theta) by the
    public plant.wave_forcing_from_phase, divided by its amplitude and shape. So the constant is
    plant's, whichever hull area and rudder moment plant's Froude-Krylov model uses (B d, or the
    mean sectional area V / L).
    """
    sea = plant.SeaState(1.0, 30.0, direction=math.radians(45.0) - math.pi)  # towards 45 deg: mu = 45 deg
    batch = plant.ShipBatch.from_ship(ship, 1, 1.0)
    waves = plant.sample_waves(sea, batch, np.random.default_rng(0), n_components=1, course=0.0)
    zero, one = np.zeros((1, 1)), np.ones((1, 1))
    coef = float(plant.wave_forcing_from_phase(batch, waves, zero, one).yaw[0] - waves.weather_helm[0])
    shape = float(_yaw_shape(ship, waves.frequency[0], math.radians(45.0))[0])
    return coef / (float(waves.amplitude[0, 0]) * shape)


def _yaw_forcing_transfer(ship: plant.Ship, omega: FloatArray, mu: float) -> FloatArray:
    """c(omega, mu): equivalent rudder angle (rad) per metre of wave amplitude (module docstring).

    plant.waves has no public function of the yaw moment per frequency (its ``_components`` computes
    it per sampled component); this is plant's model as a function: the shape k^2 D sin cos F restated
    here, the ship's constant read from plant (:func:`_yaw_constant`). tests/autopilot/test_seaway.py
    pins it to the coefficients of the components plant.sample_waves draws. A public
    ``plant.waves.yaw_forcing_transfer(ship, omega, relative_direction)`` would make the restatement
    unnecessary.
    """
    return _yaw_constant(ship) * _yaw_shape(ship, omega, mu)


@dataclass(frozen=True, eq=False)
class YawForcingSpectrum:
    """The one-sided spectrum of the wave yaw moment (as equivalent rudder) in encounter frequency.

    Parameters
    ----------
    frequency : ndarray, shape (n,)
        Bin centres of abs(omega_e), rad/s, equally spaced from 0.
    density : ndarray, shape (n,)
        Mean spectral density in each bin, rad^2 s/rad (rad of equivalent rudder).
    bin_width : float
        Width of the bins, rad/s.
    mu : float
        Relative wave direction the spectrum was computed for, rad.
    peak_encounter_frequency : float
        abs(omega_e) of the sea's peak frequency 2 pi / Tp, rad/s.
    """

    frequency: FloatArray
    density: FloatArray
    bin_width: float
    mu: float
    peak_encounter_frequency: float

    @property
    def variance(self) -> float:
        """Variance of the equivalent rudder angle, rad^2: the integral of the density."""
        return float(np.sum(self.density) * self.bin_width)

    def band_variance(self, low: float, high: float = math.inf, weight: FloatArray | None = None) -> float:
        """Integral of ``weight * density`` over the bins with low <= omega_e < high, rad^2 (x weight's unit).

        Parameters
        ----------
        low, high : float
            The band, rad/s.
        weight : ndarray, optional
            A factor per bin (e.g. abs(r / delta (j omega_e))^2 for the yaw rate's variance).

        Returns
        -------
        float
        """
        keep = (self.frequency >= low) & (self.frequency < high)
        w = 1.0 if weight is None else weight
        return float(np.sum((w * self.density)[keep]) * self.bin_width)


@functools.lru_cache(maxsize=32)
def _sea_quadrature(sea: plant.SeaState) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The quadrature grid over the sampled band, the spectrum on it (renormalised to m0), the cells.

    The same for every course, so a wave filter designed for many courses computes it once.
    """
    lo, hi = sea.frequency_range()
    omega = np.linspace(lo, hi, _QUADRATURE_POINTS)
    cell = np.gradient(omega)
    dens = sea.spectral_density(omega) if sea.significant_height > 0.0 else np.zeros_like(omega)
    total = float(np.sum(dens * cell))
    if total > 0.0:
        dens = dens * (sea.m0 / total)
    for arr in (omega, dens, cell):
        arr.setflags(write=False)
    return omega, dens, cell


def yaw_forcing_spectrum(
    ship: plant.Ship, sea_state: plant.SeaState, course: float = 0.0, bins: int = _DEFAULT_BINS
) -> YawForcingSpectrum:
    """The spectrum of the wave yaw moment (equivalent rudder) met by ``ship`` on ``course``.

    See the module docstring. The quadrature covers plant's sampling band
    (``sea_state.frequency_range()``), the spectrum renormalised to m0 = Hs^2 / 16 over it, as
    plant.sample_waves's components are: this is the spectrum of the sea the simulations sail.

    Parameters
    ----------
    ship : plant.Ship
        The ship: its speed (m/s), length and draught (m) and rudder data set the yaw moment.
    sea_state : plant.SeaState
        The sea: significant height (m), peak period (s), direction (rad) and spectrum shape.
    course : float, optional
        The ship's course, rad (true). Default 0.
    bins : int, optional
        Number of abs(omega_e) bins (>= 16). Default 800.

    Returns
    -------
    YawForcingSpectrum
        All zero in calm water (Hs = 0), in head, following and beam seas (sin mu cos mu = 0),
        and for a ship without rudder data.
    """
    s = _check_ship(ship)
    sea = _check_sea(sea_state)
    if isinstance(bins, bool) or not isinstance(bins, int | np.integer) or bins < 16:
        raise ValueError(f"bins must be an int >= 16, got {bins!r}")
    mu = relative_wave_direction(sea, course)
    omega, dens, cell = _sea_quadrature(sea)
    oe = np.abs(omega - omega * omega / GRAVITY * s.speed * math.cos(mu))
    top = float(np.max(oe)) * (1.0 + 1e-9)
    edges = np.linspace(0.0, top, int(bins) + 1)
    width = float(edges[1] - edges[0])
    centres = 0.5 * (edges[1:] + edges[:-1])
    peak = abs(float(encounter_frequency(s, sea, course)))
    # sin(mu) cos(mu) = sin(2 mu) / 2 vanishes in head, following and beam seas (to rounding here).
    if sea.significant_height == 0.0 or abs(math.sin(2.0 * mu)) < NO_YAW_TOLERANCE:
        return YawForcingSpectrum(centres, np.zeros(int(bins)), width, mu, peak)
    c = _yaw_forcing_transfer(s, omega, mu)
    energy, _ = np.histogram(oe, edges, weights=c * c * dens * cell)
    return YawForcingSpectrum(centres, energy / width, width, mu, peak)


def rate_transfer(ship: plant.Ship, omega: ArrayLike) -> NDArray[np.complex128]:
    """(r / delta)(j omega): the yaw-rate response of the ship's linear Nomoto model to the rudder.

    K / (1 + T s) (first order, n1 = 1) or K (1 + T3 s) / ((1 + T1 s)(1 + T2 s)) (second order),
    at s = j omega; the Norrbin term is left out (linearised about straight running).

    Parameters
    ----------
    ship : plant.Ship
        The ship whose steering model (plant.NomotoFirstOrder or plant.NomotoSecondOrder; K in
        1/s, time constants in s) is evaluated.
    omega : array_like
        Frequencies, rad/s.

    Returns
    -------
    ndarray of complex
        1/s per rad.
    """
    st = _check_ship(ship).steering
    s = 1j * np.asarray(omega, dtype=np.float64)
    if isinstance(st, plant.NomotoFirstOrder):
        return st.K / (st.T * s + st.n1)
    return st.K * (1.0 + st.T3 * s) / ((1.0 + st.T1 * s) * (1.0 + st.T2 * s))


@dataclass(frozen=True, eq=False)
class ShapingFilter:
    """A linear filter whose output, driven by white noise, has a spectrum fitted to a yaw-forcing spectrum.

    ``x' = A x + B w``, ``f = C x``, w a vector of independent white noises with
    E[w(t) w(s)^T] = I delta(t - s): the one-sided spectrum of f is
    ``sum_j |C (j omega I - A)^-1 B_j|^2 / pi`` (B_j the columns of B) and its variance
    ``C X C^T`` with ``A X + X A^T + B B^T = 0``.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        1/s.
    b : ndarray, shape (n, m)
        One column per white-noise input.
    c : ndarray, shape (1, n)
        Output row: the equivalent rudder angle, rad.
    relative_error : float
        sqrt(sum (S_fit - S)^2) / sqrt(sum S^2) over the spectrum's bins (0 for no forcing).
    weighted_error : float
        The same with the fit's weighting q(omega) (see :func:`fit_shaping_filter`): the relative
        error of the course-error variance of a generic steering loop.
    variance_error : float
        (variance of f - the spectrum's variance) / the spectrum's variance (0 for no forcing).
    variance : float
        The spectrum's own variance, rad^2 (what the fit approximates).
    """

    a: FloatArray
    b: FloatArray
    c: FloatArray
    relative_error: float
    weighted_error: float
    variance_error: float
    variance: float

    @property
    def order(self) -> int:
        """Number of states n."""
        return int(self.a.shape[0])

    def spectral_density(self, omega: ArrayLike) -> FloatArray:
        """The fitted one-sided spectrum at ``omega`` (rad/s, >= 0), rad^2 s/rad."""
        w = np.atleast_1d(real_array("omega", omega, nonnegative=True)).ravel()
        out = np.zeros(w.shape)
        if self.order:
            eye = np.eye(self.order)
            for lo in range(0, w.size, 2048):  # batched solves, in chunks that keep the stack small
                x = w[lo : lo + 2048]
                h = self.c @ np.linalg.solve(1j * x[:, None, None] * eye - self.a, self.b)
                out[lo : lo + x.size] = np.sum(np.abs(h) ** 2, axis=(1, 2)) / math.pi
        return out.reshape(np.shape(omega)) if np.ndim(omega) else out

    def fitted_variance(self) -> float:
        """Variance of the filter's output, rad^2: C X C^T from the Lyapunov equation."""
        if self.order == 0:
            return 0.0
        x = scipy.linalg.solve_continuous_lyapunov(self.a, -self.b @ self.b.T)
        return float((self.c @ x @ self.c.T)[0, 0])

    def state_space(self) -> control.StateSpace:
        """The filter as a python-control model: inputs the white noises, output f (rad)."""
        return control.ss(self.a, self.b, self.c, np.zeros((1, self.b.shape[1])))


LOOP_BANDWIDTH = 0.2
"""Corner omega_b of the fit's weighting, as a fraction of the peak encounter frequency (module docstring of
:func:`fit_shaping_filter`)."""


def _kernels(omega: FloatArray, omega_n: FloatArray, zeta: FloatArray, band_pass: bool) -> FloatArray:
    """Spectra, peak or DC normalised to 1, of the fourth-order kernels at ``omega``: (len(omega), k).

    Band-pass ``(2 zeta w s)^2 / D(s)^2`` (1 at w, falling as omega^4 below and omega^-4 above), or
    low-pass ``w^4 / D(s)^2`` (1 at omega = 0), D = s^2 + 2 zeta w s + w^2.
    """
    w2 = omega[:, None] ** 2
    d2 = (omega_n[None, :] ** 2 - w2) ** 2 + (2.0 * zeta[None, :] * omega_n[None, :]) ** 2 * w2
    if band_pass:
        return (2.0 * zeta * omega_n)[None, :] ** 4 * w2 * w2 / (d2 * d2)
    return omega_n[None, :] ** 8 / (d2 * d2)


_LOW_PASS_DAMPING = 0.7


def _kernel_realisation(
    omega_n: float, zeta: float, band_pass: bool, gain: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A, b, c) of one kernel, gain * (2 zeta w s)^2 / D^2 or gain * w^4 / D^2: two sections in cascade."""
    a = np.zeros((4, 4))
    for j in (0, 2):
        a[j, j + 1] = 1.0
        a[j + 1, j] = -(omega_n**2)
        a[j + 1, j + 1] = -2.0 * zeta * omega_n
    first = 2.0 * zeta * omega_n if band_pass else omega_n**2
    # the first section's output (first * y1' or first * y1) drives the second
    a[3, 1 if band_pass else 0] = first
    b = np.zeros(4)
    b[1] = 1.0
    c = np.zeros(4)
    c[3 if band_pass else 2] = gain * first
    return a, b, c


def fit_shaping_filter(spectrum: YawForcingSpectrum, resonances: int = DEFAULT_RESONANCES) -> ShapingFilter:
    """Fit a rational spectrum to ``spectrum`` by weighted least squares; a ShapingFilter.

    Model: a sum of independent fourth-order kernels, each driven by its own white noise: ``resonances``
    band-pass kernels, one more band-pass kernel started in the low frequencies and one low-pass
    kernel (damping 0.7)::

        S_fit(omega) = sum_i g_i^2 |(2 zeta_i w_i j omega)^2 / D_i(j omega)^2|^2 / pi
                     + g_0^2 |w_0^4 / D_0(j omega)^2|^2 / pi,        D_i(s) = s^2 + 2 zeta_i w_i s + w_i^2

    non-negative and stable for every parameter value.

    Why fourth order and why weighted: a steering loop turns the forcing into course error with a
    gain that falls by orders of magnitude from the loop's bandwidth to the wave frequency (a PD's
    course error follows the forcing with gain 1/Kp below its bandwidth omega_b and like the heading,
    ~omega^-2 in amplitude, above it: about 6000 times less power at the wave frequency than at 0.03
    rad/s for the Mariner's tuned PD behind its observer in a rough sea). Energy a fit misplaces into
    the low frequencies, a second-order model's omega^2 skirt or the low-frequency tail that following
    and quartering seas fold to small omega_e, counts that much more. So the kernels fall off as
    omega^4 below their resonance, and the least squares on the spectrum weight each bin's residual
    by the generic loop gain ``q(omega) = 1 / (1 + (omega / omega_b)^2)^2``, omega_b = 0.2 omega_p
    (omega_p the peak encounter frequency), which makes the weighted residual about the error of the
    course-error variance the fit predicts. (For the Mariner's observer-PD in a rough
    stern-quartering sea, against the exact cost of the true spectrum through the sampled loop's gain
    at each frequency: 15 % error for an unweighted fit of 6 % L2 error, 2.7 % with the weighting.)

    For given resonances (w_i, zeta_i) the weighted residual is linear in the g_i^2 >= 0, solved by
    scipy.optimize.nnls (variable projection, Golub and Pereyra, SIAM J. Numer. Anal. 10 (1973)
    413); the resonances then minimise it by scipy.optimize.least_squares in log(w_i), log(zeta_i),
    starting from the strongest kernels of an NNLS fit over a dictionary of 41 resonances spread over
    the spectrum (two widths; the better result is kept).

    Parameters
    ----------
    spectrum : YawForcingSpectrum
        The spectrum to fit (density in rad^2 s/rad over abs(omega_e) in rad/s), as
        :func:`yaw_forcing_spectrum` returns it.
    resonances : int, optional
        Band-pass kernels of the wave-frequency band (1 to 8). Default 4: with the one started low
        and the low-pass kernel six kernels of four states, 24 states (fewer when a kernel's weight is
        zero).

    Returns
    -------
    ShapingFilter
        With the fit's relative L2 errors (plain and weighted) and its variance error. A spectrum that
        is zero everywhere gives a filter with no states.
    """
    if not isinstance(spectrum, YawForcingSpectrum):
        raise TypeError(f"spectrum must be a YawForcingSpectrum, got {type(spectrum).__name__}")
    if (
        isinstance(resonances, bool)
        or not isinstance(resonances, int | np.integer)
        or not 1 <= resonances <= 8
    ):
        raise ValueError(f"resonances must be an int from 1 to 8, got {resonances!r}")
    var = spectrum.variance
    if not var > 0.0:
        return ShapingFilter(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((1, 0)), 0.0, 0.0, 0.0, 0.0)
    w, d = spectrum.frequency, spectrum.density
    peak = spectrum.peak_encounter_frequency or float(w[np.argmax(d)])
    corner = LOOP_BANDWIDTH * peak
    q = 1.0 / (1.0 + (w / corner) ** 2) ** 2
    scale = float(np.max(d))
    qt = q * d / scale
    lowest, highest = spectrum.bin_width, float(w[-1])
    k = int(resonances) + 1  # the wave-frequency kernels and one started low

    def design(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        v = np.clip(u, -50.0, 50.0)  # exp of a wild trial step stays finite
        wn = np.clip(np.exp(v[:k]), lowest, highest)
        zeta = np.clip(np.exp(v[k : 2 * k]), 1e-3, 0.9)
        w0 = float(np.clip(math.exp(v[2 * k]), lowest, highest))
        basis = np.concatenate(
            [_kernels(w, wn, zeta, True), _kernels(w, np.array([w0]), np.array([_LOW_PASS_DAMPING]), False)],
            axis=1,
        )
        return basis, wn, zeta, w0

    def solve(u: FloatArray) -> tuple[FloatArray, FloatArray]:
        basis = design(u)[0] * q[:, None]
        coef, _ = scipy.optimize.nnls(basis, qt, maxiter=50 * basis.shape[1])
        return coef, basis @ coef - qt

    cdf = np.cumsum(d) / np.sum(d)
    lo = float(np.interp(1e-4, cdf, w))
    hi = float(np.interp(1.0 - 1e-4, cdf, w))
    spacing = max((hi - lo) / 40.0, lowest)
    centres = np.linspace(max(lo, spacing), max(hi, 2.0 * spacing), 41)
    best = None
    for width in (0.8, 2.5):
        zeta0 = np.minimum(width * spacing / centres, 0.7)
        basis = _kernels(w, centres, zeta0, True) * q[:, None]
        coef, _ = scipy.optimize.nnls(basis, qt, maxiter=50 * basis.shape[1])
        strongest = np.argsort(coef * basis.sum(axis=0))[::-1][: k - 1]
        u0 = np.concatenate(
            [
                np.log(centres[strongest]),
                [math.log(corner)],
                np.log(zeta0[strongest]),
                [math.log(0.5)],
                [math.log(corner)],
            ]
        )
        res = scipy.optimize.least_squares(lambda u: solve(u)[1], u0, method="trf", max_nfev=80 * u0.size)
        if best is None or res.cost < best.cost:
            best = res
    basis, wn, zeta, w0 = design(best.x)
    coef = solve(best.x)[0] * scale
    kernels = [(float(wn[i]), float(zeta[i]), True, float(coef[i])) for i in range(k)]
    kernels.append((w0, _LOW_PASS_DAMPING, False, float(coef[k])))
    kernels = [kn for kn in kernels if kn[3] > 0.0]
    n = 4 * len(kernels)
    a = np.zeros((n, n))
    b = np.zeros((n, len(kernels)))
    c = np.zeros((1, n))
    fitted = np.zeros_like(d)
    for j, (omega_n, z, band_pass, g2) in enumerate(kernels):
        # |H|^2 / pi = g2 |kernel|^2  ->  H = sqrt(pi g2) kernel
        ak, bk, ck = _kernel_realisation(omega_n, z, band_pass, math.sqrt(math.pi * g2))
        sl = slice(4 * j, 4 * j + 4)
        a[sl, sl] = ak
        b[sl, j] = bk
        c[0, sl] = ck
        fitted += g2 * _kernels(w, np.array([omega_n]), np.array([z]), band_pass)[:, 0]

    def error(weight: FloatArray) -> float:
        ref = float(np.sum((weight * d) ** 2))
        return math.sqrt(float(np.sum((weight * (fitted - d)) ** 2)) / ref) if ref > 0.0 else 0.0

    out = ShapingFilter(a, b, c, error(np.ones_like(d)), error(q), 0.0, var)
    return dataclasses.replace(out, variance_error=out.fitted_variance() / var - 1.0)
