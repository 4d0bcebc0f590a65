"""The heading observer (Kalman wave filter), the notch, and the PD behind them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal
import scipy.stats

import autopilot
import compass
import envs
import plant
from autopilot.seaway.observer import discretise
from autopilot.seaway.wave_filter import heading_response, rate_response

MARINER = plant.presets.get("mariner")
ROUGH = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))
COURSE = math.radians(30.0)


@pytest.fixture(scope="module")
def observer():
    return autopilot.HeadingObserver(MARINER, ROUGH, 1.0, course=COURSE, heeling_error=math.radians(3.0))


def test_gain_is_python_controls_riccati_solution(observer):
    m = observer.model
    # P solves the filter's discrete algebraic Riccati equation (scipy's independent solver)
    p = scipy.linalg.solve_discrete_are(m.phi.T, m.c.T, m.q_d, m.r)
    np.testing.assert_allclose(m.prior_covariance, p, rtol=1e-7, atol=1e-10 * np.max(np.abs(p)))
    # control.dlqe's predictor gain is phi K, K the filter gain from P
    np.testing.assert_allclose(m.predictor_gain, m.phi @ m.gain, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(
        m.posterior_covariance,
        (np.eye(m.n_states) - m.gain @ m.c) @ p,
        rtol=1e-6,
        atol=1e-10 * np.max(np.abs(p)),
    )
    assert np.all(np.abs(m.poles) < 1.0)


def test_stationary_error_covariance_is_the_riccati_solution(observer):
    """Simulate the linear model with its noise intensities; the filter's errors have the covariance P."""
    m = observer.model
    mats = observer.matrices
    n, chains, steps, burn = m.n_states, 128, 4000, 0
    rng = np.random.default_rng(5)
    lq = np.linalg.cholesky(m.q_d + 1e-30 * np.eye(n) * np.max(np.diag(m.q_d)))
    lr = np.sqrt(np.diag(m.r))
    x = np.zeros((chains, n))
    rudder = 0.05 * rng.standard_normal(chains)  # the filter must cancel any rudder exactly
    s = observer.initial_state(np.column_stack([x[:, 0], x[:, 1], rudder]))
    # start the errors in their stationary distribution N(0, P+): no burn-in needed
    w, v = np.linalg.eigh(m.posterior_covariance)
    s[:, :n] = x + rng.standard_normal((chains, n)) @ (v * np.sqrt(np.maximum(w, 0.0))).T
    squares = np.zeros((chains, n))
    for k in range(steps):
        new_rudder = 0.05 * rng.standard_normal(chains)
        x = (
            x @ m.phi.T
            + np.outer(rudder, m.gamma0)
            + np.outer(new_rudder, m.gamma1)
            + rng.standard_normal((chains, n)) @ lq.T
        )
        rudder = new_rudder
        y = x @ m.c.T + rng.standard_normal((chains, m.c.shape[0])) * lr
        meas = np.column_stack([y[:, 0], y[:, 1], rudder])
        s = s @ mats.a.T + meas @ mats.b.T
        if k >= burn:
            err = s[:, :n] - x
            squares += err * err
    count = steps - burn
    var_chain = squares / count  # each chain's estimate of the error variance (the errors' mean is 0)
    mean = var_chain.mean(axis=0)
    half = scipy.stats.t.ppf(0.9995, chains - 1) * var_chain.std(axis=0, ddof=1) / math.sqrt(chains)
    target = np.diag(m.posterior_covariance)
    for i, label in enumerate(m.labels):
        assert abs(mean[i] - target[i]) <= half[i] + 1e-12 * target[i], (label, mean[i], target[i], half[i])


def test_wave_frequency_rate_attenuated_by_the_design(observer):
    """A heading oscillation at the encounter frequency through the policy's filter: the designed gain."""
    w0 = observer.wave_frequency
    design = rate_response(observer.matrices, w0, observer.dt)
    assert abs(design) < 0.02  # the PD sees less than 2 % of the wave-frequency yaw rate
    assert abs(heading_response(observer.matrices, w0, observer.dt)) < 0.2
    pd = autopilot.PDAutopilot(1.0, 10.0)
    policy = autopilot.FilteredPD(pd, observer).policy()
    t = np.arange(7000) * observer.dt
    amp = math.radians(2.0)
    rates = []
    for tk in t:
        psi, r = amp * math.sin(w0 * tk), amp * w0 * math.cos(w0 * tk)
        obs = np.array([psi, r, 0.0, math.sin(COURSE + psi), math.cos(COURSE + psi), 0.0])
        rates.append(policy.filter(obs)[1])
    rates = np.array(rates)[5000:]  # the slowest filter pole, 0.995, has forgotten the start
    tt = t[5000:]
    fit = np.linalg.lstsq(np.column_stack([np.cos(w0 * tt), np.sin(w0 * tt)]), rates, rcond=None)[0]
    # r_hat = f0 cos + f1 sin = Re((f0 - j f1) exp(j w0 t)); the true rate amp w0 cos has the phasor amp w0
    simulated = complex(fit[0], -fit[1]) / (amp * w0)
    assert abs(simulated) == pytest.approx(abs(design), rel=1e-6)
    assert np.angle(simulated / design) == pytest.approx(0.0, abs=1e-5)


