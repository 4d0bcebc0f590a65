"""The PD autopilot in a turn: it follows the reference, with the turn's rudder fed forward.

When the environment's course change follows a reference (envs.TurnReference: the ordered
course psi_d moves at the preset rate to the set course), the autopilot (the theory page 'Turns
at a preset rate', docs/theory/turns.md) commands::

    delta_c = -Kp (e + Td v + z / Ti) + delta_ff,      clipped to +-rudder_limit

with e = psi - psi_d the error to the reference (the environment's observation 0), v the
derivative signal of r - r_d (the PD's derivative filter, if any, acting on it) and the
feed-forward rudder of the turn, the first-order Nomoto model T r' + H(r) = K delta solved for
the rudder along the reference::

    delta_ff = (H(r_d) + T rdot_d) / K

H the ship's steering characteristic (plant.nomoto: H(r) = n1 r for a linear model, the nonlinear
presets' own curve otherwise) and T the model's time constant (T1 + T2 - T3 of a second-order
model, its low-frequency equivalent). Along the reference of a linear first-order ship this rudder
alone keeps e = 0; the PD then acts only on what the model leaves (the second-order lag, the
gear, the waves, the compass).

The reference's rate r_d and acceleration rdot_d are read from the environment's info
(``reference_rate``, ``reference_acceleration``, with ``set_course`` and ``ordered_course``): the
environment computes the reference once, also when it is driven by a schedule of set courses (an
APB log), and a policy that read them from its own copy could drift from it. Behind a wave filter
(autopilot.FilteredPD) the filter sees the heading against the set course, a fixed course as its
design assumes (psi - psi_set = e + psi_d - psi_set), and the PD its output less psi_d - psi_set.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., Wiley
(2021), ch. 12 (reference feed-forward through the ship's model); K. Nomoto et al. (1957) and
N. H. Norrbin (1963) for the model inverted (plant.nomoto).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from compass.frames import wrap_angle
from plant.nomoto import NomotoFirstOrder, NomotoSecondOrder, SteeringModel

from .._checks import real_array
from .controller import OBS_COURSE_ERROR, OBS_RATE_OF_TURN, OBS_SIZE, HoldsPD, PDAutopilot, PDPolicy

REFERENCE_KEYS = ("ordered_course", "set_course", "reference_rate", "reference_acceleration")
"""The info a :class:`autopilot.TurningPolicy` reads (rad, rad/s, rad/s^2); without the last three (an
environment without a turn) it is the plain PD."""


def feed_forward(steering: SteeringModel, rate: ArrayLike, acceleration: ArrayLike) -> NDArray[np.float64]:
    """The rudder that keeps the first-order Nomoto model on a reference, (H(r_d) + T rdot_d) / K, rad.

    Parameters
    ----------
    steering : plant.NomotoFirstOrder or plant.NomotoSecondOrder
        The ship's model: K (1/s), T (s; T1 + T2 - T3 for a second-order one) and its characteristic H.
    rate : array_like
        The reference's rate of turn r_d, rad/s.
    acceleration : array_like
        Its angular acceleration rdot_d, rad/s^2.

    Returns
    -------
    ndarray
        delta_ff, rad (broadcast over the arguments).
    """
    if not isinstance(steering, NomotoFirstOrder | NomotoSecondOrder):
        raise TypeError(f"steering must be a plant Nomoto model, got {type(steering).__name__}")
    r = real_array("rate", rate)
    a = real_array("acceleration", acceleration)
    t = steering.T if isinstance(steering, NomotoFirstOrder) else steering.equivalent_time_constant
    return np.asarray((steering.characteristic(r) + t * a) / steering.K, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class TurningPD(HoldsPD):
    """A PD autopilot (or one behind a wave filter) that follows a turn's reference.

    Parameters
    ----------
    autopilot : PDAutopilot or autopilot.FilteredPD
        The PD law (its gains, filter, integral and rudder limit), or the PD behind a wave filter.
    steering : plant.NomotoFirstOrder or plant.NomotoSecondOrder
        The ship's steering model, inverted for the feed-forward
        (:func:`autopilot.control.turning.feed_forward`).

    Raises
    ------
    TypeError
        Another kind of autopilot or model.
    """

    autopilot: Any
    steering: SteeringModel

    def __post_init__(self) -> None:
        if not isinstance(self.autopilot, PDAutopilot) and not (
                isinstance(getattr(self.autopilot, "controller", None), PDAutopilot)
                and hasattr(self.autopilot, "wave_filter")):
            raise TypeError("autopilot must be a PDAutopilot or a FilteredPD, got "
                            f"{type(self.autopilot).__name__}")
        if not isinstance(self.steering, NomotoFirstOrder | NomotoSecondOrder):
            raise TypeError(f"steering must be a plant Nomoto model, got {type(self.steering).__name__}")

    @property
    def controller(self) -> PDAutopilot:
        """The PD law."""
        return self.autopilot if isinstance(self.autopilot, PDAutopilot) else self.autopilot.controller

    @property
    def rudder_limit(self) -> float:
        """The PD's rudder limit, rad."""
        return self.controller.rudder_limit

    def feed_forward(self, rate: ArrayLike, acceleration: ArrayLike) -> NDArray[np.float64]:
        """The turn's rudder (:func:`autopilot.control.turning.feed_forward` of the steering model), rad."""
        return feed_forward(self.steering, rate, acceleration)

    def command(self, error: ArrayLike, rate: ArrayLike, reference_rate: ArrayLike = 0.0,
                reference_acceleration: ArrayLike = 0.0) -> NDArray[np.float64] | float:
        """The command of a memoryless PD on the reference, rad.

        ``clip(-Kp (e + Td (r - r_d)) + delta_ff)``; ``error`` e = psi - psi_d (rad), ``rate`` the
        measured r (rad/s), ``reference_rate`` r_d (rad/s), ``reference_acceleration`` rdot_d
        (rad/s^2).
        """
        r = real_array("rate", rate) - real_array("reference_rate", reference_rate)
        return self.controller.command(error, r, self.feed_forward(reference_rate, reference_acceleration))

    def policy(self, rudder_limit: ArrayLike | None = None, dt: float | None = None,
               ship: Any = None) -> TurningPolicy:
        """This autopilot as a policy of the environments' observations and infos
        (:class:`autopilot.TurningPolicy`)."""
        return TurningPolicy(self, rudder_limit=rudder_limit, dt=dt, ship=ship)


