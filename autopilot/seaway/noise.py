"""The white noise of the measurements the autopilot uses: the compass heading and the rate gyro.

The wave filters (observer.py, notch.py) and the seaway cost (cost.py) take these standard
deviations; autopilot.simulation.sensing measures them on an environment's configured sensors.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._checks import real_scalar


@dataclass(frozen=True)
class SensorNoise:
    """White-noise standard deviations of the measurements the autopilot uses.

    Parameters
    ----------
    heading : float
        Compass heading, rad per sample (>= 0).
    rate : float
        Rate gyro, rad/s per sample (>= 0); 0 without a gyro.
    rate_gyro : bool
        Whether the rate of turn comes from a gyro (else from the differenced compass heading).
    """

    heading: float
    rate: float
    rate_gyro: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "heading", real_scalar("heading", self.heading, nonnegative=True))
        object.__setattr__(self, "rate", real_scalar("rate", self.rate, nonnegative=True))
        if not isinstance(self.rate_gyro, bool):
            raise TypeError(f"rate_gyro must be a bool, got {self.rate_gyro!r}")
