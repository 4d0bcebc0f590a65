"""Sea state and wave forcing: spectra, sum of sinusoids, encounter frequency, yaw/roll/pitch.

Spectra (omega in rad/s, S in m^2 s/rad), from significant wave height Hs and peak
period Tp, omega_p = 2 pi / Tp (DNV-RP-C205, Environmental conditions and environmental
loads (2010/2021), section 3.5.5):

- Pierson-Moskowitz (the modified form of ITTC/ISSC, in Hs and Tp):
  ``S_PM = (5/16) Hs^2 omega_p^4 omega^-5 exp(-(5/4) (omega_p / omega)^4)``, whose zeroth
  moment is exactly m0 = Hs^2 / 16.
- JONSWAP: ``S_J = A_gamma S_PM gamma^exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2))``
  with sigma = 0.07 (omega <= omega_p) or 0.09, peakedness gamma (3.3 by default). DNV's
  A_gamma = 1 - 0.287 ln(gamma) is only approximate; here A_gamma is found by numerical
  integration so that m0 = Hs^2 / 16 holds exactly (Hs = 4 sqrt(m0)).

Realisation. The sea is long-crested (all components from one direction) and is a sum
of M sinusoids over the band [0.5, 4] omega_p, one per bin of the spectrum. The bins hold equal
energy where the spectrum is dense, but none spans a frequency ratio above
rho = 8^(1.5 / M) (``bin_ratio_limit``: 1.22 for M = 16, 1.05 for 64); a bin that reaches that
ratio ends there and holds only the energy it spans, so the thin tails are cut into narrower
bins of less energy and the bins around the peak share the rest equally. Each component's
frequency is drawn uniformly in probability (cumulative energy) within its bin, its amplitude is
sqrt(2 E_j) with E_j the bin's energy, its phase uniform in [0, 2 pi), all drawn from the
Generator passed in: the components' variance sum(a^2 / 2) equals m0 exactly, the expected
energy of the realisation at every frequency is the spectrum's, and the random frequencies avoid
the periodicity of an equally spaced comb.

Why the ratio limit: a component stands for its whole bin at one frequency, and its encounter
frequency sweeps, across the bin, a range about as wide as the bin; a wide bin near the frequency
that following and quartering seas meet at omega_e = 0 would act for a whole episode as a nearly
constant yaw moment, where the continuous sea spreads that energy over a band of omega_e. The limit
keeps the expected forcing and removes most of that scatter between episodes (tests/plant/test_waves.py,
benchmarks/sparse_sea.py).

Encounter. Deep-water waves, k = omega^2 / g. With mu the angle from the ship's heading to
the direction the waves travel (mu = 0 following, pi head seas, -pi/2 waves from
starboard), the ship meets them at omega_e = omega - k U cos(mu). The phase of each
component at midships is omega_e t + eps with omega_e fixed at the *reference course* given
when sampling (course keeping: the heading stays near it; a ship that turns far from the
reference course keeps the old encounter frequencies, an approximation).

Forcing (Froude-Krylov, long-wave box hull of length L, beam B, draught d; e.g. Faltinsen,
Sea Loads on Ships and Offshore Structures (1990), ch. 3; Lloyd, Seakeeping (1989), ch. 5),
with the box's averaging factor F(X) = 3 (sin X - X cos X) / X^3 (-> 1 for long waves):

- roll, equivalent static angle:
  ``-r_eff * a k sin(mu) F(k B sin(mu) / 2) S(k L cos(mu) / 2) sin(theta)``
  (the wave slope across the ship, times the IMO effective slope coefficient r_eff, averaged
  over the beam by F and over the length by S(X) = sin(X) / X: in oblique seas the sections
  meet the wave at different phases, so a ship much longer than the waves' length along its
  axis is hardly heeled by them; strip theory's Froude-Krylov heeling moment of a prismatic
  hull, e.g. Lloyd 1989, ch. 5);
- pitch: ``a k cos(mu) F(k L cos(mu) / 2) sin(theta)``;
- yaw moment ``N = rho g (V/L) D(kd) (L^3/12) a k^2 sin(mu) cos(mu) F(k L cos(mu)/2) cos(theta)``,
  D(kd) = (1 - exp(-k d)) / (k d) the depth attenuation of the pressure, V / L the mean
  sectional area (the sway force of a section is rho A times the fluid's acceleration; a box of
  B d would overstate it by 1 / C_B on a real hull), expressed as the equivalent rudder angle
  N / N_delta with N_delta = (rho/2) L^3 U^2 N'_delta.

These first-order forces are a simple, honest engineering estimate (no diffraction, no
radiation, no second-order drift); they give yaw and roll of the right order (a few degrees
of roll in a moderate sea on a merchant ship), not strip-theory accuracy.

A constant yaw moment (wind, weather helm) is given directly as the equivalent rudder
angle ``SeaState.weather_helm`` (rad): the rudder angle that would cancel it is its negative.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.integrate
from numpy.typing import ArrayLike, NDArray

from . import seaway
from ._checks import finite_array, real_scalar
from .dynamics import ShipBatch
from .motions import GRAVITY
from .seaway import WaveResponse
from .state import Forcing

SPECTRA = ("jonswap", "pierson-moskowitz")

MAX_STEEPNESS = 1.0 / 7.0
"""Largest Hs / lambda_p accepted: a single deep-water wave breaks beyond H / lambda = 1/7 (Michell 1893);
real seas stay below about 1/15 (DNV-RP-C205, 3.5.5.4)."""

FloatArray = NDArray[np.float64]

_BAND = (0.5, 4.0)
"""The sampled frequency band, in multiples of the peak frequency omega_p (SeaState.frequency_range)."""

BIN_RATIO_EXPONENT = 1.5
"""The widest sampling bin spans the frequency ratio (omega_max / omega_min)^(BIN_RATIO_EXPONENT / M):
one and a half times the width of M geometric bins over the band (module docstring, 'Realisation')."""


@dataclass(frozen=True)
class SeaState:
    """Waves and a constant yaw moment.

    Parameters
    ----------
    significant_height : float
        Significant wave height Hs, m (>= 0; 0 is calm water), at most 1/7 of the peak wavelength
        (MAX_STEEPNESS: steeper waves break).
    peak_period : float
        Peak period Tp, s (> 0).
    direction : float, optional
        Direction the waves come FROM, rad, NED (0 from the north, pi/2 from the east).
    spectrum : {"jonswap", "pierson-moskowitz"}, optional
        Default "jonswap".
    gamma : float, optional
        JONSWAP peak enhancement factor (>= 1), default 3.3.
    weather_helm : float, optional
        Constant yaw disturbance (wind, weather helm) as an equivalent rudder angle, rad.
    """

    significant_height: float
    peak_period: float = 8.0
    direction: float = 0.0
    spectrum: str = "jonswap"
    gamma: float = 3.3
    weather_helm: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "significant_height",
                           real_scalar("significant_height", self.significant_height, nonnegative=True))
        object.__setattr__(self, "peak_period", real_scalar("peak_period", self.peak_period, positive=True))
        object.__setattr__(self, "direction", real_scalar("direction", self.direction))
        object.__setattr__(self, "gamma", real_scalar("gamma", self.gamma))
        object.__setattr__(self, "weather_helm", real_scalar("weather_helm", self.weather_helm))
        if self.spectrum not in SPECTRA:
            raise ValueError(f"spectrum must be one of {SPECTRA}, got {self.spectrum!r}")
        if self.gamma < 1.0:
            raise ValueError(f"gamma must be >= 1, got {self.gamma!r}")
        steepness = self.significant_height / self.peak_wavelength
        if steepness > MAX_STEEPNESS:
            raise ValueError(
                f"significant_height must be at most 1/7 of the peak wavelength g Tp^2 / (2 pi) = "
                f"{self.peak_wavelength:.4g} m (waves steeper than that break), i.e. <= "
                f"{MAX_STEEPNESS * self.peak_wavelength:.4g} m for peak_period {self.peak_period:g} s; "
                f"got {self.significant_height!r} m")

    @classmethod
    def calm(cls, weather_helm: float = 0.0) -> SeaState:
        """Calm water (no waves), optionally with a constant yaw disturbance (rad)."""
        return cls(significant_height=0.0, weather_helm=weather_helm)

    @property
    def peak_wavelength(self) -> float:
        """Deep-water wavelength at the peak period, g Tp^2 / (2 pi), m."""
        return GRAVITY * self.peak_period**2 / (2.0 * math.pi)

    @property
    def peak_frequency(self) -> float:
        """omega_p = 2 pi / Tp, rad/s."""
        return 2.0 * math.pi / self.peak_period

    @property
    def m0(self) -> float:
        """Zeroth spectral moment (variance of the elevation), m^2: Hs^2 / 16."""
        return self.significant_height**2 / 16.0

    def spectral_density(self, omega: ArrayLike) -> FloatArray:
        """Wave spectrum S(omega), m^2 s/rad, at ``omega`` (rad/s, > 0)."""
        w = finite_array("omega", omega)
        if np.any(w <= 0):
            raise ValueError("omega must be > 0 everywhere")
        return self.significant_height**2 * _shape(w, self.peak_frequency, self.spectrum, self.gamma)

    def frequency_range(self) -> tuple[float, float]:
        """Frequency band used for sampling, rad/s: [0.5, 4] omega_p (tail energy < 0.5 %)."""
        return _BAND[0] * self.peak_frequency, _BAND[1] * self.peak_frequency


def _shape_raw(w: FloatArray, wp: float, kind: str, gamma: float) -> FloatArray:
    pm = (5.0 / 16.0) * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)
    if kind == "pierson-moskowitz":
        return pm
    sigma = np.where(w <= wp, 0.07, 0.09)
    return pm * gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))


def _jonswap_norm(wp: float, gamma: float) -> float:
    """A_gamma such that the JONSWAP shape integrates to 1/16 (found numerically)."""
    # The integral scales with wp only through the variable: integrate at wp = 1, once per gamma
    # (a randomised peak period must not redo the quadrature at every draw).
    return _jonswap_norm_unit(gamma)


@functools.lru_cache(maxsize=64)
def _jonswap_norm_unit(gamma: float) -> float:
    """A_gamma at wp = 1 (it does not depend on wp)."""
    def f(w: float) -> float:
        return float(_shape_raw(np.array([w]), 1.0, "jonswap", gamma)[0])

    pieces = ((1e-3, 1.0), (1.0, 3.0), (3.0, 60.0))
    total = sum(scipy.integrate.quad(f, a, b, limit=200)[0] for a, b in pieces)
    return (1.0 / 16.0) / total


def _shape(w: FloatArray, wp: float, kind: str, gamma: float) -> FloatArray:
    """Spectrum per unit Hs^2 (integrates to 1/16)."""
    raw = _shape_raw(w, wp, kind, gamma)
    if kind == "jonswap":
        raw = raw * _jonswap_norm(wp, gamma)
    return raw


def box_factor(x: FloatArray) -> FloatArray:
    """F(X) = 3 (sin X - X cos X) / X^3, the averaging of a wave over a box's length; F(0) = 1."""
    small = np.abs(x) < 0.05
    xs = np.where(small, 1.0, x)
    x2 = x * x
    series = 1.0 - x2 / 10.0 + x2 * x2 / 280.0
    return np.where(small, series, 3.0 * (np.sin(xs) - xs * np.cos(xs)) / (xs * xs * xs))