def run_closed_loop(ship, controller, steps=500, change=0.5235987755982988, dt=1.0):
    """float64 loop of plant.step in calm water, noise-free sensors: heading, rudder per step."""
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    state = plant.initial_state(batch, heading=0.0)
    policy = controller.policy(rudder_limit=ship.gear.rudder_limit, dt=dt)
    out = []
    for _ in range(steps):
        e = state.heading[0] - change
        obs = np.array(
            [
                [
                    e,
                    state.yaw_rate[0],
                    state.rudder[0],
                    math.sin(state.heading[0]),
                    math.cos(state.heading[0]),
                    0.0,
                ]
            ]
        )
        u = np.asarray(policy(obs), dtype=np.float64)[0, 0] * ship.gear.rudder_limit
        state = plant.step(batch, state, np.array([u]), None)
        out.append((state.heading[0], state.rudder[0], state.yaw_rate[0]))
    return np.array(out)


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order", "tanker"])
@pytest.mark.parametrize("waves", [True, False])
def test_without_waves_the_observer_pd_is_the_plain_pd(name, waves):
    ship = plant.presets.get(name)
    # the observer's model is the ship's linear part: on that ship its prediction is exact
    ship = dataclasses.replace(ship, steering=ship.steering.linear_part())
    if name == "tanker":
        ship = dataclasses.replace(ship, gear=plant.SteeringGear(rudder_limit=math.radians(89.0)))
    tuned = autopilot.tune(ship, step=math.radians(30.0)).controller
    pd = autopilot.PDAutopilot(tuned.gain, tuned.derivative_time, rudder_limit=ship.gear.rudder_limit)
    obsv = autopilot.HeadingObserver(
        ship,
        ROUGH if waves else plant.SeaState.calm(),
        1.0,
        course=math.radians(30.0),
        waves=waves,
        heeling_error=math.radians(2.0) if waves else 0.0,
    )
    plain = run_closed_loop(ship, pd)
    filtered = run_closed_loop(ship, autopilot.FilteredPD(pd, obsv))
    assert np.max(np.abs(plain[:, 0])) > 0.4  # the ship did turn
    np.testing.assert_allclose(filtered, plain, rtol=0.0, atol=1e-9)


def test_without_waves_the_observer_pd_is_the_plain_pd_in_the_environment():
    """The same in the co-simulation (perfect compass, calm sea); its float32 observations limit the match."""
    linear = dataclasses.replace(MARINER, steering=MARINER.steering.linear_part())  # the observer's model
    kw = dict(
        ship=linear,
        sea_state=plant.SeaState.calm(),
        magnetism=compass.ShipMagnetism.none(),
        magnetometer=compass.Magnetometer.perfect(),
        inclinometer=compass.Inclinometer(),
        gyro=envs.RateGyro.perfect(),
        scenario=envs.Scenario.fixed(0.0, math.radians(30.0)),
        episode_duration=400.0,
    )
    pd = autopilot.tune(linear, step=math.radians(30.0)).controller
    runs = []
    for ctrl in (pd, autopilot.FilteredPD(pd, autopilot.HeadingObserver(linear, ROUGH, 1.0, course=COURSE))):
        env = envs.CourseKeepingVectorEnv(num_envs=2, **kw)
        policy = ctrl.policy(rudder_limit=MARINER.gear.rudder_limit, dt=1.0)
        obs, _ = env.reset(seed=0)
        rows = []
        for _ in range(400):
            obs, _, _, _, info = env.step(policy(obs))
            rows.append(np.column_stack([info["true_error"], info["rudder"]]))
        runs.append(np.array(rows))
    np.testing.assert_allclose(runs[1], runs[0], rtol=0.0, atol=1e-6)


