"""What an environment's sensors tell the autopilot: its compass's and gyro's noise, its heeling error.

The wave filters and the seaway cost need numbers for the measurement noise and for the compass's
heeling error at the roll period. This module takes them from an environment configuration
(:class:`envs.CourseKeepingConfig`) rather than from a formula restated here:

- :func:`autopilot.sensor_noise`: the standard deviation of the compass heading's noise on a course, by
  reading the configured compass (its magnetometer and inclinometer with their noise, its heading
  mode and ship magnetism: compass.ElectronicCompass) many times on the level ship and taking the
  spread of the readings; the rate gyro's is its configured noise (or none: a "compass" rate
  source has no gyro);
- :func:`autopilot.expected_heeling_error`: the RMS of the heeling error (noise-free compass heading heeled
  minus upright, the environments' ``info["heeling_error"]``) the configured compass shows on a
  course in the configured sea, measured on the co-simulation itself with a plain PD keeping the
  course (the roll is the waves', whatever the rudder does).

Both are estimates from samples, with a fixed seed (deterministic): 20,000 readings give the noise
to about 0.5 %, two 600 s episodes the heeling error to a few per cent.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import compass
import envs

from .._checks import real_scalar
from ..control.loop import linearised
from ..control.tuning import tune
from ..seaway.noise import SensorNoise
from ..seaway.observer import MIN_HEADING_NOISE, MIN_RATE_NOISE, NO_HEELING_ERROR, HeadingObserver

NOISE_SAMPLES = 20000
"""Compass readings per noise estimate."""

HEELING_SETTLE = 60.0
"""Seconds left out at the start of each heeling-error episode (the roll builds up from rest)."""


def _check_config(config: object) -> envs.CourseKeepingConfig:
    if not isinstance(config, envs.CourseKeepingConfig):
        raise TypeError(f"config must be an envs.CourseKeepingConfig, got {type(config).__name__}")
    return config


def sensor_noise(
    config: envs.CourseKeepingConfig, course: float = 0.0, samples: int = NOISE_SAMPLES, seed: int = 0
) -> SensorNoise:
    """The compass heading's and the rate gyro's noise in the configuration, on ``course``.

    Parameters
    ----------
    config : envs.CourseKeepingConfig
        The environment's configuration: its compass (field, ship's magnetism, magnetometer,
        inclinometer, heading mode, calibration) and its rate source and gyro.
    course : float, optional
        True heading of the level ship, rad. Default 0.
    samples : int, optional
        Readings of the compass (>= 100). Default 20,000.
    seed : int, optional
        Seed of the readings' noise. Default 0.

    Returns
    -------
    SensorNoise
        Standard deviation of the compass heading about its circular mean, rad per sample; the
        rate gyro's noise, rad/s per sample (0 when the rate source is the differenced compass
        heading); and whether the rate comes from a gyro.
    """
    cfg = _check_config(config)
    psi = real_scalar("course", course)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 100:
        raise ValueError(f"samples must be an int >= 100, got {samples!r}")
    cmp = compass.ElectronicCompass(
        cfg.field, cfg.magnetism, cfg.magnetometer, cfg.inclinometer, cfg.heading_mode, cfg.calibration
    )
    heads = np.asarray(
        cmp.heading(np.full(samples, psi), np.zeros(samples), np.zeros(samples), np.random.default_rng(seed))
    )
    centre = float(np.angle(np.mean(np.exp(1j * heads))))
    spread = float(np.std(compass.wrap_angle(heads - centre)))
    gyro = cfg.rate_source == "gyro"
    return SensorNoise(spread, cfg.gyro.noise if gyro else 0.0, gyro)


def expected_heeling_error(
    config: envs.CourseKeepingConfig,
    course: float = 0.0,
    controller: object = None,
    episodes: int = 2,
    duration: float = 600.0,
    seed: int = 0,
) -> float:
    """RMS of the compass's heeling error on ``course`` in the configuration's sea, rad.

    Runs ``episodes`` episodes of ``duration`` s of the co-simulation on the course (no course
    change; the compass's sensors noise-free, since the heeling error is defined without noise),
    steered by ``controller`` (default: the ship's analytic PD optimum), and takes the RMS of
    ``info["heeling_error"]`` after the first 60 s.

    Parameters
    ----------
    config : envs.CourseKeepingConfig
        The environment's configuration (ship, sea, compass, time step); its sensors' noise is set
        to zero and its scenario to a fixed course for the measurement.
    course : float, optional
        Ordered course, rad. Default 0.
    controller : PDAutopilot or FilteredPD, optional
        What keeps the course. Default None: the PD that :func:`autopilot.tune` finds for the
        configuration's ship (with the Norrbin term n3 set to 0 for a nonlinear gear).
    episodes : int, optional
        Number of episodes run side by side (>= 1). Default 2 (seeds ``seed``, ``seed + 1``).
    duration : float, optional
        Length of each episode, s (> 60). Default 600.
    seed : int, optional
        First seed. Default 0.

    Returns
    -------
    float
        RMS heeling error, rad (0 in calm water or for a compass without heeling error).
    """
    cfg = _check_config(config)
    psi = real_scalar("course", course)
    duration = real_scalar("duration", duration, positive=True)
    if duration <= HEELING_SETTLE:
        raise ValueError(f"duration must exceed {HEELING_SETTLE:g} s, got {duration!r}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    if cfg.sea_state.significant_height == 0.0:
        return 0.0
    if controller is None:
        result = tune(linearised(cfg.ship))
        controller = result.controller
    kw = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}
    kw.pop("episode_steps")
    card = kw.pop("deviation_card")
    if card is not None:
        kw.pop("magnetism")
        kw["deviation_card"] = card
    kw.update(
        magnetometer=dataclasses.replace(cfg.magnetometer, noise=0.0),
        inclinometer=None
        if cfg.inclinometer is None
        else dataclasses.replace(cfg.inclinometer, roll_noise=0.0, pitch_noise=0.0),
        scenario=envs.Scenario.fixed(psi, 0.0),
        episode_duration=duration,
    )
    # the configuration was accepted, so its field was too (a field in the WMM's blackout zone only with
    # allow_blackout, which a configuration does not keep)
    env = envs.CourseKeepingVectorEnv(num_envs=episodes, allow_blackout=True, **kw)
    try:
        policy = controller.policy(rudder_limit=cfg.rudder_limit, dt=cfg.dt)
        obs, info = env.reset(seed=seed)
        total, count = 0.0, 0
        for _ in range(env.max_episode_steps):
            obs, _, _, _, info = env.step(policy(obs))
            if info["time"][0] > HEELING_SETTLE:
                total += float(np.sum(info["heeling_error"] ** 2))
                count += episodes
    finally:
        env.close()
    return math.sqrt(total / count) if count else 0.0


def heading_observer(
    config: envs.CourseKeepingConfig, course: float = 0.0, *, heeling_error: float | None = None,
    **options: object,
) -> HeadingObserver:
    """The Kalman heading observer for an environment configuration on ``course``.

    Ship, sea state and dt are the configuration's; the rate gyro is used when the rate source is
    "gyro"; the noise is measured on the configured sensors (:func:`autopilot.sensor_noise`, floored at
    0.01 deg and 0.001 deg/s: a Kalman filter needs a non-singular measurement noise); the heeling
    error's RMS is measured on the co-simulation on the course (:func:`autopilot.expected_heeling_error`)
    unless given.

    Parameters
    ----------
    config : envs.CourseKeepingConfig
        The environment's configuration.
    course : float, optional
        The course the observer is designed for, rad. Default 0.
    heeling_error : float, optional
        RMS of the compass's heeling error, rad (>= 0). Default: measured.
    **options
        Further HeadingObserver parameters (wave_damping, bias_intensity, ...).

    Returns
    -------
    HeadingObserver
        Designed for the configuration's ship, sea and dt on ``course``, with its sensors' noise
        and heeling error.
    """
    noise = sensor_noise(config, course)
    heel = expected_heeling_error(config, course) if heeling_error is None else heeling_error
    if heel < NO_HEELING_ERROR:  # an exact tilt compensation's rounding: no heeling-error model
        heel = 0.0
    kw: dict[str, object] = {
        "rate_gyro": noise.rate_gyro,
        "heading_noise": max(noise.heading, MIN_HEADING_NOISE),
        "heeling_error": heel,
    }
    if noise.rate_gyro:
        kw["rate_noise"] = max(noise.rate, MIN_RATE_NOISE)
    kw.update(options)
    return HeadingObserver(config.ship, config.sea_state, config.dt, course, **kw)