def length_factor(x: FloatArray) -> FloatArray:
    """sin(X) / X, the mean of a wave's phase factor over a uniform hull's length; 1 at X = 0.

    X = k L cos(mu) / 2: a wave running obliquely along the hull meets its sections out of phase,
    so their heeling moments (each proportional to the local wave slope) add up to the sectional
    moment times L sin(X) / X.
    """
    return np.sinc(x / np.pi)  # numpy's sinc(u) = sin(pi u) / (pi u)


@dataclass(frozen=True, eq=False)
class WaveComponents:
    """Sampled wave components for N ships, M each; arrays (N, M) unless noted.

    Build with :func:`sample_waves` or :func:`sample_waves_per_ship`.

    Parameters
    ----------
    amplitude : (N, M) array
        a, m.
    frequency : (N, M) array
        omega, rad/s.
    wavenumber : (N, M) array
        k = omega^2 / g, rad/m.
    direction : (N, M) array
        Direction the waves travel towards, rad, NED (the sea's direction + pi).
    encounter_frequency : (N, M) array
        omega_e at the reference course, rad/s.
    phase : (N, M) array
        eps, rad.
    course : (N,) array
        Reference course, rad.
    weather_helm : (N,) array
        Constant yaw forcing (equivalent rudder angle), rad.
    _coef : dict of str to (N, M) array
        Internal: the forcing coefficients of every component: "slope" a k (rad), "kb" and "kl"
        k B / 2 and k L / 2 (dimensionless), "roll" and "yaw" the roll and yaw forcing before
        the directional factors (rad), and "w_roll", "w_pitch", "w_yaw" the weights at the
        reference course (rad).
    """

    amplitude: FloatArray
    frequency: FloatArray
    wavenumber: FloatArray
    direction: FloatArray
    encounter_frequency: FloatArray
    phase: FloatArray
    course: FloatArray
    weather_helm: FloatArray
    _coef: dict = field(repr=False)

    @property
    def n_components(self) -> int:
        """M, components per ship."""
        return self.amplitude.shape[1]

    def assign(self, rows: ArrayLike, other: WaveComponents) -> None:
        """Overwrite the components of ships ``rows`` with those of ``other`` (its ships in order), in place.

        For environments that resample the sea of some ships at their reset; ``other`` must have
        the same number of components M and one ship per entry of ``rows``.
        """
        idx = np.asarray(rows, dtype=np.intp)
        if not isinstance(other, WaveComponents):
            raise TypeError(f"other must be WaveComponents, got {type(other).__name__}")
        if other.amplitude.shape != (idx.size, self.n_components):
            raise ValueError(f"other must hold {idx.size} ships of {self.n_components} components, got "
                             f"shape {other.amplitude.shape}")
        for name in ("amplitude", "frequency", "wavenumber", "direction", "encounter_frequency", "phase",
                     "course", "weather_helm"):
            getattr(self, name)[idx] = getattr(other, name)
        for key, value in other._coef.items():
            self._coef[key][idx] = value

    def variance(self) -> FloatArray:
        """sum(a^2 / 2) per ship, m^2: the sampled sea's elevation variance (equals m0)."""
        return 0.5 * np.sum(self.amplitude**2, axis=1)


