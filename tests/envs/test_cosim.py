"""The co-simulation against truths: the PD's analytic J, the deviation left by a PD on the compass,
the heeling error in a rolling sea, a million random steps, and the wave-phase recurrence."""

import dataclasses
import math

import numpy as np
import pytest

import autopilot
import compass
import plant
from envs import CourseKeepingEnv, CourseKeepingVectorEnv, Randomisation, RateGyro, Scenario
from envs.cosim import ANCHOR, CoSim

MARINER = plant.presets.get("mariner")
PERFECT = {"magnetometer": compass.Magnetometer.perfect(), "inclinometer": compass.Inclinometer(),
           "gyro": RateGyro.perfect()}


def _run(env, policy, seed=0):
    obs, info = env.reset(seed=seed)
    infos, ret, done = [info], 0.0, False
    while not done:
        obs, reward, _, done, info = env.step(policy(obs))
        ret += reward
        infos.append(info)
    return ret, {k: np.array([i[k] for i in infos]) for k in infos[0]}


@pytest.mark.parametrize("ship_name", ["mariner", "mariner-first-order"])
def test_pd_return_equals_the_analytic_cost(ship_name):
    """Linear loop (ideal gear, perfect compass, calm sea, small dt): -return = autopilot.control.cost's J."""
    preset = plant.presets.get(ship_name)
    ship = dataclasses.replace(preset, steering=preset.steering.linear_part(),
                               gear=plant.SteeringGear(rudder_limit=0.5 * math.pi, rate_limit=math.inf))
    step, weight = math.radians(10.0), 0.1
    pd = autopilot.tune(ship, weight=weight, step=step).controller
    pd = autopilot.PDAutopilot(pd.gain, pd.derivative_time, rudder_limit=0.5 * math.pi)
    env = CourseKeepingEnv(ship=ship, magnetism=compass.ShipMagnetism.none(),
                           sea_state=plant.SeaState.calm(), dt=0.1, episode_duration=250.0,
                           scenario=Scenario.fixed(0.7, step), weight=weight, **PERFECT)
    ret, info = _run(env, pd.policy(rudder_limit=0.5 * math.pi))
    analytic = autopilot.cost(ship, pd, weight=weight, step=step)
    # The sampled loop (dt = 0.1 s) is within about 1e-4 of the continuous J: at the optimal gains J is
    # stationary, so the sampling's small shift of effort between the two parts (about 0.3 %) cancels.
    assert -ret == pytest.approx(analytic.total, rel=2e-3)
    assert info["cost_error"].sum() == pytest.approx(analytic.error_integral, rel=0.01)
    assert info["cost_rudder"].sum() == pytest.approx(weight * analytic.rudder_integral, rel=0.01)
    assert abs(info["true_error"][-1]) < 1e-5  # settled: the episode covers the whole integral


def test_pd_on_the_compass_leaves_the_deviation_as_true_course_error():
    card = {"A": 0.5, "B": 4.0, "C": -3.0, "D": 1.5, "E": -1.0}
    course = 1.2
    env = CourseKeepingEnv(deviation_card=card, sea_state=plant.SeaState.calm(), episode_duration=900.0,
                           scenario=Scenario.fixed(course - 0.4, 0.4), **PERFECT)
    pd = autopilot.PDAutopilot(2.0, 20.0)
    _, info = _run(env, pd.policy(rudder_limit=env.config.rudder_limit))
    e_true, dev = info["true_error"][-1], info["deviation"][-1]
    assert abs(dev) > math.radians(2.0)
    assert abs(info["compass_error"][-1]) < 1e-9  # the PD holds the compass heading on the course
    assert e_true == pytest.approx(dev, abs=1e-9)  # so the true error is the deviation there
    c = env.config
    reference = compass.ElectronicCompass(c.field, c.magnetism, compass.Magnetometer.perfect())
    psi = info["true_heading"][-1]
    assert dev == pytest.approx(reference.deviation(psi, 0.0, 0.0), abs=1e-12)
    # and it is the card's deviation at that compass heading (docs/theory/deviation.md, exact relation)
    zeta = compass.wrap_angle(psi - c.field.declination)
    exact = compass.exact_deviation(c.magnetism.coefficients(c.field), zeta, reference="magnetic")
    assert dev == pytest.approx(float(exact), abs=1e-9)


