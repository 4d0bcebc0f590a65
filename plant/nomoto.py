"""Nomoto ship steering models.

The theory page 'Nomoto models and the steering gear' (docs/theory/steering.md).

First order (Nomoto 1957) with the optional Norrbin (1963) nonlinearity::

    T r' + n3 r^3 + n1 r = K delta,     psi' = r

(n1 = 1 for a directionally stable ship; n1 = -1 for a directionally unstable
one; the linear model is n3 = 0.) Second order::

    T1 T2 r'' + (T1 + T2) r' + r = K (delta + T3 delta'),     psi' = r

Directionally unstable ships have T < 0 (first order) or T1 < 0 (second
order), the linear form of the same physics.

Units: K in 1/s, time constants in s, n3 in s^2 (so n3 r^3 has the unit of
r), rudder angle delta in rad, rate of turn r in rad/s, heading psi in rad.
Rudder positive turns the ship to starboard (r > 0).

Sources: K. Nomoto et al., "On the steering qualities of ships", Int.
Shipbuilding Progress 4 (1957); N. H. Norrbin, "On the design and analysis of
the zig-zag test on base of quasi-linear frequency response", SSPA report
(1963); T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion
Control, Wiley (2011/2021), chapter 7.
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
    """First-order Nomoto model, optionally with the Norrbin cubic term.

    ``T r' + n3 r^3 + n1 r = K delta``, ``psi' = r``.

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
    """

    K: float
    T: float
    n1: float = 1.0
    n3: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", real_scalar("K", self.K, nonzero=True))
        object.__setattr__(self, "T", real_scalar("T", self.T, nonzero=True))
        object.__setattr__(self, "n1", real_scalar("n1", self.n1, nonzero=True))
        object.__setattr__(self, "n3", real_scalar("n3", self.n3, nonnegative=True))

    @property
    def is_linear(self) -> bool:
        """True when the Norrbin cubic term is absent (n3 = 0)."""
        return self.n3 == 0.0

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
    """Second-order Nomoto model.

    ``T1 T2 r'' + (T1 + T2) r' + r = K (delta + T3 delta')``, ``psi' = r``.

    Parameters
    ----------
    K : float
        Rudder gain, 1/s. Non-zero, finite.
    T1, T2, T3 : float
        Time constants, s. T1 and T2 non-zero (T1 < 0 for a directionally
        unstable ship); T3 finite (zero is allowed: no rudder-rate lead).
    """

    K: float
    T1: float
    T2: float
    T3: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", real_scalar("K", self.K, nonzero=True))
        object.__setattr__(self, "T1", real_scalar("T1", self.T1, nonzero=True))
        object.__setattr__(self, "T2", real_scalar("T2", self.T2, nonzero=True))
        object.__setattr__(self, "T3", real_scalar("T3", self.T3))

    @property
    def is_linear(self) -> bool:
        """Always True: the second-order model has no nonlinear term."""
        return True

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


SteeringModel = NomotoFirstOrder | NomotoSecondOrder
"""The type of a ship's steering model: a :class:`NomotoFirstOrder` or a :class:`NomotoSecondOrder`."""
