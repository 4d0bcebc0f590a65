"""The PD autopilot behind a wave filter, and its batched policy for the environments.

:class:`FilteredPD` composes a :class:`autopilot.PDAutopilot` with a wave filter
(:class:`autopilot.HeadingObserver` or :class:`autopilot.NotchFilter`, autopilot/seaway/wave_filter.py):
each control period the filter turns the measurements into the course error and rate of turn the
PD acts on. The composition stays in autopilot: the environments know no controller.

The policy (:class:`FilteredPDPolicy`) keeps, per ship of the batch, the filter's state, the
unwrapped course error (the filter is linear and must not see the +-pi jump of a wrapped error)
and the filter design for that ship's course. The course is read from the first observation of
an episode: the observation holds the compass course error e = zeta_c + D - psi_ref and the sine
and cosine of zeta_c + D, so psi_ref = atan2(sin, cos) - e exactly. Designs are cached per course
rounded to ``course_resolution`` (1 deg by default: the encounter frequency of the sea's peak moves
by omega_p^2 U sin(mu) / g per radian of course, about 1 % per degree for the Mariner in a rough sea),
so a batch of ships on random courses costs one design per distinct course.
The PD's own state (derivative filter, integral) is a :class:`autopilot.PDPolicy` inside.

The equations, their sources and the tests that check them: the theory page 'The heading observer and
the seaway cost' (docs/theory/observer.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

import plant
from compass.frames import wrap_angle

from .._checks import real_array, real_scalar
from ..control.controller import OBS_COURSE_ERROR, OBS_RATE_OF_TURN, OBS_SIZE, HoldsPD, PDAutopilot, PDPolicy
from .notch import NotchFilter
from .observer import HeadingObserver, rudder_held

OBS_RUDDER = 2
OBS_SIN_HEADING = 3
OBS_COS_HEADING = 4

DEFAULT_COURSE_RESOLUTION = math.radians(1.0)
"""Courses within this of each other share one filter design in the policy, rad."""

WAVE_FILTERS = (HeadingObserver, NotchFilter)


@dataclass(frozen=True, eq=False)
class FilteredPD(HoldsPD):
    """A PD autopilot acting on the output of a wave filter.

    Parameters
    ----------
    controller : PDAutopilot
        The PD law (its derivative filter and integral act on the filter's output). Array gains steer a
        batch of ships (one per ship, as for PDAutopilot); the seaway cost needs scalar ones.
    wave_filter : HeadingObserver or NotchFilter
        The filter, designed for the ship, sea and control period the autopilot will sail.

    Raises
    ------
    TypeError
        Other types.
    """

    controller: PDAutopilot
    wave_filter: HeadingObserver | NotchFilter

    def __post_init__(self) -> None:
        if not isinstance(self.controller, PDAutopilot):
            raise TypeError(f"controller must be a PDAutopilot, got {type(self.controller).__name__}")
        if not isinstance(self.wave_filter, WAVE_FILTERS):
            raise TypeError(
                f"wave_filter must be a HeadingObserver or a NotchFilter, got "
                f"{type(self.wave_filter).__name__}"
            )

    @property
    def rudder_limit(self) -> float:
        """The PD's rudder limit, rad."""
        return self.controller.rudder_limit

    def check_ship(self, ship: plant.Ship, dt: float | None = None) -> None:
        """Raise ValueError unless the filter was designed for ``ship``'s steering model (and ``dt``).

        Parameters
        ----------
        ship : plant.Ship
            The ship to be steered.
        dt : float, optional
            Its control period, s.
        """
        f = self.wave_filter
        if not isinstance(ship, plant.Ship):
            raise TypeError(f"ship must be a plant.Ship, got {type(ship).__name__}")
        if isinstance(f, HeadingObserver) and (
            f.ship.steering != ship.steering or rudder_held(f.ship) != rudder_held(ship)
        ):
            raise ValueError(
                f"wave_filter: the observer was designed for the steering model of "
                f"{f.ship.name or 'another ship'} ({f.ship.steering!r}), not for "
                f"{ship.name or 'this ship'}'s ({ship.steering!r}): design it for this ship"
            )
        if isinstance(f, NotchFilter) and f.ship.speed != ship.speed:
            raise ValueError(
                f"wave_filter: the notch was designed for a ship at {f.ship.speed!r} m/s, this one "
                f"sails at {ship.speed!r} m/s (another encounter frequency)"
            )
        if dt is not None and real_scalar("dt", dt, positive=True) != f.dt:
            raise ValueError(
                f"dt={dt!r} s differs from the wave filter's control period {f.dt!r} s: design the "
                "filter for the environment's dt"
            )

    def policy(
        self, rudder_limit: ArrayLike | None = None, dt: float | None = None, ship: plant.Ship | None = None
    ) -> FilteredPDPolicy:
        """This autopilot as a policy for the environments (see :class:`FilteredPDPolicy`).

        Parameters
        ----------
        rudder_limit : float or array_like, optional
            The ship's rudder limit, rad. Default: the controller's.
        dt : float, optional
            The environment's control period, s; checked against the filter's.
        ship : plant.Ship, optional
            The environment's ship; checked against the filter's design.

        Returns
        -------
        FilteredPDPolicy
        """
        if ship is not None:
            self.check_ship(ship, dt)
        elif dt is not None:
            real_scalar("dt", dt, positive=True)
            if dt != self.wave_filter.dt:
                raise ValueError(
                    f"dt={dt!r} s differs from the wave filter's control period "
                    f"{self.wave_filter.dt!r} s: design the filter for the environment's dt"
                )
        return FilteredPDPolicy(self, rudder_limit=rudder_limit)


class FilteredPDPolicy:
    """A :class:`FilteredPD` as a callable from observations to actions, batched over ships.

    Observation layout (envs): ``[0]`` compass course error (rad), ``[1]`` measured rate of turn
    (rad/s), ``[2]`` rudder angle (rad), ``[3]``, ``[4]`` sine and cosine of the compass heading
    referenced to true north; actions as :class:`autopilot.PDPolicy` (fraction of the rudder
    limit, (N, 1) float32).

    State per ship: the wave filter's state, the unwrapped course error, the design for its course
    and the PD's state. It starts at the first call after construction or :meth:`reset`, from that
    call's observation (the first of an episode): the filter at rest on it
    (``initial_state``), the design for the ordered course the observation implies. ``reset(mask)``
    restarts the chosen ships at the next call; with a vector environment's next-step autoreset,
    pass the ships whose last step ended their episode before calling the policy on the
    observation of their new episode.

    Parameters
    ----------
    autopilot : FilteredPD
        The wave filter and PD controller to run; its filter's control period ``dt`` (s) is the
        policy's.
    rudder_limit : float or array_like, optional
        Rad (> 0); default the controller's.
    course_resolution : float, optional
        Rad (> 0); see the module docstring.
    """

    def __init__(
        self,
        autopilot: FilteredPD,
        rudder_limit: ArrayLike | None = None,
        course_resolution: float = DEFAULT_COURSE_RESOLUTION,
    ) -> None:
        if not isinstance(autopilot, FilteredPD):
            raise TypeError(f"autopilot must be a FilteredPD, got {type(autopilot).__name__}")
        self.autopilot = autopilot
        self.dt = autopilot.wave_filter.dt
        self.course_resolution = real_scalar("course_resolution", course_resolution, positive=True)
        self._pd = PDPolicy(autopilot.controller, rudder_limit=rudder_limit, dt=self.dt)
        self._designs: dict[int, tuple] = {}
        self._state: NDArray[np.float64] | None = None
        self._key: NDArray[np.int64] | None = None
        self._restart: NDArray[np.bool_] | None = None
        self._last_error: NDArray[np.float64] | None = None
        self._unwrapped: NDArray[np.float64] | None = None
        self._mats: tuple | None = None

    @property
    def state(self) -> NDArray[np.float64] | None:
        """The filter states, (N, n) (None before the first call)."""
        return self._state

    def design(self, course: float) -> HeadingObserver | NotchFilter:
        """The wave filter used for a ship on ``course`` (rad): the design at the rounded course."""
        return self._design(self._course_key(np.array([course]))[0])[0]

    def _course_key(self, course: NDArray[np.float64]) -> NDArray[np.int64]:
        steps = round(2.0 * math.pi / self.course_resolution)
        return np.mod(np.rint(course / self.course_resolution).astype(np.int64), steps)

    def _design(self, key: int) -> tuple:
        key = int(key)
        if key not in self._designs:
            f = self.autopilot.wave_filter.for_course(float(wrap_angle(key * self.course_resolution)))
            self._designs[key] = (f, f.matrices)
        return self._designs[key]

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Restart all ships (mask None) or those where ``mask`` is True, at the next call."""
        if mask is None or self._state is None:
            self._state = self._key = self._restart = None
            self._pd.reset()
            return
        m = np.asarray(mask, dtype=bool)
        if m.shape != self._key.shape:
            raise ValueError(f"mask must have the batch shape {self._key.shape}, got {m.shape}")
        self._restart = m if self._restart is None else (self._restart | m)
        self._pd.reset(m)

    @staticmethod
    def _courses(obs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The ordered courses the observations imply, rad: atan2(sin, cos) of the heading minus the error."""
        course = wrap_angle(
            np.arctan2(obs[:, OBS_SIN_HEADING], obs[:, OBS_COS_HEADING]) - obs[:, OBS_COURSE_ERROR]
        )
        return np.asarray(course, dtype=np.float64).reshape(-1)

    def _start(self, rows: NDArray[np.intp], obs: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        """Start ships ``rows``: their course from the observation, design, filter at rest, unwrapping."""
        keys = self._course_key(self._courses(obs[rows]))
        self._key[rows] = keys
        for key in np.unique(keys):
            f, _ = self._design(key)
            sel = rows[keys == key]
            self._state[sel] = f.initial_state(meas[sel])
        self._last_error[rows] = obs[rows, OBS_COURSE_ERROR]
        self._unwrapped[rows] = obs[rows, OBS_COURSE_ERROR]
        self._mats = None

    def _matrices(self) -> tuple:
        """(A, B, C, D) shared by all ships (one design), or stacked per ship (N, ., .)."""
        if self._mats is None:
            keys = np.unique(self._key)
            if keys.size == 1:
                self._mats = (False, self._design(keys[0])[1])
            else:
                stack = [self._design(k)[1] for k in self._key]
                self._mats = (True, tuple(np.stack([getattr(m, name) for m in stack]) for name in "abcd"))
        return self._mats

    def __call__(self, observation: ArrayLike) -> NDArray[np.float32]:
        """The actions for ``observation`` ((6,) or (N, 6)): the PD on the filtered observation."""
        filtered = self.filter(observation)
        return self._pd(filtered)

    def filter(self, observation: ArrayLike) -> NDArray[np.float64]:
        """Advance the wave filters by one sample; the observation with the PD's inputs in columns 0 and 1.

        Parameters
        ----------
        observation : array_like, shape (6,) or (N, 6)

        Returns
        -------
        ndarray, float64, the shape of ``observation``
            Column 0 the filtered course error (rad), column 1 the filtered rate of turn (rad/s), the
            rest as observed.
        """
        obs = real_array("observation", observation)
        single = obs.ndim == 1
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_SIZE:
            raise ValueError(f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}), got {obs.shape}")
        obs2 = obs.reshape(-1, OBS_SIZE)
        n = obs2.shape[0]
        e_wrapped = obs2[:, OBS_COURSE_ERROR]
        if self._state is None:
            first = self._course_key(np.atleast_1d(self._courses(obs2[:1])))[0]
            self._state = np.zeros((n, self._design(first)[1].n_states))
            self._key = np.zeros(n, dtype=np.int64)
            self._last_error = np.zeros(n)
            self._unwrapped = np.zeros(n)
            fresh = np.arange(n)
        else:
            if self._key.shape != (n,):
                raise ValueError(
                    f"observation batch of {n} differs from the policy state of {self._key.size} "
                    "ships: call reset() first"
                )
            self._unwrapped = self._unwrapped + wrap_angle(e_wrapped - self._last_error)
            self._last_error = e_wrapped.copy()
            fresh = np.flatnonzero(self._restart) if self._restart is not None else np.zeros(0, np.intp)
            self._restart = None
        meas = np.empty((n, 3))
        meas[:, 1] = obs2[:, OBS_RATE_OF_TURN]
        meas[:, 2] = obs2[:, OBS_RUDDER]
        if fresh.size:
            meas[fresh, 0] = e_wrapped[fresh]
            self._start(fresh, obs2, meas)
        meas[:, 0] = self._unwrapped
        per_ship, mats = self._matrices()
        s = self._state
        if per_ship:
            a, b, c, d = mats
            u = np.einsum("nij,nj->ni", c, s) + np.einsum("nij,nj->ni", d, meas)
            self._state = np.einsum("nij,nj->ni", a, s) + np.einsum("nij,nj->ni", b, meas)
        else:
            u = s @ mats.c.T + meas @ mats.d.T
            self._state = s @ mats.a.T + meas @ mats.b.T
        filtered = obs2.copy()
        filtered[:, OBS_COURSE_ERROR] = u[:, 0]
        filtered[:, OBS_RATE_OF_TURN] = u[:, 1]
        return filtered[0] if single else filtered