def test_rolling_sea_compass_oscillates_at_the_roll_period_by_the_predicted_heeling_error():
    field = compass.EarthField.dipole(55.0, 17e-6, declination=math.radians(3.0))
    magnetism = compass.ShipMagnetism.from_coefficients(field, 0.0, 0.0, 0.0, 0.0, 0.0, J=1.5)
    course = field.declination  # magnetic north: the roll acts fully (cos z = 1), pitch not (sin z = 0)
    sea = plant.SeaState(3.0, peak_period=14.0, direction=course + math.pi / 2)  # beam sea from starboard
    dt = 0.5
    env = CourseKeepingEnv(field=field, magnetism=magnetism, sea_state=sea, dt=dt, episode_duration=1800.0,
                           scenario=Scenario.fixed(course, 0.0), **PERFECT)
    pd = autopilot.PDAutopilot(2.0, 20.0)
    _, info = _run(env, pd.policy(rudder_limit=env.config.rudder_limit))
    keep = info["time"] > 300.0
    roll, pitch, psi = info["roll"][keep], info["pitch"][keep], info["true_heading"][keep]
    heel = info["heeling_error"][keep]
    shown = compass.wrap_angle(info["compass_heading"][keep] - psi)  # compass minus true heading
    assert np.std(roll) > math.radians(1.0)  # it does roll
    # No A..E: the level compass is exact, so all the compass error is heeling error ...
    assert np.allclose(shown, heel, atol=1e-12, rtol=0)
    # ... and that is compass/'s: the same compass heeled minus upright.
    reference = compass.ElectronicCompass(field, magnetism, compass.Magnetometer.perfect())
    upright = reference.heading(psi, 0.0 * psi, 0.0 * psi)
    predicted = compass.wrap_angle(reference.heading(psi, roll, pitch) - upright)
    assert np.allclose(heel, predicted, atol=1e-12, rtol=0)
    # docs/theory/heeling-error.md: heeling error = +J phi cos z to first order (J from compass's
    # coefficients).
    z = compass.wrap_angle(psi - field.declination)
    j = magnetism.coefficients(field).J
    slope = np.sum(heel * roll * np.cos(z)) / np.sum((roll * np.cos(z)) ** 2)
    assert j == pytest.approx(1.5, rel=1e-9) and slope == pytest.approx(j, rel=0.05)
    # The oscillation is at the roll period: the spectra of roll and of the compass error peak together,
    # near the ship's natural roll period.
    freq = np.fft.rfftfreq(roll.size, dt)
    peak_roll = freq[np.argmax(np.abs(np.fft.rfft(roll - roll.mean()))[1:]) + 1]
    peak_compass = freq[np.argmax(np.abs(np.fft.rfft(shown - shown.mean()))[1:]) + 1]
    assert peak_compass == peak_roll
    assert 1.0 / peak_roll == pytest.approx(MARINER.motions.roll_period, rel=0.2)


@pytest.mark.parametrize("n", [256, pytest.param(1024, marks=pytest.mark.slow)],
                         ids=["a-quarter-million", "a-million"])
def test_random_steps_stay_finite_and_bounded(n):
    """977 steps of n randomised ships (two resets on the way) under random rudder; the bounds hold for
    every ship and step. The million ship-steps are marked slow: a quarter of them run by default."""
    steps = 977
    env = CourseKeepingVectorEnv(num_envs=n, episode_steps=400, randomise=Randomisation.default(),
                                 rate_source="gyro")
    obs, info = env.reset(seed=123)
    rng = np.random.default_rng(0)
    worst = {k: 0.0 for k in ("roll", "pitch", "rudder", "true_error")}
    worst_rate = 0.0
    for _ in range(steps):
        action = rng.uniform(-1.5, 1.5, (n, 1)).astype(np.float32)
        obs, reward, terminated, _, info = env.step(action)
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        assert all(np.isfinite(v).all() for v in info.values() if v.dtype.kind == "f")
        for k in worst:
            worst[k] = max(worst[k], float(np.abs(info[k]).max()))
        worst_rate = max(worst_rate, float(np.abs(env._sim.ship.yaw_rate).max()))
        assert not terminated.any()
    assert env.observation_space.contains(obs)
    assert worst["rudder"] <= MARINER.gear.rudder_limit
    # Bounded: the linear roll model in a resonant 4 m beam sea with random hard-over rudder rolls far,
    # but stays inside the observation's bound (and pitch, heavily damped, small).
    assert worst["roll"] < math.radians(75.0) and worst["pitch"] < math.radians(20.0)
    assert worst_rate < 2.0 * MARINER.steering.K * MARINER.gear.rudder_limit  # the steady turning rate bound
    assert worst["true_error"] <= math.pi


