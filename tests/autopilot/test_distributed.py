"""Sweeps, studies and simulated tuning on Dask's distributed (LocalCluster: processes and threads) and on
Ray (a local instance through autopilot.simulation.ray_executor.RayExecutor): the same numbers as in this
process.

Skipped, with the reason, where the optional extras [dask] or [ray] are not installed. Every cluster
listens on the loopback interface only.
"""

from __future__ import annotations

import numpy as np
import pytest

import autopilot
import envs
import plant
from autopilot.simulation.rollout import RolloutGroup
from autopilot.simulation.studies import deviation_impact, executor_workers, sweep

MARINER = plant.presets.get("mariner")
QUICK = plant.Ship(plant.NomotoFirstOrder(K=0.2, T=20.0), plant.SteeringGear(), MARINER.motions,
                   MARINER.length, MARINER.speed, "quick")
GROUPS = [RolloutGroup({"ship": QUICK, "episode_duration": 20.0, "heading_mode": m,
                        "scenario": envs.Scenario.fixed(c, 0.2)}, [1.0, 2.0], [5.0, 8.0])
          for m, c in (("gimballed", 0.0), ("tilt-compensated", 1.0))]
SEEDS = (0, 7, 3)
STUDY = dict(courses=[0.5, 4.0], modes=["gimballed", "calibrated"], episodes=2, duration=20.0)


def _assert_same(a_list, b_list) -> None:
    for a, b in zip(a_list, b_list, strict=True):
        for name in a.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.fixture(scope="module")
def here():
    return sweep(GROUPS, SEEDS), deviation_impact(QUICK, autopilot.tune(QUICK), **STUDY)


@pytest.fixture(scope="module")
def distributed():
    return pytest.importorskip("distributed", reason='Dask is the optional extra [dask]: '
                               'pip install "lubberline[dask]"')


@pytest.mark.parametrize("processes", [True, False], ids=["processes", "threads"])
def test_dask_local_cluster_gives_the_same_results(distributed, here, processes) -> None:
    sweep_here, study_here = here
    # Worker processes talk over TCP on the loopback; threads in this process over Dask's in-process
    # transport (no socket).
    where = {"host": "127.0.0.1"} if processes else {}
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                       dashboard_address=None, **where)
    with cluster, distributed.Client(cluster) as client:
        pool = client.get_executor()
        assert executor_workers(pool) == 2  # read from the cluster: the sweep cuts its work for 2
        _assert_same(sweep_here, sweep(GROUPS, SEEDS, executor=pool))
        table = deviation_impact(QUICK, autopilot.tune(QUICK), executor=pool, **STUDY)
        assert table.rows == study_here.rows


def test_ray_executor_needs_a_running_ray() -> None:
    ray = pytest.importorskip("ray", reason='Ray is the optional extra [ray]: pip install "lubberline[ray]"')
    from autopilot.simulation.ray_executor import RayExecutor

    if ray.is_initialized():
        pytest.skip("a Ray instance is running in this process")
    with pytest.raises(RuntimeError, match=r"call ray\.init\(\)"):
        RayExecutor()


@pytest.fixture(scope="module")
def ray_instance():
    ray = pytest.importorskip("ray", reason='Ray is the optional extra [ray]: pip install "lubberline[ray]"')
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_executor_gives_the_same_results(ray_instance, here) -> None:
    from autopilot.simulation.ray_executor import RayExecutor

    sweep_here, study_here = here
    with RayExecutor() as pool:
        assert pool.max_workers == 2 and executor_workers(pool) == 2
        _assert_same(sweep_here, sweep(GROUPS, SEEDS, executor=pool))
        table = deviation_impact(QUICK, autopilot.tune(QUICK), executor=pool, **STUDY)
        assert table.rows == study_here.rows
        # A task's exception reaches the caller through the future.
        with pytest.raises(ZeroDivisionError):
            pool.submit(divmod, 1, 0).result()
    with pytest.raises(RuntimeError, match="after shutdown"):
        pool.submit(divmod, 1, 1)
    with pytest.raises(ValueError, match="max_workers must be None or an int >= 1"):
        RayExecutor(max_workers=0)
