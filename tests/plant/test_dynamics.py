"""Batched stepping: exact discretisation, gear limits, batching, errors (plant/dynamics.py)."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
from characteristic_ode import add_characteristic
from hypothesis import given, settings
from hypothesis import strategies as st

import plant
from plant import presets


def _ideal(ship: plant.Ship) -> plant.Ship:
    return plant.Ship(ship.steering, plant.SteeringGear.ideal(), ship.motions, ship.length, ship.speed)


def _linear(ship: plant.Ship) -> plant.Ship:
    """The ship with its steering linearised about straight running (the closed forms are linear)."""
    return dataclasses.replace(ship, steering=ship.steering.linear_part())


def _run(batch, commands, forcing=None, state=None):
    """Step a batch through commands (steps, N); return the list of states (first = initial)."""
    state = plant.initial_state(batch) if state is None else state
    out = [state]
    for k, u in enumerate(commands):
        f = None if forcing is None else forcing(k)
        state = plant.step(batch, state, u, f)
        out.append(state)
    return out


# 0.1 s: 3000 steps (rounding does not build up); 0.7 s: one substep of another length; 2 s: two
# substeps (the hypothesis test below draws other steps). A finer step than 0.1 s would run the same
# one-substep path again, for more steps.
@pytest.mark.parametrize("dt", [0.1, 0.7, 2.0])
def test_first_order_step_response_is_exact(dt):
    ship = _ideal(_linear(presets.get("mariner-first-order")))
    k, t_ = ship.steering.K, ship.steering.T
    delta = math.radians(7.0)
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    n = round(300.0 / dt)
    states = _run(batch, np.full((n, 1), delta))
    t = dt * np.arange(n + 1)
    r = np.array([s.yaw_rate[0] for s in states])
    psi = np.array([s.heading[0] for s in states])
    r_exact = k * delta * (1.0 - np.exp(-t / t_))
    psi_exact = k * delta * (t - t_ * (1.0 - np.exp(-t / t_)))
    np.testing.assert_allclose(r[1:], r_exact[1:], rtol=1e-9, atol=0)
    np.testing.assert_allclose(psi[1:], psi_exact[1:], rtol=1e-9, atol=0)
    acc = np.array([s.yaw_acceleration[0] for s in states])
    np.testing.assert_allclose(acc[1:], k * delta / t_ * np.exp(-t[1:] / t_), rtol=1e-9)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.01, 2.0), st.floats(5.0, 300.0), st.floats(-0.6, 0.6), st.floats(0.01, 5.0))
def test_first_order_step_response_exact_for_any_ship(k, t_, delta, dt):
    base = presets.get("mariner-first-order")
    ship = plant.Ship(plant.NomotoFirstOrder(K=k, T=t_), plant.SteeringGear.ideal(), base.motions, 100.0, 8.0)
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    states = _run(batch, np.full((40, 1), delta))
    t = dt * np.arange(1, 41)
    r_exact = k * delta * -np.expm1(-t / t_)
    psi_exact = k * delta * (t + t_ * np.expm1(-t / t_))
    np.testing.assert_allclose([s.yaw_rate[0] for s in states[1:]], r_exact, rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose([s.heading[0] for s in states[1:]], psi_exact, rtol=1e-9, atol=1e-300)


@pytest.mark.parametrize("dt", [0.1, 1.3])
def test_second_order_step_response_is_exact(dt):
    ship = _ideal(_linear(presets.get("mariner")))
    s = ship.steering
    k, t1, t2, t3 = s.K, s.T1, s.T2, s.T3
    delta = math.radians(-5.0)
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    n = round(200.0 / dt)
    states = _run(batch, np.full((n, 1), delta))
    t = dt * np.arange(1, n + 1)
    c1 = (t1 - t3) / (t1 - t2)
    c2 = (t2 - t3) / (t2 - t1)
    r_exact = k * delta * (1.0 - c1 * np.exp(-t / t1) - c2 * np.exp(-t / t2))
    psi_exact = k * delta * (t - c1 * t1 * (1.0 - np.exp(-t / t1)) - c2 * t2 * (1.0 - np.exp(-t / t2)))
    np.testing.assert_allclose([x.yaw_rate[0] for x in states[1:]], r_exact, rtol=1e-9)
    np.testing.assert_allclose([x.heading[0] for x in states[1:]], psi_exact, rtol=1e-9)


def test_full_linear_model_matches_continuous_integration():
    """Yaw, roll and pitch with forcing: exact ZOH against a tight ODE solution (linear roll damping)."""
    base = _ideal(_linear(presets.get("mariner")))
    ship = dataclasses.replace(base, motions=dataclasses.replace(base.motions, roll_damping_quadratic=0.0))
    dt = 0.5
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    a, b, bf = plant.continuous_model(ship)
    delta, f = 0.1, np.array([0.02, 0.03, -0.01])
    n = 120
    force = plant.Forcing(np.array([f[0]]), np.array([f[1]]), np.array([f[2]]))
    states = _run(batch, np.full((n, 1), delta), forcing=lambda k: force)
    sol = scipy.integrate.solve_ivp(lambda t, x: a @ x + b * delta + bf @ f, (0, n * dt), np.zeros(7),
                                    t_eval=dt * np.arange(n + 1), rtol=1e-12, atol=1e-14, method="DOP853")
    got = np.array([[s.heading[0], s.yaw_rate[0], s.yaw_aux[0], s.roll[0], s.roll_rate[0], s.pitch[0],
                     s.pitch_rate[0]] for s in states])
    np.testing.assert_allclose(got, sol.y.T, rtol=1e-8, atol=1e-12)


def test_steady_turn_heel_matches_closed_form():
    ship = _ideal(_linear(presets.get("mariner-first-order")))
    delta = math.radians(5.0)
    batch = plant.ShipBatch.from_ship(ship, 1, 5.0)
    states = _run(batch, np.full((900, 1), delta))
    phi = states[-1].roll[0]
    expected = ship.steady_heel(delta)
    assert phi == pytest.approx(expected, rel=1e-9)
    # outward heel: a starboard turn heels the ship to port
    assert states[-1].yaw_rate[0] > 0 and phi < 0
    k_turn = ship.motions.heel_arm / (9.81 * ship.motions.metacentric_height)
    r = ship.steering.K * delta
    assert expected == pytest.approx(ship.rudder_heel_gain * delta - k_turn * ship.speed * r, rel=1e-12)


def test_rudder_gives_initial_inward_heel():
    ship = presets.get("mariner")
    delta = math.radians(20.0)
    batch = plant.ShipBatch.from_ship(ship, 1, 0.1)
    states = _run(batch, np.full((1500, 1), delta))
    roll = np.array([s.roll[0] for s in states])
    first = roll[:300]  # first 30 s
    assert first.max() > 0  # starboard rudder: starboard side down first (inward)
    # bounded by the dynamic overshoot of the static rudder heel
    assert first.max() < 2.0 * ship.rudder_heel_gain * delta
    assert roll[-1] < 0  # then the outward heel of the turn takes over


def test_hard_over_takes_28_seconds():
    ship = presets.get("mariner")
    dt = 0.1
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    state = plant.initial_state(batch, rudder=math.radians(35.0))
    t = 0.0
    while state.rudder[0] > math.radians(-30.0) + 1e-12:
        state = plant.step(batch, state, -math.radians(35.0))
        t += dt
        assert t < 40
    assert t == pytest.approx(28.0, abs=dt * 1.0001)
    assert ship.gear.hard_over_time == pytest.approx(28.0, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=5, max_size=40), st.sampled_from([0.05, 0.1, 0.5]),
       st.sampled_from(["mariner", "frigate-9", "zeefakkel"]))
def test_rate_and_angle_limits_hold_every_step(commands, dt, name):
    ship = presets.get(name)
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    states = _run(batch, np.array(commands)[:, None])
    rudder = np.array([s.rudder[0] for s in states])
    assert np.all(np.abs(rudder) <= ship.gear.rudder_limit * (1 + 1e-15))
    assert np.all(np.abs(np.diff(rudder)) <= ship.gear.rate_limit * dt * (1 + 1e-12))


def test_lagged_gear_follows_its_exact_path():
    """Frigate gear: 10 deg/s, lag 1 s: ramp until the error is R T = 10 deg, then exponential."""
    ship = presets.get("frigate-9")
    for dt in (0.1, 0.3):
        batch = plant.ShipBatch.from_ship(ship, 1, dt)
        states = _run(batch, np.full((30, 1), math.radians(30.0)))
        t = dt * np.arange(31)
        exact = np.where(t <= 2.0, 10.0 * t, 30.0 - 10.0 * np.exp(-(t - 2.0)))
        np.testing.assert_allclose(np.degrees([s.rudder[0] for s in states]), exact, rtol=1e-12, atol=1e-12)


def test_batch_of_different_ships_equals_separate_runs_bit_for_bit():
    names = ["mariner", "mariner-first-order", "frigate-9", "tanker", "zeefakkel", "frigate-12"]
    ships = [presets.get(n) for n in names]
    # ideal gears (the rudder jumps) on a linear and on a Norrbin ship
    names += ["mariner (ideal gear)", "frigate-6 (ideal gear)"]
    ships += [_ideal(presets.get("mariner")), _ideal(presets.get("frigate-6"))]
    dt = 0.1
    rng = np.random.default_rng(7)
    commands = rng.uniform(-0.7, 0.7, size=(150, len(ships)))
    forcing = rng.normal(0, 0.02, size=(150, 3, len(ships)))
    batch = plant.ShipBatch.from_ships(ships, dt)
    together = _run(batch, commands, forcing=lambda k: plant.Forcing(*forcing[k]))
    for i, ship in enumerate(ships):
        single = plant.ShipBatch.from_ship(ship, 1, dt)
        alone = _run(single, commands[:, i:i + 1],
                     forcing=lambda k, i=i: plant.Forcing(*forcing[k, :, i:i + 1]))
        for s_all, s_one in zip(together, alone, strict=True):
            for field, a, b in zip(plant.ShipState._fields, s_all, s_one, strict=True):
                assert a[i] == b[0] or (math.isnan(a[i]) and math.isnan(b[0])), (names[i], field)


@pytest.mark.parametrize("name", ["mariner", "frigate-9"])
def test_a_ship_steps_the_same_in_batches_of_any_size(name):
    """Row i of a batch of n copies equals the one-ship run bit for bit, for n from 1 to 257."""
    ship = presets.get(name)
    rng = np.random.default_rng(3)
    sizes = (1, 2, 3, 4, 5, 7, 8, 33, 257)
    commands = rng.uniform(-0.6, 0.6, size=(40, max(sizes)))
    forcing = rng.normal(0, 0.02, size=(40, 3, max(sizes)))
    runs = {}
    for n in sizes:
        batch = plant.ShipBatch.from_ship(ship, n, 0.1)
        runs[n] = _run(batch, commands[:, :n], forcing=lambda k, n=n: plant.Forcing(*forcing[k, :, :n]))[-1]
    for n in sizes:
        for field, a, b in zip(plant.ShipState._fields, runs[n], runs[max(sizes)], strict=True):
            assert np.array_equal(a, b[:n]), (n, field)


def test_step_is_pure():
    batch = plant.ShipBatch.from_ship(presets.get("frigate-9"), 2, 0.1)
    s0 = plant.step(batch, plant.initial_state(batch, heading=[0.1, 0.2]), 0.3)
    copy = [a.copy() for a in s0]
    cmd = np.array([0.2, -0.2])
    s1 = plant.step(batch, s0, cmd)
    s1b = plant.step(batch, s0, cmd)
    for a, b in zip(s0, copy, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(s1, s1b, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(cmd, [0.2, -0.2])
    # a hand-built state (general path) gives the same result as the packed one
    s1c = plant.step(batch, plant.ShipState(*copy), cmd)
    for a, b in zip(s1, s1c, strict=True):
        np.testing.assert_array_equal(a, b)
    replaced = s0._replace(heading=np.array([1.0, 1.0]))
    assert type(replaced) is plant.ShipState
    np.testing.assert_array_equal(plant.step(batch, replaced, cmd).yaw_rate, s1.yaw_rate)


def test_nonlinear_terms_converge_to_a_tight_ode_solution():
    """Norrbin term and quadratic roll damping (exponential trapezoidal rule) against DOP853 at rtol 1e-12:
    a few parts in 1e5 at the substeps the batch takes, and second order (the error falls fourfold when
    the substep halves)."""
    base = presets.get("frigate-9")
    ideal = plant.Ship(base.steering, plant.SteeringGear.ideal(), base.motions, base.length, base.speed)
    a, b, _ = plant.continuous_model(ideal)
    quad = ideal.motions.roll_damping_quadratic

    def rhs(t, x):
        d = a @ x + b * 0.3
        add_characteristic(d, x, ideal)
        d[4] -= quad * abs(x[4]) * x[4]
        return d

    ref = scipy.integrate.solve_ivp(rhs, (0, 60), np.zeros(7), rtol=1e-12, atol=1e-14,
                                    method="DOP853").y[:, -1]

    def error(dt):
        s = _run(plant.ShipBatch.from_ship(ideal, 1, dt), np.full((round(60 / dt), 1), 0.3))[-1]
        got = np.array([s.heading[0], s.yaw_rate[0], s.roll[0], s.roll_rate[0]])
        return np.abs(got - ref[[0, 1, 3, 4]]) / np.abs(ref[[0, 1, 3, 4]]).max()

    assert error(0.5).max() < 1e-4
    coarse, fine = error(0.8), error(0.4)  # one substep each (T_phi / 12 = 0.8 s)
    assert np.all(fine[coarse > 1e-9] < coarse[coarse > 1e-9] / 3.0)


def test_initial_state_and_forcing_zeros():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 3, 0.1)
    s = plant.initial_state(batch, heading=[0.0, 1.0, 2.0], rudder=0.1)
    assert all(a.shape == (3,) and a.dtype == np.float64 for a in s)
    np.testing.assert_array_equal(s.yaw_acceleration, 0.0)  # x3 is set so that r' = 0
    f = plant.Forcing.zeros(3)
    np.testing.assert_array_equal(f.yaw, 0.0)
    g = f + plant.Forcing(np.ones(3), np.ones(3), np.ones(3))
    np.testing.assert_array_equal(g.roll, 1.0)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf])
def test_bad_dt(dt):
    with pytest.raises(ValueError, match="dt"):
        plant.ShipBatch.from_ship(presets.get("mariner"), 1, dt)


def test_bad_step_inputs():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 2, 0.1)
    s = plant.initial_state(batch)
    with pytest.raises(ValueError, match="rudder_command"):
        plant.step(batch, s, np.zeros(3))
    with pytest.raises(ValueError, match="rudder_command"):
        plant.step(batch, s, np.array([0.0, math.nan]))
    with pytest.raises(ValueError, match="rudder_command"):
        plant.step(batch, s, np.array([0.0, math.inf]))
    with pytest.raises(ValueError, match=r"state\.heading"):
        plant.step(batch, s._replace(heading=np.zeros(3)), 0.0)
    with pytest.raises(ValueError, match=r"forcing\.roll"):
        plant.step(batch, s, 0.0, plant.Forcing(np.zeros(2), np.zeros(1), np.zeros(2)))
    with pytest.raises(ValueError, match=r"forcing\.yaw"):
        plant.step(batch, s, 0.0, plant.Forcing(np.array([0.0, math.nan]), np.zeros(2), np.zeros(2)))
    with pytest.raises(TypeError, match="state"):
        plant.step(batch, (0.0,) * 11, 0.0)
    with pytest.raises(ValueError, match=r"state\.roll must be finite"):
        plant.step(batch, s._replace(roll=np.array([0.0, math.nan])), 0.0)
    with pytest.raises(ValueError, match="heading"):
        plant.initial_state(batch, heading=[0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="rudder"):
        plant.initial_state(batch, rudder=1.0)
    with pytest.raises(ValueError, match="yaw_rate"):
        plant.initial_state(batch, yaw_rate=math.nan)
    with pytest.raises(ValueError, match="n must be"):
        plant.ShipBatch.from_ship(presets.get("mariner"), 0, 0.1)
    with pytest.raises(ValueError, match="ships"):
        plant.ShipBatch.from_ships([], 0.1)
    with pytest.raises(TypeError, match=r"ships\[1\]"):
        plant.ShipBatch.from_ships([presets.get("mariner"), "mariner"], 0.1)


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.5, 0.5).map(lambda v: round(v, 6)), st.floats(-0.6, 0.6).map(lambda v: round(v, 6)),
       st.floats(0.01, 0.3), st.floats(0.1, 3.0), st.floats(0.02, 2.0))
def test_lagged_gear_end_point_matches_ode(d0, command, rate, lag, dt):
    """The gear's exact path against a tight integration of delta' = sat_R((c - delta) / T_g)."""
    base = presets.get("mariner")
    gear = plant.SteeringGear(rudder_limit=0.6, rate_limit=rate, time_constant=lag)
    ship = plant.Ship(base.steering, gear, base.motions, base.length, base.speed)
    ships = [ship, base]  # a batch with and without lag
    batch = plant.ShipBatch.from_ships(ships, dt)
    s = plant.initial_state(batch, rudder=[d0, 0.0])
    got = plant.step(batch, s, np.array([command, 0.1])).rudder[0]
    one = plant.step(plant.ShipBatch.from_ship(ship, 1, dt), plant.initial_state(
        plant.ShipBatch.from_ship(ship, 1, dt), rudder=d0), command).rudder[0]
    assert got == one  # a ship's result does not depend on its batch

    def rhs(t, y):
        return [np.clip((command - y[0]) / lag, -rate, rate)]

    # the right side is continuous (a clipped line), so DOP853's own step control finds the switch to
    # and from the rate limit; twenty steps at least keep it from stepping over a short one
    ref = scipy.integrate.solve_ivp(rhs, (0, dt), [d0], rtol=1e-12, atol=1e-14, method="DOP853",
                                    max_step=dt / 20).y[0, -1]
    assert got == pytest.approx(ref, abs=1e-9)


def test_in_place_changes_of_a_stepped_state_are_honoured():
    """Environments overwrite rows of a state in place at a partial reset."""
    ship = presets.get("mariner")
    batch = plant.ShipBatch.from_ship(ship, 3, 0.1)
    s = plant.initial_state(batch)
    for _ in range(20):
        s = plant.step(batch, s, np.array([0.2, -0.1, 0.3]))
    fresh = plant.initial_state(plant.ShipBatch.from_ship(ship, 1, 0.1), heading=1.0)
    for name, value in zip(plant.ShipState._fields, fresh, strict=True):
        getattr(s, name)[1] = value[0]
    packed = plant.step(batch, s, np.array([0.2, -0.1, 0.3]))
    plain = plant.step(batch, plant.ShipState(*[a.copy() for a in s]), np.array([0.2, -0.1, 0.3]))
    for a, b in zip(packed, plain, strict=True):
        np.testing.assert_array_equal(a, b)
    alone = plant.step(plant.ShipBatch.from_ship(ship, 1, 0.1), fresh, -0.1)
    for a, b in zip(packed, alone, strict=True):
        assert a[1] == b[0]


def _rate_limited(ship: plant.Ship) -> plant.Ship:
    """The ship with its gear's rate and angle limits but without lag."""
    return dataclasses.replace(ship, gear=dataclasses.replace(ship.gear, time_constant=0.0))


