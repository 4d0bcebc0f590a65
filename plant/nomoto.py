"""Nomoto ship steering models.

The theory page 'Nomoto models and the steering gear' (docs/theory/steering.md).

First order (Nomoto 1957) with the optional Norrbin (1963) nonlinearity::

    T r' + H(r) = K delta,     psi' = r

(n1 = 1 for a directionally stable ship; n1 = -1 for a directionally unstable
one.) Second order, with the same characteristic (Bech's form, n1 = 1)::

    T1 T2 r'' + (T1 + T2) r' + H(r) = K (delta + T3 delta'),     psi' = r

The steering characteristic is the odd function H(r) = n1 r + n2 abs(r) r + n3 r^3
+ n5 r^5: H(r) / K is the rudder angle of the steady turn of rate r (the spiral
curve, plant.manoeuvres.spiral). Norrbin's cubic alone bends the curve too
gently for a ship whose rate of turn saturates within a few degrees of rudder,
as the Mariner's does (its steady rate grows from 0.39 to 0.61 deg/s between 5
and 35 deg): n5 r^5 is the next odd term. A directionally unstable ship's loop
is set by where the curve turns back: Bech's abs(r) r term turns it back at small
rates without stiffening the full-rudder turn as the higher powers do. Every
term keeps H odd (the same turn to either side) and leaves the linearisation at
r = 0 untouched (H'(0) = n1), so K and the time constants stay those of straight
running. The linear model is n2 = n3 = n5 = 0.

Directionally unstable ships have T < 0 (first order) or T1 < 0 (second
order), the linear form of the same physics; for large rates to be damped the
nonlinear coefficients then have the sign of T1 T2 (negative): H(r) / K still
grows with r on the stable branches of the spiral loop.

Units: K in 1/s, time constants in s, n2 in s, n3 in s^2 and n5 in s^4 (so each
term has the unit of r), rudder angle delta in rad, rate of turn r in rad/s,
heading psi in rad. Rudder positive turns the ship to starboard (r > 0).

Sources: K. Nomoto et al., "On the steering qualities of ships", Int.
Shipbuilding Progress 4 (1957); N. H. Norrbin, "On the design and analysis of
the zig-zag test on base of quasi-linear frequency response", SSPA report
(1963); M. I. Bech and L. Wagner Smitt, "Analogue simulation of ship
manoeuvres", Hydro- og Aerodynamisk Laboratorium report Hy-14 (1969) (the
second-order model with a nonlinear characteristic); T. I. Fossen, Handbook of
Marine Craft Hydrodynamics and Motion Control, Wiley (2011/2021), chapter 7.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._checks import real_scalar

if TYPE_CHECKING:  # python-control is imported where a transfer function is built, not by
    import control  # "import plant" (an environment worker never needs it)


@dataclass(frozen=True)
class NomotoFirstOrder:
    """First-order Nomoto model, optionally with a nonlinear characteristic (Norrbin).

    ``T r' + n5 r^5 + n3 r^3 + n2 abs(r) r + n1 r = K delta``, ``psi' = r``.

    Parameters
    ----------
    K : float
        Rudder gain, 1/s (rate of turn per rad of rudder in steady turning
        when n1 = 1). Non-zero, finite.
    T : float
        Time constant, s. Non-zero and finite; negative for a directionally
        unstable ship in the linear model.
    n1 : float, optional
        Norrbin linear coefficient (dimensionless): 1 (stable, default) or -1
        (directionally unstable, with T > 0). Any non-zero finite value is
        accepted.
    n3 : float, optional
        Norrbin cubic coefficient, s^2; 0 (default) gives the linear model.
        Must be >= 0, so that large turning rates are damped.
    n5 : float, optional
        Quintic coefficient of the characteristic, s^4; 0 (default). Must be >= 0.
    n2 : float, optional
        Coefficient of abs(r) r in the characteristic (Bech), s; 0 (default). Must be >= 0.
    """

    K: float
    T: float
    n1: float = 1.0
    n3: float = 0.0
    n5: float = 0.0
    n2: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", real_scalar("K", self.K, nonzero=True))
        object.__setattr__(self, "T", real_scalar("T", self.T, nonzero=True))
        object.__setattr__(self, "n1", real_scalar("n1", self.n1, nonzero=True))
        object.__setattr__(self, "n3", real_scalar("n3", self.n3, nonnegative=True))
        object.__setattr__(self, "n5", real_scalar("n5", self.n5, nonnegative=True))
        object.__setattr__(self, "n2", real_scalar("n2", self.n2, nonnegative=True))

    @property
    def is_linear(self) -> bool:
        """True when the characteristic is linear (n2 = n3 = n5 = 0)."""
        return self.n2 == 0.0 and self.n3 == 0.0 and self.n5 == 0.0

    def characteristic(self, yaw_rate: float) -> float:
        """H(r) = n1 r + n2 abs(r) r + n3 r^3 + n5 r^5, rad/s: K times the steady rudder angle of rate r."""
        return _characteristic(yaw_rate, self.n1, self.n2, self.n3, self.n5)

    def characteristic_slope(self, yaw_rate: float) -> float:
        """dH/dr = n1 + 2 n2 abs(r) + 3 n3 r^2 + 5 n5 r^4: the characteristic's slope at rate r."""
        return _characteristic_slope(yaw_rate, self.n1, self.n2, self.n3, self.n5)

    def linear_part(self) -> NomotoFirstOrder:
        """The model linearised about straight running: n2 = n3 = n5 = 0."""
        return NomotoFirstOrder(K=self.K, T=self.T, n1=self.n1)

    @property
    def directionally_stable(self) -> bool:
        """True when the straight-line course is stable with the rudder fixed (n1 / T > 0)."""
        return self.n1 / self.T > 0.0

    @property
    def linear_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """State matrices (A, B) of the linear part, states [psi, r], input delta."""
        a = np.array([[0.0, 1.0], [0.0, -self.n1 / self.T]])
        b = np.array([[0.0], [self.K / self.T]])
        return a, b

    def transfer_function(self) -> control.TransferFunction:
        """Linear transfer function from rudder angle (rad) to heading (rad).

        ``psi / delta = K / (s (T s + n1))``, i.e. ``K / (s (1 + T s))`` for
        n1 = 1. The Norrbin cubic term is left out (it has no linearisation
        about r = 0 beyond zero).
        """
        import control

        return control.tf([self.K], [self.T, self.n1, 0.0])

    def state_space(self) -> control.StateSpace:
        """Linear state space: states [psi, r], input delta (rad), output psi (rad)."""
        import control

        a, b = self.linear_coefficients
        return control.ss(a, b, [[1.0, 0.0]], [[0.0]])