def test_policy_batches_and_restarts_ships_on_their_own_courses():
    obsv = autopilot.HeadingObserver(MARINER, ROUGH, 1.0)
    pd = autopilot.tune(MARINER).controller
    ctrl = autopilot.FilteredPD(pd, obsv)
    env = envs.CourseKeepingVectorEnv(num_envs=3, sea_state=ROUGH, episode_duration=50.0)
    policy = ctrl.policy(rudder_limit=MARINER.gear.rudder_limit, dt=1.0, ship=MARINER)
    obs, info = env.reset(seed=3)
    policy(obs)
    courses = info["ordered_course"]
    for i, c in enumerate(courses):
        design = policy._designs[int(policy._key[i])][0]
        assert (
            abs(compass.wrap_angle(design.course - c))
            <= 0.5 * autopilot.seaway.filtered.DEFAULT_COURSE_RESOLUTION + 1e-12
        )
    # one ship restarted: its filter state is at rest on its new observation again, the others untouched
    before = policy.state.copy()
    obs, _, _, _, _ = env.step(policy(obs))
    mid = policy.state.copy()
    policy.reset(np.array([False, True, False]))
    policy(obs)
    after = policy.state
    assert not np.allclose(after[0], mid[0])  # advanced
    fresh = policy.design(courses[1]).initial_state(np.array([obs[1, 0], obs[1, 1], obs[1, 2]]))
    fresh_next = (
        fresh @ policy._designs[int(policy._key[1])][1].a.T
        + np.array([obs[1, 0], obs[1, 1], obs[1, 2]]) @ policy._designs[int(policy._key[1])][1].b.T
    )
    np.testing.assert_allclose(after[1], fresh_next[0], rtol=1e-12, atol=1e-15)
    assert before.shape == after.shape == (3, obsv.matrices.n_states)


def test_notch_has_its_zero_at_the_encounter_frequency_and_matches_scipy_iirnotch():
    notch = autopilot.NotchFilter(MARINER, ROUGH, 1.0, course=COURSE)
    w0 = notch.wave_frequency
    h = notch.matrices.frequency_response(w0, 1.0)
    assert abs(h[0, 0]) < 1e-12 and abs(h[1, 1]) < 1e-12
    for w in (1e-3, 0.1, 0.9 * w0, 1.5 * w0, 2.5):
        # Tustin prewarped at w0: z = exp(j w dt) is the continuous notch at
        # s = j w0 tan(w dt/2) / tan(w0 dt/2)
        s = 1j * w0 * math.tan(0.5 * w) / math.tan(0.5 * w0)
        continuous = (s * s + w0 * w0) / (s * s + 2.0 * notch.damping * w0 * s + w0 * w0)
        assert abs(notch.matrices.frequency_response(w, 1.0)[1, 1] - continuous) < 1e-10
    low = notch.matrices.frequency_response(1e-3, 1.0)[0, 0]
    assert np.angle(low) == pytest.approx(-2.0 * notch.damping * 1e-3 / w0, rel=0.03)  # the lag below w0
    d = notch.discrete
    num, den = scipy.signal.ss2tf(d.A, d.B, d.C, d.D)
    b, a = scipy.signal.iirnotch(w0 / (2.0 * math.pi), 1.0 / (2.0 * notch.damping), fs=1.0)
    np.testing.assert_allclose(num[0] / den[0], b / a[0], rtol=0.05)


def test_observer_and_notch_bad_input():
    with pytest.raises(ValueError, match="sea_state has no waves"):
        autopilot.HeadingObserver(MARINER, plant.SeaState.calm(), 1.0)
    with pytest.raises(ValueError, match="sea_state has no waves"):
        autopilot.NotchFilter(MARINER, plant.SeaState.calm(), 1.0)
    for name in ("heading_noise", "rate_noise", "bias_intensity", "yaw_noise_intensity", "heeling_error"):
        for bad in (math.nan, math.inf, -1e-3):
            with pytest.raises(ValueError, match=name):
                autopilot.HeadingObserver(MARINER, ROUGH, 1.0, **{name: bad})
    with pytest.raises(ValueError, match="heading_noise"):
        autopilot.HeadingObserver(MARINER, ROUGH, 1.0, heading_noise=0.0)
    with pytest.raises(ValueError, match="wave_damping"):
        autopilot.HeadingObserver(MARINER, ROUGH, 1.0, wave_damping=1.5)
    with pytest.raises(ValueError, match="Nyquist"):
        autopilot.HeadingObserver(MARINER, ROUGH, 10.0)
    with pytest.raises(ValueError, match="damping"):
        autopilot.NotchFilter(MARINER, ROUGH, 1.0, damping=0.0)
    pd = autopilot.PDAutopilot(1.0, 10.0)
    ctrl = autopilot.FilteredPD(pd, autopilot.HeadingObserver(MARINER, ROUGH, 1.0))
    with pytest.raises(ValueError, match="wave_filter: the observer was designed for the steering model"):
        ctrl.policy(dt=1.0, ship=plant.presets.get("tanker"))
    with pytest.raises(ValueError, match="dt"):
        ctrl.policy(dt=0.5)
    with pytest.raises(TypeError, match="wave_filter"):
        autopilot.FilteredPD(pd, ROUGH)


