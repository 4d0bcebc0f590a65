"""CourseKeepingEnv: one ship, steered through its compass, as a Gymnasium environment.

The environment is the batched co-simulation of :mod:`envs.cosim` at N = 1 (the vector
environment runs the same code at N = num_envs), configured by the keywords of
:class:`envs.config.CourseKeepingConfig` and validated at construction.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from numbers import Integral
from types import FrameType
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from numpy.typing import NDArray

from .config import EPISODE_LENGTH_KEYWORDS, CourseKeepingConfig
from .cosim import CoSim
from .streams import check_seed

RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: object) -> str | None:
    """``render_mode`` if it is None or one of RENDER_MODES, else a ValueError naming it."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {list(RENDER_MODES)}, got {render_mode!r}")
    return render_mode


def _time_limit_of_make(frame: FrameType | None) -> int | None:
    """The length of the TimeLimit that gymnasium.make, running in ``frame``, adds; None elsewhere.

    gymnasium.make adds ``TimeLimit(env, max_episode_steps)`` when its ``max_episode_steps`` is
    given (not -1), else one of the registered ``env_spec.max_episode_steps`` if any, but passes
    neither to the environment: they are read from its arguments, in the frame that is setting the
    environment's spec.
    """
    if frame is None or frame.f_code is not gym.envs.registration.make.__code__:
        return None
    steps = frame.f_locals.get("max_episode_steps")
    if steps is None:
        steps = getattr(frame.f_locals.get("env_spec"), "max_episode_steps", None)
    return None if steps is None or steps == -1 else steps


def float_actions(name: str, value: object) -> NDArray[np.float64]:
    """Rudder commands ``value`` as a float64 array, or a TypeError naming ``name``.

    Numbers (ints, floats, or an object array holding numbers) are accepted; strings, booleans,
    None and objects that are not numbers are refused, before anything is stepped.

    Parameters
    ----------
    name : str
        The argument's name, for the message ("action", "actions").
    value : array_like
        The commands, fractions of the rudder limit.

    Returns
    -------
    ndarray of float64
        Same shape as ``value``.

    Raises
    ------
    TypeError
        When ``value`` does not hold numbers.
    """
    raw = np.asarray(value)
    if raw.dtype.kind in "iuf":
        return raw.astype(np.float64, copy=False)
    if raw.dtype.kind == "O":
        try:
            converted = raw.astype(np.float64)
        except (TypeError, ValueError):
            converted = None
        if converted is not None and all(isinstance(v, int | float | np.integer | np.floating)
                                         and not isinstance(v, bool | np.bool_) for v in raw.flat):
            return converted
    raise TypeError(f"{name} must hold numbers (rudder commands, fractions of the limit in [-1, 1]), got "
                    f"{value!r} (a {type(value).__name__} of dtype {raw.dtype})")


class CourseKeepingEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """A ship on an ordered course, steered by a policy that reads an electronic compass.

    ## Description

    Each episode a ship sails at its service speed on an initial heading with the rudder
    amidships; the ordered course is changed (``scenario``) and the policy steers for
    ``episode_duration`` seconds through waves (``sea_state``). The policy sees what an autopilot
    sees: the compass, a rate of turn, the rudder angle and the roll. The reward is minus the
    autopilot's cost, measured on the TRUE course error, so that a learned policy and the tuned PD
    autopilot of ``autopilot.tune`` are compared on one number, J.

    The compass is a simulated three-axis electronic compass: the earth's field (WMM2025 or a
    dipole) in the ship's axes, bent by the ship's own magnetism (Poisson's equations: deviation)
    and by its heel (heeling error), read by a noisy magnetometer and levelled with a noisy
    inclinometer (``heading_mode``). The heading the policy steers by is the compass (magnetic)
    heading zeta_c plus the field's known declination D, so it is referenced to true north like
    the ordered course; the deviation is not corrected. A PD autopilot that holds this heading on
    the ordered course therefore keeps a steady TRUE course error equal to the deviation at that
    heading (plus the heeling error while the ship rolls); a learned policy may learn the deviation
    from the sine and cosine of the compass heading.

    The theory behind the step and the reward: the page 'The environments' step and reward'
    (docs/theory/environment.md).

    ## Action Space

    ``Box(-1.0, 1.0, (1,), float32)``: the rudder command as a fraction of the ship's rudder limit
    (35 deg for the Mariner), positive to starboard. Actions outside [-1, 1] are clipped; a
    non-finite action raises a ValueError. The steering gear moves the rudder at its rate limit
    towards the command.

    ## Observation Space

    ``Box(low, high, (6,), float32)``, each entry clipped to its bounds:

    | Num | Observation                                                     | Min    | Max   | Unit  |
    |-----|-----------------------------------------------------------------|--------|-------|-------|
    | 0   | course error as the compass shows it, wrap(zeta_c + D - psi_ref) | -pi    | pi    | rad   |
    | 1   | measured rate of turn (rate gyro, or d/dt of the compass heading) | -pi/dt | pi/dt | rad/s |
    | 2   | rudder angle delta (positive turns to starboard)                | -limit | limit | rad   |
    | 3   | sin of the compass heading zeta_c + D                           | -1     | 1     |       |
    | 4   | cos of the compass heading zeta_c + D                           | -1     | 1     |       |
    | 5   | measured roll (inclinometer, starboard down positive)           | -pi/2  | pi/2  | rad   |

    psi_ref is the ordered course, D the field's declination, limit the rudder limit.

    Each step's ``info`` holds Python floats (rad unless noted): ``time`` (s), ``true_heading``
    psi, ``ordered_course``, ``true_error`` e_true, ``compass_heading`` zeta_c + D,
    ``compass_error`` (observation 0 unclipped), ``deviation`` (magnetic minus compass heading of
    the level, noise-free compass at this heading, east positive), ``heeling_error`` (noise-free
    compass heading heeled minus upright at this heading), ``roll``, ``pitch``, ``rudder``,
    ``cost_error`` (the step's integral of e_true^2, rad^2 s) and ``cost_rudder`` (of lambda
    delta^2, rad^2 s). With a `turn` or a `course_schedule` also ``set_course`` (the course the
    ordered course goes to), ``reference_rate`` r_d (rad/s) and ``reference_acceleration`` rdot_d
    (rad/s^2) of the reference; ``ordered_course`` is then the reference psi_d (``info_keys`` lists
    the keys).

    ## Rewards

    Each step from t to t + dt the reward is minus the step's cost,
    ``-(integral from t to t + dt of e_true^2 + lambda delta^2)``, a Python float in rad^2 s, with
    e_true = wrap(psi - psi_ref) the TRUE course error and delta the rudder angle, both in rad;
    reward = -(cost_error + cost_rudder). The error is integrated with the cubic Hermite
    interpolant of e and e' = r, the rudder along the path the steering gear follows. Minus the
    return is therefore the J = integral of (e^2 + lambda delta^2) dt that the PD autopilot's
    tuning minimises. With a `turn` psi_ref is the reference psi_d(t) and e the true error to it,
    integrated with e' = r - r_d.

    ## Starting State

    The heading is drawn uniformly from ``scenario.initial_heading`` and the ordered course is that
    heading plus a change drawn from ``scenario.course_change``; the rate of turn, the rudder, the
    roll and the pitch start at zero. The waves' phases and frequencies, and with ``randomise`` the
    deviation card and the sea state, are drawn anew each episode from the environment's random
    stream: counter-based (envs.streams, Philox4x64-10), keyed by the seed of ``reset(seed=s)``
    and counted by episode, so each later ``reset()`` starts the next episode of that seed's
    stream, and a never-seeded environment is seeded from the operating system's entropy. The
    simulation does not draw from ``np_random`` (gymnasium's Generator stays the user's).

    ## Episode End

    The episode never terminates (``terminated`` is always False: the ship has no failure state).
    It is truncated after its length in steps, given once: ``episode_duration`` (s, round(T / dt)
    steps), ``episode_steps``, or ``max_episode_steps`` (gymnasium's name: ``gymnasium.make(id,
    max_episode_steps=n)`` adds its TimeLimit of n steps and the environment takes that n);
    default 600 s at ``dt`` (600 steps of dt = 1 s, 1200 of dt = 0.5 s). Two of them that disagree
    are a ValueError naming both. The ids register no ``max_episode_steps`` (a registered number of
    steps would not follow ``dt``); ``env.spec.max_episode_steps`` says the length.

    ## Arguments

    Keywords of ``gymnasium.make("lubberline/CourseKeeping-v0", ...)``, all checked at
    construction: an invalid one raises a ValueError or TypeError naming it.

    * `render_mode`: None, "human" or "rgb_array"; "rgb_array" returns a (320, 640, 3) uint8
      frame drawn headless with matplotlib's Agg.
    * `ship`: a preset name of ``plant.presets`` (default "mariner"), the path of a ship file
      (TOML, ``plant.Ship.from_toml``) or a ``plant.Ship``; its
      rudder limit must be finite (the action scales it).
    * `field`: the earth's field, a ``compass.EarthField``. Default: WMM2025 at 51.0 N, 1.5 E on
      2026-01-01. Where its horizontal intensity is below 6 uT (near the magnetic poles) a
      ``compass.MagneticPoleWarning`` is emitted; below 2 uT (the WMM's blackout zone) it is
      refused unless `allow_blackout` is True.
    * `position`: instead of `field`, (latitude_deg, longitude_deg) for WMM2025.
    * `date`: with `position`, a ``datetime.date`` or a decimal year.
    * `magnetism`: the ship's magnetism at the compass, a ``compass.ShipMagnetism``.
    * `deviation_card`: instead of `magnetism`, a mapping of A..E in degrees (and J,
      dimensionless) or a sequence (A, B, C, D, E[, J]), turned into a ShipMagnetism by
      ``ShipMagnetism.from_coefficients``. Default card A 0.5, B 3, C -2, D 1.5, E 0.5 deg, J 1.
      Either is refused when it leaves no usable compass at the field (lambda <= 0, or a compass
      heading that does not turn once with the ship).
    * `magnetometer`: a ``compass.Magnetometer``. Default: noise 0.05 uT per axis, range +-100 uT.
      A range that the field saturates on every level heading (x or y axis) is refused; on some
      headings, an ``envs.config.MagnetometerRangeWarning``.
    * `inclinometer`: a ``compass.Inclinometer``. Default: 0.1 deg noise on roll and pitch.
    * `heading_mode`: "gimballed", "strapdown", "tilt-compensated" (default) or "calibrated".
    * `calibration`: for "calibrated", the estimated ``compass.ShipMagnetism`` to remove.
    * `sea_state`: a ``plant.SeaState``. Default: Hs 2.5 m, Tp 8 s (JONSWAP), from 045 deg.
    * `dt`: control period, s (default 1.0; from 1e-3 to 10). The ship's motion in waves does
      not depend on it (the waves are integrated exactly).
    * `episode_duration`: episode length, s (default 600).
    * `episode_steps`: instead of `episode_duration`, the episode length in steps.
    * `max_episode_steps`: the episode length in steps under gymnasium's name (what
      ``gymnasium.make``'s keyword of that name sets); beside `episode_duration` or
      `episode_steps` it must agree with them.
    * `scenario`: an ``envs.Scenario``, the initial-heading and course-change distributions.
    * `weight`: lambda of the reward, dimensionless (default 0.1; from 0 to 1e6).
    * `rate_source`: "gyro" (default) or "compass": observation 1 from a rate gyro or from the
      differentiated compass heading.
    * `gyro`: the rate gyro, an ``envs.RateGyro`` (noise and bias, rad/s).
    * `randomise`: an ``envs.Randomisation``, True (a moderate default) or None: per-episode
      randomisation of the deviation coefficients and the sea state.
    * `wave_components`: sinusoids per sea (default 16).
    * `allow_blackout`: simulate a field in the WMM's blackout zone (H < 2 uT) anyway (default
      False).
    * `turn`: an ``envs.TurnReference`` (a preset rate of turn or radius, checked against the
      ship's rudder limit): the ordered course follows the reference from the initial heading to
      the set course, at most at the preset rate and without overshoot (the theory page 'Turns at a
      preset rate', docs/theory/turns.md); None (default): the set course is ordered at once.
    * `course_schedule`: later set courses, a sequence of (time s, course rad true) with increasing
      times (``envs.course_schedule`` makes one from a log): each followed along the reference with
      a `turn`, a step without; default none. The observation space is the same with either.

    ```python
    import envs, gymnasium as gym
    env = gym.make("lubberline/CourseKeeping-v0", heading_mode="strapdown", weight=0.05)
    ```

    ## Version History

    * v0: Initial release (lubberline 0.1.0).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 4}
    _spec: EnvSpec | None = None

    def __init__(self, render_mode: str | None = None, **keywords: Any) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = CourseKeepingConfig.from_keywords(**keywords)
        self._sim = self._simulation(self.config, 1)
        # the infos' keys: envs.INFO_KEYS, with envs.turns.REFERENCE_INFO_KEYS under a turn, the track's
        # with envs.TrackKeepingEnv's simulation
        self.info_keys = self._sim.info_keys
        self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.observation_space = spaces.Box(self._sim.obs_low, self._sim.obs_high, dtype=np.float32)
        self.metadata = dict(self.metadata, render_fps=max(1, round(1.0 / self.config.dt)))
        self._rows = np.zeros(1, dtype=np.intp)
        self._action = np.zeros(1)  # the command handed to the simulation (float64, refilled each step)
        self._max_steps = self.config.episode_steps
        # The keywords that fixed the episode's length, if any (else gymnasium.make's TimeLimit may).
        self._length_keywords = {k: keywords[k] for k in EPISODE_LENGTH_KEYWORDS
                                 if keywords.get(k) is not None}
        self._started = False
        self._last_info: dict[str, float] | None = None
        self._renderer = None

    def _simulation(self, config: CourseKeepingConfig, n: int) -> CoSim:
        """The co-simulation the environment steps (a subclass may give its own)."""
        return CoSim(config, n)

    @property
    def spec(self) -> EnvSpec | None:
        """The EnvSpec gymnasium.make gave the environment, its ``max_episode_steps`` the episode's length.

        (gymnasium.make gives the environment a spec without it; filling it in makes ``env.spec``
        say the length, and ``gymnasium.make(env.spec)`` make the same environment.)
        """
        spec = self._spec
        if spec is not None and spec.max_episode_steps is None:
            spec = dataclasses.replace(spec, max_episode_steps=self._max_steps)
        return spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        # gymnasium.make sets the spec after building the environment and before adding its TimeLimit,
        # whose length it does not pass to the environment: the episode takes that length here.
        self._spec = value
        steps = _time_limit_of_make(sys._getframe(1))
        if steps is not None:
            self.match_time_limit(steps)

    def match_time_limit(self, max_episode_steps: int) -> None:
        """Make the episodes ``max_episode_steps`` steps long: the length of gymnasium.make's TimeLimit.

        gymnasium.make calls it (through the ``spec`` it sets) with its ``max_episode_steps`` (or the
        registered one): the environment then ends its episodes where the TimeLimit does. When the
        keywords gave the length (``episode_duration``, ``episode_steps`` or ``max_episode_steps``),
        the environment keeps it and a different ``max_episode_steps`` raises a ValueError naming
        both.
        """
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, Integral) \
                or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be an int >= 1, got {max_episode_steps!r}")
        steps = int(max_episode_steps)
        if steps == self._max_steps:
            return
        if self._length_keywords:
            given = ", ".join(f"{k}={v!r}" for k, v in self._length_keywords.items())
            raise ValueError(f"max_episode_steps={steps} (gymnasium's TimeLimit) and {given} (an episode of "
                             f"{self._max_steps} steps of dt = {self.config.dt:g} s) disagree: give the "
                             "episode length once, or values that agree")
        self.config = dataclasses.replace(self.config, episode_steps=steps)
        self._sim.config = self.config
        self._max_steps = steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, float]]:
        """Start an episode; ``seed`` (an integer 0 <= s < 2**128, a Python or numpy integer) seeds the
        environment's random stream and gymnasium's ``np_random`` (``options`` unused)."""
        if seed is not None:
            seed = check_seed("seed", seed)  # a Python int (gymnasium's np_random refuses numpy integers)
        super().reset(seed=seed)
        out = self._sim.reset(self._rows, seed)
        self._started = True
        info = out.floats  # one ship: the info as Python floats (a new dict)
        self._last_info = info
        if self.render_mode == "human":
            self.render()
        return out.observation[0], info

    def step(self, action: NDArray[np.float32]
             ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, float]]:
        """Advance one control period dt with the rudder command ``action`` (fraction of the limit)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
            value = float(action[0])  # the common case (the action space's own arrays), checked cheaply
        else:
            a = float_actions("action", action)
            if a.size != 1:
                raise ValueError(f"action must hold one number (shape (1,)), got shape {a.shape}")
            value = float(a.reshape(1)[0])
        if not math.isfinite(value):
            raise ValueError(f"action must be finite, got {action!r}")
        self._action[0] = value
        out = self._sim.step(self._action)
        info = out.floats  # one ship: the info as Python floats (a new dict)
        self._last_info = info
        reward = -(info["cost_error"] + info["cost_rudder"])
        truncated = self._sim.common_steps >= self._max_steps  # one ship: always a common count
        if self.render_mode == "human":
            self.render()
        return out.observation[0], reward, False, truncated, info

    def render(self) -> NDArray[np.uint8] | None:
        """The frame (rgb_array), or draw it in a window (human); None when render_mode is None."""
        from .render import prepare_renderer  # matplotlib only when something is drawn

        self._renderer = prepare_renderer(self.render_mode, self._renderer, self._last_info)
        if self._renderer is None:
            return None
        frame = self._renderer.draw(self._last_info)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Close the render window, if any (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

