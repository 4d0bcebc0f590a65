"""The steering gear: rudder angle limit, rudder rate limit and a first-order lag.

The commanded rudder angle delta_c passes a first-order lag with time
constant T_gear, whose rate is limited to +-rate_limit, and the result is
limited to +-rudder_limit::

    delta' = sat_rate( (sat_angle(delta_c) - delta) / T_gear )

With T_gear = 0 the gear moves at its full rate towards the command (a
bang-bang servo) and stops on it. SOLAS II-1/29 requires a main steering gear
to move the rudder from 35 deg on one side to 30 deg on the other in at most
28 s, hence the default rate (65 deg / 28 s, about 2.32 deg/s).

Units: rad and rad/s; time constant in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ._checks import real_scalar

if TYPE_CHECKING:  # python-control is imported where a transfer function is built, not by
    import control  # "import plant" (an environment worker never needs it)

DEFAULT_RUDDER_LIMIT = math.radians(35.0)
"""Rudder angle limit of a typical merchant ship, rad (35 deg)."""

DEFAULT_RATE_LIMIT = math.radians(35.0 + 30.0) / 28.0
"""SOLAS hard-over rate: 35 deg to 30 deg the other side in 28 s, rad/s (about 2.32 deg/s)."""


@dataclass(frozen=True)
class SteeringGear:
    """Rudder angle and rate limits and a first-order lag.

    Parameters
    ----------
    rudder_limit : float, optional
        Largest rudder angle either side, rad (0 < limit <= pi/2: a rudder turned beyond 90 deg
        steers the other way; +inf for no limit, an analysis gear). Default 35 deg.
    rate_limit : float, optional
        Largest rudder rate, rad/s (> 0; +inf for none). Default 65 deg / 28 s.
    time_constant : float, optional
        Time constant of the gear's first-order lag, s (>= 0). Default 0: the
        gear follows the command as fast as its rate limit allows.
    """

    rudder_limit: float = DEFAULT_RUDDER_LIMIT
    rate_limit: float = DEFAULT_RATE_LIMIT
    time_constant: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rudder_limit", "rate_limit"):
            value = real_scalar(name, getattr(self, name), positive=True, allow_inf=True)
            object.__setattr__(self, name, value)
        if math.isfinite(self.rudder_limit) and self.rudder_limit > 0.5 * math.pi:
            raise ValueError(f"rudder_limit must be at most pi/2 rad (90 deg; rad, not deg) or inf for no "
                             f"limit, got {self.rudder_limit!r} ({math.degrees(self.rudder_limit):.4g} deg)")
        object.__setattr__(
            self, "time_constant", real_scalar("time_constant", self.time_constant, nonnegative=True)
        )

    @classmethod
    def ideal(cls) -> SteeringGear:
        """A gear for analysis: no limits, no lag (the rudder equals the command)."""
        return cls(rudder_limit=math.inf, rate_limit=math.inf, time_constant=0.0)

    @property
    def is_ideal(self) -> bool:
        """True when the gear has neither limits nor lag."""
        return (
            math.isinf(self.rudder_limit) and math.isinf(self.rate_limit) and self.time_constant == 0
        )

    @property
    def is_linear(self) -> bool:
        """True when the gear is at most a linear lag (no angle or rate limit)."""
        return math.isinf(self.rudder_limit) and math.isinf(self.rate_limit)

    @property
    def hard_over_time(self) -> float:
        """Time to move from +rudder_limit to -(rudder_limit - 5 deg) at the rate limit, s.

        For the defaults this is SOLAS's 35 deg to 30 deg the other side: 28 s.
        """
        swing = 2.0 * self.rudder_limit - math.radians(5.0)
        return swing / self.rate_limit

    def transfer_function(self) -> control.TransferFunction:
        """Linear transfer function from commanded to actual rudder angle.

        ``1 / (1 + T_gear s)``, or 1 for a gear without lag. The limits are
        nonlinear and left out.
        """
        import control

        if self.time_constant == 0.0:
            return control.tf([1.0], [1.0])
        return control.tf([1.0], [self.time_constant, 1.0])
