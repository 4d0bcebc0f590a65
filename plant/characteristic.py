"""Identification of the steering characteristic from a spiral or turning trial.

A steady turn of rate r needs the rudder angle delta = delta_0 + H(r) / K, with the characteristic
H(r) = n1 r + n2 abs(r) r + n3 r^3 + n5 r^5 (plant.nomoto) and delta_0 the rudder of straight running.
The points of a direct or reverse spiral (plant.spiral, plant.reverse_spiral; IMO MSC/Circ.1053)
or the steady ends of turning circles at several rudder angles give that curve point by point; it is
linear in delta_0, 1 / K and n_k / K, so the fit is linear least squares (the rudder angle the
dependent variable: the reverse spiral's measured mean rudder), its covariance the residual variance
times (X^T X)^-1, and that of K and the n_k by the first-order (delta method) propagation. With K given
(from a zig-zag's linear fit, plant.identify) the n_k are linear in the data themselves.

Sources: M. I. Bech and L. Wagner Smitt (1969), "Analogue simulation of ship manoeuvres",
Hy-14, Hydro- og Aerodynamisk Laboratorium, Lyngby (the reverse spiral and the characteristic);
IMO MSC/Circ.1053 (2002), explanatory notes to the standards for ship manoeuvrability (the spiral tests).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.stats

from ._checks import real_scalar
from .manoeuvres import SpiralResult, TurningCircleResult

TERMS = ("n2", "n3", "n5")
"""The characteristic's nonlinear coefficients that can be fitted (abs(r) r, r^3, r^5)."""

_POWERS = {"n2": 2, "n3": 3, "n5": 5}
_UNITS = {"K": "1/s", "n2": "s", "n3": "s^2", "n5": "s^4", "rudder_offset": "rad"}


def _term(name: str, r: np.ndarray) -> np.ndarray:
    return np.abs(r) * r if name == "n2" else r ** _POWERS[name]


@dataclass(frozen=True, eq=False)
class CharacteristicFit:
    """Least-squares estimate of a steering characteristic and its covariance.

    Parameters
    ----------
    names : tuple of str
        The estimated parameters, in the covariance's order: "rudder_offset" (rad), "K" (1/s, unless
        it was given) and the fitted terms ("n2" s, "n3" s^2, "n5" s^4).
    values : (p,) array
        Their estimates, SI.
    covariance : (p, p) array
        Their covariance, SI.
    residual_std : float
        Standard deviation of the rudder residuals, rad.
    dof : int
        Degrees of freedom of the residuals (points minus parameters).
    n1 : float
        The characteristic's linear coefficient, held (1, or -1 for an unstable first-order Norrbin).
    K : float
        The rudder gain used: estimated or given, 1/s.
    largest_rudder : float
        Largest rudder angle of the trial measured from the offset, rad.
    """

    names: tuple[str, ...]
    values: np.ndarray
    covariance: np.ndarray
    residual_std: float
    dof: int
    n1: float
    K: float
    largest_rudder: float

    def __getitem__(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def std(self, name: str) -> float:
        """Standard error of ``name``, SI."""
        i = self.names.index(name)
        return float(math.sqrt(self.covariance[i, i]))

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """Two-sided confidence interval of ``name`` at ``level`` (Student t with ``dof`` degrees), SI."""
        level = real_scalar("level", level, positive=True)
        if level >= 1.0:
            raise ValueError(f"level must be in (0, 1), got {level!r}")
        half = float(scipy.stats.t.ppf(0.5 + level / 2.0, self.dof)) * self.std(name)
        return self[name] - half, self[name] + half

    def coefficients(self) -> dict[str, float]:
        """The characteristic's coefficients as keywords of plant.NomotoFirstOrder / NomotoSecondOrder
        (K and the fitted n_k; the others zero)."""
        out = {"K": self.K}
        out.update({name: (self[name] if name in self.names else 0.0) for name in TERMS})
        return out

    def table(self) -> str:
        """The estimates with their 95 % intervals as text (SI, the offset in degrees)."""
        lines = ["steering characteristic (95 % intervals)"]
        for name in self.names:
            lo, hi = self.interval(name)
            if name == "rudder_offset":
                lines.append(f"  {name:14s} {math.degrees(self[name]):10.4g} deg  "
                             f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}]")
            else:
                lines.append(f"  {name:14s} {self[name]:10.4g} {_UNITS[name]}  [{lo:.4g}, {hi:.4g}]")
        lines.append(f"  residual {math.degrees(self.residual_std):.3g} deg, {self.dof} degrees of freedom; "
                     f"rudder up to {math.degrees(self.largest_rudder):.3g} deg")
        return "\n".join(lines)


