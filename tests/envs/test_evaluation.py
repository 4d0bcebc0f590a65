"""envs.evaluation against hand-computed cases: zero rudder (J = e0^2 T), constant rudder on an ideal gear."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import compass
import envs
import plant
from envs.evaluation import Evaluation, evaluate, mean_half_width, mean_interval, paired_difference

T_EPISODE = 300


def _calm_noise_free(**extra) -> dict:
    """A calm sea and perfect sensors: with a constant rudder the heading follows the Nomoto model exactly."""
    keywords = dict(sea_state=plant.SeaState.calm(), magnetometer=compass.Magnetometer(),
                    inclinometer=compass.Inclinometer(), gyro=envs.RateGyro.perfect(),
                    episode_steps=T_EPISODE)
    keywords.update(extra)
    return keywords


def _constant(value: float):
    return lambda obs: np.full((obs.shape[0], 1), value, dtype=np.float32)


def _ideal_gear_first_order() -> plant.Ship:
    ship = plant.presets.get("mariner-first-order")
    gear = plant.SteeringGear(rudder_limit=ship.gear.rudder_limit, rate_limit=math.inf, time_constant=0.0)
    return dataclasses.replace(ship, steering=ship.steering.linear_part(), gear=gear)  # the closed form's


def test_zero_rudder_keeps_the_initial_error_so_j_is_e0_squared_t():
    seeds = [3, 4, 5, 6]
    keywords = _calm_noise_free()  # random initial heading and course change: e0 differs per seed
    ev = evaluate(_constant(0.0), seeds, **keywords)
    single = envs.CourseKeepingEnv(**keywords)
    e0 = np.array([single.reset(seed=s)[1]["true_error"] for s in seeds])
    assert len(set(np.round(e0, 6))) == len(seeds)
    duration = T_EPISODE * 1.0
    np.testing.assert_allclose(ev.cost_error, e0**2 * duration, rtol=1e-12)
    np.testing.assert_array_equal(ev.cost_rudder, 0.0)
    np.testing.assert_allclose(ev.returns, -e0**2 * duration, rtol=1e-12)
    np.testing.assert_allclose(ev.rms_error, np.abs(e0), rtol=1e-12)
    np.testing.assert_allclose(ev.max_error, np.abs(e0), rtol=1e-12)
    np.testing.assert_allclose(ev.steady_error, e0, rtol=1e-12)
    np.testing.assert_allclose(ev.steady_rms, np.abs(e0), rtol=1e-12)
    assert ev.duration == duration and ev.steady_start == 150.0 and ev.seeds == tuple(seeds)
    # The deviation of a level ship on a constant heading is constant: its mean is the reset value.
    dev0 = np.array([single.reset(seed=s)[1]["deviation"] for s in seeds])
    np.testing.assert_allclose(ev.steady_deviation, dev0, rtol=1e-12, atol=1e-15)
    assert ev.mean_cost == pytest.approx(float(np.mean(e0**2)) * duration, rel=1e-12)


def test_constant_rudder_on_an_ideal_gear_matches_the_closed_form():
    # First-order Nomoto, rudder d from t = 0: psi(t) = psi0 + K d (t - T (1 - exp(-t/T))), so with
    # u = psi - psi0: int e^2 = e0^2 Tf + 2 e0 int u + int u^2 with
    #   int u   = K d (Tf^2/2 - T Tf + T^2 (1 - E)),                    E = exp(-Tf/T)
    #   int u^2 = (K d)^2 (((Tf - T)^3 + T^3)/3 - 2 T^2 Tf E + T^3 (1 - E^2)/2),
    # and int lambda d^2 = lambda d^2 Tf exactly.
    ship = _ideal_gear_first_order()
    change = math.radians(10.0)
    keywords = _calm_noise_free(ship=ship, scenario=envs.Scenario.fixed(0.3, change))
    action = np.float32(0.02)
    ev = evaluate(_constant(float(action)), [0, 1, 2], **keywords)
    k, t_ship = ship.steering.K, ship.steering.T
    d = float(action) * ship.gear.rudder_limit
    tf, e0, kd = float(T_EPISODE), -change, k * float(action) * ship.gear.rudder_limit
    big_e = math.exp(-tf / t_ship)
    int_u = kd * (tf**2 / 2 - t_ship * tf + t_ship**2 * (1 - big_e))
    int_u2 = kd**2 * (((tf - t_ship) ** 3 + t_ship**3) / 3 - 2 * t_ship**2 * tf * big_e
                      + t_ship**3 * (1 - big_e**2) / 2)
    np.testing.assert_allclose(ev.cost_error, e0**2 * tf + 2 * e0 * int_u + int_u2, rtol=1e-9)
    np.testing.assert_allclose(ev.cost_rudder, 0.1 * d * d * tf, rtol=1e-12)
    t = np.arange(T_EPISODE + 1.0)
    e = e0 + kd * (t - t_ship * (1 - np.exp(-t / t_ship)))
    np.testing.assert_allclose(ev.max_error, np.abs(e).max(), rtol=1e-9)
    np.testing.assert_allclose(ev.steady_error, e[150:].mean(), rtol=1e-9)
    np.testing.assert_allclose(ev.steady_rms, np.sqrt(np.mean(e[150:] ** 2)), rtol=1e-9)
    # Fixed scenario, no noise: every seed gives the same J, so the interval has zero width.
    low, high = ev.cost_interval()
    assert low == pytest.approx(ev.mean_cost, rel=1e-12) and high == pytest.approx(ev.mean_cost, rel=1e-12)


def test_batched_evaluation_equals_single_env_episodes():
    import autopilot

    keywords = {"episode_steps": 40}
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    controller = autopilot.tune(config.ship, weight=config.weight).controller
    seeds = [10, 11, 12]
    ev = evaluate(controller.policy(rudder_limit=config.rudder_limit), seeds, record=True, **keywords)
    for j, s in enumerate(seeds):
        env = envs.CourseKeepingEnv(**keywords)
        obs, info = env.reset(seed=s)
        total, errors = 0.0, [info["true_error"]]
        policy = controller.policy(rudder_limit=config.rudder_limit)
        for _ in range(40):
            obs, reward, _, truncated, info = env.step(policy(obs[None])[0])
            total += reward
            errors.append(info["true_error"])
        assert truncated
        assert ev.returns[j] == total
        np.testing.assert_array_equal(ev.trajectories["true_error"][:, j], errors)
        assert ev.max_error[j] == max(abs(e) for e in errors)
    np.testing.assert_allclose(ev.cost, -ev.returns, rtol=1e-13)
    assert ev.trajectories["time"].shape == (41, 3)
    np.testing.assert_array_equal(ev.trajectories["time"][:, 0], np.arange(41.0))


def test_a_stateful_policy_is_reset_before_the_episodes():
    class Counting:
        resets = 0

        def reset(self):
            self.resets += 1

        def __call__(self, obs):
            return np.zeros((obs.shape[0], 1))

    policy = Counting()
    evaluate(policy, [0, 1], episode_steps=3)
    evaluate(policy, [0, 1], episode_steps=3)
    assert policy.resets == 2


def test_mean_interval_of_one_sample_is_undefined():
    # the mean is the sample; no spread to estimate, so the interval's ends are nan (printed "undefined")
    mean, low, high = mean_interval([2.5])
    assert mean == 2.5 and math.isnan(low) and math.isnan(high)
    mean, half = mean_half_width([2.5])
    assert mean == 2.5 and math.isnan(half)
    m, lo, hi = mean_interval([1.0, 2.0, 4.0])
    assert (m - mean_half_width([1.0, 2.0, 4.0])[1], m + mean_half_width([1.0, 2.0, 4.0])[1]) == (lo, hi)
    assert mean_interval([2.0, 2.0]) == (2.0, 2.0, 2.0)  # two equal samples: an interval of zero width


def test_mean_interval_against_the_t_table():
    # Samples 1, 2, 3, 4: mean 2.5, s = sqrt(5/3); t(0.975, 3) = 3.182446305 (Student-t table).
    mean, low, high = mean_interval([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * math.sqrt(5.0 / 3.0) / 2.0
    assert mean == 2.5
    assert low == pytest.approx(2.5 - half, rel=1e-12) and high == pytest.approx(2.5 + half, rel=1e-12)
    # 90 %: t(0.95, 3) = 2.353363435.
    _, low90, _ = mean_interval([1.0, 2.0, 3.0, 4.0], confidence=0.9)
    assert low90 == pytest.approx(2.5 - 2.353363434801823 * math.sqrt(5.0 / 3.0) / 2.0, rel=1e-12)


def test_paired_difference_of_two_policies_on_the_same_seeds():
    keywords = _calm_noise_free(episode_steps=20)
    zero = evaluate(_constant(0.0), [1, 2, 3], **keywords)
    some = evaluate(_constant(0.1), [1, 2, 3], **keywords)
    mean, low, high = paired_difference(some, zero)
    assert mean == pytest.approx(float(np.mean(some.cost - zero.cost)), rel=1e-12)
    assert low <= mean <= high
    assert paired_difference(zero, zero) == (0.0, 0.0, 0.0)
    other = evaluate(_constant(0.0), [1, 2, 4], **keywords)
    with pytest.raises(ValueError, match="same seeds in the same order"):
        paired_difference(zero, other)
    with pytest.raises(TypeError, match="a and b must be Evaluations"):
        paired_difference(zero, 1.0)


def test_summary_names_the_numbers():
    ev = evaluate(_constant(0.0), [1, 2], **_calm_noise_free(episode_steps=10))
    text = ev.summary("zero rudder")
    assert text.startswith(f"zero rudder: J = {ev.mean_cost:.4g} [95% CI") and "(2 seeds)" in text
    assert isinstance(ev, Evaluation) and "CI" not in evaluate(_constant(0.0), [1], episode_steps=5).summary()


@pytest.mark.parametrize(("seeds", "error", "match"), [
    ([], ValueError, "seeds must hold at least one seed"),
    ([1, -2], ValueError, r"seeds must be non-negative ints, got -2"),
    ([1.5], ValueError, r"seeds must be non-negative ints, got 1\.5"),
    (3, TypeError, "seeds must be a sequence of non-negative ints, got 3"),
])
def test_bad_seeds(seeds, error, match):
    with pytest.raises(error, match=match):
        evaluate(_constant(0.0), seeds, episode_steps=3)


def test_bad_arguments_and_policies():
    with pytest.raises(ValueError, match=r"steady_fraction must be a number in \(0, 1\], got 0"):
        evaluate(_constant(0.0), [0], steady_fraction=0, episode_steps=3)
    with pytest.raises(ValueError, match=r"steady_fraction must be a number in \(0, 1\], got 1\.5"):
        evaluate(_constant(0.0), [0], steady_fraction=1.5, episode_steps=3)
    with pytest.raises(TypeError, match="policy must be callable"):
        evaluate("rudder", [0], episode_steps=3)
    with pytest.raises(ValueError, match=r"policy must return 2 actions \(shape \(2, 1\)\).*shape \(3, 1\)"):
        evaluate(lambda obs: np.zeros((3, 1)), [0, 1], episode_steps=3)
    with pytest.raises(ValueError, match="policy returned non-finite actions at step 1"):
        evaluate(lambda obs: np.full((obs.shape[0], 1), np.nan), [0, 1], episode_steps=3)
    with pytest.raises(ValueError, match="episode_steps must be >= 1, got 0"):
        evaluate(_constant(0.0), [0], episode_steps=0)
    with pytest.raises(ValueError, match="at least 1 sample, got shape"):
        mean_interval([])
    with pytest.raises(ValueError, match=r"confidence must be a number in \(0, 1\), got 1\.0"):
        mean_interval([1.0, 2.0], confidence=1.0)
    with pytest.raises(ValueError, match="values must be finite"):
        mean_interval([1.0, np.inf])
    low, high = evaluate(_constant(0.0), [0], episode_steps=3).cost_interval()
    assert math.isnan(low) and math.isnan(high)  # one seed: the interval is undefined


def test_to_pandas_gives_one_row_per_seed_with_units_in_the_column_names():
    pd = pytest.importorskip("pandas")
    seeds = [4, 2, 9]
    ev = evaluate(_constant(0.2), seeds, episode_steps=20, steady_fraction=0.25)
    frame = ev.to_pandas()
    assert isinstance(frame, pd.DataFrame) and frame.shape == (3, len(envs.evaluation.PANDAS_COLUMNS))
    assert tuple(frame.columns) == envs.evaluation.PANDAS_COLUMNS
    assert frame["seed"].tolist() == seeds and frame["seed"].dtype == np.int64
    columns = {"return_rad2_s": ev.returns, "cost_rad2_s": ev.cost, "cost_error_rad2_s": ev.cost_error,
               "cost_rudder_rad2_s": ev.cost_rudder, "true_error_rms_rad": ev.rms_error,
               "true_error_max_rad": ev.max_error, "steady_error_mean_rad": ev.steady_error,
               "steady_error_rms_rad": ev.steady_rms, "steady_deviation_mean_rad": ev.steady_deviation}
    for name, values in columns.items():
        assert frame[name].dtype == np.float64
        np.testing.assert_array_equal(frame[name].to_numpy(), values, err_msg=name)
    np.testing.assert_allclose(frame["cost_rad2_s"], -frame["return_rad2_s"], rtol=1e-12)
    assert frame.attrs == {"duration_s": 20.0, "steady_start_s": 15.0, "weight": ev.weight}
    # Seeds beyond int64 (the streams take up to 2**128) stay exact, as Python ints.
    big = dataclasses.replace(ev, seeds=(2**100, 1, 2)).to_pandas()
    assert big["seed"].tolist() == [2**100, 1, 2]


def test_to_pandas_without_pandas_says_how_to_get_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    ev = evaluate(_constant(0.0), [0], episode_steps=3)
    with pytest.raises(ImportError, match=r"Evaluation.to_pandas needs pandas, an optional dependency: "
                                          r'pip install "lubberline\[pandas\]"'):
        ev.to_pandas()
