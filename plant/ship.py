"""The ship: steering model, steering gear, roll/pitch model, length and speed composed.

A Ship is parameters only (a frozen dataclass); its motion is computed by the batched
stepping of dynamics.py. Sources of the models: nomoto.py, gear.py, motions.py.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from . import shipfile
from ._checks import real_scalar
from .gear import SteeringGear
from .motions import ShipMotions
from .nomoto import NomotoFirstOrder, NomotoSecondOrder

if TYPE_CHECKING:  # python-control is imported where a transfer function is built, not by
    import control  # "import plant" (an environment worker never needs it)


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
        Length between perpendiculars L, m (> 0).
    speed : float
        Service speed U, m/s (> 0), at which the steering model holds.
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
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a str, got {self.name!r}")
        if not isinstance(self.notes, str):
            raise TypeError(f"notes must be a str, got {self.notes!r}")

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
