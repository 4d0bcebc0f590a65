"""The reference of a turn (envs.turns) against its closed forms, and the environments that follow it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

import compass
import envs
import plant
from envs import CourseKeepingEnv, CourseKeepingVectorEnv, TurnReference
from envs.turns import DEG_PER_MIN, achievable_rate, course_schedule, smallest_radius, yaw_time_constant

MARINER = plant.presets.get("mariner")
RATE = 30.0 * DEG_PER_MIN
CALM = dict(sea_state=plant.SeaState.calm(), magnetism=compass.ShipMagnetism.none(),
            magnetometer=compass.Magnetometer.perfect(), gyro=envs.RateGyro.perfect())


def _turn(**kw):
    return TurnReference(rate_of_turn=RATE, **kw).for_ship(MARINER)


@pytest.mark.parametrize("change_deg", [90.0, -90.0, 4.0, -1.0, 179.0, 400.0])
def test_the_profile_is_its_closed_form(change_deg):
    turn = _turn()
    r, a = turn.rate, turn.angular_acceleration
    assert a == pytest.approx(r / yaw_time_constant(MARINER), rel=1e-15)
    change = math.radians(change_deg)
    d = abs(change)
    # time-optimal duration: |change| / R + R / A when it reaches R, else 2 sqrt(|change| / A)
    expected = d / r + r / a if d >= r * r / a else 2.0 * math.sqrt(d / a)
    plan = turn.plan(0.4, change)
    assert float(plan.duration[0]) == pytest.approx(expected, rel=1e-12)
    t = np.linspace(0.0, expected + 60.0, 40001)
    psi, rate, acc = turn.at(plan, t)
    side = math.copysign(1.0, change)
    assert np.all(np.abs(rate) <= r * (1 + 1e-12))  # never above the preset
    assert np.all(side * rate >= 0.0)  # one way only: no overshoot by construction
    assert np.all(side * (psi - 0.4 - change) <= 1e-15)
    assert psi[-1] == 0.4 + change and rate[-1] == 0.0 and acc[-1] == 0.0  # on the set course exactly
    assert set(np.unique(np.abs(acc))) <= {0.0, a}
    # continuity and the derivatives: psi' = r, r' = rdot
    h = t[1] - t[0]
    assert np.max(np.abs(np.diff(psi))) <= r * h * (1 + 1e-9)
    # (the trapezoid is exact but where a switch of phase falls inside a sample: there by up to a h / 4)
    assert np.allclose(np.diff(psi) / h, 0.5 * (rate[1:] + rate[:-1]), rtol=0, atol=a * h / 4 + 1e-12)
    inner = np.abs(np.diff(rate)) / h
    assert np.all(inner <= a * (1 + 1e-9))
    if d >= r * r / a:
        assert np.max(np.abs(rate)) == pytest.approx(r, rel=1e-12)


def test_a_change_during_a_turn_starts_from_the_reference_and_comes_back_if_it_must():
    turn = _turn()
    a = turn.angular_acceleration
    # moving at R towards a target closer than the stopping distance R^2 / (2 A): it stops beyond, returns
    plan = turn.plan(0.0, 0.1 * RATE**2 / a, RATE)
    t = np.linspace(0.0, float(plan.duration[0]), 20001)
    psi, rate, _ = turn.at(plan, t)
    assert psi[0] == 0.0 and rate[0] == pytest.approx(RATE, rel=1e-12)
    assert np.max(psi) == pytest.approx(RATE**2 / (2 * a), rel=1e-6)  # the stop from full rate
    assert psi[-1] == pytest.approx(0.1 * RATE**2 / a, abs=1e-15) and np.min(rate) < 0.0
    # towards a distant target at half the rate: accelerate on, no reversal
    plan = turn.plan(0.0, 1.0, 0.5 * RATE)
    psi, rate, _ = turn.at(plan, np.linspace(0.0, float(plan.duration[0]), 20001))
    assert np.all(rate >= 0.0) and psi[-1] == 1.0 and np.max(rate) == pytest.approx(RATE, rel=1e-12)
    with pytest.raises(ValueError, match="rate must be at most the preset rate"):
        turn.plan(0.0, 1.0, 2.0 * RATE)


def test_reference_turns_the_shorter_way_and_wraps():
    turn = _turn()
    psi, r, _ = turn.reference(math.radians(350.0), math.radians(10.0), 1e4)
    assert psi[0] == pytest.approx(math.radians(10.0), abs=1e-12)
    _, r, _ = turn.reference(math.radians(350.0), math.radians(10.0), 30.0)
    assert r[0] > 0.0  # through north, to starboard


def test_radius_and_time_constant():
    rho = 2000.0
    turn = TurnReference(radius=rho, time_constant=50.0).for_ship(MARINER)
    assert turn.rate == MARINER.speed / rho and turn.angular_acceleration == turn.rate / 50.0
    assert TurnReference(rate_of_turn=RATE, acceleration=1e-4).angular_acceleration == 1e-4  # no ship needed


def test_the_rudder_limit_bounds_rate_and_radius():
    limit = achievable_rate(MARINER)
    # the steady turn at full rudder: H(r) = K delta_max
    assert MARINER.steering.characteristic(limit) == pytest.approx(
        MARINER.steering.K * MARINER.gear.rudder_limit, rel=1e-9)
    assert smallest_radius(MARINER) == MARINER.speed / limit
    TurnReference(rate_of_turn=limit).for_ship(MARINER)  # exactly the limit is allowed
    with pytest.raises(ValueError, match="rate_of_turn must be at most"):
        TurnReference(rate_of_turn=120 * DEG_PER_MIN).for_ship(MARINER)
    with pytest.raises(ValueError, match="radius must be at least"):
        TurnReference(radius=0.9 * smallest_radius(MARINER)).for_ship(MARINER)


@pytest.mark.parametrize(("keywords", "match"), [
    ({"rate_of_turn": -0.01}, "rate_of_turn must be > 0"),
    ({"radius": 0.0}, "radius must be > 0"),
    ({"rate_of_turn": math.nan}, "rate_of_turn must be a finite number"),
    ({}, "exactly one of rate_of_turn"),
    ({"rate_of_turn": 0.01, "radius": 1000.0}, "exactly one of rate_of_turn"),
    ({"rate_of_turn": 0.01, "acceleration": 1e-4, "time_constant": 10.0}, "at most one of acceleration"),
    ({"rate_of_turn": 0.01, "acceleration": -1e-4}, "acceleration must be > 0"),
])
def test_bad_turns_name_the_argument(keywords, match):
    with pytest.raises(ValueError, match=match):
        TurnReference(**keywords)


def test_a_turn_needs_the_ship_for_a_radius_or_the_default_acceleration():
    with pytest.raises(ValueError, match="needs the ship"):
        TurnReference(radius=1000.0).rate  # noqa: B018
    with pytest.raises(ValueError, match="needs the ship"):
        TurnReference(rate_of_turn=RATE).angular_acceleration  # noqa: B018
    with pytest.raises(TypeError, match=r"turn must be None or an envs\.TurnReference"):
        CourseKeepingEnv(turn=0.01)
    with pytest.raises(ValueError, match="rate_of_turn must be at most"):
        CourseKeepingEnv(turn=TurnReference(rate_of_turn=0.1))  # checked against the env's ship


@pytest.mark.parametrize("dt", [0.5, 1.0, 2.0])
def test_the_ordered_course_is_the_reference_whatever_the_control_period(dt):
    turn = TurnReference(rate_of_turn=RATE)
    env = CourseKeepingEnv(turn=turn, scenario=envs.Scenario.fixed(0.3, math.radians(90.0)), dt=dt,
                           episode_duration=400.0)
    _, info = env.reset(seed=1)
    assert info["ordered_course"] == 0.3 and info["set_course"] == pytest.approx(0.3 + math.pi / 2, abs=1e-15)
    bound = env.config.turn
    for _ in range(round(400.0 / dt)):
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        psi, r, rdot = bound.reference(0.3, 0.3 + math.pi / 2, info["time"])
        assert info["ordered_course"] == pytest.approx(psi[0], abs=1e-12)
        assert info["reference_rate"] == pytest.approx(r[0], abs=1e-15)
        assert info["reference_acceleration"] == rdot[0]
    assert info["ordered_course"] == info["set_course"]


@pytest.mark.parametrize("dt", [2.0, 1.0, 0.5])
def test_the_cost_is_the_integral_of_the_error_to_the_moving_reference(dt):
    # Rudder amidships in calm water with a perfect compass: the ship holds psi = 0, so e = -psi_d and
    # J = int psi_d^2 dt, integrated here by quadrature of the closed form across its switches of phase.
    env = CourseKeepingEnv(turn=TurnReference(rate_of_turn=RATE), scenario=envs.Scenario.fixed(0.0, 1.2),
                           dt=dt, episode_duration=400.0, **CALM)
    env.reset(seed=0)
    total = sum(env.step(np.zeros(1, dtype=np.float32))[4]["cost_error"] for _ in range(round(400.0 / dt)))
    assert env.unwrapped._sim.ship.heading[0] == 0.0
    turn = env.config.turn
    plan = turn.plan(0.0, 1.2)
    switches = [float(plan.accelerating[0]), float(plan.accelerating[0] + plan.holding[0]),
                float(plan.duration[0])]
    exact = scipy.integrate.quad(lambda t: turn.at(plan, t)[0][0] ** 2, 0.0, 400.0, points=switches,
                                 limit=200, epsabs=1e-13, epsrel=1e-13)[0]
    # (the Hermite cubic of the compiled step with psi_ref held would miss by 0.1 % to 0.4 %)
    assert total == pytest.approx(exact, rel=1e-7)


def test_no_turn_is_todays_step_bit_for_bit():
    actions = np.random.default_rng(3).uniform(-1, 1, (30, 1)).astype(np.float32)
    a, b = CourseKeepingEnv(), CourseKeepingEnv(turn=None, course_schedule=None)
    assert a.info_keys == b.info_keys == envs.INFO_KEYS
    oa, ia = a.reset(seed=2)
    ob, ib = b.reset(seed=2)
    assert np.array_equal(oa, ob) and ia == ib
    for act in actions:
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1:] == rb[1:]


TURNING = {"turn": TurnReference(rate_of_turn=RATE), "course_schedule": ((25.0, 2.0), (31.0, -1.0))}
# (the vector environment equals gymnasium's SyncVectorEnv with these: tests/envs/test_environments.py)


def test_one_ship_vector_equals_the_single_env_with_a_turn():
    actions = np.random.default_rng(2).uniform(-1, 1, (40, 1)).astype(np.float32)
    vec = CourseKeepingVectorEnv(num_envs=1, episode_steps=50, **TURNING)
    single, again = (CourseKeepingEnv(episode_steps=50, **TURNING) for _ in range(2))
    obs_v, info_v = vec.reset(seed=5)
    obs_s, info_s = single.reset(seed=5)
    assert again.reset(seed=5)[1] == info_s  # same seed, same episode
    assert np.array_equal(obs_v[0], obs_s) and all(info_v[k][0] == info_s[k] for k in single.info_keys)
    for act in actions:
        obs_v, r_v, _, _, info_v = vec.step(act[None, :])
        obs_s, r_s, _, _, info_s = single.step(act)
        assert again.step(act)[4] == info_s
        assert np.array_equal(obs_v[0], obs_s) and r_v[0] == r_s
        assert all(info_v[k][0] == info_s[k] for k in single.info_keys)
    assert {"set_course", "reference_rate", "reference_acceleration"} <= set(info_s)


def test_a_schedule_changes_the_set_course_by_a_step_or_along_the_turn():
    schedule = ((10.0, 1.0), (40.0, -0.5))
    step = CourseKeepingEnv(course_schedule=schedule, scenario=envs.Scenario.fixed(0.0, 0.2),
                            episode_duration=100.0)
    _, info = step.reset(seed=0)
    assert info["ordered_course"] == info["set_course"] == 0.2 and info["reference_rate"] == 0.0
    seen = {}
    for _ in range(60):
        _, _, _, _, info = step.step(np.zeros(1, dtype=np.float32))
        seen[round(info["time"])] = (info["ordered_course"], info["set_course"])
    assert seen[9] == (0.2, 0.2) and seen[10] == (1.0, 1.0) and seen[39] == (1.0, 1.0) and seen[40] == (-0.5,
                                                                                                          -0.5)
    turning = CourseKeepingEnv(course_schedule=schedule, turn=TurnReference(rate_of_turn=RATE),
                               scenario=envs.Scenario.fixed(0.0, 0.2), episode_duration=400.0)
    _, info = turning.reset(seed=0)
    courses, sets, rates = [info["ordered_course"]], [info["set_course"]], [info["reference_rate"]]
    for _ in range(400):
        _, _, _, _, info = turning.step(np.zeros(1, dtype=np.float32))
        courses.append(info["ordered_course"])
        sets.append(info["set_course"])
        rates.append(info["reference_rate"])
    courses, rates = np.array(courses), np.array(rates)
    assert sets[9] == 0.2 and sets[10] == 1.0 and sets[40] == -0.5 and courses[-1] == -0.5
    assert np.max(np.abs(np.diff(courses))) <= RATE * (1 + 1e-12)  # continuous: never faster than R
    assert np.max(np.abs(rates)) <= RATE * (1 + 1e-12) and rates[-1] == 0.0 and np.min(rates) < 0.0
    assert np.max(courses) < 1.0  # turned back towards -0.5 before reaching 1.0


def test_course_schedule_from_a_log():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    c = [0.5, 0.5, 0.7, 0.7, 0.1]
    assert course_schedule(t, c) == ((0.0, 0.5), (2.0, 0.7), (4.0, 0.1))
    with pytest.raises(ValueError, match="must not decrease"):
        course_schedule([1.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="course_schedule's times must increase"):
        CourseKeepingEnv(course_schedule=((5.0, 0.1), (5.0, 0.2)))
    with pytest.raises(ValueError, match=r"course_schedule\[0\]\[0\] \(time_s\) must be >= 0"):
        CourseKeepingEnv(course_schedule=((-1.0, 0.1),))
    with pytest.raises(TypeError, match=r"course_schedule\[0\] must be a \(time_s, course_rad\) pair"):
        CourseKeepingEnv(course_schedule=(1.0,))