# Hull, gear and waves together against DOP853 at rtol 1e-12 on the continuous model, at dt 0.5, 1 and
# 2 s: second-order Nomoto with its nonlinear characteristic (mariner; the unstable tanker) and Norrbin
# (frigate-9), each with quadratic roll damping, a rate-limited gear and a lagged one, in a sea from the
# bow quarter.
@pytest.mark.parametrize("name", ["mariner", "frigate-9", "tanker"])
@pytest.mark.parametrize("lagged", [False, True])
def test_step_in_waves_with_its_gear_matches_a_tight_ode_solution(name, lagged):
    """The rudder commands change every 8 s, within the angle limit. Without lag each change is a ramp
    at the rate limit that ends on a step boundary at every dt compared (after 2 s), so the gear's
    true path is the hull's first-order hold and the whole step is compared with the continuous model.
    With a lag the gear's end points are compared with the gear's own ODE, and the hull with the model
    driven by the line through those end points (the hold plant.step documents)."""
    base = _rate_limited(presets.get(name))
    lag = 1.5 if lagged else 0.0
    ship = dataclasses.replace(base, gear=dataclasses.replace(base.gear, time_constant=lag))
    rate = ship.gear.rate_limit
    steps = rate * np.array([2.0, -2.0, -2.0, 2.0, 0.0, 2.0])  # each change: the rudder's travel (2 s)
    commands = np.cumsum(steps)
    duration = 8.0 * commands.size
    a, b, bf = plant.continuous_model(ship)
    quad = ship.motions.roll_damping_quadratic
    sea = plant.SeaState(2.5, 8.0, direction=math.radians(40.0))
    comps = plant.sample_waves(sea, plant.ShipBatch.from_ship(ship, 1, 1.0), np.random.default_rng(4), 12)

    def command(t):
        return commands[min(int(t // 8.0), commands.size - 1)]

    def hull(t, x, delta, resp):
        f = resp.forcing(t)
        d = a @ x + b * delta + bf @ np.array([f.yaw[0], f.roll[0], f.pitch[0]])
        add_characteristic(d, x, ship)
        d[4] -= quad * abs(x[4]) * x[4]
        return d

    for dt in (0.5, 1.0, 2.0):
        batch = plant.ShipBatch.from_ship(ship, 1, dt)
        resp = plant.wave_response(batch, comps, gain_dtype=np.float64)  # (unrounded: the formulas' check)
        n = round(duration / dt)
        state = plant.initial_state(batch)
        got = [np.array(state)[:8, 0]]
        for k in range(n):
            state = plant.step(batch, state, command(k * dt), waves=resp, time=k * dt)
            got.append(np.array(state)[:8, 0])
        got = np.array(got)  # (n + 1, 8): ShipState's first 8 fields (the rudder is field 3)
        t = dt * np.arange(n + 1)
        if lagged:

            def gear(s, y):
                return np.clip((command(s) - y[0]) / lag, -rate, rate)

            ends = scipy.integrate.solve_ivp(lambda s, y: [gear(s, y)], (0.0, duration), [0.0], t_eval=t,
                                             rtol=1e-12, atol=1e-14, method="DOP853", max_step=dt / 20).y[0]
            np.testing.assert_allclose(got[:, 3], ends, rtol=0, atol=1e-9)
            rudder = got[:, 3]  # the first-order hold of the exact end points
        else:  # the ramps at the rate limit
            start = np.concatenate([[0.0], commands[:-1]])  # the rudder when each command is given
            j = np.minimum(t // 8.0, commands.size - 1).astype(int)
            ramp = rate * (t - 8.0 * j)
            rudder = start[j] + np.clip(commands[j] - start[j], -ramp, ramp)
            np.testing.assert_allclose(got[:, 3], rudder, rtol=0, atol=1e-15)

        # the reference, step by step (no kink of the rudder's path inside an integration)
        want = [np.zeros(7)]
        for k in range(n):
            slope = (rudder[k + 1] - rudder[k]) / dt
            start = (k * dt, rudder[k], slope, resp)
            sol = scipy.integrate.solve_ivp(
                lambda s, x, c=start: hull(s, x, c[1] + c[2] * (s - c[0]), c[3]),
                (k * dt, (k + 1) * dt), want[-1], rtol=1e-12, atol=1e-14, method="DOP853")
            want.append(sol.y[:, -1])
        want = np.array(want)
        scale = np.abs(want).max(axis=0)
        err = np.abs(got[:, [0, 1, 2, 4, 5, 6, 7]] - want).max(axis=0) / np.where(scale > 0, scale, 1.0)
        # yaw and pitch: exact but for the characteristic's corrector, second order in the substep (up to
        # 2e-4 of the rate: frigate-9 at full rudder); roll: the quadratic damping's corrector: up to 1.2e-3
        # of the roll rate's amplitude (frigate-9 at dt 2 s)
        yaw = 2e-11 if ship.steering.is_linear else 1e-3
        np.testing.assert_array_less(err, [yaw, yaw, yaw, 3e-3, 3e-3, 2e-11, 2e-11], err_msg=f"dt {dt}")
