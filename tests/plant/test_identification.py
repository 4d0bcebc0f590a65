"""Output-error identification of Nomoto models from sea trials (plant/identification.py).

Truths: the fit's simulation against plant.simulate (bit-level agreement to rounding), exact
recovery from noise-free trials, coverage of the 95 % intervals over many noise seeds, unstable
ships, the classical zig-zag analysis against the output-error fit, and every documented error.
The long coverage runs (60 seeds of the first-order ship, 200 seeds of every model) are marked slow
(``python -m pytest -m slow``); a 20-seed run of the same coverage runs by default.
"""

import math
import warnings

import numpy as np
import pytest

import plant
from plant.identification import _grid, _simulate_linear

HEADING_NOISE = math.radians(0.2)
RATE_NOISE = math.radians(0.02)


def _linear_preset(name):
    """The preset with its steering linearised about straight running (the models these fits identify)."""
    ship = plant.presets.get(name)
    return plant.Ship(ship.steering.linear_part(), ship.gear, ship.motions, ship.length, ship.speed, name)


def _ship(steering, like="mariner"):
    base = plant.presets.get(like)
    return plant.Ship(steering, base.gear, base.motions, base.length, base.speed, "test")


FIRST = _ship(plant.NomotoFirstOrder(K=0.08, T=20.0), "frigate-6")
UNSTABLE_FIRST = _ship(plant.NomotoFirstOrder(K=-0.25, T=-150.0), "tanker")
NORRBIN = _ship(plant.NomotoFirstOrder(K=0.18, T=27.0, n3=0.6), "frigate-9")


def _trial(ship, *manoeuvres, dt=1.0, bias=0.0, with_rate=True):
    """Sampled zig-zags (rudder deg, change deg, reversals) as one trial, one run each."""
    trials = [plant.Trial.from_trajectory(
        plant.sampled_zigzag(ship, math.radians(r), math.radians(c), dt=dt, reversals=n, bias=bias),
        with_rate=with_rate, speed=ship.speed) for r, c, n in manoeuvres]
    return plant.Trial.concatenate(trials, name="synthetic")


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order", "tanker"])
@pytest.mark.parametrize("dt", [0.5, 1.0, 2.0])
def test_the_fits_simulation_is_plants_own_to_rounding(name, dt):
    ship = _linear_preset(name)
    tr = plant.sampled_zigzag(ship, math.radians(20.0), math.radians(5.0 if name == "tanker" else 20.0),
                              dt=dt, reversals=2)
    run = _grid(plant.Trial.from_trajectory(tr))[0]
    psi, r = _simulate_linear(ship.steering, run, 0.0, 0.0, 0.0)
    scale = np.max(np.abs(tr.psi))
    assert np.max(np.abs(psi - tr.psi)) < 1e-8 * scale  # rounding, grown by the unstable tanker
    assert np.max(np.abs(r - tr.r)) < 1e-6 * np.max(np.abs(tr.r))


