"""Sweeps and simulated tuning on executors: the work cut by candidates and episodes, results as they
complete, the same numbers whatever the executor and the cut (autopilot.simulation.studies.sweep, tune).

Truth: every sub-environment's numbers depend only on its configuration and seed, so any executor
and any cut of the work give results equal bit for bit to one in-process run.
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

import autopilot
import envs
import plant
from autopilot.simulation import studies
from autopilot.simulation.rollout import RolloutGroup
from autopilot.simulation.studies import executor_workers, plan_sweep, sweep

MARINER = plant.presets.get("mariner")
QUICK = plant.Ship(plant.NomotoFirstOrder(K=0.2, T=20.0), plant.SteeringGear(), MARINER.motions,
                   MARINER.length, MARINER.speed, "quick")
GROUPS = [RolloutGroup({"ship": QUICK, "episode_duration": 20.0, "heading_mode": m,
                        "scenario": envs.Scenario.fixed(c, 0.2)}, [1.0, 2.0, 3.0], [5.0, 8.0, 11.0])
          for m, c in (("gimballed", 0.0), ("strapdown", 1.0))]
SEEDS = (0, 7, 3, 12)


def assert_same(a_list, b_list) -> None:
    assert len(a_list) == len(b_list)
    for a, b in zip(a_list, b_list, strict=True):
        assert a.cost.shape == b.cost.shape == (3, len(SEEDS))
        for name in a.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.fixture(scope="module")
def here():
    return sweep(GROUPS, SEEDS)


@pytest.mark.parametrize("kwargs", [
    {"min_tasks": 5},                       # candidates cut
    {"min_tasks": 24},                      # one sub-environment a piece: episodes cut too
    {"min_tasks": 7, "batch_size": 5},      # pieces packed into batches of up to 5 sub-environments
    {"batch_size": 1},
])
def test_any_cut_of_the_work_gives_the_same_numbers(here, kwargs) -> None:
    assert_same(here, sweep(GROUPS, SEEDS, **kwargs))


def test_thread_and_process_pools_give_the_same_numbers(here) -> None:
    with ThreadPoolExecutor(max_workers=3) as pool:
        assert_same(here, sweep(GROUPS, SEEDS, executor=pool))
    with ProcessPoolExecutor(max_workers=2) as pool:
        assert_same(here, sweep(GROUPS, SEEDS, executor=pool, min_tasks=9))


def test_one_group_is_spread_over_every_worker() -> None:
    # One configuration, one candidate, 8 episodes: cut by episodes over 4 workers.
    g = [RolloutGroup({"ship": QUICK}, [1.0], [5.0])]
    batches, _ = plan_sweep(g, 8, None, 4)
    assert len(batches) == 4 and all(b[0][2] - b[0][1] == 2 for b in batches)
    with ThreadPoolExecutor(max_workers=4) as pool:
        assert executor_workers(pool) == 4
        assert len(plan_sweep(g, 8, None, executor_workers(pool))[0]) == 4


class ReverseExecutor(Executor):
    """Runs the tasks after all ``expected`` are submitted, completing them LAST FIRST, and waits after
    each completion for the caller's progress to advance (it cannot, if results are awaited in
    submission order)."""

    def __init__(self, expected: int) -> None:
        self.expected = expected
        self.tasks: list[tuple[Future, object, tuple]] = []
        self.progressed = threading.Event()
        self.advanced: list[bool] = []
        self.thread = threading.Thread(target=self._run, daemon=True)

    def submit(self, fn, /, *args, **kwargs):
        f: Future = Future()
        self.tasks.append((f, fn, args))
        if len(self.tasks) == self.expected:
            self.thread.start()
        return f

    def _run(self) -> None:
        results = [fn(*args) for _, fn, args in self.tasks]
        for (f, _, _), r in reversed(list(zip(self.tasks, results, strict=True))):
            self.progressed.clear()
            f.set_result(r)
            self.advanced.append(self.progressed.wait(10.0))


def test_results_are_collected_as_they_complete(here) -> None:
    n = len(plan_sweep(GROUPS, len(SEEDS), None, 4)[0])
    assert n >= 4
    pool = ReverseExecutor(n)
    calls = []

    def progress(done, total):
        calls.append((done, total))
        pool.progressed.set()

    out = sweep(GROUPS, SEEDS, executor=pool, min_tasks=4, progress=progress)
    pool.thread.join(10.0)
    assert pool.advanced == [True] * n  # each completion advanced the progress at once
    total = n * studies.TICKS_PER_BATCH
    assert calls == [(k * studies.TICKS_PER_BATCH, total) for k in range(1, n + 1)]
    assert_same(here, out)


def test_the_driver_validates_without_building_environments(monkeypatch) -> None:
    built = []
    real = envs.CourseKeepingVectorEnv.__init__

    def counting(self, *args, **kwargs):
        built.append(kwargs.get("num_envs"))
        real(self, *args, **kwargs)

    monkeypatch.setattr(envs.CourseKeepingVectorEnv, "__init__", counting)
    bad = RolloutGroup({"ship": QUICK, "heading_mode": "up"}, [1.0], [1.0])
    with pytest.raises(ValueError, match="env_kwargs: heading_mode"):
        sweep([*GROUPS, bad], SEEDS, executor=ThreadPoolExecutor(1))
    with pytest.raises(TypeError, match="env_kwargs: magnetometer"):
        sweep([RolloutGroup({"ship": QUICK, "magnetometer": 3}, [1.0], [1.0])], SEEDS)
    with pytest.raises(ValueError, match="env_kwargs: max_episode_steps"):
        sweep([RolloutGroup({"ship": QUICK, "max_episode_steps": 0}, [1.0], [1.0])], SEEDS)
    with pytest.raises(ValueError, match="env_kwargs must not hold 'num_envs'"):
        sweep([RolloutGroup({"ship": QUICK, "num_envs": 3}, [1.0], [1.0])], SEEDS)
    assert built == []  # refused before any environment was built or any work sent
    sweep(GROUPS[:1], SEEDS[:1])
    assert built == [3]  # the work itself: one vector env of 3 candidates x 1 episode


def test_bad_sweep_options_are_named() -> None:
    with pytest.raises(ValueError, match="min_tasks must be None or an int >= 1"):
        sweep(GROUPS, SEEDS, min_tasks=0)
    with pytest.raises(TypeError, match=r"executor must be None or a concurrent\.futures\.Executor"):
        sweep(GROUPS, SEEDS, executor="pool")
    other = RolloutGroup({"ship": QUICK, "episode_duration": 30.0}, [1.0], [1.0])
    with pytest.raises(ValueError, match="lockstep"):
        sweep([GROUPS[0], other], SEEDS, batch_size=100)


def test_simulated_tuning_on_an_executor_equals_in_process() -> None:
    kw = dict(method="simulation", episodes=3, seed=1, tolerance=0.2, max_batches=3,
              env_kwargs={"episode_duration": 40.0, "scenario": envs.Scenario.fixed(0.0, math.radians(20.0))})
    here = autopilot.tune(QUICK, **kw)
    with ThreadPoolExecutor(max_workers=2) as pool:
        there = autopilot.tune(QUICK, executor=pool, **kw)
    assert (there.gain, there.derivative_time) == (here.gain, here.derivative_time)
    assert there.history == here.history
    np.testing.assert_array_equal(there.simulated.episode_costs, here.simulated.episode_costs)
    with pytest.raises(TypeError, match="executor must be None"):
        autopilot.tune(QUICK, executor=object(), **kw)
