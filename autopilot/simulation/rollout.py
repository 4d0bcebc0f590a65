"""Batched rollouts of the PD autopilot on the co-simulation, and the statistics a study needs.

The one place where autopilot drives envs: a :class:`RolloutGroup` is one environment
configuration (keywords of :class:`envs.CourseKeepingVectorEnv`) and a set of candidate PD
controllers (arrays of gains); each candidate sails every episode of a seed list, so a group of
M candidates and E seeds is ONE :class:`envs.CourseKeepingVectorEnv` of M x E sub-environments,
sub-environment m * E + e seeded with ``seeds[e]``. Common random numbers: every candidate of
every group sees, for episode e, the same Generator, hence the same initial heading and course
change, waves and sensor noise (the environments draw their random numbers whatever the
actions and the sensors' noise levels: envs/cosim.py, "Random numbers"). Differences between
candidates are then differences of the controller, not of luck.

Several groups (e.g. the ordered courses and heading modes of a study, which the environments
take as configuration) are stepped in lockstep, each a vector environment, so that the Python
overhead per step is one step call per group.

Statistics are accumulated online each step (no (T, N) trajectory is stored), per
sub-environment, as float64 arrays (see :class:`RolloutStats`). The cost J is minus the return:
``J = sum over steps of (cost_error + cost_rudder) = integral (e_true^2 + lambda delta^2) dt``
with the TRUE course error (envs.CourseKeepingEnv, "Rewards").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral
from typing import Any

import numpy as np
from numpy.typing import NDArray

import envs
from compass.frames import wrap_angle

from ..control.controller import PDAutopilot, PDPolicy
from ..control.turning import TurningPD, TurningPolicy
from ..seaway.filtered import FilteredPD
from .alarms import AlarmSettings, RolloutAlarms

SATURATION_TOLERANCE = 1e-9
"""Relative closeness to a gear limit counted as saturated (the gear clips exactly at its limit)."""

Progress = Callable[[int, int], Any] | Any | None


def check_seeds(seeds: object, name: str = "seeds") -> tuple[int, ...]:
    """``seeds`` as a non-empty tuple of distinct non-negative ints, else a clear error."""
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a sequence of non-negative ints (one per episode), got {seeds!r}")
    out = []
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, Integral | np.integer) or int(s) < 0:
            raise TypeError(f"{name} must hold non-negative ints, got {s!r} in {seeds!r}")
        out.append(int(s))
    if not out:
        raise ValueError(f"{name} must hold at least one seed (episodes >= 1), got {seeds!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{name} must be distinct (a repeated seed repeats the same episode), got {seeds!r}")
    return tuple(out)


def episode_seeds(episodes: object, seed: object, seeds: object = None) -> tuple[int, ...]:
    """The episodes' seeds: ``seeds`` if given, else ``seed, seed + 1, ..., seed + episodes - 1``.

    Raises
    ------
    ValueError, TypeError
        episodes < 1 or not an int, seed not a non-negative int, seeds invalid, or both given and
        ``len(seeds) != episodes``.
    """
    if seeds is not None:
        out = check_seeds(seeds)
        if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, Integral)
                                     or int(episodes) != len(out)):  # None: take the seeds' number
            raise ValueError(f"episodes={episodes!r} differs from the number of seeds ({len(out)}): give one "
                             "or make them agree")
        return out
    if isinstance(episodes, bool) or not isinstance(episodes, Integral):
        raise TypeError(f"episodes must be an int >= 1, got {episodes!r}")
    if int(episodes) < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, Integral) or int(seed) < 0:
        raise TypeError(f"seed must be a non-negative int, got {seed!r}")
    return tuple(range(int(seed), int(seed) + int(episodes)))


class ProgressReporter:
    """Adapts ``progress`` (None, a callable ``progress(done, total)`` or a tqdm-like object) to counts.

    A tqdm-like object (anything with ``update``) gets ``update(n)`` for each unit done and, when it
    has a ``total`` attribute, the total (which may grow); a callable gets ``(done, total)``.
    """

    def __init__(self, progress: Progress, total: int) -> None:
        if progress is not None and not callable(progress) and not hasattr(progress, "update"):
            raise TypeError(f"progress must be None, a callable progress(done, total) or an object with "
                            f"update(n) (e.g. tqdm), got {progress!r}")
        self.progress = progress
        self.done = 0
        self.total = int(total)
        self._set_total()

    def _set_total(self) -> None:
        p = self.progress
        if p is not None and hasattr(p, "update") and hasattr(p, "total"):
            try:
                p.total = self.total
                if hasattr(p, "refresh"):
                    p.refresh()
            except (AttributeError, TypeError):
                pass

    def grow(self, total: int) -> None:
        """Raise the expected total (a search that needs more batches than planned)."""
        if total > self.total:
            self.total = int(total)
            self._set_total()

    def advance(self, n: int = 1) -> None:
        """Report n more units done."""
        self.done += n
        self.grow(self.done)
        p = self.progress
        if p is None:
            return
        if hasattr(p, "update"):
            p.update(n)
        else:
            p(self.done, self.total)


@dataclass(frozen=True)
class RolloutGroup:
    """One environment configuration and the candidate controllers that sail it.

    Parameters
    ----------
    env_kwargs : mapping
        Keywords of :class:`envs.CourseKeepingVectorEnv` (validated there).
    gains, derivative_times : array_like, shape (M,)
        The candidates' Kp (rad/rad) and Td (s).
    controller_options : mapping, optional
        Further :class:`autopilot.PDAutopilot` keywords shared by the candidates (``derivative_filter``,
        ``integral_time``); the rudder limit is always the ship's.
    wave_filter : HeadingObserver or NotchFilter, optional
        A wave filter the candidates steer behind (autopilot.FilteredPD), designed for this
        configuration's ship, sea and dt; None (default): the plain PD.
    alarms : autopilot.simulation.alarms.AlarmSettings, optional
        Watch the off-heading alarm and the heading monitor in the statistics window (the
        ``*_alarm`` statistics); None (default): not watched (nan).

    In a configuration with a turn (``env_kwargs["turn"]``, an envs.TurnReference) the candidates
    follow its reference with the feed-forward rudder (autopilot.TurningPD).
    """

    env_kwargs: Mapping[str, Any]
    gains: NDArray[np.float64]
    derivative_times: NDArray[np.float64]
    controller_options: Mapping[str, Any] = field(default_factory=dict)
    wave_filter: Any = None
    alarms: AlarmSettings | None = None

    def __post_init__(self) -> None:
        kp = np.atleast_1d(np.asarray(self.gains, dtype=np.float64))
        td = np.atleast_1d(np.asarray(self.derivative_times, dtype=np.float64))
        if kp.ndim != 1 or kp.shape != td.shape or kp.size == 0:
            raise ValueError(f"gains and derivative_times must be non-empty 1-d arrays of one shape, got "
                             f"{kp.shape} and {td.shape}")
        if not (np.all(np.isfinite(kp)) and np.all(kp > 0) and np.all(np.isfinite(td)) and np.all(td >= 0)):
            raise ValueError(f"gains must be finite and > 0, derivative_times finite and >= 0, got "
                             f"{kp!r} and {td!r}")
        object.__setattr__(self, "gains", kp)
        object.__setattr__(self, "derivative_times", td)
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        object.__setattr__(self, "controller_options", dict(self.controller_options))
        if self.alarms is not None and not isinstance(self.alarms, AlarmSettings):
            raise TypeError(f"alarms must be None or an AlarmSettings, got {type(self.alarms).__name__}")

    @property
    def candidates(self) -> int:
        """Number of candidate controllers M."""
        return int(self.gains.size)


@dataclass(frozen=True)
class RolloutStats:
    """Per-episode statistics of one group: every array has shape (M, E), candidates x episodes.

    The "window" is the part of each episode after ``settle_time`` (s): the steady state of a
    study. Angles in rad, rates in rad/s, costs in rad^2 s.

    Attributes
    ----------
    cost : ndarray
        J = integral of (e_true^2 + lambda delta^2) dt over the episode.
    cost_error, cost_rudder : ndarray
        Its two parts, integral of e_true^2 dt and of lambda delta^2 dt.
    true_error_mean, true_error_rms : ndarray
        Mean and RMS of the true course error psi - psi_ref in the window.
    heading_error_mean, heading_error_std : ndarray
        Mean and standard deviation of the compass's heading error (compass heading - true
        heading, the instrument's error: minus the deviation plus heeling error and noise) in the window.
    deviation_mean : ndarray
        Mean of the env's noise-free upright deviation at the ship's heading, in the window.
    heading_noise_rms : ndarray
        RMS of what the sensors' noise adds to the compass heading in the window: the heading
        error less its noise-free part (heeling error - deviation, from the env's info).
    heeling_error_rms : ndarray
        RMS of the noise-free heeling error (compass heading heeled minus upright) in the window.
    heeling_error_period : ndarray
        Its mean period from its zero crossings, s (nan when it does not cross zero twice).
    roll_rms : ndarray
        RMS of the true roll in the window.
    rudder_rms, rudder_rate_rms : ndarray
        RMS of the rudder angle and of its rate (difference over dt) over the whole episode.
    rudder_saturation, rate_saturation : ndarray
        Fraction of the steps with the rudder at its angle limit, and with it moving at its rate
        limit (over the whole episode).
    off_heading_alarm, heading_monitor_alarm : ndarray
        Seconds during which the off-heading alarm and the heading monitor's alarm are raised in
        the window (autopilot.simulation.alarms; nan when the group watches no alarms).
    """

    cost: NDArray[np.float64]
    cost_error: NDArray[np.float64]
    cost_rudder: NDArray[np.float64]
    true_error_mean: NDArray[np.float64]
    true_error_rms: NDArray[np.float64]
    heading_error_mean: NDArray[np.float64]
    heading_error_std: NDArray[np.float64]
    deviation_mean: NDArray[np.float64]
    heading_noise_rms: NDArray[np.float64]
    heeling_error_rms: NDArray[np.float64]
    heeling_error_period: NDArray[np.float64]
    roll_rms: NDArray[np.float64]
    rudder_rms: NDArray[np.float64]
    rudder_rate_rms: NDArray[np.float64]
    rudder_saturation: NDArray[np.float64]
    rate_saturation: NDArray[np.float64]
    off_heading_alarm: NDArray[np.float64]
    heading_monitor_alarm: NDArray[np.float64]

    def candidate(self, m: int) -> RolloutStats:
        """The statistics of candidate m alone (arrays of shape (1, E))."""
        return RolloutStats(**{k: getattr(self, k)[m:m + 1] for k in self.__dataclass_fields__})


class _Accumulator:
    """Online sums of one vector environment's sub-environments."""

    def __init__(self, env: envs.CourseKeepingVectorEnv, settle_time: float,
                 alarms: AlarmSettings | None = None, seeds: Sequence[int] = ()) -> None:
        n = env.num_envs
        self.alarms = None if alarms is None else RolloutAlarms(alarms, seeds, env.max_episode_steps)
        cfg = env.config
        self.n = n
        self.dt = cfg.dt
        self.settle_time = settle_time
        self.rudder_limit = cfg.ship.gear.rudder_limit
        self.rate_step = cfg.ship.gear.rate_limit * cfg.dt
        z = np.zeros
        self.cost_error, self.cost_rudder = z(n), z(n)
        self.e_sum, self.e_sq = z(n), z(n)
        self.h_sum, self.h_sq = z(n), z(n)
        self.dev_sum, self.noise_sq = z(n), z(n)
        self.heel_sq, self.roll_sq = z(n), z(n)
        self.heel_cross = np.zeros(n, dtype=np.int64)
        self.heel_first, self.heel_last = np.full(n, np.nan), np.full(n, np.nan)
        self.d_sq, self.rate_sq = z(n), z(n)
        self.sat, self.rate_sat = z(n), z(n)
        self.steps, self.window = 0, 0
        self.prev_delta: NDArray[np.float64] | None = None
        self.prev_heel: NDArray[np.float64] | None = None

    def start(self, info: Mapping[str, NDArray[np.float64]]) -> None:
        self.prev_delta = np.asarray(info["rudder"], dtype=np.float64).copy()

    def add(self, info: Mapping[str, NDArray[np.float64]]) -> None:
        self.steps += 1
        self.cost_error += info["cost_error"]
        self.cost_rudder += info["cost_rudder"]
        delta = info["rudder"]
        self.d_sq += delta * delta
        dd = delta - self.prev_delta
        self.rate_sq += dd * dd
        self.prev_delta = delta
        if math.isfinite(self.rudder_limit):
            self.sat += np.abs(delta) >= self.rudder_limit * (1.0 - SATURATION_TOLERANCE)
        if math.isfinite(self.rate_step):
            self.rate_sat += np.abs(dd) >= self.rate_step * (1.0 - SATURATION_TOLERANCE)
        if info["time"][0] <= self.settle_time + 1e-9 * self.dt:
            return
        self.window += 1
        if self.alarms is not None:
            self.alarms.update(self.steps, info)
        e = info["true_error"]
        self.e_sum += e
        self.e_sq += e * e
        h = wrap_angle(info["compass_heading"] - info["true_heading"])
        self.h_sum += h
        self.h_sq += h * h
        dev = info["deviation"]
        self.dev_sum += dev
        heel = info["heeling_error"]
        noise = wrap_angle(h - heel + dev)
        self.noise_sq += noise * noise
        self.heel_sq += heel * heel
        self.roll_sq += info["roll"] ** 2
        if self.prev_heel is not None:
            crossed = (heel > 0.0) != (self.prev_heel > 0.0)
            if crossed.any():
                t = info["time"]
                self.heel_cross += crossed
                self.heel_first = np.where(crossed & np.isnan(self.heel_first), t, self.heel_first)
                self.heel_last = np.where(crossed, t, self.heel_last)
        self.prev_heel = heel.copy()

    def stats(self, m: int, e: int) -> RolloutStats:
        def shape(v: NDArray) -> NDArray[np.float64]:
            return np.asarray(v, dtype=np.float64).reshape(m, e)

        steps = max(self.steps, 1)
        w = self.window
        nan = np.full(self.n, np.nan)
        if w:
            e_mean, h_mean = self.e_sum / w, self.h_sum / w
            e_rms = np.sqrt(self.e_sq / w)
            h_std = np.sqrt(np.maximum(self.h_sq / w - h_mean * h_mean, 0.0))
            dev, heel_rms, roll_rms = self.dev_sum / w, np.sqrt(self.heel_sq / w), np.sqrt(self.roll_sq / w)
            noise_rms = np.sqrt(self.noise_sq / w)
        else:
            e_mean = h_mean = e_rms = h_std = dev = heel_rms = roll_rms = noise_rms = nan
        if self.alarms is not None:
            off_heading, monitor = self.alarms.off_heading.seconds(), self.alarms.monitor.seconds()
        else:
            off_heading = monitor = nan
        crossings = self.heel_cross - 1
        with np.errstate(invalid="ignore", divide="ignore"):
            period = np.where(crossings >= 1, 2.0 * (self.heel_last - self.heel_first)
                              / np.maximum(crossings, 1), np.nan)
        return RolloutStats(
            cost=shape(self.cost_error + self.cost_rudder), cost_error=shape(self.cost_error),
            cost_rudder=shape(self.cost_rudder), true_error_mean=shape(e_mean), true_error_rms=shape(e_rms),
            heading_error_mean=shape(h_mean), heading_error_std=shape(h_std), deviation_mean=shape(dev),
            heading_noise_rms=shape(noise_rms),
            heeling_error_rms=shape(heel_rms), heeling_error_period=shape(period), roll_rms=shape(roll_rms),
            rudder_rms=shape(np.sqrt(self.d_sq / steps)),
            rudder_rate_rms=shape(np.sqrt(self.rate_sq / steps) / self.dt),
            rudder_saturation=shape(self.sat / steps), rate_saturation=shape(self.rate_sat / steps),
            off_heading_alarm=shape(off_heading), heading_monitor_alarm=shape(monitor),
        )


def make_env(env_kwargs: Mapping[str, Any], num_envs: int) -> envs.CourseKeepingVectorEnv:
    """The vector environment of a group, its configuration errors re-raised naming env_kwargs."""
    try:
        return envs.CourseKeepingVectorEnv(num_envs=num_envs, **env_kwargs)
    except TypeError as exc:
        raise TypeError(f"env_kwargs: {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"env_kwargs: {exc}") from exc


def check_env_kwargs(env_kwargs: Mapping[str, Any]) -> envs.CourseKeepingConfig:
    """Validate a group's keywords of envs.CourseKeepingVectorEnv without building the environment.

    The configuration keywords are resolved by ``envs.CourseKeepingConfig.from_keywords`` (what
    the environment does first); ``max_episode_steps`` and ``render_mode``, the vector
    environment's own, are checked as it checks them. Building the environment (its ship batch,
    waves and compiled-step buffers) costs some ten times more and is left to the worker.

    Parameters
    ----------
    env_kwargs : mapping
        The keywords (not ``num_envs``: a rollout sets it).

    Returns
    -------
    envs.CourseKeepingConfig
        The resolved configuration.

    Raises
    ------
    ValueError, TypeError
        A bad keyword, the message starting ``env_kwargs:``.
    """
    if not isinstance(env_kwargs, Mapping):
        raise TypeError(f"env_kwargs must be a mapping of envs.CourseKeepingVectorEnv keywords, got "
                        f"{env_kwargs!r}")
    kw = dict(env_kwargs)
    if "num_envs" in kw:
        raise ValueError(f"env_kwargs must not hold 'num_envs' (a rollout sets it), got {kw['num_envs']!r}")
    steps = kw.pop("max_episode_steps", None)
    render_mode = kw.pop("render_mode", None)
    try:
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, Integral) or steps < 1):
            raise ValueError(f"max_episode_steps must be None or an int >= 1, got {steps!r}")
        envs.course_keeping.check_render_mode(render_mode)
        return envs.CourseKeepingConfig.from_keywords(**kw)
    except TypeError as exc:
        raise TypeError(f"env_kwargs: {exc}") from exc
    except ValueError as exc:
        raise ValueError(f"env_kwargs: {exc}") from exc