def sample_waves(
    sea_states: SeaState | Sequence[SeaState],
    batch: ShipBatch,
    rng: np.random.Generator,
    n_components: int = 32,
    course: ArrayLike = 0.0,
) -> WaveComponents:
    """Draw the wave components of each ship's sea.

    Parameters
    ----------
    sea_states : SeaState or sequence of N SeaState
        One sea for all ships, or one per ship.
    batch : ShipBatch
        The N ships (their speed, m/s, sets the encounter frequencies; their hulls the forcing).
    rng : numpy.random.Generator
        Source of all randomness (frequencies within their bins and phases).
    n_components : int, optional
        M, sinusoids per ship (>= 1), default 32.
    course : float or (N,) array, optional
        Reference course for the encounter frequencies, rad (see module docstring).

    Returns
    -------
    WaveComponents
        M components per ship, one per sampling bin (module docstring): amplitudes (m), frequencies
        and encounter frequencies (rad/s), wavenumbers (rad/m), directions and phases (rad).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    seas, n, m, crs = _check_sampling(sea_states, batch, n_components, course)
    jitter = rng.random((n, m))
    phase = rng.uniform(0.0, 2.0 * math.pi, (n, m))
    return _components(seas, batch, crs, jitter, phase)


def _check_sampling(
    sea_states: SeaState | Sequence[SeaState], batch: ShipBatch, n_components: int, course: ArrayLike
) -> tuple[list[SeaState], int, int, FloatArray]:
    """Check the arguments both samplers share; return (seas, N, M, course as (N,) array)."""
    if not isinstance(batch, ShipBatch):
        raise TypeError(f"batch must be a ShipBatch, got {type(batch).__name__}")
    n = batch.n
    seas = _check_seas(sea_states, n)
    if isinstance(n_components, bool) or not isinstance(n_components, int | np.integer) or n_components < 1:
        raise ValueError(f"n_components must be a positive integer, got {n_components!r}")
    crs = finite_array("course", course)
    if crs.ndim == 0:
        crs = np.full(n, float(crs))
    elif crs.shape != (n,):
        raise ValueError(f"course must be a scalar or have shape ({n},), got shape {crs.shape}")
    return seas, n, int(n_components), crs


def _check_seas(sea_states: SeaState | Sequence[SeaState], n: int) -> list[SeaState]:
    if isinstance(sea_states, SeaState):
        return [sea_states] * n
    seas = list(sea_states)
    if len(seas) != n:
        raise ValueError(f"sea_states must be one SeaState or {n} of them, got {len(seas)}")
    for i, s in enumerate(seas):
        if not isinstance(s, SeaState):
            raise TypeError(f"sea_states[{i}] must be a SeaState, got {type(s).__name__}")
    return seas


def sample_waves_per_ship(
    sea_states: SeaState | Sequence[SeaState],
    batch: ShipBatch,
    rngs: Sequence[np.random.Generator],
    n_components: int = 32,
    course: ArrayLike = 0.0,
) -> WaveComponents:
    """:func:`sample_waves` with one Generator per ship (for vectorised environments).

    Ship i draws its components from ``rngs[i]`` alone, the same numbers in the same order as
    ``sample_waves(sea_i, <one-ship batch>, rngs[i], n_components, course_i)`` does, so row i
    of the result equals that one-ship call bit for bit: a ship's sea does not depend on the
    batch it is sampled in. The deterministic rest (spectrum quantiles, encounter frequencies,
    forcing coefficients) is computed once for the whole batch.

    Parameters
    ----------
    sea_states : SeaState or sequence of N SeaState
        One sea for all ships, or one per ship.
    batch : ShipBatch
        The N ships (their speed, m/s, sets the encounter frequencies; their hulls the forcing).
    rngs : sequence of N numpy.random.Generator
        Ship i's source of randomness (frequencies within their bins and phases).
    n_components : int, optional
        M, sinusoids per ship (>= 1), default 32.
    course : float or (N,) array, optional
        Reference course for the encounter frequencies, rad.

    Returns
    -------
    WaveComponents
        M components per ship, as :func:`sample_waves` gives them: amplitudes (m), frequencies
        and encounter frequencies (rad/s), wavenumbers (rad/m), directions and phases (rad).
    """
    seas, n, m, crs = _check_sampling(sea_states, batch, n_components, course)
    rngs = list(rngs)
    if len(rngs) != n:
        raise ValueError(f"rngs must hold one Generator per ship ({n}), got {len(rngs)}")
    for i, r in enumerate(rngs):
        if not isinstance(r, np.random.Generator):
            raise TypeError(f"rngs[{i}] must be a numpy.random.Generator, got {type(r).__name__}")
    # The draws of sample_waves for a batch of one, in its order: m uniforms for the jitter, then m
    # for the phases (Generator.uniform(0, 2 pi) is 0 + 2 pi u of the same u).
    uniforms = np.array([r.random(2 * m) for r in rngs]).reshape(n, 2 * m)
    return _from_uniforms(seas, batch, crs, uniforms)


def waves_from_uniforms(
    sea_states: SeaState | Sequence[SeaState],
    batch: ShipBatch,
    uniforms: ArrayLike,
    course: ArrayLike = 0.0,
) -> WaveComponents:
    """The wave components of each ship's sea from random numbers drawn elsewhere.

    Row i of the result is what :func:`sample_waves` of a one-ship batch gives for a Generator
    whose first 2 M uniforms are ``uniforms[i]``: the caller chooses the source (the environments
    use counter-based streams, envs.streams).

    Parameters
    ----------
    sea_states : SeaState or sequence of N SeaState
        One sea for all ships, or one per ship.
    batch : ShipBatch
        The N ships (their speed, m/s, sets the encounter frequencies; their hulls the forcing).
    uniforms : (N, 2 M) array
        Numbers in [0, 1): per ship, M positions of the frequencies within their sampling bins,
        then M phases as fractions of a turn.
    course : float or (N,) array, optional
        Reference course for the encounter frequencies, rad.

    Returns
    -------
    WaveComponents
        M components per ship, as :func:`sample_waves` gives them: amplitudes (m), frequencies
        and encounter frequencies (rad/s), wavenumbers (rad/m), directions and phases (rad).
    """
    u = np.asarray(uniforms, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] < 2 or u.shape[1] % 2:
        raise ValueError(f"uniforms must have shape (N, 2 M) with M >= 1, got shape {u.shape}")
    if not ((u >= 0.0) & (u < 1.0)).all():
        raise ValueError("uniforms must lie in [0, 1)")
    seas, _, _, crs = _check_sampling(sea_states, batch, u.shape[1] // 2, course)
    if u.shape[0] != batch.n:
        raise ValueError(f"uniforms must have one row per ship ({batch.n}), got {u.shape[0]}")
    return _from_uniforms(seas, batch, crs, u)


def _from_uniforms(seas: list[SeaState], batch: ShipBatch, crs: FloatArray,
                   uniforms: FloatArray) -> WaveComponents:
    """The components from (N, 2 M) uniforms: the jitter within the bins, then the phases / 2 pi."""
    m = uniforms.shape[1] // 2
    return _components(seas, batch, crs, uniforms[:, :m], 0.0 + 2.0 * math.pi * uniforms[:, m:])


class SamplingBins(NamedTuple):
    """A spectrum's sampling bins (module docstring, 'Realisation'), as :func:`sampling_bins` gives them.

    A component's frequency is the frequency whose cumulative energy is lower + u * share for its
    bin and a uniform u in [0, 1): numpy.interp(lower + u * share, cdf, frequency).
    """

    cdf: FloatArray
    """(G,) normalised cumulative energy of the spectrum, 0 to 1, on the grid ``frequency``."""
    frequency: FloatArray
    """(G,) the grid's frequencies, rad/s, over the sampled band [0.5, 4] omega_p."""
    lower: FloatArray
    """(M,) each bin's lower edge in cumulative energy."""
    share: FloatArray
    """(M,) each bin's share of the energy (the amplitude of its component is sqrt(2 m0 share))."""


