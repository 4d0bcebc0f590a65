"""Tests of the simulated tuning (autopilot/simulation/simulated.py) and the batched rollouts
(autopilot/simulation/rollout.py).

Truths: on a linear loop (ideal gear, perfect compass, calm sea) the co-simulation's J is the
Lyapunov J of autopilot.control.cost for each episode's course change, so the simulated optimum is the
analytic one; common random numbers make a candidate's J independent of the batch it sails in;
the t interval is scipy's; saturation and sensor noise are measured where they exist and are
zero where they cannot.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import scipy.stats

import autopilot
import compass
import envs
import plant
from autopilot.simulation.rollout import (
    ProgressReporter,
    RolloutGroup,
    RolloutStats,
    episode_seeds,
    run_groups,
)
from autopilot.simulation.simulated import (
    LoopDiagnostics,
    SimulatedTuningResult,
    noise_free_kwargs,
    simulate_gains,
)

MARINER = plant.presets.get("mariner")

# A quick first-order ship (closed loop settles in ~40 s) with a gear that never saturates.
LINEAR_SHIP = plant.Ship(plant.NomotoFirstOrder(K=0.2, T=20.0),
                         plant.SteeringGear(rudder_limit=0.5 * math.pi, rate_limit=math.inf),
                         MARINER.motions, MARINER.length, MARINER.speed, "linear")

PERFECT = dict(magnetism=compass.ShipMagnetism.none(), magnetometer=compass.Magnetometer.perfect(),
               inclinometer=compass.Inclinometer(), gyro=envs.RateGyro.perfect(),
               sea_state=plant.SeaState.calm())

LINEAR_KW = dict(PERFECT, dt=0.5, episode_duration=150.0,
                 scenario=envs.Scenario(course_change=(math.radians(15.0), math.radians(30.0))))


@pytest.fixture(scope="module")
def linear_result() -> SimulatedTuningResult:
    return autopilot.tune(LINEAR_SHIP, method="simulation", episodes=4, seed=3, env_kwargs=LINEAR_KW,
                          tolerance=0.02)


def _course_changes(kw: dict, seeds: tuple[int, ...]) -> np.ndarray:
    env = envs.CourseKeepingVectorEnv(num_envs=len(seeds), ship=LINEAR_SHIP, **kw)
    _, info = env.reset(seed=list(seeds))
    return compass.wrap_angle(info["ordered_course"] - info["true_heading"])


def test_linear_loop_returns_the_analytic_optimum(linear_result: SimulatedTuningResult) -> None:
    r = linear_result
    assert isinstance(r, SimulatedTuningResult) and r.method == "simulation"
    changes = _course_changes(LINEAR_KW, r.seeds)
    assert np.ptp(changes) > math.radians(1.0)  # the episodes differ: the interval has a width
    unit = autopilot.cost(LINEAR_SHIP, r.analytic.controller, 0.1, 1.0).total  # J per rad^2 of step
    predicted = unit * changes ** 2
    # Each episode at the analytic gains is the Lyapunov J of its course change, up to the sampled
    # control (the PD's command held over dt = 0.5 s costs 1.6e-3 of J here, falling as dt^2).
    np.testing.assert_allclose(r.analytic_simulated.episode_costs, predicted, rtol=2.5e-3)
    low, high = r.cost_interval
    assert low < float(np.mean(predicted)) < high
    assert r.simulated_cost == pytest.approx(float(np.mean(predicted)), rel=2.5e-3)
    assert r.simulated_cost <= r.analytic_simulated.cost  # the search never returns a worse point
    assert r.gain == pytest.approx(r.analytic.gain, rel=0.06)
    assert r.derivative_time == pytest.approx(r.analytic.derivative_time, rel=0.06)
    # J is flat there: less than 0.5 % to gain (what the sampled control prefers), and the
    # explanation says so.
    assert 0.0 <= -r.relative_change["cost"] < autopilot.simulation.simulated.SIGNIFICANT_COST_CHANGE
    assert "not significantly better" in r.explanation
    assert "no rudder saturation" in r.explanation


def test_linear_loop_measures_no_saturation_noise_or_heeling(linear_result: SimulatedTuningResult) -> None:
    for d in (linear_result.simulated, linear_result.analytic_simulated):
        assert d.rudder_saturation == 0.0 and d.rate_saturation == 0.0
        assert d.rudder_rate_rms == d.rudder_rate_rms_noise_free  # no noise to remove
        assert d.noise_rudder_rate_rms == 0.0
        assert d.heeling_error_amplitude < 1e-12  # a perfect compass has none, whatever the heel


def test_result_fields_and_summary(linear_result: SimulatedTuningResult) -> None:
    r = linear_result
    assert r.episodes == 4 and r.seeds == (3, 4, 5, 6)
    assert r.start == (r.analytic.gain, r.analytic.derivative_time)
    assert r.env_kwargs["ship"] is LINEAR_SHIP and r.env_kwargs["weight"] == 0.1
    assert r.history[0][:2] == pytest.approx(r.start)
    js = [h[2] for h in r.history]
    assert all(b <= a for a, b in itertools.pairwise(js))  # the centre's J never rises
    assert r.relative_change["gain"] == pytest.approx(r.gain / r.analytic.gain - 1.0)
    assert r.cost.total == pytest.approx(autopilot.cost(LINEAR_SHIP, r.controller, 0.1, r.cost.step).total)
    text = r.summary()
    for word in ("analytic", "simulated", "Kp", "Td (s)", "95% interval", "rate limit", "why:"):
        assert word in text
    # The paired improvement is the difference of the two gain pairs' episode costs.
    diff = r.analytic_simulated.episode_costs - r.simulated.episode_costs
    assert r.improvement == pytest.approx(float(np.mean(diff)), rel=1e-12, abs=1e-15)


def test_common_random_numbers_make_a_candidate_independent_of_its_batch() -> None:
    kw = dict(ship=MARINER, episode_duration=60.0)
    seeds = (11, 12)
    alone = simulate_gains(kw, [2.0], [10.0], seeds)[0]
    together = simulate_gains(kw, [0.5, 2.0, 4.0], [5.0, 10.0, 20.0], seeds)[1]
    np.testing.assert_allclose(together.episode_costs, alone.episode_costs, rtol=1e-12)
    assert together.rudder_rate_rms == pytest.approx(alone.rudder_rate_rms, rel=1e-12)
    # Different seeds are different waves and noise.
    other = simulate_gains(kw, [2.0], [10.0], (13, 14))[0]
    assert not np.allclose(other.episode_costs, alone.episode_costs)


def test_rate_limit_and_noise_are_measured_in_a_rough_sea() -> None:
    kw = dict(ship=MARINER, episode_duration=120.0, sea_state=plant.SeaState(4.0, 9.0, math.radians(90.0)))
    d = simulate_gains(kw, [3.5], [12.0], (0, 1), noise_free=True)[0]
    assert d.rate_saturation > 0.05  # the SOLAS gear (2.3 deg/s) cannot follow a 3.5-gain PD in waves
    # at the rate limit the sensors' noise cannot add rudder rate: their share is measured in calm water
    # (test_compass_noise_share_of_the_rudder_rate)
    assert d.heeling_error_amplitude > math.radians(0.1)  # the default card has J = 1
    assert 5.0 < d.heeling_error_period < 40.0


def test_saturating_loop_moves_the_optimum_and_says_why() -> None:
    # A 40 deg course change with the SOLAS gear: the analytic gains drive the rudder into its rate limit.
    kw = dict(PERFECT, dt=1.0, episode_duration=300.0)
    r = autopilot.tune(MARINER, step=math.radians(40.0), method="simulation", seeds=[0, 1], env_kwargs=kw,
                       tolerance=0.04)
    assert r.analytic_simulated.rate_saturation > 0.01
    assert r.improvement > 0.0 and r.simulated_cost < r.analytic_simulated.cost
    assert "rate limit" in r.explanation


def test_validation_seeds_measure_on_other_episodes() -> None:
    kw = dict(episode_duration=60.0)
    r = autopilot.tune(MARINER, method="simulation", seeds=[0, 1], validation_seeds=[5, 6, 7], env_kwargs=kw,
                       tolerance=0.3)
    assert r.validation_seeds == (5, 6, 7) and r.simulated.episode_costs.shape == (3,)
    again = simulate_gains(r.env_kwargs, [r.gain], [r.derivative_time], (5, 6, 7))[0]
    np.testing.assert_allclose(r.simulated.episode_costs, again.episode_costs, rtol=1e-12)
    assert "3 other episodes" in r.summary()
    with pytest.raises(ValueError, match="validation_seeds must not repeat"):
        autopilot.tune(MARINER, method="simulation", seeds=[0, 1], validation_seeds=[1, 2], env_kwargs=kw)


def test_compass_noise_share_of_the_rudder_rate() -> None:
    # the linear ship: the shares are differences of mean squares, which the characteristic's nonlinearity
    # in the course change would blur
    linear = dataclasses.replace(MARINER, steering=MARINER.steering.linear_part())
    kw = dict(ship=linear, episode_duration=120.0, gyro=envs.RateGyro(noise=math.radians(0.2)),
              sea_state=plant.SeaState.calm())
    d = simulate_gains(kw, [3.5], [12.0], (0, 1), noise_free=True)[0]
    assert d.rudder_rate_rms_noise_free < d.rudder_rate_rms  # the sensors' noise adds rudder rate
    assert d.noise_rudder_rate_rms > 0.0
    # A noisy gyro: its noise (through Kp Td) is more of the rudder rate than the compass's (through Kp).
    assert 0.0 < d.compass_noise_rudder_rate_rms < d.noise_rudder_rate_rms
    assert d.rudder_rate_rms_noise_free <= d.rudder_rate_rms_compass_noise_free <= d.rudder_rate_rms
    assert d.rate_source == "gyro"


def test_the_interval_is_envs_mean_interval_students_t() -> None:
    x = np.array([1.0, 2.5, 2.0, 4.0, 3.2])
    mean, low, high = envs.mean_interval(x, 0.95)
    lo, hi = scipy.stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=scipy.stats.sem(x))
    assert (mean, low, high) == pytest.approx((x.mean(), lo, hi), rel=1e-12)
    stats = RolloutStats(**{f.name: np.full((1, 1), 2.0) for f in dataclasses.fields(RolloutStats)})
    one = LoopDiagnostics.from_stats(1.0, 10.0, stats)  # one episode: the interval is undefined
    assert one.cost == 2.0 and math.isnan(one.cost_low) and math.isnan(one.cost_high)


def test_progress_callable_and_tqdm_like() -> None:
    calls = []

    class Bar:
        total = None
        n = 0

        def update(self, k: int) -> None:
            self.n += k

    bar = Bar()
    kw = dict(LINEAR_KW, episode_duration=20.0)
    autopilot.tune(LINEAR_SHIP, method="simulation", episodes=1, env_kwargs=kw, tolerance=0.3,
                   progress=lambda done, total: calls.append((done, total)))
    assert calls and [c[0] for c in calls] == list(range(1, len(calls) + 1))
    assert all(done <= total for done, total in calls)
    autopilot.tune(LINEAR_SHIP, method="simulation", episodes=1, env_kwargs=kw, tolerance=0.3, progress=bar)
    assert bar.n == len(calls) and bar.total == bar.n


def test_noise_free_kwargs_keep_biases_and_drop_noise() -> None:
    kw = dict(ship=MARINER, magnetometer=compass.Magnetometer(noise=1e-7, bias=(1e-7, 0.0, 0.0)),
              gyro=envs.RateGyro(noise=1e-3, bias=1e-4))
    nf = noise_free_kwargs(kw)
    assert nf["magnetometer"].noise == 0.0 and nf["magnetometer"].bias[0] == 1e-7
    assert nf["gyro"].noise == 0.0 and nf["gyro"].bias == 1e-4
    assert nf["inclinometer"].roll_noise == 0.0 and nf["inclinometer"].pitch_noise == 0.0


def test_run_groups_shapes_and_lockstep_check() -> None:
    g = RolloutGroup({"ship": MARINER, "episode_duration": 10.0}, [1.0, 2.0], [10.0, 20.0])
    (stats,) = run_groups([g], (0, 1, 2))
    assert stats.cost.shape == (2, 3) and np.all(stats.cost > 0)
    h = RolloutGroup({"ship": MARINER, "episode_duration": 20.0}, [1.0], [10.0])
    with pytest.raises(ValueError, match="lockstep"):
        run_groups([g, h], (0,))


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"episodes": 0}, ValueError, "episodes must be >= 1"),
    ({"episodes": 2.5}, TypeError, "episodes must be an int"),
    ({"seeds": []}, ValueError, "at least one seed"),
    ({"seeds": [1, 1]}, ValueError, "distinct"),
    ({"seeds": [1, -2]}, TypeError, "non-negative ints"),
    ({"seeds": [1, 2], "episodes": 3}, ValueError, "differs from the number of seeds"),
    ({"seed": -1}, TypeError, "seed must be a non-negative int"),
    ({"env_kwargs": {"ship": "mariner"}}, ValueError, "must not hold 'ship'"),
    ({"env_kwargs": {"weight": 0.5}}, ValueError, "differs from the tuning weight"),
    ({"env_kwargs": {"num_envs": 4}}, ValueError, "must not hold 'num_envs'"),
    ({"env_kwargs": {"heading_mode": "sideways"}}, ValueError, "env_kwargs: heading_mode must be one of"),
    ({"env_kwargs": {"colour": "red"}}, TypeError, "colour"),
    ({"env_kwargs": [1, 2]}, TypeError, "env_kwargs must be a mapping"),
    ({"tolerance": 0.0}, ValueError, "tolerance must be a number in"),
    ({"max_batches": 0}, ValueError, "max_batches must be >= 1"),
    ({"progress": 3}, TypeError, "progress must be None"),
])
def test_bad_input_is_a_clear_error(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        autopilot.tune(MARINER, method="simulation", **kwargs)


def test_bad_model_is_a_clear_error() -> None:
    with pytest.raises(TypeError, match=r"needs a plant\.Ship, a preset name or a ship file"):
        autopilot.tune(plant.NomotoFirstOrder(K=0.2, T=20.0), method="simulation")
    with pytest.raises(ValueError, match="a preset name"):
        autopilot.tune("titanic", method="simulation")


def test_episode_seeds() -> None:
    assert episode_seeds(3, 5) == (5, 6, 7)
    assert episode_seeds(None, 0, [4, 2]) == (4, 2)


def test_progress_reporter_refuses_junk() -> None:
    with pytest.raises(TypeError, match="progress must be None"):
        ProgressReporter("bar", 3)
