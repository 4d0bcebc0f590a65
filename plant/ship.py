"""The ship: steering model, steering gear, roll/pitch model, length and speed composed.

A Ship is parameters only (a frozen dataclass); its motion is computed by the batched
stepping of dynamics.py. Sources of the models: nomoto.py, gear.py, motions.py.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import seaway, shipfile
from ._checks import real_scalar
from .gear import SteeringGear
from .motions import ShipMotions
from .nomoto import NomotoFirstOrder, NomotoSecondOrder

if TYPE_CHECKING:  # python-control is imported where a transfer function is built, not by
    import control  # "import plant" (an environment worker never needs it)

# Where the models are meaningful. The Nomoto models linearise a hull's yaw at forward speed, so
# their parameters are bounded through the non-dimensional K' = K L / U, T' = T U / L, n3' =
# n3 (U / L)^2 (plant.nondimensional): published ships lie well inside these ranges (Fossen,
# Handbook of Marine Craft Hydrodynamics and Motion Control (2011), ch. 7; Clarke, "The foundations
# of steering and manoeuvring", IFAC MCMC (2003): K' 0.5 to 5, |T'| 0.3 to 10), which are set a
# factor of ten or so wider so that no real ship is refused.
SPEED_RANGE = (0.5, 30.0)
"""Speed U, m/s: below 1 kn a rudder hardly steers (the forward-speed linearisation fails); 30 m/s
(58 kn) is the top of fast craft."""
LENGTH_RANGE = (5.0, 500.0)
"""Length L, m: a small boat to beyond the largest ships afloat (some 460 m)."""
GAIN_RANGE = (0.02, 50.0)
"""abs(K') = abs(K) L / U, dimensionless."""
TIME_CONSTANT_RANGE = (0.05, 50.0)
"""abs(T') = abs(T) U / L (and T1', T2'; abs(T3') at most the upper end), dimensionless."""
N1_RANGE = (0.1, 10.0)
"""abs(n1), dimensionless (1 stable, -1 unstable; other values rescale K and T)."""
HEEL_LIMIT = math.radians(45.0)
"""Largest static heel from the rudder's force at full rudder, k_rudder delta_max, rad (which grows as
L^2 U^2 / displacement): beyond it the linear roll model means nothing (the IMO's intact-stability
code asks for less than 10 deg in a turn)."""


def _within(name: str, value: float, low: float, high: float, unit: str, scale: str = "",
            skip: tuple[str, ...] = ()) -> None:
    if name not in skip and not low <= abs(value) <= high:
        raise ValueError(f"{name} must have a magnitude in [{low:.3g}, {high:.3g}] {unit}{scale}, got "
                         f"{value:.6g} {unit}".rstrip())


def check_steering(steering: object, length: float | None = None, speed: float | None = None, *,
                   skip: tuple[str, ...] = ()) -> None:
    """Check that a steering model is one a ship can have (:data:`plant.ship.GAIN_RANGE`, the others).

    With ``length`` and ``speed`` the ranges are the non-dimensional ones at that length and
    speed; without, the widest they allow over :data:`plant.ship.LENGTH_RANGE` and
    :data:`plant.ship.SPEED_RANGE`. The signs must be those of a rudder that turns the ship to
    starboard at first: K / T > 0 (first
    order), K / T1 > 0 with T2 > 0 (second order).

    Parameters
    ----------
    steering : NomotoFirstOrder or NomotoSecondOrder
        Other models are not checked here.
    length : float, optional
        L, m.
    speed : float, optional
        U, m/s.
    skip : tuple of str, optional
        Parameters not checked (with the sign conditions they enter): those a fit did not
        determine, whose values mean nothing.

    Raises
    ------
    ValueError
        Naming the parameter, its value and its allowed range (in SI units).
    """
    if length is not None and speed is not None:
        u_l_low = u_l_high = speed / length
        at = f" (at L = {length:g} m, U = {speed:g} m/s)"
    else:
        u_l_low, u_l_high = SPEED_RANGE[0] / LENGTH_RANGE[1], SPEED_RANGE[1] / LENGTH_RANGE[0]
        at = " (for any ship)"
    k_low, k_high = GAIN_RANGE[0] * u_l_low, GAIN_RANGE[1] * u_l_high
    t_low, t_high = TIME_CONSTANT_RANGE[0] / u_l_high, TIME_CONSTANT_RANGE[1] / u_l_low
    if isinstance(steering, NomotoFirstOrder):
        _within("K", steering.K, k_low, k_high, "1/s", at, skip)
        _within("T", steering.T, t_low, t_high, "s", at, skip)
        _within("n1", steering.n1, *N1_RANGE, "", "", skip)
        if not {"K", "T"} & set(skip) and not steering.K / steering.T > 0.0:
            raise ValueError(f"K and T must have the same sign (the rudder turns the ship to starboard "
                             f"first: r' = K delta / T), got K = {steering.K:.6g} 1/s, T = "
                             f"{steering.T:.6g} s")
    elif isinstance(steering, NomotoSecondOrder):
        _within("K", steering.K, k_low, k_high, "1/s", at, skip)
        _within("T1", steering.T1, t_low, t_high, "s", at, skip)
        if "T2" not in skip and not t_low <= steering.T2 <= t_high:
            raise ValueError(f"T2 must lie in [{t_low:.3g}, {t_high:.3g}] s{at} (T1 carries an unstable "
                             f"ship's sign), got {steering.T2:.6g} s")
        if "T3" not in skip and not abs(steering.T3) <= t_high:
            raise ValueError(f"T3 must have a magnitude of at most {t_high:.3g} s{at}, got "
                             f"{steering.T3:.6g} s")
        if not {"K", "T1"} & set(skip) and not steering.K / steering.T1 > 0.0:
            raise ValueError(f"K and T1 must have the same sign (the rudder turns the ship to starboard "
                             f"first), got K = {steering.K:.6g} 1/s, T1 = {steering.T1:.6g} s")


@dataclass(frozen=True)
class Ship:
    """A ship for simulation.

    Parameters
    ----------
    steering : NomotoFirstOrder or NomotoSecondOrder
        Yaw response to the rudder.
    gear : SteeringGear
        Steering gear (rudder limits and lag).
    motions : ShipMotions
        Roll and pitch model and hull data for wave forcing.
    length : float
        Length between perpendiculars L, m, within :data:`plant.ship.LENGTH_RANGE` (5-500 m).
    speed : float
        Service speed U, m/s, within :data:`plant.ship.SPEED_RANGE` (0.5-30 m/s), at which the steering
        model holds; the steering's parameters must lie in the ranges of :func:`plant.ship.check_steering`
        at this length and speed.
    name : str, optional
        A label.
    notes : str, optional
        Where the numbers come from (sources, estimates, how they were identified): free text,
        kept with the ship in its ship file.
    """

    steering: NomotoFirstOrder | NomotoSecondOrder
    gear: SteeringGear
    motions: ShipMotions
    length: float
    speed: float
    name: str = ""
    notes: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.steering, NomotoFirstOrder | NomotoSecondOrder):
            raise TypeError(
                "steering must be a NomotoFirstOrder or NomotoSecondOrder, "
                f"got {type(self.steering).__name__}"
            )
        if not isinstance(self.gear, SteeringGear):
            raise TypeError(f"gear must be a SteeringGear, got {type(self.gear).__name__}")
        if not isinstance(self.motions, ShipMotions):
            raise TypeError(f"motions must be a ShipMotions, got {type(self.motions).__name__}")
        object.__setattr__(self, "length", real_scalar("length", self.length, positive=True))
        object.__setattr__(self, "speed", real_scalar("speed", self.speed, positive=True))
        _within("length", self.length, *LENGTH_RANGE, "m")
        _within("speed", self.speed, *SPEED_RANGE, "m/s")
        check_steering(self.steering, self.length, self.speed)
        self._check_hull()
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a str, got {self.name!r}")
        if not isinstance(self.notes, str):
            raise TypeError(f"notes must be a str, got {self.notes!r}")

    def _check_hull(self) -> None:
        """The hull data must fit the length and speed (beam, HEEL_LIMIT), and a nonlinear steering
        characteristic must stay within what plant.step integrates stably."""
        m = self.motions
        st = self.steering
        if not st.is_linear:
            self._check_characteristic_stiffness()
        if not m.beam < self.length:
            raise ValueError(f"motions.beam must be below the length ({self.length:g} m): a hull is longer "
                             f"than it is wide, got {m.beam:g} m")
        full = self.gear.rudder_limit if math.isfinite(self.gear.rudder_limit) else math.radians(35.0)
        heel = abs(self.rudder_heel_gain * full)
        if not heel <= HEEL_LIMIT:
            raise ValueError(f"the ship heels {math.degrees(heel):.3g} deg at full rudder from the rudder's "
                             f"force (k_rudder = {self.rudder_heel_gain:.3g} at L = {self.length:g} m, U = "
                             f"{self.speed:g} m/s): more than {math.degrees(HEEL_LIMIT):g} deg, where the "
                             "linear roll model ends; the hull data (motions) do not fit this length and "
                             "speed")

    def _check_characteristic_stiffness(self) -> None:
        """The characteristic's nonlinear part must be integrable by plant.step's substeps.

        It is integrated explicitly (a predictor and one corrector) over substeps of at most T_phi / 12
        (plant.seaway.max_substep): its stiffness |H'(r) - n1| / T (first order; |T1 + T2| for the
        second, whose slow mode carries the turn) times the substep must stay below 1 (a Heun
        corrector is stable below 2) for every rate up to the one at which the characteristic asks
        for 1.5 times the full rudder: the full-rudder turn with a margin for the waves' yaw and the
        overshoot of a course change (a ship cannot turn much faster than its full-rudder steady
        rate, and at that rate the nonlinear term damps any faster one).
        """
        st = self.steering
        full = self.gear.rudder_limit if math.isfinite(self.gear.rudder_limit) else math.radians(35.0)
        rates = np.linspace(0.0, math.radians(30.0), 3001)
        demand = np.abs(np.array([st.characteristic(float(r)) for r in rates]))
        beyond = np.flatnonzero(demand > 1.5 * abs(st.K) * full)
        rates = rates[: beyond[0] + 1] if beyond.size else rates
        n2, n3, n5 = st.n2, st.n3, st.n5
        linear_slope = st.characteristic_slope(0.0)
        slope = np.abs(np.array([st.characteristic_slope(float(r)) for r in rates]) - linear_slope)
        time_scale = abs(st.T) if isinstance(st, NomotoFirstOrder) else abs(st.T1 + st.T2)
        worst = int(np.argmax(slope))
        stiffness = float(slope[worst]) / time_scale
        substep = seaway.max_substep(self.motions.roll_period)
        if not stiffness * substep <= 1.0:
            raise ValueError(f"the steering characteristic (n2 = {n2:.6g} s, n3 = {n3:.6g} s^2, n5 = "
                             f"{n5:.6g} s^4) is too stiff to integrate at {rates[worst]:.3g} rad/s (up "
                             f"to 1.5 x full rudder): |H'(r) - n1| / T = {stiffness:.3g} 1/s over "
                             f"substeps of {substep:.3g} s (T_phi / 12) must stay below 1; smaller "
                             "nonlinear terms or a larger time constant")

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Ship:
        """Read a ship file (TOML; the format of ``plant.shipfile``), every key checked.

        Parameters
        ----------
        path : str or os.PathLike
            The file.

        Returns
        -------
        Ship

        Raises
        ------
        ValueError
            A file that cannot be read or is not TOML, an unknown or missing key, or a value of
            the wrong type or out of range; the message names the file and the key.
        """
        return shipfile.read_ship(path, cls)

    def to_toml(self, path: str | os.PathLike[str] | None = None) -> str:
        """Write the ship as a ship file (TOML), and return its text.

        Parameters
        ----------
        path : str or os.PathLike, optional
            Where to write; None only returns the text.

        Returns
        -------
        str
            The file's text.
        """
        return shipfile.write_ship(self, path)

    @property
    def length_over_speed(self) -> float:
        """L / U, s: the time scale of the IMO manoeuvring criteria."""
        return self.length / self.speed

    @property
    def turn_heel_gain(self) -> float:
        """k_turn U, s: static heel per rate of turn, -k_turn U r (rad per rad/s)."""
        return self.motions.turn_heel_gain * self.speed

    @property
    def rudder_heel_gain(self) -> float:
        """k_rudder: static heel per rad of rudder (inward), rad/rad."""
        return self.motions.rudder_heel_gain(self.length, self.speed)

    def steady_heel(self, rudder: float) -> float:
        """Heel in the steady linear turn with rudder angle ``rudder`` (rad), rad.

        phi_ss = (k_rudder - k_turn U K) delta, with r_ss = K delta the steady rate of turn of
        the linear (n1 = 1, n3 = 0) model. Only meaningful for a directionally stable ship.
        """
        rudder = real_scalar("rudder", rudder)
        return (self.rudder_heel_gain - self.turn_heel_gain * self.steering.K) * rudder

    def transfer_function(self) -> control.TransferFunction:
        """Linear transfer function of gear and steering, rudder command (rad) -> heading (rad).

        The gear contributes its lag 1 / (1 + T_gear s); its angle and rate limits are
        nonlinear and left out.
        """
        return self.gear.transfer_function() * self.steering.transfer_function()
