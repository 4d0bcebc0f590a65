"""The seaway cost against long simulations: the linear loop, the sum-of-sinusoids sea, the environment."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.stats

import autopilot
import compass
import envs
import plant
from autopilot.seaway.cost import SeawayProblem, seaway_cost
from autopilot.seaway.observer import discretise, rudder_held
from compass.frames import wrap_angle

_PRESET = plant.presets.get("mariner")
# the seaway cost is the linear loop's: the ship's linear part
MARINER = plant.Ship(_PRESET.steering.linear_part(), _PRESET.gear, _PRESET.motions, _PRESET.length,
                     _PRESET.speed, _PRESET.name)
ROUGH = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))
COURSE = math.radians(30.0)
NOISE = autopilot.SensorNoise(math.radians(0.3), math.radians(0.02), True)
WIDE = math.radians(89.0)


def interval(samples, confidence=0.99):
    """Mean and half-width of its Student-t interval."""
    x = np.asarray(samples)
    return float(x.mean()), float(
        scipy.stats.t.ppf(0.5 + 0.5 * confidence, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    )


def observation(e_m, r_m, rudder, course):
    obs = np.zeros((e_m.size, 6))
    obs[:, 0], obs[:, 1], obs[:, 2] = e_m, r_m, rudder
    obs[:, 3], obs[:, 4] = np.sin(course + e_m), np.cos(course + e_m)
    return obs


def white_noise_loop(
    ship,
    controller,
    sea,
    course,
    dt,
    noise,
    *,
    weight=0.1,
    ships=32,
    duration=2000.0,
    warm=300.0,
    substeps=5,
    seed=1,
):
    """The continuous ship and shaping filter driven by white noise, stepped finely (exact over each substep),
    sampled with noisy sensors, steered by the controller's real policy; the cost integrated along the fine
    path (trapezoid for e^2, the rudder's exact ramp). It shares seaway_cost's continuous model only, not its
    discrete loop, Lyapunov equation or step integrals."""
    a_c, b_c, g_c = SeawayProblem(ship, sea, course=course, dt=dt).continuous_model()
    nc = a_c.shape[0]
    h = dt / substeps
    gear = ship.gear
    held = rudder_held(ship)
    lag = math.exp(-dt / gear.time_constant) if gear.time_constant > 0 else 0.0
    phi, g0, g1, q = discretise(a_c, b_c, g_c, np.eye(g_c.shape[1]), h, held)
    helm = sea.weather_helm * discretise(a_c, b_c, g_c, np.eye(g_c.shape[1]), h, True)[2]  # a constant moment
    w, v = np.linalg.eigh(q)
    root = v * np.sqrt(np.maximum(w, 0.0))
    rng = np.random.default_rng(seed)
    x = np.zeros((ships, nc))
    delta = np.zeros(ships)
    policy = controller.policy(rudder_limit=WIDE, dt=dt)
    total = np.zeros(ships)
    steps = round((duration + warm) / dt)
    last_e = None
    for k in range(steps):
        e_m = x[:, 0] + noise.heading * rng.standard_normal(ships)
        if noise.rate_gyro:
            r_m = x[:, 1] + noise.rate * rng.standard_normal(ships)
        else:
            r_m = np.zeros(ships) if last_e is None else (e_m - last_e) / dt
        last_e = e_m
        u = np.asarray(policy(observation(e_m, r_m, delta, course)), dtype=np.float64)[:, 0] * WIDE
        nxt = lag * delta + (1.0 - lag) * u
        cost = np.zeros(ships)
        e_prev = x[:, 0]
        for j in range(substeps):
            if held:
                da = db = nxt
            else:
                da, db = delta + (nxt - delta) * j / substeps, delta + (nxt - delta) * (j + 1) / substeps
            x = (
                x @ phi.T
                + np.outer(da, g0)
                + np.outer(db, g1)
                + helm
                + rng.standard_normal((ships, nc)) @ root.T
            )
            cost += 0.5 * h * (e_prev**2 + x[:, 0] ** 2) + weight * h * (da * da + da * db + db * db) / 3.0
            e_prev = x[:, 0]
        delta = nxt
        if k * dt >= warm:
            total += cost
    return total / duration


def pd_for(ship, **options):
    tuned = autopilot.tune(
        ship
        if ship.steering.is_linear
        else dataclasses.replace(ship, steering=dataclasses.replace(ship.steering, n3=0.0)),
        step=math.radians(30.0),
    )
    return autopilot.PDAutopilot(tuned.gain, tuned.derivative_time, rudder_limit=WIDE, **options)


CASES = {
    "kalman, rough quartering sea": lambda: (
        MARINER,
        autopilot.FilteredPD(pd_for(MARINER), autopilot.HeadingObserver(MARINER, ROUGH, 1.0, course=COURSE)),
        ROUGH,
        NOISE,
    ),
    "plain PD with derivative filter and integral, slight sea": lambda: (
        MARINER,
        pd_for(MARINER, derivative_filter=4.0, integral_time=120.0),
        plant.SeaState(1.0, 5.5, direction=math.radians(100.0), weather_helm=math.radians(2.0)),
        NOISE,
    ),
    "plain PD on the differenced compass, slight sea": lambda: (
        MARINER,
        pd_for(MARINER),
        plant.SeaState(1.0, 5.5, direction=math.radians(100.0)),
        autopilot.SensorNoise(math.radians(0.2), 0.0, False),
    ),
    "notch, lagging gear": lambda: (
        plant.presets.get("frigate-12"),
        autopilot.FilteredPD(
            pd_for(plant.presets.get("frigate-12")),
            autopilot.NotchFilter(
                plant.presets.get("frigate-12"),
                plant.SeaState(2.5, 8.0, direction=math.radians(120.0)),
                1.0,
                course=COURSE,
            ),
        ),
        plant.SeaState(2.5, 8.0, direction=math.radians(120.0)),
        NOISE,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_cost_equals_a_white_noise_simulation_of_the_loop(case):
    ship, controller, sea, noise = CASES[case]()
    predicted = seaway_cost(ship, controller, sea, course=COURSE, noise=noise)
    assert predicted.stable
    ship_linear = (
        ship
        if ship.steering.is_linear
        else dataclasses.replace(ship, steering=dataclasses.replace(ship.steering, n3=0.0))
    )
    # the integral action removes the weather helm's start-up error with a time constant of a few Ti
    rates = white_noise_loop(ship_linear, controller, sea, COURSE, 1.0, noise, warm=800.0)
    mean, half = interval(rates)
    assert abs(mean - predicted.total) <= half, (mean, half, predicted.total)


@pytest.mark.parametrize("ships", [32, pytest.param(128, marks=pytest.mark.slow)])
def test_cost_equals_plants_sum_of_sinusoids_sea(ships):
    """plant.step with plant.sample_waves's components (the real sea, not the shaping filter).

    The mean over the ships must hold the predicted cost within its 99 % interval widened by the
    shaping filter's variance error, and the interval
    must be narrow enough to mean something: its half-width under 15 % of the cost for 128 ships
    (marked slow), and for fewer ships that bound widened as the interval does, by sqrt(128 / ships).
    """
    controller = autopilot.FilteredPD(
        pd_for(MARINER), autopilot.HeadingObserver(MARINER, ROUGH, 1.0, course=COURSE)
    )
    ship = MARINER
    dt, warm, duration = 1.0, 300.0, 1500.0
    predicted = seaway_cost(ship, controller, ROUGH, course=COURSE, noise=NOISE)
    batch = plant.ShipBatch.from_ship(ship, ships, dt)
    rng = np.random.default_rng(7)
    waves = plant.sample_waves(ROUGH, batch, rng, n_components=256, course=COURSE)
    state = plant.initial_state(batch, heading=COURSE)
    policy = controller.policy(rudder_limit=ship.gear.rudder_limit, dt=dt, ship=ship)
    h22, h13, k2, k3 = 22 * dt / 210, 13 * dt / 210, 2 * dt * dt / 210, 3 * dt * dt / 210
    total = np.zeros(ships)
    saturated = 0
    for k in range(round((warm + duration) / dt)):
        e, r, d0 = state.heading - COURSE, state.yaw_rate, state.rudder
        e_m = wrap_angle(e + NOISE.heading * rng.standard_normal(ships))
        r_m = r + NOISE.rate * rng.standard_normal(ships)
        u = (
            np.asarray(policy(observation(e_m, r_m, d0, COURSE)), dtype=np.float64)[:, 0]
            * ship.gear.rudder_limit
        )
        new = plant.step(batch, state, u, plant.wave_forcing(batch, waves, (k + 0.5) * dt))
        e1, r1, d1 = new.heading - COURSE, new.yaw_rate, new.rudder
        # the environments' step integrals: Hermite for e, the ramp for the rudder
        ce = dt * (
            e * ((13 / 35) * e + (9 / 35) * e1 + (h22 * r - h13 * r1))
            + e1 * ((13 / 35) * e1 + (h13 * r - h22 * r1))
            + (r * (k2 * r - k3 * r1) + k2 * r1 * r1)
        )
        cd = 0.1 * dt / 3.0 * (d0 * d0 + d0 * d1 + d1 * d1)
        if k * dt >= warm:
            total += ce + cd
            saturated += int(np.sum(np.abs(d1) >= ship.gear.rudder_limit * (1 - 1e-9)))
        state = new
    assert saturated == 0
    mean, half = interval(total / duration)
    # The prediction is as good as its shaping filter, whose variance is the sea's within its
    # variance_error (+4.4 % here); the simulated mean sits 4 to 6 % below the prediction for the seeds
    # 7 to 11, inside a half-width of 3 % (128 ships) plus that error.
    fit = abs(predicted.shaping.variance_error) * predicted.total
    assert abs(mean - predicted.total) <= half + fit, (mean, half, fit, predicted.total)
    assert half < 0.15 * math.sqrt(128 / ships) * predicted.total


def test_cost_equals_the_environments_mean_reward_rate():
    """The co-simulation (a compass without ship magnetism, its noise measured), rudder far from limits."""
    course = COURSE
    kw = dict(
        sea_state=ROUGH,
        magnetism=compass.ShipMagnetism.none(),
        scenario=envs.Scenario.fixed(course, 0.0),
        episode_duration=1800.0,
        wave_components=256,
        ship=MARINER,
    )
    config = envs.CourseKeepingConfig.from_keywords(**kw)
    noise = autopilot.sensor_noise(config, course)
    obsv = autopilot.heading_observer(config, course, heeling_error=0.0)
    controller = autopilot.FilteredPD(pd_for(MARINER), obsv)
    predicted = seaway_cost(MARINER, controller, ROUGH, course=course, noise=noise)
    env = envs.CourseKeepingVectorEnv(num_envs=32, **kw)
    policy = controller.policy(rudder_limit=MARINER.gear.rudder_limit, dt=1.0, ship=MARINER)
    obs, info = env.reset(seed=100)
    total = np.zeros(32)
    biggest = 0.0
    for _ in range(env.max_episode_steps):
        obs, reward, _, _, info = env.step(policy(obs))
        if info["time"][0] > 300.0:
            total -= reward
            biggest = max(biggest, float(np.max(np.abs(info["rudder"]))))
    assert biggest < 0.5 * MARINER.gear.rudder_limit
    rate = total / 1500.0
    assert rate.mean() == pytest.approx(predicted.total, rel=0.1)


def test_weather_helm_adds_its_steady_state_exactly():
    pd = pd_for(MARINER)
    calm = plant.SeaState.calm()
    helm = math.radians(3.0)
    base = seaway_cost(MARINER, pd, calm, noise=NOISE)
    with_helm = seaway_cost(MARINER, pd, plant.SeaState.calm(weather_helm=helm), noise=NOISE)
    # the PD holds e = helm / Kp with the rudder at -helm
    assert with_helm.total - base.total == pytest.approx(
        (helm / float(pd.gain)) ** 2 + 0.1 * helm**2, rel=1e-9
    )
    pi = dataclasses.replace(pd, integral_time=300.0)
    base_i = seaway_cost(MARINER, pi, calm, noise=NOISE)
    helm_i = seaway_cost(MARINER, pi, plant.SeaState.calm(weather_helm=helm), noise=NOISE)
    assert helm_i.total - base_i.total == pytest.approx(0.1 * helm**2, rel=1e-9)  # integral action: e = 0


def test_noise_free_calm_water_costs_nothing_and_an_unstable_loop_is_infinite():
    pd = pd_for(MARINER)
    quiet = autopilot.SensorNoise(0.0, 0.0, True)
    assert seaway_cost(MARINER, pd, plant.SeaState.calm(), noise=quiet).total == 0.0
    unstable = autopilot.PDAutopilot(300.0, 0.0, rudder_limit=WIDE)  # a huge gain at dt = 1 s
    out = seaway_cost(MARINER, unstable, ROUGH, course=COURSE)
    assert not out.stable and out.total == math.inf


def test_sampled_course_change_tends_to_the_continuous_j():
    res = autopilot.tune(MARINER)
    js = [
        SeawayProblem(MARINER, plant.SeaState.calm(), dt=dt).course_change(
            res.controller, math.radians(10.0)
        )[0]
        for dt in (0.2, 0.1, 0.05)
    ]
    err = [abs(j - res.cost.total) for j in js]
    assert err[2] < 2e-3 * res.cost.total
    assert err[0] / err[1] == pytest.approx(2.0, rel=0.15)  # first order in dt (the held samples)
    # the exact observer changes nothing of a course change (its model is the ship's)
    obsv = autopilot.HeadingObserver(MARINER, ROUGH, 1.0, course=COURSE)
    with_obs = SeawayProblem(MARINER, ROUGH, course=COURSE, wave_filter=obsv).course_change(
        res.controller, 0.2
    )
    plain = SeawayProblem(MARINER, ROUGH, course=COURSE).course_change(res.controller, 0.2)
    assert with_obs == pytest.approx(plain, rel=1e-9)


def test_tuning_for_a_seaway():
    obsv = autopilot.HeadingObserver(MARINER, ROUGH, 1.0, course=COURSE)
    both = autopilot.tune(MARINER, sea_state=ROUGH, wave_filter=obsv, course=COURSE)
    assert both.objective == "both" and isinstance(both.autopilot, autopilot.FilteredPD)
    assert not any(both.at_bound) and np.all(np.abs(both.gradient) < 1e-4)
    # the optimum of J + T_k s is no worse than the calm optimum on that objective, and the parts add up
    problem = SeawayProblem(MARINER, ROUGH, course=COURSE, wave_filter=obsv)
    calm_gains = both.analytic.controller
    calm_value = problem.course_change(calm_gains, both.cost.step)[0] + 600.0 * problem.cost(calm_gains).total
    assert both.objective_value <= calm_value
    assert both.objective_value == pytest.approx(both.course_change[0] + 600.0 * both.seaway.total, rel=1e-12)
    seaway_only = autopilot.tune(
        MARINER, sea_state=ROUGH, wave_filter=obsv, course=COURSE, objective="seaway"
    )
    assert seaway_only.seaway.total <= both.seaway.total
    change_only = autopilot.tune(
        MARINER, sea_state=ROUGH, wave_filter=obsv, course=COURSE, objective="course-change"
    )
    assert change_only.course_change[0] <= both.course_change[0]
    assert "seaway cost" in both.summary()


def test_seaway_bad_input():
    pd = pd_for(MARINER)
    with pytest.raises(ValueError, match="objective"):
        autopilot.tune(MARINER, sea_state=ROUGH, objective="fast")
    with pytest.raises(ValueError, match="sea_state"):
        autopilot.tune(MARINER, objective="seaway")
    with pytest.raises(ValueError, match="keeping_time"):
        autopilot.tune(MARINER, sea_state=ROUGH, keeping_time=-1.0)
    with pytest.raises(ValueError, match="weight"):
        seaway_cost(MARINER, pd, ROUGH, weight=-0.1)
    with pytest.raises(ValueError, match="rate_gyro"):
        seaway_cost(
            MARINER,
            autopilot.FilteredPD(pd, autopilot.HeadingObserver(MARINER, ROUGH, 1.0)),
            ROUGH,
            noise=autopilot.SensorNoise(0.01, 0.0, False),
        )
    with pytest.raises(ValueError, match="steering model"):
        seaway_cost(
            plant.presets.get("tanker"),
            autopilot.FilteredPD(pd, autopilot.HeadingObserver(MARINER, ROUGH, 1.0)),
            ROUGH,
        )
    with pytest.raises(ValueError, match="heading"):
        autopilot.SensorNoise(-1.0, 0.0, True)