def sampling_bins(sea: SeaState, n_components: int) -> SamplingBins:
    """The sampling bins of ``sea``'s spectrum for ``n_components`` components (read-only arrays).

    Parameters
    ----------
    sea : SeaState
        Its peak period, spectrum and gamma are used (not its height, direction or weather helm).
    n_components : int
        M, components per ship (>= 1).

    Returns
    -------
    SamplingBins
        The cumulative energy and its frequency grid, the bins' lower edges and energy shares.
    """
    if not isinstance(sea, SeaState):
        raise TypeError(f"sea must be a SeaState, got {type(sea).__name__}")
    if isinstance(n_components, bool) or not isinstance(n_components, int | np.integer) or n_components < 1:
        raise ValueError(f"n_components must be a positive integer, got {n_components!r}")
    cdf, grid = _quantiles(sea.peak_period, sea.spectrum, sea.gamma)
    lower, share = _bins(sea.spectrum, sea.gamma, int(n_components))
    return SamplingBins(cdf, grid, lower, share)


@functools.lru_cache(maxsize=256)
def _quantiles(peak_period: float, spectrum: str, gamma: float) -> tuple[FloatArray, FloatArray]:
    """Normalised cumulative energy and its frequency grid (read-only), for equal-energy bins."""
    s = SeaState(1.0, peak_period, spectrum=spectrum, gamma=gamma)
    lo, hi = s.frequency_range()
    grid = np.linspace(lo, hi, 4001)
    dens = _shape(grid, s.peak_frequency, s.spectrum, s.gamma)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(grid))])
    cdf = cdf / cdf[-1]
    cdf.setflags(write=False)
    grid.setflags(write=False)
    return cdf, grid