def identify_characteristic(rudder: object, rate: Sequence[float] | np.ndarray | None = None, *,
                            terms: Sequence[str] = ("n3", "n5"), K: float | None = None, n1: float = 1.0,
                            needed: float | None = None) -> CharacteristicFit:
    """Fit delta = delta_0 + H(r) / K to the steady points of a spiral or turning trial.

    Parameters
    ----------
    rudder : plant.SpiralResult or (n,) array
        A spiral's result (its rudder angles and rates; points that did not settle are left out), or
        the rudder angles of the steady points, rad.
    rate : (n,) array, optional
        The steady rates of turn, rad/s (with an array of rudder angles).
    terms : sequence of str, optional
        The nonlinear terms to fit, of TERMS (default "n3", "n5").
    K : float, optional
        The rudder gain, 1/s, if known (e.g. from plant.identify); default: estimated with the rest.
    n1 : float, optional
        The linear coefficient, held (1; -1 for a first-order Norrbin model of an unstable ship).
    needed : float, optional
        The rudder angle (rad, from straight running) the characteristic is wanted to: a
        :class:`UserWarning` when the trial's points do not reach it (the curve beyond is an
        extrapolation).

    Returns
    -------
    CharacteristicFit
        The estimates (rudder offset rad, K 1/s unless given, the terms' coefficients SI) with their
        covariance.

    Raises
    ------
    ValueError
        Unknown terms, mismatched or too few points (fewer than parameters plus one), non-finite
        values.
    """
    if isinstance(rudder, SpiralResult):
        if rate is not None:
            raise ValueError("rate must be None when rudder is a plant.SpiralResult (it holds the rates)")
        keep = np.asarray(rudder.settled, dtype=bool)
        delta, r = np.asarray(rudder.rudder)[keep], np.asarray(rudder.rate)[keep]
    else:
        if rate is None:
            raise ValueError("rate must be given with an array of rudder angles")
        delta = np.asarray(rudder, dtype=np.float64)
        r = np.asarray(rate, dtype=np.float64)
    if delta.ndim != 1 or delta.shape != r.shape or not (np.isfinite(delta).all() and np.isfinite(r).all()):
        raise ValueError(f"rudder and rate must be finite 1-d arrays of one length, got shapes {delta.shape} "
                         f"and {r.shape}")
    terms = tuple(terms)
    unknown = [t for t in terms if t not in TERMS]
    if unknown or len(set(terms)) != len(terms):
        raise ValueError(f"terms must be distinct names of {TERMS}, got {terms!r}")
    n1 = real_scalar("n1", n1, nonzero=True)
    columns = [np.ones_like(r)] + ([] if K is not None else [r]) + [_term(t, r) for t in terms]
    x = np.column_stack(columns)
    p = x.shape[1]
    if r.size < p + 1:
        raise ValueError(f"the fit of {p} parameters needs at least {p + 1} steady points, got {r.size}")
    if K is None:
        y = delta
    else:
        K = real_scalar("K", K, nonzero=True)
        y = K * delta - n1 * r  # = K delta_0 + sum n_k f_k(r)
    theta, *_ = np.linalg.lstsq(x, y, rcond=None)
    residual = y - x @ theta
    dof = r.size - p
    s2 = float(residual @ residual) / dof
    cov = s2 * np.linalg.inv(x.T @ x)
    if K is None:
        # theta = [delta_0, n1 / K, n_k / K]: K = n1 / a1, n_k = n1 a_k / a1
        a1 = theta[1]
        k_hat = n1 / a1
        values = np.concatenate([[theta[0], k_hat], n1 * theta[2:] / a1])
        jac = np.zeros((p, p))
        jac[0, 0] = 1.0
        jac[1, 1] = -n1 / a1**2
        jac[2:, 1] = -n1 * theta[2:] / a1**2
        jac[2:, 2:] = np.eye(p - 2) * n1 / a1
        cov = jac @ cov @ jac.T
        names = ("rudder_offset", "K", *terms)
        residual_std = math.sqrt(s2)
    else:
        k_hat = K
        values = np.concatenate([[theta[0] / K], theta[1:]])
        scale = np.diag([1.0 / K] + [1.0] * (p - 1))
        cov = scale @ cov @ scale
        names = ("rudder_offset", *terms)
        residual_std = math.sqrt(s2) / abs(K)
    largest = float(np.max(np.abs(delta - values[0])))
    if needed is not None:
        needed = real_scalar("needed", needed, positive=True)
        if largest < needed:
            warnings.warn(f"the trial reached {math.degrees(largest):.3g} deg of rudder (from straight "
                          f"running), not the {math.degrees(needed):.3g} deg the characteristic is wanted "
                          "to: beyond, it is an extrapolation", UserWarning, stacklevel=2)
    return CharacteristicFit(names, values, cov, residual_std, dof, n1, float(k_hat), largest)


