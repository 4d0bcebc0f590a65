"""Roll and pitch of the ship: oscillators excited by waves, the turn and the rudder.

Roll (phi, starboard side down positive) is a second-order oscillator with natural frequency
omega_phi = 2 pi / T_phi, linear damping ratio zeta_phi and a quadratic damping b_phi (1/rad),
driven by an *equivalent static angle* (the angle the ship would take if the excitation were
applied slowly); pitch (theta, bow up positive) is a linear oscillator::

    phi''   + 2 zeta_phi omega_phi phi' + b_phi |phi'| phi' + omega_phi^2 phi
            = omega_phi^2 (phi_wave + k_rudder delta - k_turn U r)
    theta'' + 2 zeta_theta omega_theta theta' + omega_theta^2 theta = omega_theta^2 theta_wave

Roll damping. Linear plus quadratic in the roll rate is the standard form of the roll damping
moment of a ship (Himeno, "Prediction of ship roll damping - state of the art", Univ. of
Michigan, Dept. of Naval Architecture and Marine Engineering, report 239 (1981); ITTC
Recommended Procedure 7.5-02-07-04.5, "Numerical estimation of roll damping" (2011)): the
linear part collects wave radiation, skin friction and the lift of the hull at forward speed,
the quadratic part eddy making at the bilges and the normal force on the bilge keels (Ikeda,
Himeno & Tanaka, "A prediction method for ship roll damping", Univ. Osaka Prefecture, report
00405 (1978)). Divided by the roll inertia (with added inertia) the moment B1 phi' + B2 |phi'|
phi' becomes 2 zeta_phi omega_phi phi' + b_phi |phi'| phi'. Harmonic rolling of amplitude
phi_a dissipates per cycle what a linear damping of ratio

    zeta_eq(phi_a) = zeta_phi + (4 / (3 pi)) b_phi phi_a

would (the equivalent linearisation of Himeno 1981, eq. 2.10, in ratio form); a free decay
loses per half swing (Froude's extinction curve, small damping)

    delta_phi = pi zeta_phi phi_m + (4/3) b_phi phi_m^2

with phi_m the mean amplitude of the swing. So the quadratic term bounds resonant rolling: the
equivalent damping grows with the amplitude. The presets quote zeta_phi and b_phi through the
equivalent damping at 10 deg (:func:`quadratic_roll_damping`).

Heel in a turn. In a steady turn of rate r at speed U the centripetal acceleration U r
acts at the centre of gravity G, while the hydrodynamic side force that supplies it
acts near half draught; the couple heels a displacement ship *outward* (away from the
centre of the turn). For small angles (e.g. Rawson & Tupper, Basic Ship Theory, 5th ed.
(2001), section 4 "heel when turning"; Principles of Naval Architecture vol. I (1988),
ch. II)::

    tan(phi) = - U^2 (KG - d/2) / (g R GM)   =>   phi ~ - k_turn U r,   k_turn = (KG - d/2) / (g GM)

(KG height of G above the keel, d draught, GM transverse metacentric height, R = U / r):
a starboard turn (r > 0) heels the ship to port (phi < 0).

Heel from the rudder. The rudder's side force Y_delta delta acts at the rudder's centre,
about half draught, below G. Rudder to starboard pushes the stern to port; that force
below G heels the ship to starboard (inward) before the turn has built up::

    k_rudder = Y_delta z_R / (rho g V GM),   Y_delta = (rho / 2) L^2 U^2 Y'_delta,  z_R = KG - d/2

with Y'_delta the non-dimensional rudder force derivative (per rad) of the manoeuvring
model. Rho cancels: k_rudder = L^2 U^2 Y'_delta z_R / (2 g V GM).

The natural roll period follows from GM and the radius of gyration k_xx (about 0.35 to
0.45 B for merchant ships): T_phi = 2 pi k_xx / sqrt(g GM) (e.g. Lloyd, Seakeeping:
Ship Behaviour in Rough Weather (1989), ch. 9); a roll period whose k_xx falls outside
0.2 B to 0.8 B is refused as unphysical. Wave excitation (the equivalent wave slopes) is
computed in waves.py, its exact integration in seaway.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._checks import real_scalar

GRAVITY = 9.81
"""Acceleration of gravity, m/s^2."""


ROLL_PERIOD_RANGE = (1.0, 60.0)
"""Natural roll periods accepted, s: from small craft to the stiffest and the tenderest ships."""

GYRATION_RATIO_RANGE = (0.2, 0.8)
"""Roll radius of gyration k_xx / B that a roll period and GM may imply (ships: 0.35 to 0.45)."""

PITCH_PERIOD_RANGE = (1.0, 60.0)
"""Natural pitch periods accepted, s."""


@dataclass(frozen=True)
class ShipMotions:
    """Roll and pitch parameters and the hull data the wave and heel forcing need.

    Parameters
    ----------
    roll_period : float
        Natural roll period T_phi, s, in [1, 60] and consistent with GM and the beam: the
        radius of gyration it implies, T_phi sqrt(g GM) / (2 pi), must lie between 0.2 B and
        0.8 B.
    roll_damping : float
        Linear roll damping ratio zeta_phi, dimensionless, in [0, 1): wave radiation, skin
        friction and hull lift (see the module docstring).
    pitch_period : float
        Natural pitch period T_theta, s, in [1, 60]; pitch is heavily damped.
    pitch_damping : float
        Pitch damping ratio zeta_theta, dimensionless, in [0, 2], typically 0.3 to 0.5
        (Lloyd 1989, ch. 7).
    beam : float
        Beam B, m (> 0).
    draught : float
        Draught d, m (> 0).
    displacement : float
        Displaced volume V, m^3 (> 0).
    metacentric_height : float
        Transverse metacentric height GM, m, in (0, B].
    centre_of_gravity : float
        Height KG of the centre of gravity above the keel, m (> 0).
    rudder_force_coefficient : float
        Non-dimensional rudder side-force derivative Y'_delta = Y_delta / ((rho/2) L^2 U^2),
        per rad (>= 0). The rudder's yaw-moment derivative is taken as N'_delta = Y'_delta / 2
        (rudder at L/2 abaft midships), used to turn wave yaw moments into equivalent rudder.
    roll_slope_factor : float, optional
        Effective wave slope coefficient r (dimensionless, in (0, 1]): the fraction of the
        wave slope that excites roll. Default: the IMO weather criterion's
        r = 0.73 + 0.6 OG / d with OG = KG - d (IMO Intact Stability Code 2008, part A,
        2.3.4), clipped to [0.1, 1].
    roll_damping_quadratic : float, optional
        Quadratic roll damping b_phi, 1/rad, in [0, 5] (default 0: linear damping only): the
        roll acceleration -b_phi abs(p) p of eddies and bilge keels. 0.5 to 1 for ships with
        bilge keels (:func:`quadratic_roll_damping` from an equivalent damping ratio).
    """

    roll_period: float
    roll_damping: float
    pitch_period: float
    pitch_damping: float
    beam: float
    draught: float
    displacement: float
    metacentric_height: float
    centre_of_gravity: float
    rudder_force_coefficient: float
    roll_slope_factor: float | None = None
    roll_damping_quadratic: float = 0.0

    def __post_init__(self) -> None:
        for name in ("roll_period", "pitch_period", "beam", "draught", "displacement",
                     "metacentric_height", "centre_of_gravity"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name), positive=True))
        for name in ("roll_damping", "pitch_damping", "rudder_force_coefficient", "roll_damping_quadratic"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name), nonnegative=True))
        _in_range("roll_period", self.roll_period, *ROLL_PERIOD_RANGE, "s")
        _in_range("pitch_period", self.pitch_period, *PITCH_PERIOD_RANGE, "s")
        if not self.roll_damping < 1.0:
            raise ValueError(f"roll_damping must be in [0, 1) (an oscillating roll), got "
                             f"{self.roll_damping!r}")
        _in_range("pitch_damping", self.pitch_damping, 0.0, 2.0, "")
        _in_range("roll_damping_quadratic", self.roll_damping_quadratic, 0.0, 5.0, "1/rad")
        if self.metacentric_height > self.beam:
            raise ValueError(f"metacentric_height must be in (0, beam = {self.beam:g} m], got "
                             f"{self.metacentric_height!r} m")
        ratio = self.roll_period * math.sqrt(GRAVITY * self.metacentric_height) / (2.0 * math.pi * self.beam)
        lo, hi = GYRATION_RATIO_RANGE
        if not lo <= ratio <= hi:
            t_lo = 2.0 * math.pi * lo * self.beam / math.sqrt(GRAVITY * self.metacentric_height)
            t_hi = 2.0 * math.pi * hi * self.beam / math.sqrt(GRAVITY * self.metacentric_height)
            raise ValueError(
                f"roll_period must imply a roll radius of gyration between {lo:g} and {hi:g} of the beam "
                f"(T_phi sqrt(g GM) / (2 pi B)), i.e. lie in [{t_lo:.3g}, {t_hi:.3g}] s for GM "
                f"{self.metacentric_height:g} m and beam {self.beam:g} m; got {self.roll_period!r} s "
                f"(k_xx = {ratio:.3g} B)")
        if self.roll_slope_factor is None:
            r = 0.73 + 0.6 * (self.centre_of_gravity - self.draught) / self.draught
            object.__setattr__(self, "roll_slope_factor", min(1.0, max(0.1, r)))
        else:
            r = real_scalar("roll_slope_factor", self.roll_slope_factor, positive=True)
            if r > 1.0:
                raise ValueError(f"roll_slope_factor must be in (0, 1], got {self.roll_slope_factor!r}")
            object.__setattr__(self, "roll_slope_factor", r)

    def equivalent_roll_damping(self, amplitude: float) -> float:
        """Equivalent linear damping ratio at roll amplitude ``amplitude`` (rad, >= 0).

        Returns
        -------
        float
            zeta_eq = zeta_phi + (4 / (3 pi)) b_phi phi_a, dimensionless: the linear damping
            ratio that dissipates per cycle of harmonic rolling what the linear and quadratic
            damping do together (module docstring).
        """
        a = real_scalar("amplitude", amplitude, nonnegative=True)
        return self.roll_damping + 4.0 / (3.0 * math.pi) * self.roll_damping_quadratic * a

    def roll_decrement(self, amplitude: float) -> float:
        """Decrease of the roll amplitude per half swing of a free decay, rad.

        Parameters
        ----------
        amplitude : float
            Mean amplitude phi_m of the swing, rad (>= 0).

        Returns
        -------
        float
            delta_phi = pi zeta_phi phi_m + (4/3) b_phi phi_m^2, rad (Froude's extinction curve
            for small damping; module docstring).
        """
        a = real_scalar("amplitude", amplitude, nonnegative=True)
        return math.pi * self.roll_damping * a + 4.0 / 3.0 * self.roll_damping_quadratic * a * a

    @property
    def roll_frequency(self) -> float:
        """Natural roll frequency omega_phi = 2 pi / T_phi, rad/s."""
        return 2.0 * math.pi / self.roll_period

    @property
    def pitch_frequency(self) -> float:
        """Natural pitch frequency omega_theta = 2 pi / T_theta, rad/s."""
        return 2.0 * math.pi / self.pitch_period

    @property
    def heel_arm(self) -> float:
        """Lever KG - d/2 between G and the centre of lateral resistance (and of the rudder), m."""
        return self.centre_of_gravity - 0.5 * self.draught

    @property
    def turn_heel_gain(self) -> float:
        """k_turn = (KG - d/2) / (g GM), s^2/m: static heel -k_turn U r (rad) in a turn."""
        return self.heel_arm / (GRAVITY * self.metacentric_height)

    def rudder_heel_gain(self, length: float, speed: float) -> float:
        """k_rudder, rad of static heel per rad of rudder (inward: same sign as the rudder).

        Parameters
        ----------
        length : float
            Ship length L, m.
        speed : float
            Ship speed U, m/s.
        """
        return (length**2 * speed**2 * self.rudder_force_coefficient * self.heel_arm
                / (2.0 * GRAVITY * self.displacement * self.metacentric_height))

    @property
    def rudder_moment_coefficient(self) -> float:
        """N'_delta = Y'_delta / 2, the rudder's non-dimensional yaw-moment derivative, per rad."""
        return 0.5 * self.rudder_force_coefficient

    @staticmethod
    def roll_period_estimate(beam: float, metacentric_height: float, gyration_ratio: float = 0.4) -> float:
        """T_phi = 2 pi k_xx / sqrt(g GM) with k_xx = gyration_ratio * B, s (Lloyd 1989, ch. 9)."""
        return 2.0 * math.pi * gyration_ratio * beam / math.sqrt(GRAVITY * metacentric_height)


def quadratic_roll_damping(equivalent: float, linear: float, amplitude: float) -> float:
    """The quadratic roll damping b_phi that gives an equivalent damping ratio at an amplitude.

    Parameters
    ----------
    equivalent : float
        Equivalent linear damping ratio zeta_eq at ``amplitude`` (>= ``linear``).
    linear : float
        The linear part zeta_phi (>= 0).
    amplitude : float
        Roll amplitude phi_a, rad (> 0).

    Returns
    -------
    float
        b_phi = (zeta_eq - zeta_phi) 3 pi / (4 phi_a), 1/rad (inverse of
        :meth:`ShipMotions.equivalent_roll_damping`).
    """
    eq = real_scalar("equivalent", equivalent, nonnegative=True)
    lin = real_scalar("linear", linear, nonnegative=True)
    amp = real_scalar("amplitude", amplitude, positive=True)
    if eq < lin:
        raise ValueError(f"equivalent must be >= linear ({lin!r}), got {equivalent!r}")
    return (eq - lin) * 3.0 * math.pi / (4.0 * amp)


def _in_range(name: str, value: float, lo: float, hi: float, unit: str) -> None:
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}, got {value!r}")