def bin_ratio_limit(n_components: int) -> float:
    """The largest ratio of upper to lower frequency of a sampling bin with ``n_components`` components.

    Parameters
    ----------
    n_components : int
        M, components per ship (>= 1).

    Returns
    -------
    float
        rho = (omega_max / omega_min)^(BIN_RATIO_EXPONENT / M) over the sampled band [0.5, 4] omega_p,
        dimensionless: 1.22 for M = 16, 1.10 for 32, 1.05 for 64 (module docstring).
    """
    if isinstance(n_components, bool) or not isinstance(n_components, int | np.integer) or n_components < 1:
        raise ValueError(f"n_components must be a positive integer, got {n_components!r}")
    lo, hi = _BAND
    return (hi / lo) ** (BIN_RATIO_EXPONENT / int(n_components))


def _bin_edges(cdf: FloatArray, widest: FloatArray, energy: FloatArray, limit: int) -> FloatArray:
    """Cumulative energies of the bin edges for each trial ``energy`` E, (rows, len(E)).

    Each bin holds E or ends where it spans the ratio limit, whichever comes first; ``widest`` is that
    end as a function of the bin's start, tabulated at the cumulative energies ``cdf`` of the grid. Rows
    past the band's end repeat 1; stops after ``limit`` + 1 bins (more than the search needs to know).
    """
    f = np.zeros_like(energy)
    rows = [f]
    for _ in range(limit + 1):
        if np.all(f >= 1.0):
            break
        f = np.minimum(1.0, np.minimum(f + energy, np.interp(f, cdf, widest)))
        rows.append(f)
    return np.array(rows)


