"""Deviation analysis: the Fourier coefficients of a deviation card and the exact forward relation.

Models (the theory page 'Deviation coefficients', docs/theory/deviation.md). Deviation tabulated
against compass heading z is the Fourier series

    dev = A + B sin z + C cos z + D sin 2z + E cos 2z + F sin 3z + G cos 3z + H sin 4z + I cos 4z + ...

(A constant, B and C semicircular, D and E quadrantal). From N equally spaced
headings the coefficients are Fourier sums (A the mean, B = (2/N) sum dev sin z,
...); for unequal spacing a least-squares fit. N distinct headings support A and
at most floor((N - 1)/2) harmonic pairs.

The exact relation between deviation and the exact coefficients A0..E0 of
Poisson's parameters (:meth:`compass.ShipMagnetism.coefficients`) is, with z the
compass heading,

    sin(dev) = A0 cos(dev) + B0 sin z + C0 cos z + D0 sin(2z + dev) + E0 cos(2z + dev),

and with zeta the magnetic heading

    tan(dev) = (A0 + B0 sin zeta + C0 cos zeta + D0 sin 2zeta + E0 cos 2zeta)
             / (1 + B0 cos zeta - C0 sin zeta + D0 cos 2zeta - E0 sin 2zeta).

:func:`exact_deviation` evaluates both in closed form. Angles in rad.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from numbers import Integral

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar
from .frames import wrap_angle
from .magnetism import DeviationCoefficients

# Headings closer than this (rad) count as one heading, and spacings that differ by less than this
# count as equal: far below any swing's accuracy, far above rounding.
_HEADING_TOLERANCE = 1e-9

_CLASSICAL_NAMES = ("A", "B", "C", "D", "E", "F", "G", "H", "I")

MAX_HEADING_GAP = math.radians(90.0)
"""Widest sector of compass headings without an observation, rad, before :func:`analyse_deviation`
warns: over a wider gap the harmonics are extrapolated, not measured."""

NOISE_RATIO = 3.0
"""Residual standard deviation, in multiples of the stated noise, above which :func:`analyse_deviation`
warns (the series does not explain the table: a wrong heading column, a misread entry)."""


class PoorlyDeterminedDeviationWarning(UserWarning):
    """A deviation table that does not determine its coefficients well: a wide sector of headings
    without an observation, no degree of freedom left to judge the fit, or residuals far above
    the stated noise."""


def coefficient_names(harmonics: int) -> tuple[str, ...]:
    """Names of the coefficients of a deviation card with ``harmonics`` harmonic pairs.

    Parameters
    ----------
    harmonics : int
        Harmonic pairs (>= 0).

    Returns
    -------
    tuple of str
        The 1 + 2 harmonics names: A, B, C, ..., I, then sin5, cos5, sin6, cos6, ...
    """
    names = list(_CLASSICAL_NAMES[: 1 + 2 * min(harmonics, 4)])
    for k in range(5, harmonics + 1):
        names += [f"sin{k}", f"cos{k}"]
    return tuple(names)


def _design(headings: NDArray[np.float64], n_coefficients: int) -> NDArray[np.float64]:
    """Columns 1, sin z, cos z, sin 2z, cos 2z, ... (the first n_coefficients of them)."""
    cols = [np.ones_like(headings)]
    k = 1
    while len(cols) < n_coefficients:
        cols += [np.sin(k * headings), np.cos(k * headings)]
        k += 1
    return np.stack(cols[:n_coefficients], axis=-1)


@dataclass(frozen=True, eq=False)
class DeviationAnalysis:
    """The Fourier analysis of a deviation card (the result of :func:`analyse_deviation`).

    Parameters
    ----------
    coefficients : ndarray, shape (1 + 2 harmonics,)
        A, B, C, D, E, ... in rad (the approximate coefficients: in degrees, times 180/pi).
    names : tuple of str
        Their names, A, B, C, ...
    harmonics : int
        Number of harmonic pairs fitted.
    method : str
        "fourier" (equally spaced headings, Fourier sums) or "least-squares".
    residual_std : ndarray, shape (1 + 2 harmonics,)
        residual_std[n - 1] is the residual standard deviation, sqrt(sum r^2 / (N - n)) in rad, of the
        card after keeping the first n coefficients (A; A, B; A, B, C; ...), each refitted (0 when
        n = N: no degrees of freedom left).
    headings, deviations : ndarray
        The card analysed (compass headings and deviations, rad).
    """

    coefficients: NDArray[np.float64]
    names: tuple[str, ...]
    harmonics: int
    method: str
    residual_std: NDArray[np.float64]
    headings: NDArray[np.float64]
    deviations: NDArray[np.float64]

    def __getitem__(self, name: str) -> float:
        """A coefficient by name, e.g. ``analysis["B"]`` (rad)."""
        try:
            return float(self.coefficients[self.names.index(name)])
        except ValueError:
            raise KeyError(f"no coefficient {name!r}; this analysis has {self.names}") from None

    def as_dict(self) -> dict[str, float]:
        """The coefficients by name, rad."""
        return {n: float(v) for n, v in zip(self.names, self.coefficients, strict=True)}

    def degrees(self) -> dict[str, float]:
        """The coefficients by name, in degrees (as a deviation card prints them)."""
        return {n: float(np.degrees(v)) for n, v in zip(self.names, self.coefficients, strict=True)}

    def __call__(self, heading: ArrayLike, n_coefficients: int | None = None) -> NDArray[np.float64]:
        """The fitted deviation at compass headings ``heading`` (rad), with the first n coefficients."""
        z = finite_array("heading", heading)
        n = self.coefficients.size if n_coefficients is None else n_coefficients
        if isinstance(n, bool) or not isinstance(n, Integral) or not 1 <= n <= self.coefficients.size:
            raise ValueError(f"n_coefficients must be an integer in [1, {self.coefficients.size}], got {n!r}")
        return _design(z, int(n)) @ self.coefficients[:n]


def analyse_deviation(headings: ArrayLike, deviations: ArrayLike, harmonics: int = 2,
                      noise: float | None = None) -> DeviationAnalysis:
    """Fit the Fourier coefficients A, B, C, ... to a deviation card.

    Parameters
    ----------
    headings : array_like, shape (N,)
        Compass headings z_n, rad.
    deviations : array_like, shape (N,)
        Deviations at those headings, rad (east +).
    harmonics : int, optional
        Harmonic pairs to fit: 2 gives A..E (the classical five), 4 gives A..I.
    noise : float, optional
        The stated accuracy of the deviations, standard deviation, rad (> 0): a residual standard
        deviation above ``NOISE_RATIO`` times it warns.

    Returns
    -------
    DeviationAnalysis
        The coefficients (rad) in the order of :func:`coefficient_names`, the residual standard
        deviation (rad) and the method (Fourier sums or least squares).

    Raises
    ------
    ValueError
        When there are fewer than 1 + 2 harmonics distinct headings (modulo 2 pi), on shape mismatch
        or non-finite values.

    Warns
    -----
    PoorlyDeterminedDeviationWarning
        When no heading lies within a sector wider than ``MAX_HEADING_GAP``; when the distinct
        headings are exactly as many as the coefficients (the fit interpolates the table and no
        residual is left to judge it); when the residual is above ``NOISE_RATIO`` x ``noise``.

    Notes
    -----
    Equally spaced headings (any start, any order, no repeats) use the Fourier sums A = mean(dev),
    B_k = (2/N) sum dev sin(k z), C_k = (2/N) sum dev cos(k z); otherwise linear least squares
    (numpy.linalg.lstsq), which for equal spacing gives the same numbers.
    """
    z = finite_array("headings", headings)
    dev = finite_array("deviations", deviations)
    if z.ndim != 1:
        raise ValueError(f"headings must be one-dimensional, got shape {z.shape}")
    if dev.shape != z.shape:
        raise ValueError(f"deviations must have the shape of headings {z.shape}, got shape {dev.shape}")
    if isinstance(harmonics, bool) or not isinstance(harmonics, Integral) or harmonics < 0:
        raise ValueError(f"harmonics must be an integer >= 0, got {harmonics!r}")
    if noise is not None:
        noise = real_scalar("noise", noise, positive=True)
    harmonics = int(harmonics)
    n_coef = 1 + 2 * harmonics
    ordered = np.sort(np.mod(z, 2 * np.pi))
    gaps = np.diff(np.concatenate([ordered, ordered[:1] + 2 * np.pi]))
    distinct = int(np.sum(gaps > _HEADING_TOLERANCE)) if z.size else 0
    if distinct < n_coef:
        raise ValueError(
            f"harmonics={harmonics} needs at least {n_coef} distinct headings, got {distinct} "
            f"({z.size} given): N distinct headings support at most floor((N - 1)/2) harmonic pairs")
    n = z.size
    equal = distinct == n and np.all(np.abs(gaps - 2 * np.pi / n) < _HEADING_TOLERANCE)
    if equal:
        coef = np.empty(n_coef)
        coef[0] = np.mean(dev)
        for k in range(1, harmonics + 1):
            coef[2 * k - 1] = 2.0 / n * np.sum(dev * np.sin(k * z))
            coef[2 * k] = 2.0 / n * np.sum(dev * np.cos(k * z))
    else:
        coef = np.linalg.lstsq(_design(z, n_coef), dev, rcond=None)[0]
    design = _design(z, n_coef)
    resid = np.empty(n_coef)
    for kept in range(1, n_coef + 1):
        # Orthogonal columns (equal spacing): truncating is refitting. Otherwise refit the kept columns.
        c = coef[:kept] if equal else np.linalg.lstsq(design[:, :kept], dev, rcond=None)[0]
        r = dev - design[:, :kept] @ c
        resid[kept - 1] = np.sqrt(np.sum(r * r) / (n - kept)) if n > kept else 0.0
    for arr in (coef, resid, z, dev):
        arr.setflags(write=False)
    _warn_poorly_determined(float(np.max(gaps)), distinct, n_coef, float(resid[-1]), noise)
    return DeviationAnalysis(coef, coefficient_names(harmonics), harmonics,
                             "fourier" if equal else "least-squares", resid, z, dev)


def _warn_poorly_determined(gap: float, distinct: int, n_coef: int, residual: float,
                            noise: float | None) -> None:
    """The warnings of :func:`analyse_deviation` (PoorlyDeterminedDeviationWarning)."""
    if gap > MAX_HEADING_GAP:
        warnings.warn(f"headings: no heading within a sector of {math.degrees(gap):.0f} deg: the "
                      "coefficients are poorly determined (swing the ship through all headings)",
                      PoorlyDeterminedDeviationWarning, stacklevel=3)
    if distinct == n_coef:
        warnings.warn(f"headings: {distinct} distinct headings for {n_coef} coefficients: the series "
                      "passes through every entry and no residual is left to show an error in the table "
                      "(give more headings, or fit fewer harmonics)", PoorlyDeterminedDeviationWarning,
                      stacklevel=3)
    if noise is not None and residual > NOISE_RATIO * noise:
        warnings.warn(f"deviations: the residual standard deviation {math.degrees(residual):.3g} deg is "
                      f"{residual / noise:.3g} times the stated noise {math.degrees(noise):.3g} deg: the "
                      "series does not explain the table (a wrong heading column, a misread entry, or "
                      "more harmonics needed)", PoorlyDeterminedDeviationWarning, stacklevel=3)


def exact_deviation(coefficients: DeviationCoefficients | Sequence[float], heading: ArrayLike,
                    reference: str = "compass") -> NDArray[np.float64] | float:
    """Deviation from the exact coefficients A0..E0 at compass or magnetic headings.

    The exact relation of the theory page 'Deviation coefficients' (docs/theory/deviation.md).

    Parameters
    ----------
    coefficients : DeviationCoefficients or sequence of 5 floats
        The exact coefficients (A0, B0, C0, D0, E0), dimensionless.
    heading : array_like
        Headings, rad: compass headings z (``reference="compass"``) or magnetic headings zeta
        (``reference="magnetic"``).
    reference : str, optional
        "compass" or "magnetic".

    Returns
    -------
    float or ndarray
        Deviation zeta - z in [-pi, pi), rad.

    Raises
    ------
    ValueError
        For a compass heading that the compass cannot show (``abs(B0 sin z + C0 cos z)`` larger than the
        amplitude of the left-hand side: a ship magnetism that overwhelms the earth's field).

    Notes
    -----
    Magnetic: dev = atan2(numerator, denominator) of the tan(dev) form. Compass: the relation is
    alpha sin(dev) - beta cos(dev) = B0 sin z + C0 cos z with alpha = 1 - D0 cos 2z + E0 sin 2z and
    beta = A0 + D0 sin 2z + E0 cos 2z, so dev = phi + arcsin((B0 sin z + C0 cos z)/rho) with
    rho = hypot(alpha, beta), phi = atan2(beta, alpha); the arcsin's principal branch is the one that
    joins dev = 0 when the coefficients vanish.
    """
    if isinstance(coefficients, DeviationCoefficients):
        a0, b0, c0, d0, e0 = coefficients.exact
    else:
        vals = finite_array("coefficients", coefficients, shape=(5,))
        a0, b0, c0, d0, e0 = (float(v) for v in vals)
    if reference not in ("compass", "magnetic"):
        raise ValueError(f"reference must be 'compass' or 'magnetic', got {reference!r}")
    z = finite_array("heading", heading)
    s1, c1, s2, c2 = np.sin(z), np.cos(z), np.sin(2 * z), np.cos(2 * z)
    if reference == "magnetic":
        num = a0 + b0 * s1 + c0 * c1 + d0 * s2 + e0 * c2
        dev = np.arctan2(num, 1 + b0 * c1 - c0 * s1 + d0 * c2 - e0 * s2)
    else:
        alpha = 1 - d0 * c2 + e0 * s2
        beta = a0 + d0 * s2 + e0 * c2
        rho = np.hypot(alpha, beta)
        ratio = (b0 * s1 + c0 * c1) / rho
        if np.any(np.abs(ratio) > 1.0):
            bad = np.ravel(z)[np.ravel(np.abs(ratio) > 1.0)][:5]
            raise ValueError(f"heading: the compass cannot show compass headings {bad} with these "
                             f"coefficients {(a0, b0, c0, d0, e0)} (the ship's field overwhelms the earth's)")
        dev = np.arctan2(beta, alpha) + np.arcsin(ratio)
    return wrap_angle(dev)
