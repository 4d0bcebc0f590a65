"""The ship's own magnetism: Poisson's equations and the exact deviation coefficients.

Models (the theory pages 'Ship magnetism: Poisson's equations' (docs/theory/poisson.md),
'Deviation coefficients' (docs/theory/deviation.md) and 'Heeling error' (docs/theory/heeling-error.md)):
the field at the compass is the
earth's field b (body axes) plus the ship's induced (soft-iron) and permanent
(hard-iron) magnetism, b' = (I + S) b + p, with
S = [[a, b, c], [d, e, f], [g, h, k]] dimensionless and p = (P, Q, R) in T.
From S, p and the earth's field follow the exact deviation coefficients
lambda, A0..E0, the mean vertical force ratio mu and the heeling-error
coefficients J (roll) and I (pitch). Sources: the classical theory of the
marine compass (Poisson 1824, Archibald Smith's coefficients), with the signs of the theory page
'Frames, angles and signs' (docs/theory/frames.md). Poisson's equations and their inverse are scalar
formulas (:mod:`compass.compiled`) whose elementwise arithmetic takes arrays as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar
from .compiled import formula
from .field import EarthField

# Condition number of I + S above which the Poisson map is treated as singular: its inverse (needed to
# remove an estimated magnetism) would lose every significant digit.
_SINGULAR_CONDITION = 1e12


@dataclass(frozen=True, eq=False)
class ShipMagnetism:
    """Poisson's model of a ship's magnetism at the compass position.

    Parameters
    ----------
    soft : array_like, shape (3, 3)
        Soft-iron matrix S = [[a, b, c], [d, e, f], [g, h, k]], dimensionless: the induced field per
        unit of earth's field, fixed in ship axes. I + S must be invertible.
    hard : array_like, shape (3,)
        Permanent (hard-iron) field p = (P, Q, R) in body axes, T.

    Notes
    -----
    Stored as read-only float64 arrays; two models are equal when their arrays are.
    """

    soft: NDArray[np.float64]
    hard: NDArray[np.float64]

    def __post_init__(self) -> None:
        s = finite_array("soft", self.soft, shape=(3, 3)).copy()
        p = finite_array("hard", self.hard, shape=(3,)).copy()
        m = np.eye(3) + s
        cond = np.linalg.cond(m)
        if not cond < _SINGULAR_CONDITION:
            raise ValueError(f"soft: I + S is singular (condition number {cond:.3g}), got soft={s.tolist()}; "
                             "the compass field would not determine the earth's field")
        s.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "soft", s)
        object.__setattr__(self, "hard", p)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ShipMagnetism):
            return NotImplemented
        return bool(np.array_equal(self.soft, other.soft) and np.array_equal(self.hard, other.hard))

    __hash__ = None  # type: ignore[assignment]  # equal by value, mutable-looking arrays: not hashable

    # -- construction ----------------------------------------------------------------------------------
    @classmethod
    def none(cls) -> ShipMagnetism:
        """No ship magnetism: S = 0, p = 0 (the compass sees the earth's field alone)."""
        return cls(np.zeros((3, 3)), np.zeros(3))

    @classmethod
    def from_parameters(cls, a: float = 0.0, b: float = 0.0, c: float = 0.0, d: float = 0.0,
                        e: float = 0.0, f: float = 0.0, g: float = 0.0, h: float = 0.0, k: float = 0.0,
                        P: float = 0.0, Q: float = 0.0, R: float = 0.0) -> ShipMagnetism:
        """Build from Poisson's named parameters (a..k dimensionless, P, Q, R in T)."""
        return cls(np.array([[a, b, c], [d, e, f], [g, h, k]], dtype=np.float64),
                   np.array([P, Q, R], dtype=np.float64))

    @classmethod
    def from_coefficients(cls, field: EarthField, A: float = 0.0, B: float = 0.0,
                          C: float = 0.0, D: float = 0.0, E: float = 0.0, *, J: float = 0.0,
                          lambda_: float = 1.0, induced_fraction: float = 0.0,
                          heeling_induced_fraction: float = 0.0) -> ShipMagnetism:
        """A Poisson model that produces the exact coefficients A..E and heeling coefficient J at ``field``.

        Parameters
        ----------
        field : EarthField
            The earth's field at which the coefficients hold.
        A, B, C, D, E : float
            Exact deviation coefficients A0..E0, dimensionless (for small
            deviation each is about the coefficient in degrees times pi/180).
        J : float, optional
            Heeling-error coefficient for roll, dimensionless (rad of deviation
            per rad of heel, times cos of the compass heading).
        lambda_ : float, optional
            Mean directive force lambda = 1 + (a + e)/2 (> 0); a free choice, 1 by default (the
            induced horizontal field neither weakens nor strengthens the mean directive force).
        induced_fraction : float, optional
            The share of B and C due to induced vertical soft iron (c tan I, f tan I) rather than to
            permanent magnetism (P/H, Q/H), in [0, 1]; 0 by default (all permanent). It decides how B and
            C change with latitude.
        heeling_induced_fraction : float, optional
            The share of lambda J due to induced magnetism (k - e) tan I rather than to the permanent R/H,
            in [0, 1]; 0 by default (all permanent, k = e).

        Returns
        -------
        ShipMagnetism

        Notes
        -----
        Fixed by the coefficients: a = lambda (1 + D) - 1, e = lambda (1 - D) - 1 and, from A and E
        together, b = lambda (E - A), d = lambda (E + A): there is no free split of b and d once both A
        and E are given. The free choices are lambda and the two fractions above; g and h (which
        enter no deviation or heeling-error coefficient) are set to 0. The pitch coefficient I is then fixed:
        I = J - 2 D tan I(dip). Where the field has no vertical component the induced fractions must be 0.

        The coefficients must describe a compass: as the ship turns once, the compass heading must
        turn once with it, always forwards (see ``compass.magnetism.usable_card``). Coefficients of
        order one or more (a deviation beyond 90 deg, a permanent field stronger than the earth's
        horizontal field) do not; they are refused, as are coefficients given in degrees by mistake.
        """
        if not isinstance(field, EarthField):
            raise TypeError(f"field must be an EarthField, got {type(field).__name__}")
        A, B, C, D, E, J = (real_scalar(n, v) for n, v in
                            zip("ABCDEJ", (A, B, C, D, E, J), strict=True))
        lam = real_scalar("lambda_", lambda_, positive=True)
        fi = real_scalar("induced_fraction", induced_fraction)
        fh = real_scalar("heeling_induced_fraction", heeling_induced_fraction)
        for name, frac in (("induced_fraction", fi), ("heeling_induced_fraction", fh)):
            if not 0.0 <= frac <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {frac!r}")
        t, hor = field.tan_dip, field.horizontal
        if t == 0.0 and ((fi > 0 and (B or C)) or (fh > 0 and J)):
            raise ValueError("induced_fraction and heeling_induced_fraction must be 0 where the field has "
                             f"no vertical component (vertical={field.vertical!r}): nothing is induced")
        _check_usable_card(A, B, C, D, E)
        a, e = lam * (1.0 + D) - 1.0, lam * (1.0 - D) - 1.0
        b, d = lam * (E - A), lam * (E + A)
        c = fi * lam * B / t if fi and B else 0.0
        f = fi * lam * C / t if fi and C else 0.0
        k = e + (fh * lam * J / t if fh and J else 0.0)
        return cls.from_parameters(a=a, b=b, c=c, d=d, e=e, f=f, g=0.0, h=0.0, k=k,
                                   P=(1.0 - fi) * lam * B * hor, Q=(1.0 - fi) * lam * C * hor,
                                   R=(1.0 - fh) * lam * J * hor)

    # -- the model -------------------------------------------------------------------------------------
    @cached_property
    def poisson_terms(self) -> tuple[tuple[float, ...], tuple[float, float, float]]:
        """((m00, m01, ..., m22), (P, Q, R)) with m = I + S, as Python floats for :func:`poisson_xyz`."""
        m = np.eye(3) + self.soft
        return tuple(float(v) for v in m.ravel()), tuple(float(v) for v in self.hard)

    @cached_property
    def inverse_terms(self) -> tuple[tuple[float, ...], tuple[float, float, float]]:
        """((n00, ..., n22), (P, Q, R)) with n = (I + S)^-1, b = n (b' - p): see remove_magnetism_xyz."""
        n = np.linalg.inv(np.eye(3) + self.soft)
        return tuple(float(v) for v in n.ravel()), tuple(float(v) for v in self.hard)

    @cached_property
    def poisson_row(self) -> NDArray[np.float64]:
        """I + S row by row, then P, Q, R (T): the (12,) vector the compiled readings take (read-only)."""
        return _row(self.poisson_terms)

    @cached_property
    def inverse_row(self) -> NDArray[np.float64]:
        """(I + S)^-1 row by row, then P, Q, R (T): the (12,) vector of the calibrated mode (read-only)."""
        return _row(self.inverse_terms)

    @cached_property
    def is_none(self) -> bool:
        """True when S = 0 and p = 0."""
        return not (np.any(self.soft) or np.any(self.hard))

    def apply(self, b_body: ArrayLike) -> NDArray[np.float64]:
        """The field at the compass, b' = (I + S) b + p, batched.

        Parameters
        ----------
        b_body : array_like, shape (..., 3)
            Earth's field in body axes, T.

        Returns
        -------
        ndarray, shape (..., 3)
            Total field in body axes, T.
        """
        b = finite_array("b_body", b_body, last_dim=3)
        return np.stack(poisson_xyz(b[..., 0], b[..., 1], b[..., 2], *self.poisson_terms), axis=-1)

    def remove(self, b_compass: ArrayLike) -> NDArray[np.float64]:
        """Invert Poisson's equations, b = (I + S)^-1 (b' - p), batched ((..., 3) -> (..., 3), T)."""
        b = finite_array("b_compass", b_compass, last_dim=3)
        return np.stack(remove_magnetism_xyz(b[..., 0], b[..., 1], b[..., 2], *self.inverse_terms), axis=-1)

    def coefficients(self, field: EarthField) -> DeviationCoefficients:
        """The exact deviation and heeling-error coefficients at ``field``.

        The theory pages 'Deviation coefficients' (docs/theory/deviation.md) and
        'Heeling error' (docs/theory/heeling-error.md).

        lambda = 1 + (a + e)/2; lambda A0 = (d - b)/2; lambda B0 = c tan I + P/H;
        lambda C0 = f tan I + Q/H; lambda D0 = (a - e)/2; lambda E0 = (d + b)/2;
        mu = 1 + k + R/Z; J = (R/H + (k - e) tan I)/lambda; I = (R/H + (k - a) tan I)/lambda.
        """
        if not isinstance(field, EarthField):
            raise TypeError(f"field must be an EarthField, got {type(field).__name__}")
        (a, b, c), (d, e, f), (_, _, k) = self.soft.tolist()
        P, Q, R = self.hard.tolist()
        t, hor, z = field.tan_dip, field.horizontal, field.vertical
        lam = 1.0 + 0.5 * (a + e)
        if not lam > 0.0:
            raise ValueError(f"the mean directive force lambda = 1 + (a + e)/2 must be > 0, got {lam!r} "
                             "(the ship's soft iron reverses the horizontal field)")
        return DeviationCoefficients(
            lambda_=lam, A=0.5 * (d - b) / lam, B=(c * t + P / hor) / lam, C=(f * t + Q / hor) / lam,
            D=0.5 * (a - e) / lam, E=0.5 * (d + b) / lam,
            mu=(1.0 + k + R / z) if z != 0.0 else None,
            J=(R / hor + (k - e) * t) / lam, I=(R / hor + (k - a) * t) / lam)


def _row(terms: tuple) -> NDArray[np.float64]:
    row = np.array(terms[0] + terms[1], dtype=np.float64)
    row.setflags(write=False)
    return row


@dataclass(frozen=True)
class DeviationCoefficients:
    """Exact deviation coefficients of a ship at one field.

    The theory pages 'Deviation coefficients' (docs/theory/deviation.md) and 'Heeling error'
    (docs/theory/heeling-error.md).

    Parameters
    ----------
    lambda_ : float
        Mean directive force, dimensionless.
    A, B, C, D, E : float
        Exact coefficients A0..E0, dimensionless (the exact deviation relation holds with them).
    mu : float or None
        Mean vertical force ratio 1 + k + R/Z (None on the magnetic equator, Z = 0).
    J, I : float
        Heeling-error coefficients for roll and pitch, dimensionless: dev_j - dev ~ -J j cos z and
        dev_i - dev ~ +I i sin z, heel j and pitch i in rad.
    """

    lambda_: float
    A: float
    B: float
    C: float
    D: float
    E: float
    mu: float | None
    J: float
    I: float  # noqa: E741  (the classical name of the pitching coefficient)

    @property
    def exact(self) -> tuple[float, float, float, float, float]:
        """(A0, B0, C0, D0, E0), dimensionless."""
        return self.A, self.B, self.C, self.D, self.E

    def degrees(self) -> dict[str, float]:
        """A..E in degrees (first-order approximate coefficients: exact ones times 180/pi).

        J and I are ratios (degrees of deviation per degree of heel) and keep their values.
        """
        out = {n: math.degrees(v) for n, v in zip("ABCDE", self.exact, strict=True)}
        out.update(J=self.J, I=self.I)
        return out


_CARD_SAMPLES = 1440
"""Magnetic headings (every 0.25 deg) at which :func:`usable_card` checks the exact relation."""


def usable_card(A: float, B: float, C: float, D: float, E: float) -> bool:
    """Whether exact coefficients A0..E0 give a compass heading that turns once, forwards, with the ship.

    With magnetic heading zeta the exact relation (the theory page 'Deviation coefficients',
    docs/theory/deviation.md) puts the horizontal field at the compass, in the frame of the magnetic
    meridian, along (den, num) with
    num = A + B sin zeta + C cos zeta + D sin 2 zeta + E cos 2 zeta and
    den = 1 + B cos zeta - C sin zeta + D cos 2 zeta - E sin 2 zeta, so the deviation is
    atan2(num, den) and the compass heading zeta - dev. A compass works when that heading turns
    through exactly one revolution as zeta does, with d(zeta - dev)/d zeta > 0 everywhere (no
    heading read twice); it fails when the curve (den, num) passes through or winds round the
    origin (e.g. |B| >= 1: a permanent field at least the earth's horizontal field).
    Checked on 1440 headings, with the derivative in closed form.

    Parameters
    ----------
    A, B, C, D, E : float
        Exact coefficients, dimensionless.

    Returns
    -------
    bool
    """
    z = np.linspace(0.0, 2.0 * math.pi, _CARD_SAMPLES, endpoint=False)
    s1, c1, s2, c2 = np.sin(z), np.cos(z), np.sin(2.0 * z), np.cos(2.0 * z)
    num = A + B * s1 + C * c1 + D * s2 + E * c2
    den = 1.0 + B * c1 - C * s1 + D * c2 - E * s2
    d_num = B * c1 - C * s1 + 2.0 * D * c2 - 2.0 * E * s2
    d_den = -B * s1 - C * c1 - 2.0 * D * s2 - 2.0 * E * c2
    r2 = num * num + den * den
    if not np.all(r2 > 1e-12):
        return False
    turning = 1.0 - (d_num * den - num * d_den) / r2  # d(zeta - dev) / d zeta
    if not np.all(turning > 0.0):
        return False
    dev = np.arctan2(num, den)
    winding = np.sum(np.angle(np.exp(1j * np.diff(np.append(dev, dev[0])))))
    return bool(abs(winding) < math.pi)  # the deviation returns to itself without a whole turn


def _check_usable_card(A: float, B: float, C: float, D: float, E: float) -> None:
    if not usable_card(A, B, C, D, E):
        raise ValueError(
            f"the coefficients A={A!r}, B={B!r}, C={C!r}, D={D!r}, E={E!r} give no usable compass: with them "
            "the compass heading does not turn once, forwards, as the ship turns (the exact relation "
            "holds for a deviation within 90 deg). They are dimensionless, about the deviation in rad: "
            "a coefficient of 10 deg is math.radians(10) = 0.1745")


@formula
def poisson_xyz(bx: ArrayLike, by: ArrayLike, bz: ArrayLike, m: tuple, p: tuple) -> tuple:
    """Poisson's equations in component form: b' = m b + p (a formula: floats, tuples or arrays).

    Parameters
    ----------
    bx, by, bz : array_like
        Earth's field in body axes, T.
    m : tuple of 9
        Row-major entries of I + S (floats, or arrays broadcasting against bx for a batch of ships).
    p : tuple of 3
        Permanent field (P, Q, R), T.

    Returns
    -------
    tuple of three arrays
        The field at the compass (bx', by', bz'), T.
    """
    return (m[0] * bx + m[1] * by + m[2] * bz + p[0],
            m[3] * bx + m[4] * by + m[5] * bz + p[1],
            m[6] * bx + m[7] * by + m[8] * bz + p[2])


@formula
def remove_magnetism_xyz(bx: ArrayLike, by: ArrayLike, bz: ArrayLike, n: tuple, p: tuple) -> tuple:
    """Undo Poisson's equations in component form: b = n (b' - p) with n = (I + S)^-1.

    Parameters
    ----------
    bx, by, bz : array_like
        The field at the compass in body axes, T.
    n : tuple of 9 floats or arrays
        (I + S)^-1 row by row, dimensionless.
    p : tuple of 3 floats or arrays
        The permanent field (P, Q, R), T.

    Returns
    -------
    tuple of three arrays
        The earth's field in body axes (bx, by, bz), T.
    """
    x, y, z = bx - p[0], by - p[1], bz - p[2]
    return (n[0] * x + n[1] * y + n[2] * z, n[3] * x + n[4] * y + n[5] * z, n[6] * x + n[7] * y + n[8] * z)
