"""Generic hard/soft-iron calibration by ellipsoid fit, for comparison with a swing.

Hand-held and tumbling magnetometers are calibrated without any heading
reference: the earth's field b has a constant magnitude F wherever the sensor
points, so the measured field b' = (I + S) b + p (Poisson's equations) lies on
the ellipsoid abs(W (b' - p)) = F with W = (I + S)^-1. Fitting that ellipsoid to
the readings gives p and W^T W, hence I + S up to an orthogonal factor, which
this fit resolves by taking the symmetric one.

The theory page 'Estimating ship magnetism from a swing' (docs/theory/swing.md)
says why this is not enough on a ship, and the tests show
both failures rather than hide them:

* the ellipsoid determines (I + S)(I + S)^T only, so the antisymmetric parts of
  S, (b - d), (c - g) and (f - h), which act as a rotation, are invisible; the
  constant deviation A0 = (d - b)/(2 lambda) is one of them and survives the
  calibration untouched;
* the sensor must be turned through large tilts. A ship rolls some 20 deg and
  pitches some 5 deg, so its readings cover a thin band of the ellipsoid
  around the cone of the dip, and the vertical terms are barely determined:
  with sensor noise the fit is far from the truth (or not an ellipsoid at all).

Method: the algebraic least-squares quadric (the smallest right singular
vector of [x^2, y^2, z^2, 2xy, 2xz, 2yz, 2x, 2y, 2z, 1] on centred, scaled
data) as a start, then scipy.optimize.least_squares on the geometric residuals
abs(W (b'_i - p)) - F over the symmetric W and p.

Sources: the standard algebraic ellipsoid fit of
magnetometer calibration (e.g. NXP application note AN4246 and the
least-squares conic fitting literature).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar
from .magnetism import ShipMagnetism

#: Fewest readings :func:`ellipsoid_fit` accepts: nine unknowns (six of a symmetric W, three of p)
#: and one degree of freedom more.
MIN_READINGS = 10

_UPPER = np.triu_indices(3)
# Budget of residual evaluations for the geometric refinement: a converging fit needs a few dozen;
# one that drifts off on a thin band of attitudes would use all it is given.
_MAX_EVALUATIONS = 2000


class EllipsoidFitError(ValueError):
    """The readings do not determine an ellipsoid (the fitted quadric is not one)."""


@dataclass(frozen=True, eq=False)
class EllipsoidFit:
    """Result of :func:`ellipsoid_fit`.

    Parameters
    ----------
    magnetism : ShipMagnetism
        The estimate: symmetric soft iron S (dimensionless) and hard iron p (T).
    residual_rms : float
        RMS of abs(W (b'_i - p)) - F over the readings, T.
    condition_number : float
        Condition number of the geometric fit's Jacobian at the solution (W in
        units of 1, p in units of F): large when the coverage leaves directions
        of the ellipsoid unseen.
    converged : bool
        True when the geometric refinement converged; False for an unrefined
        algebraic fit (``refine=False``).
    """

    magnetism: ShipMagnetism
    residual_rms: float
    condition_number: float
    converged: bool


def _symmetric(upper: NDArray[np.float64]) -> NDArray[np.float64]:
    w = np.zeros((3, 3))
    w[_UPPER] = upper
    return w + np.triu(w, 1).T


def _algebraic(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Algebraic quadric fit on scaled points; returns (M, centre) with (x - c)^T M (x - c) = 1."""
    x, y, z = points.T
    design = np.column_stack([x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z,
                              2 * x, 2 * y, 2 * z, np.ones_like(x)])
    v = np.linalg.svd(design, full_matrices=False)[2][-1]
    quad = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
    lin = v[6:9]
    try:
        centre = -np.linalg.solve(quad, lin)
    except np.linalg.LinAlgError as exc:
        raise EllipsoidFitError("measured: the fitted quadric has a singular quadratic part (the readings "
                                "lie on a cylinder, a plane or a line): no ellipsoid is determined") from exc
    kappa = centre @ quad @ centre - v[9]
    if not (math.isfinite(kappa) and abs(kappa) > 0.0) or not np.all(np.isfinite(centre)):
        raise EllipsoidFitError("measured: the fitted quadric is degenerate (no finite centre or scale): "
                                "no ellipsoid is determined")
    shape = quad / kappa
    eig = np.linalg.eigvalsh(shape)
    if not np.all(eig > 0.0):
        raise EllipsoidFitError(
            f"measured: the fitted quadric is not an ellipsoid (eigenvalues of its shape matrix "
            f"{np.array2string(eig, precision=3)}): the readings do not cover enough of the sphere of "
            f"directions to determine one"
        )
    return shape, centre


def ellipsoid_fit(measured: ArrayLike, total: float, *, refine: bool = True) -> EllipsoidFit:
    """Hard- and soft-iron calibration from readings alone, by fitting an ellipsoid.

    Parameters
    ----------
    measured : array_like, shape (n, 3)
        Measured field vectors b'_i in body axes, T, taken at many attitudes at one
        place (constant earth field), n >= ``MIN_READINGS`` (10).
    total : float
        The earth's total intensity F at that place, T (> 0), e.g. from
        ``EarthField.total``. Without it the scale of I + S is not determined.
    refine : bool
        True (default): refine the algebraic fit by geometric least squares, and
        raise :class:`EllipsoidFitError` when that does not converge (on a thin
        band of attitudes with noise the geometric optimum runs off towards a
        degenerate, ever larger ellipsoid). False: return the algebraic fit as it
        is (no convergence check; ``converged`` is False), which shows how far
        off such data put it.

    Returns
    -------
    EllipsoidFit
        The estimated magnetism with the symmetric S, and diagnostics.

    Raises
    ------
    ValueError, TypeError
        Wrong shape, non-finite readings, too few readings, F <= 0.
    EllipsoidFitError
        The readings do not determine an ellipsoid: the algebraic quadric is not
        one, or the geometric refinement does not converge.

    Notes
    -----
    The fit determines p and (I + S)(I + S)^T exactly (for noise-free readings
    covering enough of the ellipsoid) but not the antisymmetric part of S, and it
    needs large tilts; see the module docstring.
    """
    m = finite_array("measured", measured)
    if m.ndim != 2 or m.shape[1] != 3:
        raise ValueError(f"measured must have shape (n, 3) (field vectors in body axes, T), "
                         f"got shape {m.shape}")
    if m.shape[0] < MIN_READINGS:
        raise ValueError(f"ellipsoid_fit needs at least {MIN_READINGS} readings (9 unknowns), "
                         f"got {m.shape[0]}")
    big_f = real_scalar("total", total, positive=True)
    if not isinstance(refine, bool):
        raise TypeError(f"refine must be a bool, got {refine!r}")

    # Work in units of F about the readings' mean, so the algebraic fit is well scaled.
    mean = m.mean(axis=0)
    pts = (m - mean) / big_f
    shape, centre = _algebraic(pts)
    # (x - c)^T shape (x - c) = 1 in scaled units; W = sqrtm(shape) maps the ellipsoid to the unit sphere.
    eval_, evec = np.linalg.eigh(shape)
    w0 = (evec * np.sqrt(eval_)) @ evec.T

    def residuals(params: NDArray[np.float64]) -> NDArray[np.float64]:
        w = _symmetric(params[:6])
        return np.linalg.norm((pts - params[6:]) @ w.T, axis=1) - 1.0

    import scipy.optimize  # here, not at import: the environments import compass but never fit (0.6 s)

    start = np.concatenate([w0[_UPPER], centre])
    if refine:
        sol = scipy.optimize.least_squares(residuals, start, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                           max_nfev=_MAX_EVALUATIONS)
        if sol.status <= 0:
            raise EllipsoidFitError(
                f"measured: the geometric ellipsoid fit did not converge ({sol.message}); the readings cover "
                f"too little of the sphere of directions (a ship's roll and pitch leave a thin band) for the "
                f"noise: the fit drifts towards a degenerate ellipsoid. Use least_squares with a reference "
                f"heading, or refine=False to see the algebraic fit"
            )
        params, fun, jac, converged = sol.x, sol.fun, sol.jac, True
    else:
        params, converged = start, False
        fun = residuals(params)
        jac = scipy.optimize.approx_fprime(params, residuals, 1e-7)
    w = _symmetric(params[:6])
    if not np.all(np.linalg.eigvalsh(w) > 0.0):
        raise EllipsoidFitError("measured: the geometric fit left the set of ellipsoids (W not positive "
                                "definite): the readings do not determine one")
    soft = np.linalg.inv(w) - np.eye(3)
    hard = mean + big_f * params[6:]
    sing = np.linalg.svd(jac, compute_uv=False)
    cond = float(sing[0] / sing[-1]) if sing[-1] > 0 else math.inf
    return EllipsoidFit(
        magnetism=ShipMagnetism(0.5 * (soft + soft.T), hard),
        residual_rms=float(big_f * np.sqrt(np.mean(fun**2))),
        condition_number=cond,
        converged=converged,
    )