@dataclass(frozen=True)
class NomotoSecondOrder:
    """Second-order Nomoto model, optionally with a nonlinear characteristic (Bech).

    ``T1 T2 r'' + (T1 + T2) r' + H(r) = K (delta + T3 delta')``, ``psi' = r``, with the characteristic
    H(r) = r + n2 abs(r) r + n3 r^3 + n5 r^5.

    Parameters
    ----------
    K : float
        Rudder gain, 1/s. Non-zero, finite.
    T1, T2, T3 : float
        Time constants, s. T1 and T2 non-zero (T1 < 0 for a directionally
        unstable ship); T3 finite (zero is allowed: no rudder-rate lead).
    n3, n5, n2 : float, optional
        Cubic (s^2), quintic (s^4) and abs(r) r (s) coefficients of the characteristic;
        0 (default) gives the linear model. Each is zero or has the sign of
        T1 T2, so that large turning rates are damped.
    """

    K: float
    T1: float
    T2: float
    T3: float
    n3: float = 0.0
    n5: float = 0.0
    n2: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", real_scalar("K", self.K, nonzero=True))
        object.__setattr__(self, "T1", real_scalar("T1", self.T1, nonzero=True))
        object.__setattr__(self, "T2", real_scalar("T2", self.T2, nonzero=True))
        object.__setattr__(self, "T3", real_scalar("T3", self.T3))
        for name in ("n2", "n3", "n5"):
            value = real_scalar(name, getattr(self, name))
            if value * self.T1 * self.T2 < 0.0:
                raise ValueError(f"{name} must be zero or have the sign of T1 T2 = {self.T1 * self.T2:g} s^2 "
                                 f"(large turning rates damped), got {value!r}")
            object.__setattr__(self, name, value)

    @property
    def n1(self) -> float:
        """The characteristic's linear coefficient: 1 (the second-order form's r)."""
        return 1.0

    @property
    def is_linear(self) -> bool:
        """True when the characteristic is linear (n2 = n3 = n5 = 0)."""
        return self.n2 == 0.0 and self.n3 == 0.0 and self.n5 == 0.0

    def characteristic(self, yaw_rate: float) -> float:
        """H(r) = r + n2 abs(r) r + n3 r^3 + n5 r^5, rad/s: K times the steady rudder angle of the rate r."""
        return _characteristic(yaw_rate, 1.0, self.n2, self.n3, self.n5)

    def characteristic_slope(self, yaw_rate: float) -> float:
        """dH/dr = 1 + 2 n2 abs(r) + 3 n3 r^2 + 5 n5 r^4: the characteristic's slope at rate r."""
        return _characteristic_slope(yaw_rate, 1.0, self.n2, self.n3, self.n5)

    def linear_part(self) -> NomotoSecondOrder:
        """The model linearised about straight running: n2 = n3 = n5 = 0."""
        return NomotoSecondOrder(K=self.K, T1=self.T1, T2=self.T2, T3=self.T3)

    @property
    def directionally_stable(self) -> bool:
        """True when both poles of r / delta are in the left half plane."""
        return self.T1 > 0.0 and self.T2 > 0.0

    @property
    def equivalent_time_constant(self) -> float:
        """T = T1 + T2 - T3, s: the first-order model with the same low-frequency behaviour."""
        return self.T1 + self.T2 - self.T3

    @property
    def linear_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """State matrices (A, B), states [psi, r, x3], input delta.

        x3 = r' - (K T3 / (T1 T2)) delta is an internal state chosen so that
        the realisation is proper while psi and r stay states 0 and 1 (the
        autopilot's derivative feedback and the environments need r).
        """
        t1t2 = self.T1 * self.T2
        s = self.T1 + self.T2
        g = self.K * self.T3 / t1t2
        a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0 / t1t2, -s / t1t2]])
        b = np.array([[0.0], [g], [self.K / t1t2 - s * g / t1t2]])
        return a, b

    def transfer_function(self) -> control.TransferFunction:
        """Transfer function from rudder angle (rad) to heading (rad).

        ``psi / delta = K (1 + T3 s) / (s (1 + T1 s)(1 + T2 s))``.
        """
        import control

        den = np.polymul([self.T1, 1.0], [self.T2, 1.0])
        return control.tf([self.K * self.T3, self.K], np.polymul(den, [1.0, 0.0]))

    def state_space(self) -> control.StateSpace:
        """Linear state space: states [psi, r, x3], input delta (rad), output psi (rad)."""
        import control

        a, b = self.linear_coefficients
        return control.ss(a, b, [[1.0, 0.0, 0.0]], [[0.0]])


def _characteristic(r: float, n1: float, n2: float, n3: float, n5: float) -> float:
    r2 = r * r
    return r * (n1 + n2 * abs(r) + r2 * (n3 + n5 * r2))


def _characteristic_slope(r: float, n1: float, n2: float, n3: float, n5: float) -> float:
    r2 = r * r
    return n1 + 2.0 * n2 * abs(r) + r2 * (3.0 * n3 + 5.0 * n5 * r2)


SteeringModel = NomotoFirstOrder | NomotoSecondOrder
"""The type of a ship's steering model: a :class:`NomotoFirstOrder` or a :class:`NomotoSecondOrder`."""
