"""The steering gear: rudder angle limit, rudder rate limit and a first-order lag.

The commanded rudder angle delta_c passes a first-order lag with time
constant T_gear, whose rate is limited to +-rate_limit, and the result is
limited to +-rudder_limit::

    delta' = sat_rate( (sat_angle(delta_c) - delta) / T_gear )

With T_gear = 0 the gear moves at its full rate towards the command (a
bang-bang servo) and stops on it. SOLAS II-1/29 requires a main steering gear
to move the rudder from 35 deg on one side to 30 deg on the other in at most
28 s, hence the default rate (65 deg / 28 s, about 2.32 deg/s).

Over a step dt with the command held, the gear's end point is exact
(:func:`rudder_end`): without lag, delta(dt) = clip(sat(delta_c), delta -
R dt, delta + R dt); with a lag, a ramp at the rate limit while |error| >
R T_gear, then the exponential (:func:`lagged_rudder_end`). Both are plain
Python on floats that numba compiles (plant.step and the environments'
step call them).

Units: rad and rad/s; time constant in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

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
    def rudder_jumps(self) -> bool:
        """True when the rudder reaches the command at once: no rate limit and no lag.

        plant.step then holds the rudder at its end value over the step (a zero-order hold);
        otherwise the rudder ramps from its start to its end value (a first-order hold).
        """
        return math.isinf(self.rate_limit) and self.time_constant == 0.0

    def terms(self, dt: float) -> GearTerms:
        """The constants of the gear's end point over a step ``dt`` (s, > 0), for ``plant.gear.rudder_end``.

        Parameters
        ----------
        dt : float
            Step, s.

        Returns
        -------
        GearTerms
            Python floats and bools.
        """
        dt = real_scalar("dt", dt, positive=True)
        rate, tg = self.rate_limit, self.time_constant
        lagged = tg > 0.0
        finite = math.isfinite(rate)
        return GearTerms(
            limit=self.rudder_limit,
            rate_step=rate * dt,
            lagged=lagged,
            # the error below which the lag, not the rate limit, governs; huge for no rate limit
            switch=(rate * tg if finite else 1e300) if lagged else 0.0,
            decay=float(np.exp(-dt / tg)) if lagged else 0.0,
            inv_rate=1.0 / rate if lagged and finite else 0.0,
            inv_tg=1.0 / tg if lagged else 0.0,
            dt=dt,
            jumps=self.rudder_jumps,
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


class GearTerms(NamedTuple):
    """A steering gear's constants over one step dt (:meth:`SteeringGear.terms`)."""

    limit: float
    """Rudder angle limit, rad (inf for none)."""
    rate_step: float
    """Rate limit times dt, R dt, rad (inf for none)."""
    lagged: bool
    """Whether the gear has a lag (T_g > 0)."""
    switch: float
    """R T_g, rad: the error below which the lag governs (1e300 without a rate limit; 0 without lag)."""
    decay: float
    """exp(-dt / T_g) (0 without lag)."""
    inv_rate: float
    """1 / R, s/rad (0 without a rate limit or without lag)."""
    inv_tg: float
    """1 / T_g, 1/s (0 without lag)."""
    dt: float
    """The step, s."""
    jumps: bool
    """SteeringGear.rudder_jumps: no rate limit and no lag."""


def rudder_end(rudder, command, gear):
    """The rudder angle after one step of the gear, from ``rudder`` with ``command`` held.

    Parameters
    ----------
    rudder, command : float
        The rudder angle now and the command, rad.
    gear : GearTerms
        The gear's constants for the step.

    Returns
    -------
    float
        The rudder angle at t + dt, rad: the command limited to +-limit, then reached at the rate
        limit (no lag) or along the lagged gear's exact path (:func:`lagged_rudder_end`).
    """
    limit = gear.limit
    target = min(max(command, -limit), limit)
    if gear.lagged:
        return lagged_rudder_end(rudder, target, gear.switch, gear.decay, gear.inv_rate, gear.rate_step,
                                 gear.inv_tg, gear.dt)
    return min(max(target, rudder - gear.rate_step), rudder + gear.rate_step)


def lagged_rudder_end(rudder, target, switch, decay, inv_rate, rate_dt, inv_tg, dt):
    """The rudder angle after dt of a gear with lag T_g and rate limit R, from ``rudder`` towards ``target``.

    Parameters
    ----------
    rudder, target : float
        The rudder angle now and the (angle-limited) command, rad.
    switch : float
        R T_g, rad: the error below which the lag, not the rate limit, governs (1e300 without a
        rate limit).
    decay : float
        exp(-dt / T_g).
    inv_rate, rate_dt, inv_tg : float
        1 / R (s/rad; 0 without a rate limit), R dt (rad), 1 / T_g (1/s).
    dt : float
        Step, s.

    Returns
    -------
    float
        The rudder angle at t + dt, rad: the pure lag e(dt) = e0 exp(-dt / T_g) while |e0| <= R T_g;
        else a ramp at the rate limit until |e| = R T_g at t1 = (|e0| - R T_g) / R, then the lag.
    """
    e0 = target - rudder
    ae = abs(e0)
    if ae <= switch:
        e1 = e0 * decay
    else:
        sg = 1.0 if e0 > 0 else -1.0
        t1 = (ae - switch) * inv_rate
        if t1 >= dt:
            e1 = e0 - sg * rate_dt
        else:
            e1 = sg * switch * np.exp((min(max(t1, 0.0), dt) - dt) * inv_tg)
    return target - e1