class TurningPolicy:
    """A :class:`autopilot.TurningPD` as a callable ``policy(observation, info) -> action``.

    ``observation`` as :class:`autopilot.PDPolicy` takes it ((6,) or (N, 6)); ``info`` the
    environment's info of that observation (a dict of floats, or of (N,) arrays), of which
    :data:`autopilot.control.turning.REFERENCE_KEYS` are read. Without the reference's keys (an
    environment without a turn) the policy is the plain PD (or FilteredPD). State, ``reset(mask)``
    and the action as :class:`autopilot.PDPolicy` (behind a wave filter: its policy's).

    Parameters
    ----------
    autopilot : TurningPD
        The autopilot to run.
    rudder_limit : float or array_like, optional
        rad; default the controller's.
    dt : float, optional
        s; needed for a PD with state, checked against a wave filter's.
    ship : plant.Ship, optional
        Checked against a wave filter's design.
    """

    reads_info = True
    """Call it with the info too: ``policy(observation, info)``."""

    def __init__(self, autopilot: TurningPD, rudder_limit: ArrayLike | None = None, dt: float | None = None,
                 ship: Any = None) -> None:
        if not isinstance(autopilot, TurningPD):
            raise TypeError(f"autopilot must be a TurningPD, got {type(autopilot).__name__}")
        self.autopilot = autopilot
        inner = autopilot.autopilot
        self._filter = None
        if not isinstance(inner, PDAutopilot):  # a FilteredPD: its policy's filter, the PD here
            self._filter = inner.policy(rudder_limit=rudder_limit, dt=dt, ship=ship)
            dt = self._filter.dt
        self._pd = PDPolicy(autopilot.controller, rudder_limit=rudder_limit, dt=dt)

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Restart all ships (mask None) or those where ``mask`` is True (see autopilot.PDPolicy)."""
        if self._filter is not None:
            self._filter.reset(mask)
        self._pd.reset(mask)

    def __call__(self, observation: ArrayLike, info: Mapping[str, Any] | None = None) -> NDArray[np.float32]:
        obs = real_array("observation", observation)
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}), got {obs.shape}")
        n = 1 if obs.ndim == 1 else obs.shape[0]
        turning = info is not None and all(k in info for k in REFERENCE_KEYS)
        if turning:
            rd, ad, shift = (np.broadcast_to(real_array(k, info[k]).reshape(-1), (n,)) for k in
                             ("reference_rate", "reference_acceleration", "ordered_course"))
            shift = np.asarray(wrap_angle(shift - real_array("set_course", info["set_course"]).reshape(-1)))
        else:
            rd = ad = shift = np.zeros(n)
        x = obs.reshape(n, OBS_SIZE).copy()
        if self._filter is not None:  # the filter sees the heading against the set course
            x[:, OBS_COURSE_ERROR] = np.asarray(wrap_angle(x[:, OBS_COURSE_ERROR] + shift))
            x = self._filter.filter(x)
            x[:, OBS_COURSE_ERROR] = x[:, OBS_COURSE_ERROR] - shift
        x[:, OBS_RATE_OF_TURN] = x[:, OBS_RATE_OF_TURN] - rd
        ff = self.autopilot.feed_forward(rd, ad) if turning else np.zeros(n)
        if obs.ndim == 1:
            return self._pd(x[0], feed_forward=ff[0])
        return self._pd(x, feed_forward=ff)
