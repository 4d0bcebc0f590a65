"""Train PPO (Stable-Baselines3, CPU) to steer the Mariner and compare it with the tuned PD autopilot.

The agent trains on ``lubberline/CourseKeeping-v0`` (or ``--env-id lubberline/CourseKeepingRough-v0``,
the same env in a rough sea, Hs 4 m, Tp 10 s) through :class:`envs.sb3.SB3VecEnv` (SB3's VecEnv
over the native, batched numpy vector env: all ships stepped in one call), behind SB3's
VecNormalize (observations and rewards scaled by running statistics: the rate of turn is
~1e-3 rad/s, the course error ~0.1-0.5 rad) and VecMonitor (episode returns). Every
``--eval-every`` steps the current deterministic policy is evaluated on fixed validation seeds
(the learning curve); at the end the policy and the normalisation statistics are saved, and three
policies are evaluated on the same test seeds with :func:`envs.evaluation.evaluate`:

- the agent;
- the plain PD: the autopilot tuned analytically by ``autopilot.tune`` for the same ship and
  lambda (calm water), acting on the measured course error and rate, trusting the compass;
- the observer-PD (:func:`observer_pd`; left out in calm water and with ``--no-observer``): the PD
  behind ``autopilot.HeadingObserver`` (the Kalman wave filter), tuned for the env's sea with
  ``autopilot.tune(..., sea_state=..., wave_filter=observer)``, the baseline an agent in a seaway
  must beat.

Each gets mean J with a 95 % Student-t interval and the RMS rudder rate; PPO's paired differences
to both PDs have their intervals too. The last printed line is the training's row of the results
table in docs/results/reinforcement-learning.md (also ``results.json["readme_row"]``). One command
per training seed measures it all::

    python examples/train_ppo.py --env-id lubberline/CourseKeepingRough-v0 --seed 0 --out ppo_rough0

Usage (2 CPU cores)::

    python examples/train_ppo.py                     # the default budget: 500k steps, a few minutes
    python examples/train_ppo.py --timesteps 20000 --eval-seeds 8 --out /tmp/ppo     # a quick look
    python examples/train_ppo.py --card 1,8,-6,3,1,1 --randomise-deviation 6  # other deviation cards;
        # examples/fixed_magnetism_experiment.py is the experiment built on these options

Budget. ``--timesteps`` 500 000 environment steps (16 ships x 52 episodes of 600 s at dt = 1 s),
PPO rollouts of 16 x 256 steps, 10 epochs of minibatches of 256, an MLP of 64 x 64, torch on one
thread: a few minutes of training on 2 cores, longer when they are shared with other heavy work
(``train_seconds`` in ``results.json``). A training is deterministic
for a given ``--seed`` and simulation code; results differ between seeds (and after last-bit
changes of the simulation, by as much).

What the trainings measured, seed by seed, against both PDs: docs/results/reinforcement-learning.md.
examples/fixed_magnetism_experiment.py makes the point with a larger deviation.

Outputs in ``--out``: ``ppo_course_keeping.zip`` (the SB3 model), ``vecnormalize.pkl`` (its
observation statistics: load with ``VecNormalize.load`` and pass to ``envs.sb3.sb3_policy``),
``learning_curve.png`` and ``results.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless: the figure goes to a PNG
import gymnasium
import matplotlib.pyplot as plt
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import autopilot
import envs
from envs.evaluation import Evaluation, evaluate, paired_difference
from envs.sb3 import make_sb3_vec_env, sb3_policy

DEFAULT_TIMESTEPS = 500_000
ENV_IDS = (envs.ENV_ID, envs.ROUGH_ENV_ID)
"""The registered ids the agent may train on (--env-id)."""
OBSERVER_HEADINGS = tuple(math.radians(h) for h in range(0, 360, 45))
"""Headings on which the observer-PD is tuned and its heeling-error model measured, rad."""
SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL") == "1"
"""LUBBERLINE_EXAMPLE_SMALL=1 (the examples' smoke test): a tiny budget, short episodes, few seeds."""
SMALL_DEFAULTS = {"timesteps": 1024, "eval_seeds": 3, "eval_every": 1024, "episode_steps": 48}
VALIDATION_SEED0 = 100_000  # learning-curve episodes
TEST_SEED0 = 200_000  # final comparison episodes (never seen during training or validation)


def pd_policy(env_keywords: dict[str, Any]) -> tuple[Any, autopilot.TuningResult]:
    """The PD autopilot tuned analytically for the env's ship and lambda, as a policy."""
    config = envs.CourseKeepingConfig.from_keywords(**env_keywords)
    tuned = autopilot.tune(config.ship, weight=config.weight)
    return tuned.controller.policy(rudder_limit=config.rudder_limit), tuned


def rms_course_change(scenario: envs.Scenario) -> float:
    """RMS of the scenario's course change c ~ U(a, b): sqrt((a^2 + a b + b^2) / 3), rad.

    The course change's J on the linear loop scales with c^2, so a step of this size makes its J
    the mean over the scenario's episodes.
    """
    a, b = scenario.course_change
    return math.sqrt((a * a + a * b + b * b) / 3.0)


@dataclass
class ObserverPD:
    """The PD behind the Kalman heading observer, tuned for the env's sea (see :func:`observer_pd`)."""

    autopilot: autopilot.FilteredPD
    tuned: autopilot.control.tuning.TuningResult
    course: float
    heeling_error: float
    gains: list[tuple[float, float]]

    def policy(self, config: envs.CourseKeepingConfig) -> autopilot.FilteredPDPolicy:
        """The batched policy (the observer redesigned for each ship's ordered course)."""
        return self.autopilot.policy(rudder_limit=config.rudder_limit, dt=config.dt, ship=config.ship)

    def describe(self) -> str:
        """One line: gains, the heading tuned on, the spread over the headings, the heeling-error model."""
        kp, td = np.array(self.gains).T
        return (f"observer-PD (Kp {self.tuned.gain:.3g}, Td {self.tuned.derivative_time:.3g} s; tuned for "
                f"the sea on heading {math.degrees(self.course):03.0f}, the costliest of {len(self.gains)}; "
                f"Kp {kp.min():.3g} to {kp.max():.3g}, Td {td.min():.3g} to {td.max():.3g} s over them; "
                f"heeling-error model {math.degrees(self.heeling_error):.2f} deg RMS)")


def observer_pd(env_keywords: dict[str, Any]) -> ObserverPD | None:
    """The PD behind autopilot.HeadingObserver, tuned for the env's sea; None in calm water.

    The env draws its headings from the whole compass card, the tuning is for one course: the PD is
    tuned by ``autopilot.tune(..., sea_state=..., wave_filter=observer, objective="both")`` on each of
    OBSERVER_HEADINGS, with the course change the scenario's RMS one and the course keeping the
    episode's duration, and the gains of the heading whose tuned objective is the largest are kept
    (a weather setting chosen for the worst heading; the gains barely move between headings: the
    range is reported). The observer models the compass's heeling error with its RMS over those
    headings (measured on the co-simulation), its noise is measured on the env's sensors, and the
    policy redesigns it for each ship's ordered course.
    """
    config = envs.CourseKeepingConfig.from_keywords(**env_keywords)
    sea = config.sea_state
    if sea.significant_height == 0.0:
        return None
    heel = math.sqrt(np.mean([autopilot.expected_heeling_error(config, c) ** 2 for c in OBSERVER_HEADINGS]))
    step = rms_course_change(config.scenario) or autopilot.DEFAULT_STEP
    results = []
    for course in OBSERVER_HEADINGS:
        observer = autopilot.heading_observer(config, course, heeling_error=heel)
        results.append(autopilot.tune(config.ship, weight=config.weight, step=step, sea_state=sea,
                                      wave_filter=observer, objective="both", course=course, dt=config.dt,
                                      keeping_time=config.episode_duration,
                                      noise=autopilot.sensor_noise(config, course)))
    worst = int(np.argmax([r.objective_value for r in results]))
    return ObserverPD(results[worst].autopilot, results[worst], OBSERVER_HEADINGS[worst], heel,
                      [(r.gain, r.derivative_time) for r in results])


def registered_keywords(env_id: str) -> dict[str, Any]:
    """The keywords a registered id gives the environment (its spec's kwargs)."""
    return dict(gymnasium.spec(env_id).kwargs)


class LearningCurve(BaseCallback):
    """Evaluate the deterministic policy on fixed seeds every ``every`` steps (mean J and interval)."""

    def __init__(self, every: int, seeds: list[int], env_keywords: dict[str, Any]) -> None:
        super().__init__()
        self.every = every
        self.seeds = seeds
        self.env_keywords = env_keywords
        self.points: list[dict[str, float]] = []
        self._next = 0

    def _evaluate(self) -> None:
        normalizer = self.model.get_env()
        ev = evaluate(sb3_policy(self.model, normalizer=normalizer), self.seeds, **self.env_keywords)
        low, high = ev.cost_interval() if len(self.seeds) > 1 else (ev.mean_cost, ev.mean_cost)
        steady = float(np.degrees(np.abs(ev.steady_error)).mean())
        self.points.append({"timesteps": int(self.num_timesteps), "mean_J": ev.mean_cost, "low": low,
                            "high": high, "steady_abs_error_deg": steady})

    def _on_training_start(self) -> None:
        self._evaluate()
        self._next = self.every

    def _on_rollout_end(self) -> None:
        if self.num_timesteps >= self._next:
            self._evaluate()
            self._next += self.every

    def _on_step(self) -> bool:
        return True


class EpisodeReturns(BaseCallback):
    """Collect the training episodes' returns from VecMonitor's ``info["episode"]``."""

    def __init__(self) -> None:
        super().__init__()
        self.points: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode" in info:
                self.points.append((int(self.num_timesteps), float(info["episode"]["r"])))
        return True


def deviation_slope(ev: Evaluation) -> float:
    """Least-squares slope of the steady true error on the deviation over the seeds (PD: about 1)."""
    d = ev.steady_deviation - ev.steady_deviation.mean()
    return float(d @ (ev.steady_error - ev.steady_error.mean()) / (d @ d))


def describe(ev: Evaluation) -> dict[str, float]:
    """The numbers results.json keeps for one evaluation."""
    low, high = ev.cost_interval()
    return {
        "mean_J": ev.mean_cost, "J_low": low, "J_high": high, "mean_return": ev.mean_return,
        "int_e2": float(ev.cost_error.mean()), "int_lambda_delta2": float(ev.cost_rudder.mean()),
        "rms_error_deg": float(np.degrees(ev.rms_error).mean()),
        "max_error_deg": float(np.degrees(ev.max_error).mean()),
        "steady_abs_error_deg": float(np.degrees(np.abs(ev.steady_error)).mean()),
        "steady_rms_deg": float(np.degrees(ev.steady_rms).mean()),
        "steady_abs_deviation_deg": float(np.degrees(np.abs(ev.steady_deviation)).mean()),
        "steady_error_on_deviation_slope": deviation_slope(ev),
        **({"rudder_rate_rms_deg_s": rudder_rate_rms_deg(ev)} if "rudder" in ev.trajectories else {}),
    }


def rudder_rate_rms_deg(ev: Evaluation) -> float:
    """RMS rudder rate over the recorded episodes (``evaluate(..., record=True)``), deg/s."""
    rudder, t = ev.trajectories["rudder"], ev.trajectories["time"]
    return float(np.degrees(np.sqrt(np.mean((np.diff(rudder, axis=0) / np.diff(t, axis=0)) ** 2))))


def plot(curve: list[dict[str, float]], episodes: list[tuple[int, float]], pd_j: float, title: str,
         path: Path, observer_j: float | None = None) -> None:
    """Learning curve: validation mean J (with its interval) and training episodes' J, the PDs' J as lines."""
    fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
    if episodes:
        t, r = np.array(episodes).T
        ax.plot(t, -r, ".", ms=2, color="0.7", label="training episodes (J = -return)")
    steps = [p["timesteps"] for p in curve]
    ax.fill_between(steps, [p["low"] for p in curve], [p["high"] for p in curve], color="tab:blue", alpha=0.2)
    ax.plot(steps, [p["mean_J"] for p in curve], "o-", color="tab:blue", ms=3,
            label="PPO, validation seeds (mean J, 95 % CI)")
    ax.axhline(pd_j, color="tab:red", ls="--", label=f"tuned PD on the same seeds (J = {pd_j:.3g})")
    if observer_j is not None:
        ax.axhline(observer_j, color="tab:green", ls=":",
                   label=f"observer-PD on the same seeds (J = {observer_j:.3g})")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("J = int (e_true^2 + lambda delta^2) dt  [rad^2 s]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass
class Trained:
    """A trained agent: the SB3 model, its frozen observation normaliser, the curves, the training time."""

    model: PPO
    normalizer: VecNormalize
    curve: list[dict[str, float]]
    episodes: list[tuple[int, float]]
    seconds: float

    def policy(self) -> Any:
        """The deterministic agent as a policy for envs.evaluation."""
        return sb3_policy(self.model, normalizer=self.normalizer)


def train(timesteps: int, n_envs: int, seed: int, validation: list[int], eval_every: int,
          env_keywords: dict[str, Any], env_id: str = envs.ENV_ID,
          curve_class: type[LearningCurve] = LearningCurve) -> Trained:
    """PPO on the env ``env_id`` (with ``env_keywords``) through the SB3 adapter, behind VecMonitor and
    VecNormalize; ``curve_class`` evaluates the learning curve (another env's evaluation)."""
    # Rollout length per ship: 256, or less for a small budget (a multiple of 16, so that the rollout
    # of 16 ships divides into minibatches of 256 and small budgets still make updates).
    n_steps = 256 if timesteps >= 256 * n_envs else max(16, (timesteps // n_envs) // 16 * 16)
    venv = VecNormalize(VecMonitor(make_sb3_vec_env(n_envs, env_id=env_id, **env_keywords)), norm_obs=True,
                        norm_reward=True, gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(256, n_steps * n_envs), n_epochs=10,
                gamma=0.99, gae_lambda=0.95, learning_rate=3e-4, clip_range=0.2, ent_coef=0.0,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0}, seed=seed, device="cpu",
                verbose=0)
    curve = curve_class(eval_every, validation, env_keywords)
    episodes = EpisodeReturns()
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=[curve, episodes])
    seconds = time.perf_counter() - start
    curve._evaluate()  # the final point
    venv.training = False  # freeze the statistics for evaluation
    return Trained(model, venv, curve.points, episodes.points, seconds)


def run(timesteps: int = DEFAULT_TIMESTEPS, n_envs: int = 16, seed: int = 0, eval_seeds: int = 64,
        eval_every: int = 25_000, out: Path | str = "ppo_output", env_keywords: dict[str, Any] | None = None,
        title: str | None = None, threads: int = 1, verbose: bool = True,
        baselines: dict[str, Any] | None = None, env_id: str = envs.ENV_ID,
        observer: bool = True) -> dict[str, Any]:
    """Train, save, evaluate against the tuned PD, the observer-PD (and any other ``baselines``).

    Parameters
    ----------
    timesteps : int
        Training budget in environment steps (all ships together).
    n_envs : int
        Ships in the training vector env.
    seed : int
        Seed of PPO (torch) and of the training env (sub-environment i: seed + i).
    eval_seeds : int
        Number of validation seeds (learning curve) and of test seeds (final comparison).
    eval_every : int
        Steps between validation evaluations.
    out : path
        Output directory (created); results.json, the model, the normaliser and the figure go there.
    env_keywords : dict, optional
        Configuration of the env (see envs.CourseKeepingEnv) on top of the registered id's own
        keywords; the same for training and evaluation.
    title : str, optional
        Title of the figure (default: "PPO on <env_id>").
    threads : int
        torch threads.
    verbose : bool
        Print the results and the results table's row.
    baselines : dict of name -> policy, optional
        More policies to evaluate on the test seeds beside PPO and the PDs.
    env_id : str
        The registered id to train and evaluate on (one of ENV_IDS).
    observer : bool
        Evaluate the observer-PD (:func:`observer_pd`) too, when the env's sea has waves.

    Returns
    -------
    dict
        What results.json holds: the budget, the training time, and per policy J with its 95 %
        interval and parts (rad^2 s), error figures (deg), the paired differences, the learning curve.
    """
    torch.set_num_threads(threads)
    env_keywords = {**registered_keywords(env_id), **(env_keywords or {})}
    title = f"PPO on {env_id}" if title is None else title
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    validation = list(range(VALIDATION_SEED0, VALIDATION_SEED0 + eval_seeds))
    test = list(range(TEST_SEED0, TEST_SEED0 + eval_seeds))
    config = envs.CourseKeepingConfig.from_keywords(**env_keywords)
    seaway_pd = observer_pd(env_keywords) if observer else None
    trained = train(timesteps, n_envs, seed, validation, eval_every, env_keywords, env_id)
    trained.model.save(out / "ppo_course_keeping.zip")
    trained.normalizer.save(str(out / "vecnormalize.pkl"))

    agent = evaluate(trained.policy(), test, record=True, **env_keywords)
    pd, tuned = pd_policy(env_keywords)
    baseline = evaluate(pd, test, record=True, **env_keywords)
    diff, diff_low, diff_high = paired_difference(agent, baseline)
    pd_validation = evaluate(pd, validation, **env_keywords)
    results: dict[str, Any] = {
        "env_id": env_id, "timesteps": int(trained.model.num_timesteps), "budget": timesteps,
        "n_envs": n_envs, "seed": seed, "train_seconds": trained.seconds,
        "env_keywords": {k: repr(v) for k, v in env_keywords.items()},
        "pd": {"gain": tuned.gain, "derivative_time": tuned.derivative_time, **describe(baseline)},
        "ppo": describe(agent), "ppo_minus_pd": {"mean": diff, "low": diff_low, "high": diff_high},
        "test_seeds": [test[0], test[-1]], "learning_curve": trained.curve,
    }
    observer_ev = observer_j = None
    if seaway_pd is not None:
        observer_ev = evaluate(seaway_pd.policy(config), test, record=True, **env_keywords)
        observer_j = evaluate(seaway_pd.policy(config), validation, **env_keywords).mean_cost
        d, lo, hi = paired_difference(agent, observer_ev)
        d2, lo2, hi2 = paired_difference(observer_ev, baseline)
        results["observer_pd"] = {
            "gain": seaway_pd.tuned.gain, "derivative_time": seaway_pd.tuned.derivative_time,
            "tuned_course_deg": math.degrees(seaway_pd.course),
            "heeling_error_model_deg": math.degrees(seaway_pd.heeling_error),
            "gains_over_headings": seaway_pd.gains, **describe(observer_ev),
            "observer_pd_minus_pd": {"mean": d2, "low": lo2, "high": hi2}}
        results["ppo_minus_observer_pd"] = {"mean": d, "low": lo, "high": hi}
    plot(trained.curve, trained.episodes, pd_validation.mean_cost, title, out / "learning_curve.png",
         observer_j)
    others = {}
    for name, policy in (baselines or {}).items():
        ev = evaluate(policy, test, record=True, **env_keywords)
        others[name] = ev
        d, lo, hi = paired_difference(agent, ev)
        results.setdefault("baselines", {})[name] = {**describe(ev), "ppo_minus_this": {"mean": d, "low": lo,
                                                                                        "high": hi}}
    results["readme_row"] = readme_row(results)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    if verbose:
        print(f"trained {trained.model.num_timesteps} steps on {env_id} in {trained.seconds:.0f} s "
              f"({n_envs} ships); saved to {out}")
        print(agent.summary("PPO"))
        print(baseline.summary(f"PD (Kp {tuned.gain:.3g}, Td {tuned.derivative_time:.3g} s)"))
        if observer_ev is not None:
            print(observer_ev.summary(seaway_pd.describe()))
        for name, ev in others.items():
            print(ev.summary(name))
        print(f"PPO - PD: mean J difference {diff:+.4g} [95% CI {diff_low:+.4g}, {diff_high:+.4g}] rad^2 s "
              f"(paired, {len(test)} test seeds)")
        if observer_ev is not None:
            po, op = results["ppo_minus_observer_pd"], results["observer_pd"]["observer_pd_minus_pd"]
            print(f"PPO - observer-PD: {po['mean']:+.4g} [95% CI {po['low']:+.4g}, {po['high']:+.4g}] "
                  f"rad^2 s; observer-PD - PD: {op['mean']:+.4g} [{op['low']:+.4g}, {op['high']:+.4g}] "
                  "(paired)")
        rates = ", ".join(f"{name} {r['rudder_rate_rms_deg_s']:.2f}" for name, r in
                          [("PPO", results["ppo"]), ("PD", results["pd"])]
                          + ([("observer-PD", results["observer_pd"])] if observer_ev is not None else []))
        print(f"RMS rudder rate, deg/s: {rates}")
        slopes = ", ".join(f"{name} {deviation_slope(ev):.3f}" for name, ev in others.items())
        print(f"slope of the steady true error on the deviation: PPO {deviation_slope(agent):.3f}, PD "
              f"{deviation_slope(baseline):.3f}" + (f", {slopes}" if slopes else ""))
        print("results row (env | PPO seed | PPO J | PPO - PD | PPO - observer-PD | RMS rudder rate PPO / PD "
              "/ observer-PD | steady |e| PPO / PD):")
        print(results["readme_row"])
    return results


def _interval(r: dict[str, float], mean: str = "mean", low: str = "low", high: str = "high") -> str:
    return f"{r[mean]:+.2f} [{r[low]:+.2f}, {r[high]:+.2f}]"


def readme_row(results: dict[str, Any]) -> str:
    """The results table's row of one training: J with intervals, paired differences, rudder rates (deg/s)."""
    ppo, pd = results["ppo"], results["pd"]
    obs = results.get("observer_pd")
    j = f"{ppo['mean_J']:.2f} [{ppo['J_low']:.2f}, {ppo['J_high']:.2f}]"
    against_observer = "-" if obs is None else _interval(results["ppo_minus_observer_pd"])
    rate = f"{ppo['rudder_rate_rms_deg_s']:.2f} / {pd['rudder_rate_rms_deg_s']:.2f}"
    rate += "" if obs is None else f" / {obs['rudder_rate_rms_deg_s']:.2f}"
    steady = f"{ppo['steady_abs_error_deg']:.2f} / {pd['steady_abs_error_deg']:.2f}"
    return (f"| {results['env_id'].split('/')[-1]} | {results['seed']} | {j} | "
            f"{_interval(results['ppo_minus_pd'])} | {against_observer} | {rate} | {steady} |")


def parse_card(text: str) -> tuple[float, ...]:
    """"A,B,C,D,E[,J]" (deg, J ratio) -> a tuple for the env's deviation_card."""
    values = tuple(float(v) for v in text.split(","))
    if len(values) not in (5, 6):
        raise argparse.ArgumentTypeError(f"--card needs 5 or 6 comma-separated numbers, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    small = SMALL_DEFAULTS if SMALL else {}
    parser.add_argument("--timesteps", type=int, default=small.get("timesteps", DEFAULT_TIMESTEPS),
                        help="training budget, env steps")
    parser.add_argument("--envs", type=int, default=16, help="ships in the training vector env")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-id", choices=ENV_IDS, default=envs.ENV_ID,
                        help=f"registered environment to train on (default {envs.ENV_ID}; "
                             f"{envs.ROUGH_ENV_ID}: the rough sea)")
    parser.add_argument("--no-observer", action="store_true",
                        help="leave the observer-PD out of the comparison (about half a minute to tune)")
    parser.add_argument("--eval-seeds", type=int, default=small.get("eval_seeds", 64),
                        help="validation and test episodes each")
    parser.add_argument("--eval-every", type=int, default=small.get("eval_every", 25_000),
                        help="steps between learning-curve points")
    parser.add_argument("--episode-steps", type=int, default=small.get("episode_steps"),
                        help="episode length (default 600)")
    parser.add_argument("--card", type=parse_card, default=None,
                        help="deviation card A,B,C,D,E[,J] in deg (default: the env's)")
    parser.add_argument("--randomise-deviation", type=float, default=0.0, metavar="DEG",
                        help="move each coefficient A..E by U(-DEG, DEG) every episode (0: fixed magnetism)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=Path("ppo_output"))
    args = parser.parse_args(argv)
    keywords: dict[str, Any] = {}
    if args.episode_steps is not None:
        keywords["episode_steps"] = args.episode_steps
    if args.card is not None:
        keywords["deviation_card"] = args.card
    if args.randomise_deviation:
        keywords["randomise"] = envs.Randomisation(deviation=math.radians(args.randomise_deviation))
    return run(timesteps=args.timesteps, n_envs=args.envs, seed=args.seed, eval_seeds=args.eval_seeds,
               eval_every=args.eval_every, out=args.out, env_keywords=keywords, threads=args.threads,
               env_id=args.env_id, observer=not args.no_observer)


if __name__ == "__main__":
    main()