def steady_points(turns: Sequence[object]) -> tuple[np.ndarray, np.ndarray]:
    """The steady points (rudder rad, rate rad/s) of turning circles: each run's rudder and its last rate.

    plant.turning_circle runs each turn through 360 deg of heading, by when the rate has settled for a
    ship whose slowest time constant is short against the time of the turn; the rate of its last sample
    is the point.

    Parameters
    ----------
    turns : sequence of plant.TurningCircleResult
        Turning circles of one ship at several rudder angles.

    Returns
    -------
    rudder, rate : (n,) arrays
        Each turn's rudder angle (rad) and the rate of turn it reached (rad/s).
    """
    if not turns or not all(isinstance(t, TurningCircleResult) for t in turns):
        raise TypeError(f"turns must be a non-empty sequence of plant.TurningCircleResult, got {turns!r}")
    return (np.array([t.rudder for t in turns]), np.array([t.trajectory.r[-1] for t in turns]))


def linear_range(steering: object, tolerance: float = 0.1) -> tuple[float, float]:
    """Where the linear model holds: the rate of turn, and its rudder angle, up to which the characteristic
    stays within ``tolerance`` of its linear part.

    For a directionally stable ship H(r) / (n1 r) = K delta / r is the ratio of the linear model's
    steady rate to the nonlinear ship's at the same rudder, so within the range the linear gain is
    within ``tolerance`` of the nonlinear ship's; for an unstable one the range is that of the rates
    (the rudder angle is that of the unstable branch).

    Parameters
    ----------
    steering : plant.NomotoFirstOrder or plant.NomotoSecondOrder
        The steering model.
    tolerance : float, optional
        Relative departure of H(r) from n1 r (default 0.1).

    Returns
    -------
    rate : float
        The rate of turn, rad/s (inf for a linear model).
    rudder : float
        The steady rudder angle abs(H(rate) / K) at that rate, rad (inf for a linear model).
    """
    tolerance = real_scalar("tolerance", tolerance, positive=True)
    if getattr(steering, "is_linear", True):
        return math.inf, math.inf
    n1, n2, n3, n5 = (getattr(steering, n) for n in ("n1", "n2", "n3", "n5"))
    # |H(r) / (n1 r) - 1| = |n2 r + n3 r^2 + n5 r^4| / |n1| (r > 0) grows from 0: its first crossing
    bound = tolerance * abs(n1)
    crossings = [z for side in (1.0, -1.0) for z in np.roots([n5, 0.0, n3, n2, -side * bound])]
    positive = [float(z.real) for z in crossings if abs(z.imag) <= 1e-9 * abs(z) and z.real > 0.0]
    rate = min(positive)
    return rate, abs(steering.characteristic(rate) / steering.K)