def test_wave_phase_rotation_stays_on_the_exact_phase():
    sim_env = CourseKeepingVectorEnv(num_envs=2, episode_steps=ANCHOR + 10, dt=0.5)
    sim_env.reset(seed=0)
    sim: CoSim = sim_env._sim
    a = np.zeros((2, 1), dtype=np.float32)
    for k in range(1, ANCHOR + 3):
        sim_env.step(a)
        if k in (1000, ANCHOR - 1, ANCHOR + 2):
            theta = sim.response.frequency * sim.time[:, None] + sim.response.phase
            assert np.allclose(sim._z_im, np.sin(theta), rtol=0, atol=1e-11)
            assert np.allclose(sim._z_re, np.cos(theta), rtol=0, atol=1e-11)
        if k == ANCHOR:  # re-anchored on the exact phase
            theta = sim.response.frequency * sim.time[:, None] + sim.response.phase
            assert np.array_equal(sim._z_im, np.sin(theta))


def test_cost_uses_the_wrapped_true_error_while_circling():
    """Hard over for 1200 s: the ship turns full circles (the Mariner at 0.73 deg/s), the true error stays
    wrapped, each step's cost of the error is at most pi^2 dt (but in the steps that cross the wrap,
    integrated along the continuous error: at most (pi + |d psi|)^2 dt), and the Hermite rule tracks e^2
    closely."""
    env = CourseKeepingEnv(sea_state=plant.SeaState.calm(), episode_duration=1200.0, **PERFECT)
    _, info = _run(env, lambda obs: np.ones(1, dtype=np.float32))
    turned = np.sum(np.abs(np.diff(np.unwrap(info["true_heading"]))))
    assert turned > 4.0 * math.pi
    dt = env.config.dt
    e = info["true_error"]
    assert np.all(np.abs(e) <= math.pi)
    smooth = np.abs(np.diff(e)) < 1.0  # steps that do not cross the wrap
    assert np.all(info["cost_error"][1:][smooth] <= math.pi**2 * dt * (1 + 1e-12))
    bound = (math.pi + np.abs(np.diff(np.unwrap(info["true_heading"])))) ** 2 * dt
    assert np.all(info["cost_error"][1:] <= bound * (1 + 1e-12))
    # The same manoeuvre at dt / 10 (constant command, calm sea: the same trajectory up to plant's
    # O(dt^2) error where the rudder's ramp ends inside a step): its summed costs are the reference
    # for each coarse step's integral (a trapezoid rule on e^2 would be off by about 2 %).
    fine = CourseKeepingEnv(sea_state=plant.SeaState.calm(), episode_duration=1200.0, dt=0.1, **PERFECT)
    _, finfo = _run(fine, lambda obs: np.ones(1, dtype=np.float32))
    assert np.allclose(finfo["true_heading"][::10], info["true_heading"], rtol=0, atol=1e-3)
    reference = finfo["cost_error"][1:].reshape(-1, 10).sum(axis=1)
    fine_smooth = (np.abs(np.diff(finfo["true_error"])) < 1.0).reshape(-1, 10).all(axis=1)
    ok = smooth & fine_smooth
    assert np.allclose(info["cost_error"][1:][ok], reference[ok], rtol=2e-3, atol=1e-4)
    rudder_ref = finfo["cost_rudder"][1:].reshape(-1, 10).sum(axis=1)
    # exact along the ramp and hard over; only the step in which the ramp ends differs
    assert np.sum(~np.isclose(info["cost_rudder"][1:], rudder_ref, rtol=1e-12, atol=0)) == 1