@functools.lru_cache(maxsize=256)
def _bins(spectrum: str, gamma: float, m: int) -> tuple[FloatArray, FloatArray]:
    """The m sampling bins in cumulative energy: (lower edge, energy share) of each, read-only arrays.

    Each bin holds the same energy E, except where that bin would span more than the frequency ratio
    bin_ratio_limit(m); there it ends at that ratio and holds less. E is the smallest energy that makes
    m bins cover the band. It lies in [1 / m, 1] (no bin holds more than E; at E = 1 the ratio alone
    makes ceil(m / BIN_RATIO_EXPONENT) <= m bins), and the number of bins falls by one at a time as E
    grows (every edge is a continuous, non-decreasing function of E): a search over 256 trial energies
    at a time narrows the bracket to 1e-14. The end of a bin at the ratio is interpolated between the
    grid's points, so the ratio holds to a few 1e-5. In cumulative energy the bins do not depend on the
    peak period (the spectrum's shape is a function of omega / omega_p), so they are computed once per
    shape and M.
    """
    cdf, grid = _quantiles(2.0 * math.pi, spectrum, gamma)  # omega_p = 1
    widest = np.interp(bin_ratio_limit(m) * grid, grid, cdf)  # where a bin from each grid point would end

    def count(energy: FloatArray) -> FloatArray:
        edges = _bin_edges(cdf, widest, energy, m)
        return np.sum(edges[:-1] < 1.0, axis=0)  # bins that start before the band's end

    low, high = 1.0 / m, 1.0
    if count(np.array([low]))[0] > m:
        while high - low > 1e-14 * high:
            trial = np.linspace(low, high, 257)
            first = int(np.argmax(count(trial) <= m))  # count(high) <= m: first exists, and is > 0
            low, high = trial[first - 1], trial[first]
    else:
        high = low  # equal energy alone: no bin reaches the ratio
    edges = _bin_edges(cdf, widest, np.array([high]), m)[:, 0]
    edges = edges[: int(np.argmax(edges >= 1.0)) + 1]
    if edges.size != m + 1:
        raise RuntimeError(f"internal error: {edges.size - 1} sampling bins for {m} components")
    lower, share = edges[:-1].copy(), np.diff(edges)
    lower.setflags(write=False)
    share.setflags(write=False)
    return lower, share


def _components(seas: list[SeaState], batch: ShipBatch, crs: FloatArray, jitter: FloatArray,
                phase: FloatArray) -> WaveComponents:
    """The wave components from the random draws (jitter within the bins, phases), (N, M) each."""
    n, m = jitter.shape
    omega = np.empty((n, m))
    amp = np.empty((n, m))
    # Ships with the same spectrum shape and energy (the common case: one sea state) share one
    # interpolation (elementwise, so each row equals its own call bit for bit).
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(seas):
        groups.setdefault((s.peak_period, s.spectrum, s.gamma, s.m0), []).append(i)
    for (peak_period, spectrum, gamma, m0), members in groups.items():
        cdf, grid = _quantiles(peak_period, spectrum, gamma)
        rows = members[0] if len(members) == 1 else np.array(members)
        lower, share = _bins(spectrum, gamma, m)
        omega[rows] = np.interp(lower + jitter[rows] * share, cdf, grid)
        amp[rows] = np.sqrt(2.0 * m0 * share)
    towards = np.array([s.direction + math.pi for s in seas])[:, None] * np.ones((1, m))
    mu_ref = towards - crs[:, None]
    hull = [a[:, None] for a in component_hull(batch)]
    k, omega_e, slope, kb, kl, roll, yaw, w_roll, w_pitch, w_yaw = component_forcing(omega, amp, mu_ref,
                                                                                      *hull)
    coef = dict(slope=slope, kb=kb, kl=kl, roll=roll, yaw=yaw, w_roll=w_roll, w_pitch=w_pitch, w_yaw=w_yaw)
    helm = np.array([s.weather_helm for s in seas])
    return WaveComponents(amp, omega, k, towards, omega_e, phase, crs, helm, coef)


