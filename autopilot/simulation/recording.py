"""Recorded course changes on the co-simulation: every info quantity of every step, and its figures.

Where :mod:`autopilot.simulation.rollout` accumulates statistics online over many candidates and
seeds, a :class:`Recording` keeps the whole time series of a few ships (for a figure, an NMEA log
or the summary of one run): one batched :class:`envs.CourseKeepingVectorEnv`, sub-environment i
seeded with seed + i, stepped for exactly one episode. The predicted steady course error is the
deviation at the compass heading steered (the theory page 'Deviation coefficients',
docs/theory/deviation.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

import compass
import envs

WAVE_COMPONENTS = 64
"""Sinusoids of a recorded run's sea (the environments' default is 16). A recording is one seed, and a
sea of few sinusoids scatters between seeds: in stern-quartering seas the 99th percentile over seeds
of a PD-steered ship's course-error variance is 2.3 times the continuous sea's with 16 components and
1.4 times with 64 (benchmarks/sparse_sea.py; plant.waves's sampling bins)."""

SEAWAY_SETTLE = 200.0
"""Seconds left out at the start of each episode when the seaway cost is measured on a recording."""


@dataclasses.dataclass(frozen=True)
class Recording:
    """Recorded course changes of a batch of ships on the co-simulation (rad, s; rows = ships).

    Parameters
    ----------
    info : dict of str to ndarray
        ``info[key]`` has shape (n_ships, steps + 1): the reset values, then one column per step
        (the keys of envs.INFO_KEYS, and with a turn or a course schedule
        envs.turns.REFERENCE_INFO_KEYS).
    cost : ndarray, shape (n_ships,)
        J = sum of the step costs of each ship, rad^2 s.
    config : envs.CourseKeepingConfig
        The environments' configuration.
    rate : ndarray, shape (n_ships, steps + 1), optional
        The measured rate of turn the autopilot saw (observation 1), rad/s.
    """

    info: dict[str, NDArray[np.float64]]
    cost: NDArray[np.float64]
    config: Any
    rate: NDArray[np.float64] | None = None

    @property
    def time(self) -> NDArray[np.float64]:
        """Time of each column, s."""
        return self.info["time"][0]

    def summary(self, row: int, settle_from: float) -> dict[str, float]:
        """Figures of ship ``row``: J and the course keeping after ``settle_from`` s (angles in deg).

        Parameters
        ----------
        row : int
            The ship.
        settle_from : float
            Start of the course-keeping figures, s.

        Returns
        -------
        dict of str to float
            J and its parts (rad^2 s), the overshoot (fraction of the course change), mean and RMS
            of the true and compass course errors, deviation, heeling error, roll, rudder and
            rudder rate (deg, deg/s), and the time at the gear limit (s).
        """
        deg = math.degrees
        info = {k: v[row] for k, v in self.info.items()}
        t = info["time"]
        keep = t >= settle_from
        e = info["true_error"][keep]
        ce = info["compass_error"][keep]
        rud = info["rudder"]
        rate = np.diff(rud) / np.diff(t)
        change = info["ordered_course"][0] - info["true_heading"][0]
        e_all = info["true_error"]
        if "set_course" in info:  # a turn's ordered course starts on the heading: measure from the set course
            change = float(compass.wrap_angle(info["set_course"][0] - info["true_heading"][0]))
            e_all = np.asarray(compass.wrap_angle(info["true_heading"] - info["set_course"]))
        # Overshoot beyond the new course, as a fraction of the course change (0 if it never crosses).
        over = max(0.0, float(np.max(np.sign(change) * e_all))) / abs(change) if change else 0.0
        limit = self.config.rudder_limit
        return {
            "J": float(self.cost[row]),
            "J_error": float(np.sum(self.info["cost_error"][row])),
            "J_rudder": float(np.sum(self.info["cost_rudder"][row])),
            "overshoot": over,
            "mean_true_error_deg": deg(float(np.mean(e))),
            "rms_true_error_deg": deg(float(np.sqrt(np.mean(e**2)))),
            "mean_compass_error_deg": deg(float(np.mean(ce))),
            "rms_compass_error_deg": deg(float(np.sqrt(np.mean(ce**2)))),
            "deviation_deg": deg(float(np.mean(info["deviation"][keep]))),
            "heeling_error_rms_deg": deg(float(np.sqrt(np.mean(info["heeling_error"][keep] ** 2)))),
            "heeling_error_max_deg": deg(float(np.max(np.abs(info["heeling_error"][keep])))),
            "roll_rms_deg": deg(float(np.sqrt(np.mean(info["roll"][keep] ** 2)))),
            "rudder_rms_deg": deg(float(np.sqrt(np.mean(rud[keep] ** 2)))),
            "rudder_max_deg": deg(float(np.max(np.abs(rud)))),
            "rudder_rate_rms_deg_s": deg(float(np.sqrt(np.mean(rate[keep[1:]] ** 2)))),
            "time_at_rudder_limit_s": float(np.sum(np.abs(rud[1:]) >= limit * (1 - 1e-3)) * self.config.dt),
            "time_at_rudder_limit_after_60s_s": float(
                np.sum((np.abs(rud[1:]) >= limit * (1 - 1e-3)) & (t[1:] > 60.0)) * self.config.dt),
        }


def progress_units(steps: int) -> int:
    """Units of progress :func:`record_course_change` reports for an episode of ``steps`` steps.

    Parameters
    ----------
    steps : int
        Steps of the episode.

    Returns
    -------
    int
    """
    chunk = max(steps // 50, 1)
    return (steps // chunk) * chunk


def record_course_change(controller: Any, episodes: int, seed: int, env_keywords: Mapping[str, Any],
                         progress: Any = None) -> Recording:
    """Steer ``episodes`` ships through the course change of ``env_keywords`` with ``controller``.

    Parameters
    ----------
    controller : PDAutopilot, FilteredPD or TurningPD
        Anything with ``policy(rudder_limit=, dt=)``; a policy whose ``reads_info`` is True is called
        with the info too (autopilot.TurningPolicy).
    episodes : int
        Ships, sub-environment i seeded with ``seed + i``.
    seed : int
        The first seed.
    env_keywords : mapping
        Keywords of envs.CourseKeepingVectorEnv (its scenario the course change).
    progress : tqdm-like, optional
        Its ``update(n)`` is told of every fiftieth of the episode (:func:`progress_units` units in
        all; its total is the caller's, who may record several runs on one bar).

    Returns
    -------
    Recording
    """
    env = envs.CourseKeepingVectorEnv(num_envs=episodes, **env_keywords)
    try:
        policy = controller.policy(rudder_limit=env.config.rudder_limit, dt=env.config.dt)
        reads_info = getattr(policy, "reads_info", False)
        obs, info = env.reset(seed=seed)
        steps = env.max_episode_steps
        record = {k: np.empty((episodes, steps + 1)) for k in env.info_keys}
        for k in env.info_keys:
            record[k][:, 0] = info[k]
        rate = np.empty((episodes, steps + 1))
        rate[:, 0] = obs[:, 1]
        cost = np.zeros(episodes)
        chunk = max(steps // 50, 1)
        for i in range(steps):
            obs, reward, _, _, info = env.step(policy(obs, info) if reads_info else policy(obs))
            cost -= reward
            for k in env.info_keys:
                record[k][:, i + 1] = info[k]
            rate[:, i + 1] = obs[:, 1]
            if progress is not None and (i + 1) % chunk == 0:
                progress.update(chunk)
        return Recording(record, cost, env.config, rate)
    finally:
        env.close()


def steady_course_error(config: Any, ordered_course: float) -> float:
    """True course error, rad, of a ship whose autopilot holds the compass on ``ordered_course``.

    The autopilot steers compass heading + declination onto the ordered course, so the magnetic
    compass heading is z = ordered - D and the ship's true heading is ordered + dev(z): the
    steady true course error is the deviation at that compass heading, from the exact relation
    (compass.exact_deviation) for the configuration's magnetism and field.

    Parameters
    ----------
    config : envs.CourseKeepingConfig
        The configuration (its ship magnetism and earth's field).
    ordered_course : float
        rad.

    Returns
    -------
    float
        rad.
    """
    co = config.magnetism.coefficients(config.field)
    z = compass.wrap_angle(ordered_course - config.field.declination)
    return float(compass.exact_deviation(co, z, reference="compass"))