@pytest.mark.parametrize("ship,model,manoeuvres", [
    (FIRST, "first-order", [(10, 10, 4)]),
    (_linear_preset("mariner"), "second-order", [(10, 10, 4), (20, 20, 3)]),
    (_linear_preset("tanker"), "second-order", [(10, 2, 2), (35, 2, 2)]),
    (UNSTABLE_FIRST, "first-order", [(20, 5, 2), (10, 10, 2)]),
    (NORRBIN, "norrbin", [(10, 10, 3), (20, 20, 3)]),
])
def test_a_noise_free_trial_gives_the_ship_back(ship, model, manoeuvres):
    trial = _trial(ship, *manoeuvres, bias=math.radians(0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("error", plant.PoorlyExcitedTrialWarning)
        res = plant.identify(trial, model, like=ship)
    for name in plant.identification.MODEL_PARAMETERS[model]:
        assert res.value(name) == pytest.approx(getattr(ship.steering, name), rel=1e-5, abs=1e-7), name
    assert res.rudder_offset == pytest.approx(math.radians(0.5), abs=1e-7)
    assert res.fit_percent["heading"] > 99.99 and res.fit_percent["rate"] > 99.9
    assert isinstance(res.model, type(ship.steering))


def _coverage(ship, model, manoeuvres, seeds, dt=1.0, with_rate=True):
    trial = _trial(ship, *manoeuvres, dt=dt, with_rate=with_rate)
    names = plant.identification.MODEL_PARAMETERS[model]
    inside = np.zeros(len(names))
    z = []
    for seed in range(seeds):
        noisy = trial.with_noise(np.random.default_rng(seed), HEADING_NOISE, RATE_NOISE)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", plant.PoorlyExcitedTrialWarning)
            res = plant.identify(noisy, model, like=ship)
        for i, n in enumerate(names):
            lo, hi = res.interval(n)
            inside[i] += lo <= getattr(ship.steering, n) <= hi
        z.append([(res.value(n) - getattr(ship.steering, n)) / res.std(n) for n in names])
    return inside / seeds, np.std(z, axis=0), np.mean(z, axis=0)


def _assert_calibrated(coverage, z_std, z_mean, seeds):
    """The intervals hold the truth about 95 % of the time and the normalised errors are standard normal.

    Bounds in standard errors of ``seeds`` samples: coverage at least 3.5 binomial standard errors
    below 95 %; the standard deviation of the normalised errors within -2.7 and +3.3 standard errors
    (about 1 / sqrt(2 (seeds - 1))) of 1, so that the covariance is neither too small nor too large;
    their mean within 3.5 standard errors (1 / sqrt(seeds)) of 0 (no bias). For 60 seeds: coverage
    0.85, standard deviation 0.75 to 1.3, mean 0.45.
    """
    se_std = 1.0 / math.sqrt(2.0 * (seeds - 1))
    assert np.all(coverage >= 0.95 - 3.5 * math.sqrt(0.95 * 0.05 / seeds)), coverage
    assert np.all((z_std > 1.0 - 2.7 * se_std) & (z_std < 1.0 + 3.3 * se_std)), z_std
    assert np.all(np.abs(z_mean) < 3.5 / math.sqrt(seeds)), z_mean


def test_the_95_percent_intervals_cover_the_truth_over_noise_seeds():
    # 20 seeds: the bounds of _assert_calibrated for 20 samples (coverage 0.80, standard deviation
    # 0.56 to 1.53, mean 0.78); the 60-seed run below holds them for 60.
    coverage, z_std, z_mean = _coverage(FIRST, "first-order", [(10, 10, 3)], seeds=20, dt=2.0)
    _assert_calibrated(coverage, z_std, z_mean, 20)


@pytest.mark.slow
def test_the_95_percent_intervals_cover_the_truth_over_many_noise_seeds():
    # 60 seeds: the binomial spread of a 95 % coverage is 2.8 %, so 0.85 is a 3.5 sigma bound.
    coverage, z_std, z_mean = _coverage(FIRST, "first-order", [(10, 10, 3)], seeds=60, dt=2.0)
    _assert_calibrated(coverage, z_std, z_mean, 60)


@pytest.mark.slow
@pytest.mark.parametrize("ship,model,manoeuvres,with_rate", [
    (FIRST, "first-order", [(10, 10, 4)], True),
    (FIRST, "first-order", [(10, 10, 4)], False),
    (UNSTABLE_FIRST, "first-order", [(20, 5, 2), (10, 10, 2)], True),
    (_linear_preset("mariner"), "second-order", [(10, 10, 4), (20, 20, 3)], True),
    (_linear_preset("tanker"), "second-order", [(10, 2, 2), (35, 2, 2)], True),
    (NORRBIN, "norrbin", [(10, 10, 3), (20, 20, 3)], True),
])
def test_coverage_of_every_model_over_200_seeds(ship, model, manoeuvres, with_rate):
    coverage, z_std, z_mean = _coverage(ship, model, manoeuvres, seeds=200, with_rate=with_rate)
    print(model, ship.steering, "coverage", coverage, "z std", z_std, "z mean", z_mean)
    assert np.all((coverage >= 0.91) & (coverage <= 0.99)), coverage


def test_a_second_order_model_of_a_first_order_ship_warns_that_t2_t3_are_not_separated():
    trial = _trial(FIRST, (10, 10, 4)).with_noise(np.random.default_rng(0), HEADING_NOISE, RATE_NOISE)
    with pytest.warns(plant.PoorlyExcitedTrialWarning, match="T2|T3"):
        res = plant.identify(trial, "second-order", like=FIRST)
    assert any("T2" in w or "T3" in w for w in res.warnings)
    # the low-frequency behaviour is still the ship's: K and T1 + T2 - T3
    assert res.model.K == pytest.approx(0.08, rel=0.05)
    assert res.model.equivalent_time_constant == pytest.approx(20.0, rel=0.1)


def test_heading_only_trials_fit_heading_alone():
    trial = _trial(FIRST, (10, 10, 4), with_rate=False)
    res = plant.identify(trial.with_noise(np.random.default_rng(3), HEADING_NOISE))
    assert set(res.fit_percent) == {"heading"} and "rate" not in res.residuals
    assert abs(res.model.K - 0.08) < 4 * res.std("K") and abs(res.model.T - 20.0) < 4 * res.std("T")


def test_the_result_makes_a_ship_and_says_where_its_parts_came_from():
    like = plant.presets.get("frigate-6")
    res = plant.identify(_trial(FIRST, (10, 10, 4)))
    ship = res.ship(like)
    assert ship.steering == res.model and ship.gear == like.gear and ship.motions == like.motions
    assert ship.speed == FIRST.speed  # from the trial
    assert "identified" in ship.notes and "frigate-6" in ship.notes
    assert "K" in res.summary() and "fit:" in res.summary()


def test_bad_trials_give_clear_errors():
    t = np.arange(100.0)
    with pytest.raises(ValueError, match="rudder is constant"):
        plant.identify(plant.Trial(t, 0.01 * t, np.full(100, 0.1)))
    with pytest.raises(ValueError, match="too short: 10 samples for"):
        plant.identify(plant.Trial(t[:10], 0.01 * t[:10], np.linspace(0, 0.1, 10)), "second-order")
    jitter = t + np.where(np.arange(100) == 50, 0.3, 0.0)
    with pytest.raises(ValueError, match=r"uniform grid.*sample 50"):
        plant.identify(plant.Trial(jitter, 0.01 * t, np.sin(t / 10)))
    with pytest.raises(ValueError, match="model must be one of"):
        plant.identify(plant.Trial(t, 0.01 * t, np.sin(t / 10)), "third-order")
    with pytest.raises(TypeError, match=r"trial must be a plant.Trial"):
        plant.identify({"time": t})
    with pytest.raises(ValueError, match="n1 is held fixed only in the norrbin model"):
        plant.identify(plant.Trial(t, 0.01 * t, np.sin(t / 10)), n1=-1.0)


def test_missing_samples_of_whole_steps_are_allowed():
    trial = _trial(FIRST, (10, 10, 4))
    keep = np.ones(trial.n, dtype=bool)
    keep[[5, 6, 40, 77]] = False
    holed = plant.Trial(trial.time[keep], trial.heading[keep], trial.rudder[keep], trial.rate[keep])
    res = plant.identify(holed)
    # the rudder in a gap is taken linear between its neighbours: a small model error there only
    assert res.model.K == pytest.approx(0.08, rel=2e-3) and res.model.T == pytest.approx(20.0, rel=2e-3)


def test_the_classical_zigzag_analysis_agrees_with_the_output_error_fit():
    ship = _linear_preset("mariner-first-order")
    result = plant.zigzag(ship, math.radians(10.0))
    classical = plant.nomoto_from_zigzag(plant.ZigZagSummary.from_result(result, ship.gear.rate_limit))
    # Nomoto's K between extremes is exact for a first-order ship; T from the figures within 0.5 %
    assert classical.K_direct == pytest.approx(0.185, rel=1e-3)
    assert classical.K == pytest.approx(0.185, rel=5e-3) and classical.T == pytest.approx(107.3, rel=5e-3)
    trial = _trial(ship, (10, 10, 4)).with_noise(np.random.default_rng(1), HEADING_NOISE, RATE_NOISE)
    fit = plant.identify(trial)
    for name in ("K", "T"):
        assert abs(getattr(classical, name) - fit.value(name)) < 3 * fit.std(name) + 5e-3 * fit.value(name)


def test_zigzag_summary_checks_its_figures():
    with pytest.raises(ValueError, match="execute_times must start at 0"):
        plant.ZigZagSummary(0.17, 0.17, (1.0, 50.0, 90.0), (0.1, 0.1), (60.0, 100.0))
    with pytest.raises(ValueError, match=r"overshoot_times\[0\] = 40.0 s must come after its reversal"):
        plant.ZigZagSummary(0.17, 0.17, (0.0, 50.0, 90.0), (0.1, 0.1), (40.0, 100.0))


def test_nondimensional_forms_carry_a_ship_to_another_speed():
    st = _linear_preset("mariner").steering
    nd = plant.nondimensional(st, 160.93, 7.7175)
    assert nd["K'"] == pytest.approx(0.185 * 160.93 / 7.7175)
    assert nd["T1'"] == pytest.approx(118 * 7.7175 / 160.93)
    faster = plant.at_speed(st, 160.93, 7.7175, 10.0)
    assert plant.nondimensional(faster, 160.93, 10.0) == pytest.approx(nd)
    assert faster.K == pytest.approx(0.185 * 10 / 7.7175) and faster.T3 == pytest.approx(18.5 * 7.7175 / 10)
    norrbin = plant.at_speed(NORRBIN.steering, 100.0, 9.0, 6.0)
    assert norrbin.n3 == pytest.approx(0.6 * (9.0 / 6.0) ** 2)
    assert plant.at_speed(norrbin, 100.0, 6.0, 9.0).n3 == pytest.approx(0.6)


@pytest.mark.parametrize("ship,model,manoeuvres,start", [
    (_linear_preset("mariner"), "second-order", [(10, 10, 4), (20, 20, 3)], {"K": 0.05, "T1": 0.5}),
    (FIRST, "first-order", [(10, 10, 4)], {"K": 10.0, "T": 0.5}),
    (FIRST, "first-order", [(10, 10, 4)], {"K": -1.0, "T": 0.5}),
])
def test_wild_candidates_of_a_noise_free_trial_neither_overflow_nor_mislead(ship, model, manoeuvres, start):
    # From these starts the optimiser tries models whose simulated heading is near the largest float,
    # divided by the weight of a noise-free trial (some 1e-9 rad): the residuals are capped before the
    # division, so no overflow (a RuntimeWarning is an error here) and the fit still finds the ship.
    trial = _trial(ship, *manoeuvres, bias=math.radians(0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.simplefilter("ignore", plant.PoorlyExcitedTrialWarning)
        res = plant.identify(trial, model, like=ship, start=start)
    for name in plant.identification.MODEL_PARAMETERS[model]:
        assert res.value(name) == pytest.approx(getattr(ship.steering, name), rel=1e-5), name


def test_capped_residuals_are_the_ratio_within_the_cap_and_the_cap_beyond():
    from plant.identification import _RESIDUAL_CAP, _capped_ratio, _rms

    error = np.array([3e-10, -2e-10, 1e300, -np.inf, np.nan, 1.7e308, -5e-2])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ratio = _capped_ratio(error, 1e-10)
        assert _rms(np.array([1e200, -1e200])) == 1e200 and _rms(np.array([np.inf])) == math.inf
    assert ratio[:2] == pytest.approx([3.0, -2.0], rel=1e-15)
    assert list(ratio[2:]) == [_RESIDUAL_CAP, _RESIDUAL_CAP, _RESIDUAL_CAP, _RESIDUAL_CAP, -_RESIDUAL_CAP]
    assert _rms(np.array([3.0, -4.0])) == pytest.approx(math.sqrt(12.5), rel=1e-15)