def run_groups(groups: Sequence[RolloutGroup], seeds: Sequence[int], *,
               settle_time: float | None = None, on_tick: Callable[[], Any] | None = None,
               ticks: int = 0, group_seeds: Sequence[Sequence[int]] | None = None) -> list[RolloutStats]:
    """Sail every candidate of every group through every episode; return each group's statistics.

    Parameters
    ----------
    groups : sequence of RolloutGroup
        The configurations and their candidates. All must have the same number of steps per
        episode (they are stepped in lockstep).
    seeds : sequence of int
        One seed per episode; candidate m, episode e is seeded with ``seeds[e]`` (common random
        numbers).
    settle_time : float, optional
        Start of the statistics window, s. Default: half the episode.
    on_tick : callable, optional
        Called ``ticks`` times, evenly spread over the episode (for a progress bar).
    ticks : int, optional
        How many times to call ``on_tick``.
    group_seeds : sequence of sequences of int, optional
        One seed list per group, replacing ``seeds`` for it (a sweep's piece sails some of the
        episodes); E is then that group's number of seeds.

    Returns
    -------
    list of RolloutStats
        One per group, arrays of shape (M, E).
    """
    seeds = check_seeds(seeds)
    if group_seeds is None:
        per_group = [seeds] * len(groups)
    else:
        per_group = [check_seeds(s, "group_seeds") for s in group_seeds]
        if len(per_group) != len(groups):
            raise ValueError(f"group_seeds must hold one seed list per group ({len(groups)}), got "
                             f"{len(per_group)}")
    built = []
    for g, g_seeds in zip(groups, per_group, strict=True):
        e = len(g_seeds)
        env = make_env(g.env_kwargs, g.candidates * e)
        limit = env.config.ship.gear.rudder_limit
        kp = np.repeat(g.gains, e)
        td = np.repeat(g.derivative_times, e)
        ctrl = PDAutopilot(kp, td, rudder_limit=limit, **g.controller_options)
        pilot = ctrl if g.wave_filter is None else FilteredPD(ctrl, g.wave_filter)
        if env.config.turn is not None:  # the candidates follow the turn's reference with its feed-forward
            policy = TurningPD(pilot, env.config.ship.steering).policy(rudder_limit=limit, dt=env.config.dt,
                                                                       ship=env.config.ship)
        elif g.wave_filter is None:
            policy = PDPolicy(ctrl, rudder_limit=limit, dt=env.config.dt)
        else:
            policy = pilot.policy(rudder_limit=limit, dt=env.config.dt, ship=env.config.ship)
        built.append((env, policy))
    steps = {env.max_episode_steps for env, _ in built}
    dts = {env.config.dt for env, _ in built}
    if len(steps) > 1 or len(dts) > 1:
        raise ValueError(f"the groups must share dt and the episode length to run in lockstep, got dt "
                         f"{sorted(dts)} and steps {sorted(steps)}")
    (n_steps,), (dt,) = steps, dts
    settle = 0.5 * n_steps * dt if settle_time is None else float(settle_time)
    states = []
    for (env, _policy), g, g_seeds in zip(built, groups, per_group, strict=True):
        obs, info = env.reset(seed=list(g_seeds) * g.candidates)
        acc = _Accumulator(env, settle, g.alarms, list(g_seeds) * g.candidates)
        acc.start(info)
        states.append([obs, acc, info])
    marks = set()
    if on_tick is not None and ticks > 0:
        marks = {round((i + 1) * n_steps / ticks) for i in range(ticks)}
    try:
        for k in range(n_steps):
            for (env, policy), st in zip(built, states, strict=True):
                action = policy(st[0], st[2]) if isinstance(policy, TurningPolicy) else policy(st[0])
                obs, _, _, _, info = env.step(action)
                st[0], st[2] = obs, info
                st[1].add(info)
            if k + 1 in marks:
                on_tick()
    finally:
        for env, _ in built:
            env.close()
    return [st[1].stats(g.candidates, len(g_seeds))
            for st, g, g_seeds in zip(states, groups, per_group, strict=True)]

