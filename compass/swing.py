"""Estimating Poisson's parameters of a ship's magnetism from a swing.

The ship's magnetism is Poisson's model b' = (I + S) b + p (the theory page
'Ship magnetism: Poisson's equations' (docs/theory/poisson.md)):
b the earth's field in body axes for the ship's attitude, b' the field the
sensor measures, S = [[a, b, c], [d, e, f], [g, h, k]] the soft-iron matrix
and p = (P, Q, R) the permanent (hard-iron) field. This module estimates
S and p (the theory page 'Estimating ship magnetism from a swing' (docs/theory/swing.md)) by

* :func:`four_heading`: the classical four-cardinal-heading method with a
  three-axis sensor and one heeled reading, with the corrected
  formulas for f and k; :func:`four_heading_covariance` says exactly how
  sensor noise propagates into its twelve estimates (badly, for the heeled
  step);
* :func:`least_squares`: the general linear regression b'_r - b_r = S_r . b + p_r
  from any set of attitudes and places, with the parameter covariance from
  the residuals, the condition number of the design, and a clear error (or,
  on request, a lumped solution) when the samples cannot separate induced
  from permanent magnetism (a level swing at one place);
* :func:`single_heading_bc`: the single-heading estimate of the semicircular
  coefficients B and C, which one observation cannot determine: it returns the
  solution it chose and why.

The estimated S and p describe whatever lies between the earth's field and
the numbers the sensor reports: a magnetometer's constant bias is absorbed in
p and its scale and misalignment errors in S. That is what a calibration must
remove, so it is what is estimated.

Sources: the theory pages of docs/theory/ named above (Poisson's equations; the
four-heading method with the misprints of the source paper in f and k
corrected; the regression and its identifiability; the single-heading
estimate of B and C).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar
from .magnetism import ShipMagnetism

#: Names of the twelve Poisson parameters in the order used by every vector and
#: covariance of this module: the rows of S, then p.
PARAMETER_NAMES: tuple[str, ...] = ("a", "b", "c", "d", "e", "f", "g", "h", "k", "P", "Q", "R")

#: Fewest samples :func:`least_squares` accepts: four unknowns per measured axis
#: and at least one degree of freedom left to estimate the noise from.
MIN_SAMPLES = 5

#: Relative singular value of the (scaled) design below which the regression is
#: treated as rank-deficient: the samples lie in one plane to rounding error.
RANK_TOL = 1e-10

#: Condition number above which :func:`least_squares` warns that some
#: combinations of parameters are barely determined.
WARN_CONDITION = 1e6

# Permutation from the regression's axis-major order (a, b, c, P, d, e, f, Q, g, h, k, R)
# to PARAMETER_NAMES order.
_AXIS_MAJOR_TO_NAMES = np.array([0, 1, 2, 4, 5, 6, 8, 9, 10, 3, 7, 11])


class UnidentifiableSwingError(ValueError):
    """The swing's samples cannot separate some of Poisson's parameters.

    Raised by :func:`least_squares` when the earth-field vectors of the samples
    lie in one plane (a level swing at one place) or on a line; the message
    names the lumped combinations that the data do determine.
    """


class PoorlyFittedSwingWarning(UserWarning):
    """A swing whose residuals are far above the magnetometer's noise: Poisson's model with this
    earth's field does not explain the readings (a wrong place or date, a wrong heading reference,
    swapped axes), so its parameters mean little."""


NOISE_RATIO = 5.0
"""Residual standard deviation, in multiples of the stated noise, above which a fit warns
(:class:`PoorlyFittedSwingWarning`; an honest fit's residual is about the noise)."""

RESIDUAL_FIELD_FRACTION = 0.01
"""Without a stated noise: the residual standard deviation, as a fraction of the earth's field
(some 0.5 uT), above which a fit warns; a magnetometer's noise is a few hundredths of that."""


def check_heading_degrees(heading_deg: ArrayLike) -> None:
    """Refuse swing headings in degrees that look like radians: a swing turns through all headings.

    Parameters
    ----------
    heading_deg : array_like, shape (n,)
        The reference headings of a swing, deg.

    Raises
    ------
    ValueError
        When four or more headings all lie within +-2 pi (deg): headings given in radians.
    """
    h = finite_array("heading_deg", heading_deg).ravel()
    if h.size >= 4 and float(np.max(np.abs(h))) <= 2.0 * math.pi:
        raise ValueError(f"heading_deg spans only {np.min(h):.3g} to {np.max(h):.3g}: a swing turns the ship "
                         "through all headings; give the headings in degrees, not radians")


class PoorlyConditionedSwingWarning(UserWarning):
    """The swing determines some combinations of Poisson's parameters only barely."""


def _parameter_vector(soft: NDArray[np.float64], hard: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([np.asarray(soft, dtype=np.float64).reshape(9), np.asarray(hard, dtype=np.float64)])


def parameter_vector(magnetism: ShipMagnetism) -> NDArray[np.float64]:
    """The twelve Poisson parameters of ``magnetism`` as a vector in :data:`PARAMETER_NAMES` order.

    Parameters
    ----------
    magnetism : ShipMagnetism
        A Poisson model (soft iron dimensionless, hard iron in T).

    Returns
    -------
    ndarray, shape (12,)
        (a, b, c, d, e, f, g, h, k, P, Q, R); the first nine dimensionless, the last three in T.
    """
    return _parameter_vector(magnetism.soft, magnetism.hard)


# --------------------------------------------------------------------------------------------
# Four-heading method
# --------------------------------------------------------------------------------------------


def _four_heading_arrays(readings: NDArray[np.float64], horizontal: float, vertical: float, heel: float
                         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The four-heading closed forms on validated input; returns (S, p). Affine in ``readings``."""
    (x0, y0, z0), (x90, y90, z90), (x180, y180, z180), (x270, y270, z270), (xr, yr, zr) = readings
    big_h, big_z = horizontal, vertical
    a = (x0 - x180 - 2.0 * big_h) / (2.0 * big_h)
    b = (x270 - x90) / (2.0 * big_h)
    d = (y0 - y180) / (2.0 * big_h)
    e = (y270 - y90 - 2.0 * big_h) / (2.0 * big_h)
    g = (z0 - z180) / (2.0 * big_h)
    h = (z270 - z90) / (2.0 * big_h)
    # The heeled reading at heading 0 sees b_heeled = (H, Z sin(alpha), Z cos(alpha)); subtracting the
    # upright reading at heading 0 leaves only the terms in Z. The earth's own field turns into the y
    # and z axes as well, hence (1 + e) in f and the -1 in k (the correction of the source's formulas).
    # cos(alpha) - 1 is computed as -2 sin^2(alpha/2) to keep its digits at small heel.
    denom = big_z * (-2.0 * math.sin(0.5 * heel) ** 2)
    s_alpha = math.sin(heel)
    c = ((xr - x0) - b * big_z * s_alpha) / denom
    f = ((yr - y0) - (1.0 + e) * big_z * s_alpha) / denom
    k = ((zr - z0) - h * big_z * s_alpha) / denom - 1.0
    big_p = x0 - (1.0 + a) * big_h - c * big_z
    big_q = y0 - d * big_h - f * big_z
    big_r = z0 - (1.0 + k) * big_z - g * big_h
    soft = np.array([[a, b, c], [d, e, f], [g, h, k]], dtype=np.float64)
    hard = np.array([big_p, big_q, big_r], dtype=np.float64)
    return soft, hard


def _four_heading_inputs(horizontal: object, vertical: object, heel: object) -> tuple[float, float, float]:
    big_h = real_scalar("horizontal", horizontal, positive=True)
    big_z = real_scalar("vertical", vertical)
    if big_z == 0.0:
        raise ValueError(f"vertical must be non-zero (T): on the magnetic equator the heeled reading sees no "
                         f"vertical field and c, f, k are lost, got {vertical!r}")
    alpha = real_scalar("heel", heel)
    if not 0.0 < abs(alpha) < 0.5 * math.pi:
        raise ValueError(f"heel must lie in (-pi/2, pi/2) rad and be non-zero, got {heel!r}")
    return big_h, big_z, alpha


MAGNITUDE_RATIO_LIMIT = 10.0
"""Largest factor between the field at the compass and the earth's field that a swing accepts.

A ship's magnetism bends and scales the earth's field at a compass site (lambda of some 0.7 to
1.3, permanent fields of a few microtesla at a compensated site): it does not multiply it by 10.
A larger factor means readings and field in different units (microtesla against tesla: 1e6).
"""


def check_units(name: str, readings: NDArray[np.float64], field_name: str, field_size: float) -> None:
    """Refuse readings whose typical magnitude is not within MAGNITUDE_RATIO_LIMIT of the field's.

    Parameters
    ----------
    name : str
        The readings' argument name (for the message).
    readings : ndarray, shape (n, 3)
        Field vectors at the compass, T.
    field_name : str
        The field's argument name(s) (for the message).
    field_size : float
        The magnitude of the earth's field they are measured in, T (> 0).

    Raises
    ------
    ValueError
        When the median magnitude of the readings differs from ``field_size`` by more than
        MAGNITUDE_RATIO_LIMIT either way.
    """
    size = float(np.median(np.linalg.norm(readings, axis=-1)))
    ratio = size / field_size
    if not 1.0 / MAGNITUDE_RATIO_LIMIT <= ratio <= MAGNITUDE_RATIO_LIMIT:
        raise ValueError(
            f"{name} (median magnitude {size:.4g}) and {field_name} (magnitude {field_size:.4g}) differ by a "
            f"factor of {ratio:.3g}: both must be in tesla (a ship's magnetism changes the field at the "
            f"compass by far less than {MAGNITUDE_RATIO_LIMIT:g} times)")


def four_heading(readings: ArrayLike, horizontal: float, vertical: float, heel: float) -> ShipMagnetism:
    """Poisson's twelve parameters from four cardinal headings and one heeled reading.

    The theory page 'Estimating ship magnetism from a swing' (docs/theory/swing.md), with
    its corrected formulas for f and k. With the
    earth's field in body axes (X, Y, Z) = (H cos zeta, -H sin zeta, Z) on a level
    ship at magnetic heading zeta, and X', Y', Z' the measured components::

        a = (X'0 - X'180 - 2H)/(2H)     b = (X'270 - X'90)/(2H)
        d = (Y'0 - Y'180)/(2H)          e = (Y'270 - Y'90 - 2H)/(2H)
        g = (Z'0 - Z'180)/(2H)          h = (Z'270 - Z'90)/(2H)
        c = ((X'r - X'0) - b Z sin(alpha)) / (Z (cos(alpha) - 1))
        f = ((Y'r - Y'0) - (1 + e) Z sin(alpha)) / (Z (cos(alpha) - 1))
        k = ((Z'r - Z'0) - h Z sin(alpha)) / (Z (cos(alpha) - 1)) - 1
        P = X'0 - (1 + a) H - c Z,  Q = Y'0 - d H - f Z,  R = Z'0 - (1 + k) Z - g H

    The result is exact for noise-free readings (to rounding).

    Conditioning. The heeled step divides a difference of two readings by
    Z (cos(alpha) - 1) ~ -Z alpha^2 / 2, which is -0.0038 Z at 5 deg. White
    sensor noise sigma on every reading therefore moves c, f and k with a
    standard deviation of about sigma sqrt(2) / (Z (1 - cos(alpha))), e.g.
    0.1 uT sqrt(2) / (45 uT x 0.0038) = 0.83 at 5 deg heel: order one, for
    parameters whose true size is of order 0.01 to 0.1. P, Q and R inherit
    Z times that (some 40 uT). The upright parameters a, b, d, e, g, h are
    well conditioned (sigma / (sqrt(2) H), some 0.004). The exact covariance
    of all twelve estimates is :func:`four_heading_covariance` (the estimator
    is affine in the readings, so linear propagation is exact). A heel on an
    east or west heading changes the body z-component to first order in alpha
    and conditions far better; :func:`least_squares` takes any attitudes.

    Parameters
    ----------
    readings : array_like, shape (5, 3)
        Measured field (X', Y', Z') in body axes, T: rows at magnetic headings
        0, 90, 180 and 270 deg on an upright ship, then at magnetic heading 0
        heeled by ``heel``.
    horizontal : float
        Horizontal intensity H of the earth's field, T (> 0).
    vertical : float
        Vertical intensity Z, T (down positive; non-zero: on the magnetic
        equator the heeled step sees no vertical field and c, f, k are lost).
    heel : float
        Roll of the heeled reading, rad (starboard down positive), non-zero and
        within (-pi/2, pi/2).

    Returns
    -------
    ShipMagnetism
        The estimated soft iron S (dimensionless) and hard iron p (T).

    Raises
    ------
    ValueError, TypeError
        Readings not of shape (5, 3) or not finite; H <= 0; Z = 0; heel = 0 or
        out of range; readings and field of magnitudes more than
        MAGNITUDE_RATIO_LIMIT apart (different units).
    """
    values = finite_array("readings", readings)
    if values.shape != (5, 3):
        raise ValueError(
            f"readings must have shape (5, 3) (headings 0, 90, 180, 270 deg upright and 0 deg heeled; "
            f"X', Y', Z'), got shape {values.shape}"
        )
    big_h, big_z, alpha = _four_heading_inputs(horizontal, vertical, heel)
    check_units("readings", values, "the field (horizontal, vertical)", math.hypot(big_h, big_z))
    return ShipMagnetism(*_four_heading_arrays(values, big_h, big_z, alpha))


def four_heading_covariance(horizontal: float, vertical: float, heel: float, noise: float
                            ) -> NDArray[np.float64]:
    """Covariance of :func:`four_heading`'s estimates under white sensor noise.

    The four-heading estimator is affine in the fifteen readings, theta = J r + c0,
    so for independent noise of standard deviation ``noise`` on every component
    of every reading the covariance is exactly noise^2 J J^T (no linearisation).
    J is obtained by applying the estimator to the unit readings.

    Parameters
    ----------
    horizontal, vertical : float
        H (> 0) and Z (non-zero) of the earth's field, T.
    heel : float
        Heel of the fifth reading, rad (non-zero, within (-pi/2, pi/2)).
    noise : float
        Standard deviation of the sensor's white noise on each axis, T (>= 0).

    Returns
    -------
    ndarray, shape (12, 12)
        Covariance of (a, b, c, d, e, f, g, h, k, P, Q, R) (:data:`PARAMETER_NAMES`);
        dimensionless squared for S, T^2 for p, T for the cross terms.
    """
    big_h, big_z, alpha = _four_heading_inputs(horizontal, vertical, heel)
    sigma = real_scalar("noise", noise, nonnegative=True)
    offset = _parameter_vector(*_four_heading_arrays(np.zeros((5, 3)), big_h, big_z, alpha))
    jac = np.empty((12, 15))
    for j in range(15):
        unit = np.zeros(15)
        # A unit of the field's own size keeps the difference well above rounding.
        unit[j] = big_h
        jac[:, j] = (_parameter_vector(*_four_heading_arrays(unit.reshape(5, 3), big_h, big_z, alpha))
                     - offset) / big_h
    return sigma**2 * (jac @ jac.T)


# --------------------------------------------------------------------------------------------
# Least squares
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SwingFit:
    """Result of :func:`least_squares`: the estimated magnetism and how well it is determined.

    Parameters
    ----------
    magnetism : ShipMagnetism
        Estimated soft iron S (dimensionless) and hard iron p (T).
    covariance : ndarray, shape (12, 12)
        Covariance of the estimates of (a, ..., k, P, Q, R) (:data:`PARAMETER_NAMES`),
        Sigma_hat kron (A^T A)^-1 with Sigma_hat = E^T E / (n - 4) the 3x3 covariance
        of the residuals E: the usual regression covariance, exact (with t
        statistics on n - 4 degrees of freedom) for Gaussian sensor noise when the
        earth field of every sample is known exactly; it does not include errors
        of the heading reference or the inclinometer. Zero where a parameter is
        fixed by the lumped solution.
    residuals : ndarray, shape (n, 3)
        measured - model, T.
    residual_covariance : ndarray, shape (3, 3)
        Sigma_hat, T^2: the sensor noise as the fit sees it.
    condition_number : float
        2-norm condition number of the design [b / mean(abs(b)), 1] (the constant
        column scaled by the mean field so the number does not depend on units);
        ``inf`` when rank-deficient.
    dof : int
        Residual degrees of freedom, n minus the unknowns per axis.
    lumped : tuple of str
        Empty for a full fit; otherwise the lumped combinations that were
        estimated in place of the separate parameters (see ``lumped=True``).
    """

    magnetism: ShipMagnetism
    covariance: NDArray[np.float64]
    residuals: NDArray[np.float64]
    residual_covariance: NDArray[np.float64]
    condition_number: float
    dof: int
    lumped: tuple[str, ...] = field(default=())

    @property
    def parameters(self) -> NDArray[np.float64]:
        """The estimates as a (12,) vector in :data:`PARAMETER_NAMES` order."""
        return parameter_vector(self.magnetism)

    @property
    def standard_errors(self) -> NDArray[np.float64]:
        """Standard errors of the twelve estimates (square roots of the covariance's diagonal)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def residual_std(self) -> NDArray[np.float64]:
        """Standard deviation of the residuals on each measured axis, T."""
        return np.sqrt(np.diag(self.residual_covariance))


def _samples(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = finite_array(name, value)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3) (field vectors in body axes, T), "
                         f"got shape {arr.shape}")
    return arr


def _format_direction(normal: NDArray[np.float64], letters: tuple[str, str, str]) -> str:
    """S_r . n as text: a single letter when n is a coordinate axis, else a weighted sum."""
    big = np.abs(normal) > 1e-9 * np.max(np.abs(normal))
    if big.sum() == 1:
        i = int(np.flatnonzero(big)[0])
        return letters[i] if normal[i] > 0 else f"-{letters[i]}"
    text = ""
    for i in np.flatnonzero(big):
        sign = "-" if normal[i] < 0 else ("+" if text else "")
        text += f" {sign} " if text else sign
        text += f"{abs(normal[i]):.4g} {letters[i]}"
    return "(" + text + ")"


def _lumped_names(normal: NDArray[np.float64]) -> tuple[str, ...]:
    """The determined combinations (S_r . n) d + p_r, named; d is called Z when n is the body z axis."""
    rows = (("a", "b", "c"), ("d", "e", "f"), ("g", "h", "k"))
    offset_name = "Z" if normal[0] == 0.0 and normal[1] == 0.0 else "d"
    return tuple(f"{_format_direction(normal, rows[r])}*{offset_name} + {hard}"
                 for r, hard in enumerate(("P", "Q", "R")))


def _plane(v: NDArray[np.float64], scale: float) -> tuple[NDArray[np.float64], float]:
    """The plane n . b = d of a null (or weakest) direction v of the scaled design [b / scale, 1]."""
    norm = np.linalg.norm(v[:3])
    normal = v[:3] / norm
    offset = float(-v[3] * scale / norm)
    # Rounding leaves components of order 1e-16 where the plane is a coordinate plane; drop them so
    # that the message names the parameters (c Z + P rather than a sum of three terms).
    normal = np.where(np.abs(normal) < 1e-9, 0.0, normal)
    normal /= np.linalg.norm(normal)
    if offset < 0.0 or (offset == 0.0 and normal[np.flatnonzero(normal)[0]] < 0.0):
        normal, offset = -normal, -offset
    return normal + 0.0, offset


def least_squares(earth_body: ArrayLike, measured: ArrayLike, *, lumped: bool = False,
                  noise: float | None = None) -> SwingFit:
    """Poisson's parameters by linear regression on samples of known earth field.

    Each sample i pairs the earth's field in body axes b_i (from a reference
    heading, the measured attitude and the field at the place) with the measured
    field b'_i. Row by row, b'_ir - b_ir = S_r . b_i + p_r (the theory page
    'Estimating ship magnetism from a swing' (docs/theory/swing.md)):
    one regression of each measured axis on [b_i, 1], all three sharing the design.

    The regression is identifiable only if the b_i do not lie in one plane. A
    level swing at one place puts them all in the plane b_z = Z, and only
    c Z + P, f Z + Q and k Z + R are determined, not induced and permanent
    vertical magnetism separately; a swing at one constant heel is just as
    degenerate (its plane is tilted). Heel or pitch that varies, or samples from
    a second latitude (different Z), break the tie, as the classical
    two-latitude method does.

    Parameters
    ----------
    earth_body : array_like, shape (n, 3)
        The earth's field in body axes for each sample, T.
    measured : array_like, shape (n, 3)
        The measured field for each sample, T.
    lumped : bool
        What to do when the samples lie in one plane n . b = d. False (default):
        raise :class:`UnidentifiableSwingError` naming the lumped parameters.
        True: warn (:class:`PoorlyConditionedSwingWarning`) and estimate the
        lumped model, in which the induced magnetism along n is set to zero and
        carried by the permanent part (for a level swing: c = f = k = 0 and
        P, Q, R stand for c Z + P, f Z + Q, k Z + R). That model corrects the
        heading exactly on the plane it was fitted on (the level ship at this
        place) and nowhere else.
    noise : float, optional
        The magnetometer's noise, standard deviation per axis, T (> 0). A residual standard
        deviation above :data:`compass.swing.NOISE_RATIO` times it warns; without it, above
        :data:`compass.swing.RESIDUAL_FIELD_FRACTION` of the earth's field.

    Returns
    -------
    SwingFit
        The estimate, its covariance from the residuals, the residuals and the
        condition number.

    Raises
    ------
    ValueError, TypeError
        Wrong shapes, shapes that differ, non-finite values, fewer than
        ``MIN_SAMPLES`` (5) samples, an all-zero field.
    UnidentifiableSwingError
        The samples lie in one plane (and ``lumped`` is False) or on a line.

    Warns
    -----
    PoorlyConditionedSwingWarning
        When the condition number exceeds ``WARN_CONDITION`` (1e6); names the
        barely separated combinations. Also for every lumped fit.
    PoorlyFittedSwingWarning
        When the residuals are far above the noise (see ``noise``): the readings do not follow
        Poisson's model in this earth's field.

    Examples
    --------
    A swing: the reference heading (gyro or satellite compass) and the
    inclinometer give the attitude, the field model the earth's field there.

    >>> import numpy as np
    >>> from compass import EarthField, ShipMagnetism, least_squares
    >>> field = EarthField(18e-6, 46e-6)
    >>> psi = np.radians(np.arange(0.0, 360.0, 10.0))
    >>> roll = np.radians(5.0) * (-1.0) ** np.arange(36)
    >>> ship = ShipMagnetism.from_parameters(a=-0.05, c=0.03, k=0.1, P=2e-6, R=3e-6)
    >>> earth = field.body(psi, roll, 0.0)
    >>> fit = least_squares(earth, ship.apply(earth))
    >>> bool(np.allclose(fit.magnetism.soft, ship.soft, atol=1e-12))
    True
    """
    if not isinstance(lumped, bool):
        raise TypeError(f"lumped must be a bool, got {lumped!r}")
    if noise is not None:
        noise = real_scalar("noise", noise, positive=True)
    b = _samples("earth_body", earth_body)
    m = _samples("measured", measured)
    if b.shape != m.shape:
        raise ValueError(f"earth_body and measured must have the same shape, got {b.shape} and {m.shape}")
    n = b.shape[0]
    if n < MIN_SAMPLES:
        raise ValueError(
            f"least_squares needs at least {MIN_SAMPLES} samples (4 unknowns per axis and one degree of "
            f"freedom for the noise), got {n}"
        )
    scale = float(np.mean(np.linalg.norm(b, axis=1)))
    if not scale > 0.0:
        raise ValueError("earth_body must not be all zero: the earth's field sets the regression's scale")
    design = np.column_stack([b / scale, np.ones(n)])
    target = m - b
    _, sing, vt = np.linalg.svd(design, full_matrices=False)
    deficient = sing < RANK_TOL * sing[0]
    condition = float(sing[0] / sing[-1]) if sing[-1] > 0 else math.inf

    lumped_names: tuple[str, ...] = ()
    if deficient.any():
        null = vt[deficient]
        if null.shape[0] > 1:
            raise UnidentifiableSwingError(
                f"earth_body: the {n} samples' earth-field vectors lie on a line or at a point (the "
                f"regression is rank-deficient by {null.shape[0]}): take samples at more headings"
            )
        normal, offset = _plane(null[0], scale)
        lumped_names = _lumped_names(normal)
        message = (
            f"earth_body: the samples' earth-field vectors all lie in one plane n . b = d with "
            f"n = {np.array2string(normal, precision=4)}, d = {offset:.6g} T (a level swing at one place "
            f"gives n = (0, 0, 1), d = Z, the vertical field): only the lumped parameters "
            f"{', '.join(lumped_names)} are determined, not induced and permanent magnetism separately; "
            f"add heeled or pitched samples or a second latitude"
        )
        if not lumped:
            raise UnidentifiableSwingError(message + ", or pass lumped=True")
        warnings.warn(message + "; lumped=True: estimating the lumped model", PoorlyConditionedSwingWarning,
                      stacklevel=2)
        # Constrain S_r . n = 0: regress on a basis of the remaining directions.
        basis3 = np.linalg.svd(normal.reshape(1, 3))[2][1:]  # (2, 3), orthonormal, orthogonal to n
        constraint = np.zeros((4, 3))
        constraint[:3, :2] = basis3.T
        constraint[3, 2] = 1.0
    else:
        constraint = np.eye(4)
        if condition > WARN_CONDITION:
            normal, offset = _plane(vt[-1], scale)
            warnings.warn(
                f"earth_body: the swing is poorly conditioned (condition number {condition:.3g} > "
                f"{WARN_CONDITION:.0e}): the samples nearly lie in the plane n . b = d with "
                f"n = {np.array2string(normal, precision=4)}, d = {offset:.6g} T, so the combinations "
                f"{', '.join(_lumped_names(normal))} are well determined but their parts barely; "
                f"see the covariance",
                PoorlyConditionedSwingWarning,
                stacklevel=2,
            )

    reduced = design @ constraint
    coef, _, _, red_sing = np.linalg.lstsq(reduced, target, rcond=None)
    if lumped_names:
        condition = float(red_sing[0] / red_sing[-1])
    residuals = target - reduced @ coef
    n_unknown = reduced.shape[1]
    dof = n - n_unknown
    sigma_hat = residuals.T @ residuals / dof
    # (A^T A)^-1 of the reduced design via its SVD (stable for moderately ill-conditioned swings).
    _, rs, rvt = np.linalg.svd(reduced, full_matrices=False)
    inv_normal = (rvt.T / rs**2) @ rvt
    theta_scaled = constraint @ coef  # (4, 3): columns are axes; rows S_r0..S_r2 (times scale), p_r
    unscale = np.array([1.0 / scale, 1.0 / scale, 1.0 / scale, 1.0])
    theta = theta_scaled * unscale[:, None]
    soft = theta[:3].T.copy()
    hard = theta[3].copy()
    per_axis = unscale[:, None] * (constraint @ inv_normal @ constraint.T) * unscale[None, :]
    cov_axis_major = np.kron(sigma_hat, per_axis)
    cov = cov_axis_major[np.ix_(_AXIS_MAJOR_TO_NAMES, _AXIS_MAJOR_TO_NAMES)]
    for arr in (cov, residuals, sigma_hat):
        arr.flags.writeable = False
    _check_residuals(np.sqrt(np.diag(sigma_hat)), noise, scale)
    return SwingFit(
        magnetism=ShipMagnetism(soft, hard),
        covariance=cov,
        residuals=residuals,
        residual_covariance=sigma_hat,
        condition_number=condition,
        dof=dof,
        lumped=lumped_names,
    )


def _check_residuals(residual_std: NDArray[np.float64], noise: float | None, field_size: float) -> None:
    """Warn when the residuals are far above the noise (or, without one, a percent of the field)."""
    worst = float(np.max(residual_std))
    limit = NOISE_RATIO * noise if noise is not None else RESIDUAL_FIELD_FRACTION * field_size
    if worst > limit:
        against = (f"{worst / noise:.3g} times the stated noise {noise:.3g} T" if noise is not None else
                   f"{100 * worst / field_size:.3g} % of the earth's field {field_size:.3g} T")
        warnings.warn(f"the swing's residuals (standard deviation up to {worst:.3g} T) are {against}: the "
                      "readings do not follow Poisson's model in this earth's field (check the place and "
                      "date, the heading reference and the axes of the readings)",
                      PoorlyFittedSwingWarning, stacklevel=3)


# --------------------------------------------------------------------------------------------
# Single-heading estimate of B and C
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SingleHeadingBC:
    """Result of :func:`single_heading_bc`.

    Parameters
    ----------
    B, C : float
        The chosen exact semicircular coefficients B0, C0 (dimensionless;
        lambda B0 = c tan(dip) + P/H, lambda C0 = f tan(dip) + Q/H).
    u1 : float
        U1 = H'/(lambda H) of the chosen solution (H' the horizontal field the
        sensor sees at the observed heading).
    u2 : float
        U2 = D0, the quadrantal coefficient assumed.
    null_direction : tuple of float
        Unit vector in the (B, C) plane along which the observation says
        nothing: every (B, C) + t * null_direction explains the deviation equally.
    method : str
        "measured U1" or "minimum norm".
    reason : str
        Why this solution, in words.
    """

    B: float
    C: float
    u1: float
    u2: float
    null_direction: tuple[float, float]
    method: str
    reason: str

    def family(self, u1: ArrayLike) -> NDArray[np.float64]:
        """All the exact solutions: (B, C) for given values of U1, shape (..., 2)."""
        t = np.asarray(u1, dtype=np.float64) - self.u1
        return np.stack([self.B + t * self.null_direction[0], self.C + t * self.null_direction[1]], axis=-1)


def single_heading_bc(compass_heading: float, deviation: float, *, quadrantal: float = 0.0,
                      horizontal_ratio: float | None = None) -> SingleHeadingBC:
    """Semicircular coefficients B and C from one deviation observed at one heading.

    The theory page 'Estimating ship magnetism from a swing' (docs/theory/swing.md): on a
    level ship with A0 = E0 = 0, observing deviation
    dev_s at compass heading z_s (magnetic heading zeta_s = z_s + dev_s) gives
    exactly::

        B0 = U1 cos z_s - (1 + U2) cos(zeta_s)
        C0 = -U1 sin z_s + (1 - U2) sin(zeta_s)

    with U1 = H'/(lambda H) and U2 = D0. One angle cannot fix two unknowns:
    every U1 gives a pair (B0, C0) that reproduces the observation exactly,
    B0 sin z_s + C0 cos z_s = sin(dev_s) - D0 sin(2 z_s + dev_s) (the exact
    relation of the theory page 'Deviation coefficients'), and U1 moves (B0, C0) along the direction
    (cos z_s, -sin z_s), the component of the ship's semicircular field along
    the compass needle, which changes the directive force and not the heading.

    The choice made here:

    * If ``horizontal_ratio`` (U1) is given, as it is by a three-axis sensor that
      measures H' when lambda and H are known, the solution is unique and exact.
    * Otherwise the minimum-norm (B0, C0) on the line of exact solutions:
      (B0, C0) = s (sin z_s, cos z_s) with s = sin(dev_s) - D0 sin(2 z_s + dev_s).
      It attributes the whole deviation to the part of the ship's field across
      the needle and none to the part along it (which this observation cannot
      see), so it is the smallest semicircular magnetism consistent with the
      observation; its U1 is cos(dev_s) + D0 cos(2 z_s + dev_s). To first order
      it is the minimum-norm solution of dev_s = B sin z_s + C cos z_s that
      the classical search minimises. It is wrong by the unseen component of the
      true (B0, C0), whatever that is: a second heading (ideally 90 deg away)
      resolves it.

    Parameters
    ----------
    compass_heading : float
        Compass heading z_s of the observation, rad.
    deviation : float
        Observed deviation dev_s = magnetic - compass heading, rad, abs(dev_s) < pi/2.
    quadrantal : float
        The quadrantal coefficient D0 assumed known (from a card or the
        correctors), dimensionless, abs(D0) < 1; default 0.
    horizontal_ratio : float, optional
        U1 = H'/(lambda H) if known (> 0).

    Returns
    -------
    SingleHeadingBC
        The chosen (B0, C0), U1, U2, the unresolved direction and the reason.
    """
    z_s = real_scalar("compass_heading", compass_heading)
    dev = real_scalar("deviation", deviation)
    if not abs(dev) < 0.5 * math.pi:
        raise ValueError(f"deviation must lie in (-pi/2, pi/2) rad, got {deviation!r}")
    d0 = real_scalar("quadrantal", quadrantal)
    if not abs(d0) < 1.0:
        raise ValueError(f"quadrantal must lie in (-1, 1), got {quadrantal!r}")
    zeta = z_s + dev
    null = (math.cos(z_s), -math.sin(z_s))
    if horizontal_ratio is not None:
        u1 = real_scalar("horizontal_ratio", horizontal_ratio, positive=True)
        method = "measured U1"
        reason = ("U1 = H'/(lambda H) was given (a three-axis sensor measures H'), so B0 and C0 follow "
                  "exactly from the observation (assuming A0 = E0 = 0 and the given D0)")
    else:
        # U1 of the minimum-norm point: (B0, C0) . null_direction = 0.
        u1 = math.cos(dev) + d0 * math.cos(2.0 * z_s + dev)
        method = "minimum norm"
        reason = ("one deviation fixes only B0 sin z + C0 cos z; chose the minimum-norm (B0, C0), i.e. no "
                  "semicircular field along the needle (U1 = cos(dev) + D0 cos(2z + dev)); the component "
                  "along null_direction is unknown and needs a second heading")
    big_b = u1 * math.cos(z_s) - (1.0 + d0) * math.cos(zeta)
    big_c = -u1 * math.sin(z_s) + (1.0 - d0) * math.sin(zeta)
    return SingleHeadingBC(B=big_b, C=big_c, u1=u1, u2=d0, null_direction=null, method=method, reason=reason)


MIN_SOFT_IRON_SINGULAR_VALUE = 0.1
"""Smallest singular value of a swing's fitted I + S taken for a ship's: a ship's soft iron scales the
field at the compass by some 0.5 to 1.5 (lambda and mu), so a value below 0.1 means readings that do
not follow the earth's field (a fit that is, for the compass, singular)."""


def coefficients_with_errors(fit: SwingFit, field: object) -> tuple[dict[str, float], dict[str, float]]:
    """Deviation coefficients of a swing's estimated magnetism and their standard errors.

    The errors propagate the fit's covariance linearly, through the Jacobian of the coefficients
    with respect to the twelve parameters (central differences: the coefficients are smooth
    rational functions of the parameters).

    Parameters
    ----------
    fit : SwingFit
        A swing's least-squares fit.
    field : compass.EarthField
        The earth's field the coefficients are taken at.

    Returns
    -------
    tuple of two dicts
        The coefficients A..E (deg), lambda and J (ratios), and their standard errors, by name.
    """

    def coefficients(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        m = ShipMagnetism(theta[:9].reshape(3, 3), theta[9:])
        co = m.coefficients(field)
        return np.array([*np.degrees(co.exact), co.lambda_, co.J])

    theta = fit.parameters
    scale = np.where(np.arange(12) < 9, 1.0, field.horizontal)
    jac = np.empty((7, 12))
    for i in range(12):
        h = 1e-6 * scale[i]
        e = np.zeros(12)
        e[i] = h
        jac[:, i] = (coefficients(theta + e) - coefficients(theta - e)) / (2.0 * h)
    cov = jac @ fit.covariance @ jac.T
    names = ("A", "B", "C", "D", "E", "lambda", "J")
    value = coefficients(theta)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return ({n: float(v) for n, v in zip(names, value, strict=True)},
            {n: float(v) for n, v in zip(names, se, strict=True)})