def component_hull(batch: ShipBatch) -> tuple[FloatArray, ...]:
    """The hull quantities :func:`component_forcing` takes, per ship of ``batch`` ((N,) arrays each).

    Parameters
    ----------
    batch : ShipBatch
        The N ships.

    Returns
    -------
    tuple of 6 (N,) arrays
        Speed U (m/s), half beam B / 2 and half length L / 2 (m), draught d (m), the roll slope
        factor r (dimensionless) and the yaw moment's scale g (V / L) / (6 U^2 N_delta) (s^2/m;
        0 for a ship without rudder data: no wave yaw).
    """
    mot = [s.motions for s in batch.ships]
    speed = np.array([s.speed for s in batch.ships])
    half_beam = np.array([mo.beam / 2.0 for mo in mot])
    half_length = np.array([s.length / 2.0 for s in batch.ships])
    draught = np.array([mo.draught for mo in mot])
    r_eff = np.array([mo.roll_slope_factor for mo in mot])
    nd = np.array([mo.rudder_moment_coefficient for mo in mot])
    # equivalent rudder of the Froude-Krylov yaw moment; no rudder data -> no wave yaw
    safe_nd = np.where(nd > 0, nd, 1.0)
    # the sections' Froude-Krylov force is rho A a_fluid with A the mean sectional area V / L (a box of
    # the ship's displacement, not of B d: the fine ends carry little of the moment)
    area = np.array([mo.displacement / s.length for mo, s in zip(mot, batch.ships, strict=True)])
    yaw_scale = np.where(nd > 0, GRAVITY * area / (6.0 * speed**2 * safe_nd), 0.0)
    return speed, half_beam, half_length, draught, r_eff, yaw_scale


def component_forcing(omega, amplitude, mu, speed, half_beam, half_length, draught, roll_slope_factor,
                      yaw_scale):
    """Wavenumber, encounter frequency and forcing coefficients of wave components.

    Elementwise arithmetic only, so that it works on numbers and arrays alike: plant computes a
    batch's components with numpy, the environments compile it for theirs (numba).

    Parameters
    ----------
    omega : float or array
        Wave frequencies, rad/s.
    amplitude : float or array
        Amplitudes a, m.
    mu : float or array
        Direction the waves travel towards relative to the reference course, rad (0: following).
    speed, half_beam, half_length, draught, roll_slope_factor, yaw_scale : float or array
        :func:`component_hull` of the ship.

    Returns
    -------
    tuple
        k (rad/m), omega_e = omega - k U cos mu (rad/s), the slope a k, k B / 2, k L / 2, the roll
        and yaw forcing before the directional factors (rad), and the weights at mu: roll
        -r a k sin mu F(k B sin mu / 2) sin X / X, pitch a k cos mu F(X), yaw (equivalent rudder)
        sin mu cos mu F(X) times the yaw forcing, X = k L cos mu / 2 (rad).
    """
    k = omega**2 / GRAVITY
    omega_e = omega - k * speed * np.cos(mu)
    kd = k * draught
    depth = -np.expm1(-kd) / kd
    slope = amplitude * k
    kb = k * half_beam
    kl = k * half_length
    roll = -roll_slope_factor * slope
    yaw = yaw_scale * slope * k * depth
    s_mu, c_mu = np.sin(mu), np.cos(mu)
    fl = box_factor(kl * c_mu)
    w_roll = roll * s_mu * box_factor(kb * s_mu) * length_factor(kl * c_mu)
    w_pitch = slope * c_mu * fl
    w_yaw = yaw * s_mu * c_mu * fl
    return k, omega_e, slope, kb, kl, roll, yaw, w_roll, w_pitch, w_yaw


def wave_response(batch: ShipBatch, waves: WaveComponents, *, gain_dtype: type = seaway.GAIN_DTYPE
                  ) -> WaveResponse:
    """The exact per-substep response of ``batch``'s ships to the components ``waves``.

    Parameters
    ----------
    batch : ShipBatch
        The ships (N of them); their step dt and substeps set the substep h = dt / substeps, s.
    waves : WaveComponents
        From :func:`sample_waves` (or :func:`sample_waves_per_ship`) for this batch.
    gain_dtype : numpy.float32 or numpy.float64, optional
        The gains' storage: float32 (plant.seaway.GAIN_DTYPE, the default, as the environments hold
        them: plant.seaway's module docstring says why) or float64, the gains unrounded (for checks of
        the formulas against an ODE solver, whose agreement float32 gains limit to about 1e-7).

    Returns
    -------
    WaveResponse
        The gains are those of plant.seaway (state phasors from the ship's continuous model, the
        substep's transition matrix), at the reference course's weights and encounter frequencies.
    """
    if not isinstance(batch, ShipBatch):
        raise TypeError(f"batch must be a ShipBatch, got {type(batch).__name__}")
    if not isinstance(waves, WaveComponents):
        raise TypeError(f"waves must be WaveComponents, got {type(waves).__name__}")
    if gain_dtype not in (np.float32, np.float64):
        raise TypeError(f"gain_dtype must be numpy.float32 or numpy.float64, got {gain_dtype!r}")
    n = batch.n
    if waves.amplitude.shape[0] != n:
        raise ValueError(f"waves must hold the batch's {n} ships, got {waves.amplitude.shape[0]}")
    c = waves._coef
    weights = np.ascontiguousarray(np.stack([c["w_yaw"], c["w_roll"], c["w_pitch"]], axis=1))
    h = batch.dt / batch.substeps
    omega = waves.encounter_frequency
    gains = wave_gains(batch, omega, weights, h)
    rotation, _ = seaway.rotation_and_integral(omega, h[:, None])
    return WaveResponse(omega.copy(), waves.phase.copy(), weights, waves.weather_helm.copy(),
                        h.astype(np.float64),
                        np.ascontiguousarray(gains.real, dtype=gain_dtype),
                        np.ascontiguousarray(gains.imag, dtype=gain_dtype),
                        rotation.real.copy(), rotation.imag.copy())


