"""The RL examples on a tiny budget: PPO trains through the SB3 adapter, saves a policy that loads, and the
evaluation helpers accept it. Training quality is measured by the examples themselves, not asserted here.

The observer-PD baseline is most of a tiny run's cost (a seaway tuning and a co-simulated heeling error
per heading of train_ppo.OBSERVER_HEADINGS): the runs that compare with it tune it on two of those
headings (the loop over headings and the choice of the costliest run all the same), and the run on the
default env, whose checks are of the training, the saving and the evaluation, leaves it out
(``--no-observer``), as the rough-sea run tests it.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

import envs
from envs.evaluation import evaluate
from envs.sb3 import make_sb3_vec_env, sb3_policy

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
if not EXAMPLES.is_dir():  # the examples lie beside tests/ in a checkout and in the sdist
    pytest.skip(f"no examples/ beside the tests ({EXAMPLES} is absent)", allow_module_level=True)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _load(name: str):
    """Import an example script as a module (the experiment imports train_ppo from beside it)."""
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))
    return importlib.import_module(name)


@pytest.fixture
def two_observer_headings(monkeypatch):
    """The observer-PD tuned on two of train_ppo.OBSERVER_HEADINGS (0 and 180 deg) instead of all eight."""
    train_ppo = _load("train_ppo")
    monkeypatch.setattr(train_ppo, "OBSERVER_HEADINGS", train_ppo.OBSERVER_HEADINGS[::4])
    return train_ppo


def test_train_ppo_on_a_tiny_budget_saves_a_policy_the_evaluation_accepts(tmp_path, capsys):
    train_ppo = _load("train_ppo")
    keywords = ["--timesteps", "1024", "--envs", "8", "--eval-seeds", "3", "--eval-every", "1024",
                "--episode-steps", "50", "--no-observer", "--out", str(tmp_path)]
    results = train_ppo.main(keywords)
    printed = capsys.readouterr().out
    assert "PPO: J = " in printed and "PD (Kp " in printed and "PPO - PD: mean J difference" in printed
    assert "observer_pd" not in results and "observer-PD (Kp " not in printed  # --no-observer
    assert results["timesteps"] == 1024 and results["n_envs"] == 8
    assert json.loads((tmp_path / "results.json").read_text())["ppo"]["mean_J"] == results["ppo"]["mean_J"]
    assert (tmp_path / "learning_curve.png").read_bytes()[:8] == PNG_MAGIC
    assert [p["timesteps"] for p in results["learning_curve"]] == [0, 1024, 1024]  # start, rollout, end
    # The saved model and normaliser load, and the evaluation helpers take the agent as a policy.
    venv = VecNormalize.load(str(tmp_path / "vecnormalize.pkl"), make_sb3_vec_env(2, episode_steps=50))
    venv.training = False
    model = PPO.load(tmp_path / "ppo_course_keeping.zip", device="cpu")
    seeds = list(range(train_ppo.TEST_SEED0, train_ppo.TEST_SEED0 + 3))
    ev = evaluate(sb3_policy(model, normalizer=venv), seeds, episode_steps=50)
    assert np.isfinite(ev.cost).all() and (ev.cost > 0).all()
    np.testing.assert_allclose(ev.cost, -ev.returns, rtol=1e-12)
    # The same numbers as the example's own evaluation of the trained agent on those seeds.
    assert ev.mean_cost == pytest.approx(results["ppo"]["mean_J"], rel=1e-6)
    assert ev.summary("PPO").startswith("PPO: J = ")


def test_the_pd_baseline_is_the_analytic_tuning_of_the_env_ship():
    import autopilot

    train_ppo = _load("train_ppo")
    policy, tuned = train_ppo.pd_policy({"ship": "mariner-first-order", "weight": 0.5})
    reference = autopilot.tune(envs.CourseKeepingConfig.from_keywords(ship="mariner-first-order").ship,
                               weight=0.5)
    assert tuned.gain == reference.gain and tuned.derivative_time == reference.derivative_time
    assert policy(np.zeros((2, 6), dtype=np.float32)).shape == (2, 1)


def test_fixed_magnetism_experiment_runs_one_condition(tmp_path, capsys, two_observer_headings):
    experiment = _load("fixed_magnetism_experiment")
    summary = experiment.main(["--timesteps", "1024", "--eval-seeds", "2", "--eval-every", "1024",
                               "--episode-steps", "40", "--only", "fixed", "--out", str(tmp_path)])
    assert set(summary) == {"fixed"}
    assert "PD with the card" in summary["fixed"]["baselines"]
    assert (tmp_path / "fixed" / "learning_curve.png").exists()
    printed = capsys.readouterr().out
    assert "--- condition fixed" in printed
    # The write-up's table: one line per policy, PPO's with its paired difference to the PD.
    fixed = summary["fixed"]
    assert experiment.table(fixed) in printed
    lines = experiment.table(fixed).splitlines()
    assert [line.strip().split("  ")[0] for line in lines[1:]] == [
        "PD (trusts compass)", "observer-PD", "PD with the card", "PPO seed 0"]
    assert f"{fixed['ppo_minus_pd']['mean']:+5.2f} [" in lines[-1]


def test_card_corrected_pd_removes_the_deviation_from_the_error_it_steers():
    # With the card's exact deviation added, the corrected course error is the true error (no heel,
    # no noise): the steady true error vanishes while the plain PD keeps the deviation.
    import compass
    import plant

    experiment = _load("fixed_magnetism_experiment")
    keywords = {"deviation_card": experiment.CARD, "sea_state": plant.SeaState.calm(),
                "magnetometer": compass.Magnetometer(), "inclinometer": compass.Inclinometer(),
                "gyro": envs.RateGyro.perfect(), "episode_steps": 400}
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    pd, _ = experiment.pd_policy(keywords)
    corrected = experiment.CardCorrectedPD(pd, config.nominal_coefficients, config.field.declination)
    plain, fixed = evaluate(pd, [1, 2, 3], **keywords), evaluate(corrected, [1, 2, 3], **keywords)
    np.testing.assert_allclose(plain.steady_error, plain.steady_deviation, atol=np.radians(0.05))
    assert np.abs(plain.steady_deviation).min() > np.radians(1.0)
    np.testing.assert_allclose(fixed.steady_error, 0.0, atol=np.radians(0.05))


def test_rms_course_change_is_the_mean_square_of_the_uniform_draw():
    train_ppo = _load("train_ppo")
    scenario = envs.Scenario.from_degrees(course_change_deg=(5.0, 45.0))
    a, b = np.radians([5.0, 45.0])
    mean_square = scipy.integrate.quad(lambda c: c * c, a, b)[0] / (b - a)
    assert train_ppo.rms_course_change(scenario) == pytest.approx(np.sqrt(mean_square), rel=1e-12)
    assert train_ppo.rms_course_change(envs.Scenario.fixed(0.0, 0.3)) == pytest.approx(0.3, rel=1e-15)


def test_observer_pd_baseline_is_none_in_calm_water():
    import plant

    train_ppo = _load("train_ppo")
    assert train_ppo.observer_pd({"sea_state": plant.SeaState.calm(), "episode_steps": 50}) is None


def test_train_ppo_in_the_rough_sea_compares_with_the_observer_pd(tmp_path, capsys, monkeypatch,
                                                                 two_observer_headings):
    import autopilot

    train_ppo = two_observer_headings
    # The observer-PD the run tunes, kept with the keywords it was tuned for (one tuning, not a second
    # one here to compare with).
    tuned = []
    original = train_ppo.observer_pd

    def observer_pd(env_keywords):
        tuned.append((dict(env_keywords), original(env_keywords)))
        return tuned[-1][1]

    monkeypatch.setattr(train_ppo, "observer_pd", observer_pd)
    results = train_ppo.main(["--env-id", envs.ROUGH_ENV_ID, "--timesteps", "1024", "--envs", "8",
                              "--eval-seeds", "3", "--eval-every", "1024", "--episode-steps", "50",
                              "--out", str(tmp_path)])
    printed = capsys.readouterr().out
    assert results["env_id"] == envs.ROUGH_ENV_ID
    assert results["env_keywords"]["sea_state"] == repr(envs.ROUGH_SEA_STATE)
    # The observer-PD is the one tuned for the rough sea (the registered id's keywords and the episode's
    # length), evaluated on the same test seeds.
    keywords = {"sea_state": envs.ROUGH_SEA_STATE, "episode_steps": 50}
    assert len(tuned) == 1
    called, seaway = tuned[0]
    assert called == {**train_ppo.registered_keywords(envs.ROUGH_ENV_ID), "episode_steps": 50}
    assert called["sea_state"] == envs.ROUGH_SEA_STATE
    assert len(seaway.gains) == 2 and seaway.course in train_ppo.OBSERVER_HEADINGS
    assert isinstance(seaway.autopilot, autopilot.FilteredPD)
    assert isinstance(seaway.autopilot.wave_filter, autopilot.HeadingObserver)
    assert seaway.autopilot.wave_filter.sea_state == envs.ROUGH_SEA_STATE
    observer = results["observer_pd"]
    assert observer["gain"] == seaway.tuned.gain
    assert observer["derivative_time"] == seaway.tuned.derivative_time
    config = envs.CourseKeepingConfig.from_keywords(**keywords)
    seeds = list(range(train_ppo.TEST_SEED0, train_ppo.TEST_SEED0 + 3))
    ev = evaluate(seaway.policy(config), seeds, **keywords)
    assert ev.mean_cost == pytest.approx(observer["mean_J"], rel=1e-12)
    # Paired differences of the means, and the row printed for the README.
    diff = results["ppo_minus_observer_pd"]["mean"]
    assert diff == pytest.approx(results["ppo"]["mean_J"] - observer["mean_J"], rel=1e-9)
    assert observer["rudder_rate_rms_deg_s"] > 0.0 and results["pd"]["rudder_rate_rms_deg_s"] > 0.0
    row = results["readme_row"]
    assert row.startswith("| CourseKeepingRough-v0 | 0 | ") and row.count("|") == 8
    assert f"{diff:+.2f} [" in row and row in printed
    assert "PPO - observer-PD: " in printed and "observer-PD (Kp " in printed


def test_track_ppo_compares_the_agent_with_the_track_controller_on_the_same_cost(tmp_path, capsys):
    track_ppo = _load("track_ppo")
    args = ["--seeds", "0", "--timesteps", "1024", "--eval-seeds", "3", "--eval-every", "1024",
            "--episode-steps", "60", "--out", str(tmp_path)]
    assert track_ppo.main(args) == 0
    printed = capsys.readouterr().out
    results = json.loads((tmp_path / "results.json").read_text())
    assert {"heading-mode PD", "ILOS + PD", "PPO seed 0"} <= set(results["results"])
    assert "| ILOS + PD |" in printed and "| PPO seed 0 |" in printed
    # the saved agent loads and scores the same on the same seeds (a deterministic policy)
    assert track_ppo.main([*args, "--evaluate-only"]) == 0
    again = json.loads((tmp_path / "results.json").read_text())
    assert again["results"]["PPO seed 0"]["J"] == results["results"]["PPO seed 0"]["J"]
    # the cross-track RMS solved from the cost is the RMS of the cross-track error stepped by hand (the
    # cost integrates (e0^2 + e0 e1 + e1^2) / 3 over each step: e linear in time)
    keywords = {**track_ppo.registered_keywords(track_ppo.ENV_ID), "episode_steps": 60}
    env = envs.TrackKeepingVectorEnv(num_envs=3, **keywords)
    from autopilot import tune
    from autopilot.control.guidance import track_policy

    config, track = env.config, env.track
    policy = track_policy(config.ship, tune(config.ship, weight=config.weight).controller, "track",
                          track.turn_radius, track.track_scale, config.dt)
    policy.reset()
    obs, info = env.reset(seed=[200_000, 200_001, 200_002])
    e0, square = info["cross_track"], np.zeros(3)
    for _ in range(60):
        obs, _, _, _, info = env.step(policy(obs))
        e1 = info["cross_track"]
        square += config.dt * (e0 * e0 + e0 * e1 + e1 * e1) / 3.0
        e0 = e1
    env.close()
    expected = float(np.sqrt(np.mean(square / (60 * config.dt))))
    assert results["results"]["ILOS + PD"]["cross_track_rms_m"] == pytest.approx(expected, rel=1e-6)