def test_discretise_is_exact_for_a_ramp_and_white_noise():
    """The ramp's discrete matrices against an ODE solution, the noise covariance against quadrature."""
    a = np.array([[0.0, 1.0], [-0.3, -0.2]])
    b = np.array([0.0, 1.0])
    g = np.array([[0.0], [0.5]])
    phi, g0, g1, q = discretise(a, b, g, np.eye(1), 2.0, False)
    x = np.array([0.3, -0.1])
    d0, d1 = 0.2, -0.4
    sol = scipy.integrate.solve_ivp(
        lambda t, y: a @ y + b * (d0 + (d1 - d0) * t / 2.0), (0.0, 2.0), x, rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(phi @ x + g0 * d0 + g1 * d1, sol.y[:, -1], rtol=1e-9, atol=1e-12)
    grid = np.linspace(0.0, 2.0, 401)
    lam, vec = np.linalg.eig(a)  # exp(A t) = V exp(Lambda t) V^-1, independent of discretise's expm
    inv = np.linalg.inv(vec)
    e_at = np.real(np.einsum("ij,tj,jk->tik", vec, np.exp(np.outer(grid, lam)), inv))
    integrand = e_at @ (g @ g.T) @ np.transpose(e_at, (0, 2, 1))
    q_num = scipy.integrate.simpson(integrand, x=grid, axis=0)
    np.testing.assert_allclose(q, q_num, rtol=1e-7)


def test_sensor_noise_is_what_the_environments_compass_shows():
    course = math.radians(40.0)
    kw = dict(
        sea_state=plant.SeaState.calm(), scenario=envs.Scenario.fixed(course, 0.0), episode_duration=300.0
    )
    config = envs.CourseKeepingConfig.from_keywords(**kw)
    noise = autopilot.sensor_noise(config, course)
    assert noise.rate_gyro and noise.rate == config.gyro.noise
    env = envs.CourseKeepingVectorEnv(num_envs=8, **kw)
    pd = autopilot.tune(MARINER).controller
    policy = pd.policy()
    obs, _ = env.reset(seed=0)
    parts = []
    for _ in range(300):
        obs, _, _, _, info = env.step(policy(obs))
        # compass heading = psi - deviation + heeling error + noise (envs.cosim)
        parts.append(
            compass.wrap_angle(
                info["compass_heading"] - info["true_heading"] + info["deviation"] - info["heeling_error"]
            )
        )
    measured = float(np.std(np.array(parts)))
    assert measured == pytest.approx(noise.heading, rel=0.04)
    no_gyro = autopilot.sensor_noise(
        envs.CourseKeepingConfig.from_keywords(rate_source="compass", **kw), course
    )
    assert not no_gyro.rate_gyro and no_gyro.rate == 0.0


def test_observer_from_config_takes_the_configurations_sensors_and_heeling_error():
    kw = dict(sea_state=ROUGH, rate_source="compass")
    config = envs.CourseKeepingConfig.from_keywords(**kw)
    obsv = autopilot.heading_observer(config, COURSE)
    assert not obsv.rate_gyro and obsv.model.c.shape == (1, obsv.model.n_states)
    assert obsv.heading_noise == pytest.approx(autopilot.sensor_noise(config, COURSE).heading)
    assert obsv.heeling_error == pytest.approx(autopilot.expected_heeling_error(config, COURSE))
    assert obsv.heeling_error > math.radians(1.0)  # the default card's J = 1 in a rough sea
    calm_cfg = envs.CourseKeepingConfig.from_keywords(sea_state=ROUGH, magnetism=compass.ShipMagnetism.none())
    assert (
        autopilot.expected_heeling_error(calm_cfg, COURSE) < 1e-12
    )  # no ship magnetism: exact tilt compensation