def wave_gains(batch: ShipBatch, omega: FloatArray, weights: FloatArray,
               h: FloatArray) -> NDArray[np.complex128]:
    """The complex gains (N, 7, M) of every ship's states over its substep ``h`` (s, (N,)).

    Parameters
    ----------
    batch : ShipBatch
    omega : (N, M) array
        Encounter frequencies, rad/s.
    weights : (N, 3, M) array
        Yaw, roll and pitch weights (see WaveResponse), rad.
    h : (N,) array
        Substeps, s.

    Returns
    -------
    (N, 7, M) complex array
        plant.seaway.step_gains of each component, per unit phasor.
    """
    a, b, bf = batch.continuous
    blocks = [seaway.response_blocks(a[i], b[i], bf[i]) for i in range(batch.n)]
    yaw, roll, pitch = (tuple(np.array([blk[k] for blk in blocks]).T[:, :, None]) for k in range(3))
    x = seaway.state_phasors(omega, weights[:, 0], weights[:, 1], weights[:, 2], yaw, roll, pitch)
    rotation, e1 = seaway.rotation_and_integral(omega, h[:, None])
    phi = np.moveaxis(batch.phi, 0, -1)[..., None]  # (7, 7, N, 1): phi[s, j] broadcasts over (N, M)
    return np.stack(seaway.step_gains(x, rotation, e1, phi), axis=1)


def wave_forcing(
    batch: ShipBatch, waves: WaveComponents, t: float, heading: ArrayLike | None = None
) -> Forcing:
    """Yaw, roll and pitch forcing of the waves (and the weather helm) at time ``t``.

    Parameters
    ----------
    batch : ShipBatch
        The N ships the waves were sampled for.
    waves : WaveComponents
        From :func:`sample_waves` for this batch.
    t : float or (N, 1) array
        Time, s (one per ship as an (N, 1) array when the ships' clocks differ).
    heading : (N,) array or None, optional
        Current headings psi, rad: the directional factors (sin mu, cos mu, the box
        factors) are evaluated at these. None uses the reference course of
        :func:`sample_waves` (about three times cheaper; exact while the ship holds that
        course).

    Returns
    -------
    Forcing
        yaw (equivalent rudder angle, rad), roll and pitch (equivalent static angles, rad).
    """
    theta = waves.encounter_frequency * t + waves.phase
    return wave_forcing_from_phase(batch, waves, np.sin(theta), np.cos(theta), heading)


def wave_forcing_from_phase(
    batch: ShipBatch, waves: WaveComponents, sin_phase: FloatArray, cos_phase: FloatArray,
    heading: ArrayLike | None = None,
) -> Forcing:
    """:func:`wave_forcing` from the sines and cosines of the component phases, (N, M) each.

    The phase of component j of ship i at time t is theta = omega_e t + eps
    (``waves.encounter_frequency``, ``waves.phase``). A caller that steps time uniformly can
    advance sin(theta) and cos(theta) by rotation (two products and a sum each) instead of
    evaluating them anew each step, which is most of the cost of :func:`wave_forcing`;
    ``wave_forcing(batch, waves, t, heading)`` is exactly this function with
    ``np.sin(theta), np.cos(theta)``.

    Parameters
    ----------
    batch : ShipBatch
        The N ships the waves were sampled for.
    waves : WaveComponents
        From :func:`sample_waves` for this batch.
    sin_phase : (N, M) array
        sin(theta) of every component, dimensionless.
    cos_phase : (N, M) array
        cos(theta) of every component, dimensionless.
    heading : (N,) array or None, optional
        Current headings psi, rad, for the directional factors; None uses the reference course
        (as in :func:`wave_forcing`).

    Returns
    -------
    Forcing
        yaw (equivalent rudder angle, rad, with the weather helm), roll and pitch (equivalent
        static angles, rad).
    """
    c = waves._coef
    sin_t, cos_t = sin_phase, cos_phase
    # Sums over the components as np.vecdot, row by row: the same inner loop for every ship
    # whatever the batch (a ship's forcing does not depend on the batch, bit for bit), and about
    # three times faster than a product and a sum along axis 1 for a large batch.
    if heading is None:
        roll = np.vecdot(c["w_roll"], sin_t)
        pitch = np.vecdot(c["w_pitch"], sin_t)
        yaw = np.vecdot(c["w_yaw"], cos_t)
    else:
        psi = np.asarray(heading, dtype=np.float64)
        if psi.shape != (batch.n,):
            raise ValueError(f"heading must have shape ({batch.n},), got shape {psi.shape}")
        mu = waves.direction - psi[:, None]
        s_mu = np.sin(mu)
        c_mu = np.cos(mu)
        fl = box_factor(c["kl"] * c_mu)
        roll = np.vecdot(c["roll"] * s_mu * box_factor(c["kb"] * s_mu) * length_factor(c["kl"] * c_mu), sin_t)
        pitch = np.vecdot(c["slope"] * c_mu * fl, sin_t)
        yaw = np.vecdot(c["yaw"] * s_mu * c_mu * fl, cos_t)
    return Forcing(yaw + waves.weather_helm, roll, pitch)
