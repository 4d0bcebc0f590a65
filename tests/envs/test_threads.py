"""Threads that share the machine (envs/threads.py): the timed choice, the lock, every threading layer.

The numbers never depend on how a step ran: serial or parallel, from one Python thread or several,
in this process or a forked or spawned one, under numba's omp, tbb or workqueue layer.
"""

import os
import subprocess
import sys
import textwrap

import pytest

import envs
from envs import threads


def _run(choice, seconds, steps):
    """``steps`` steps through ``choice``, each taking ``seconds(parallel, k)`` (s); the kinds run."""
    kinds = []
    for k in range(steps):
        parallel = choice.next()
        choice.record(parallel, seconds(parallel, k))
        kinds.append(parallel)
    return kinds


def test_the_choice_follows_the_faster_kind_and_probes_less_often_while_it_holds():
    choice = threads.ThreadChoice(4096, mode="auto")
    if not choice.possible:
        pytest.skip("one usable core or thread here")
    tries = threads.PROBE_STEPS

    def idle(parallel, k):  # steps short enough for a try of PROBE_STEPS steps
        return 1e-4 if parallel else 2e-4

    def loaded(parallel, k):
        return 5e-3 if parallel else 2e-4

    # parallel first; then the serial kind is tried for PROBE_STEPS steps, is slower: parallel stays and
    # the next try comes after twice the first interval
    assert _run(choice, idle, 2 * tries) == [True] * tries + [False] * tries
    assert choice.parallel and choice._interval == 2 * threads.PROBE_FIRST
    kinds = _run(choice, idle, 2 * threads.PROBE_FIRST + tries)
    assert kinds == [True] * 2 * threads.PROBE_FIRST + [False] * tries
    assert choice.parallel and choice._interval == 4 * threads.PROBE_FIRST
    # a load arrives: parallel steps become slow, the next try finds serial faster and switches
    _run(choice, loaded, 4 * threads.PROBE_FIRST + tries)
    assert not choice.parallel and choice._interval == threads.PROBE_FIRST
    # and when it goes, the try of the parallel kind switches back
    _run(choice, idle, threads.PROBE_FIRST + tries)
    assert choice.parallel


def test_a_try_that_is_usually_quick_but_slower_on_average_does_not_switch():
    """Under load most parallel steps are quick and every few a thread preempted mid-share makes one
    long: the mean decides, not the luckiest step."""
    choice = threads.ThreadChoice(4096, mode="auto")
    if not choice.possible:
        pytest.skip("one usable core or thread here")

    def loaded(parallel, k):  # parallel: 0.5 ms, and every fourth step 5 ms (a mean of 1.6 ms)
        return (5e-3 if k % 4 == 0 else 0.5e-3) if parallel else 0.8e-3

    kinds = _run(choice, loaded, 10_000)
    assert not choice.parallel
    assert sum(kinds) < 0.02 * len(kinds)  # the tries of the parallel kind cost little


def test_a_try_of_long_steps_ends_once_it_has_lasted_probe_seconds():
    """A large batch's step outlasts a time slice: a try is one step when a step takes PROBE_SECONDS."""
    choice = threads.ThreadChoice(65536, mode="auto")
    if not choice.possible:
        pytest.skip("one usable core or thread here")

    def large(parallel, k):
        return threads.PROBE_SECONDS * (1.0 if parallel else 2.0)

    kinds = _run(choice, large, threads.PROBE_STEPS + 1 + 2 * threads.PROBE_FIRST + 1)
    assert kinds == ([True] * threads.PROBE_STEPS + [False] + [True] * 2 * threads.PROBE_FIRST + [False])
    assert choice.parallel


def test_small_batches_serial_mode_and_bad_variable():
    assert not threads.ThreadChoice(threads.PARALLEL_MIN - 1).possible
    assert not threads.ThreadChoice(100_000, mode="serial").possible
    with pytest.raises(ValueError, match="mode must be one of auto, serial, parallel"):
        threads.ThreadChoice(10, mode="fast")
    os.environ["LUBBERLINE_THREADS"] = "fast"
    try:
        with pytest.raises(ValueError, match="LUBBERLINE_THREADS must be one of auto, serial, parallel, "
                                             "got 'fast'"):
            threads.mode_from_environment()
    finally:
        del os.environ["LUBBERLINE_THREADS"]


_SCRIPT = textwrap.dedent("""
    import multiprocessing, sys
    from concurrent.futures import ThreadPoolExecutor, ProcessPoolExecutor
    import numpy as np
    import numba

    def run(seed, mode=None):
        # the smallest batch that runs on numba's threads, over an episode's end (the autoreset)
        import os
        if mode:
            os.environ["LUBBERLINE_THREADS"] = mode
        from envs import CourseKeepingVectorEnv, threads
        n = threads.PARALLEL_MIN
        env = CourseKeepingVectorEnv(num_envs=n, episode_steps=4)
        env.reset(seed=seed)
        out = [env.step(np.full((n, 1), 0.2, dtype=np.float32))[0] for _ in range(7)]
        return np.array(out)

    if __name__ == "__main__":
        numba.get_num_threads()  # loads the threading layer: one that is missing fails here, at once
        reference = run(3, "serial")
        with ThreadPoolExecutor(3) as pool:  # concurrent simulations from threads (Dask's default workers)
            results = list(pool.map(run, [3, 3, 3], ["parallel"] * 3))
        # a process by each start method in argv: forked after the parent ran parallel regions (its
        # layer already loaded), or spawned (a fresh interpreter)
        for method in sys.argv[1:]:
            with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context(method)) as pool:
                results += list(pool.map(run, [3], ["parallel"]))
        results.append(run(3, "parallel"))
        assert all(np.array_equal(r, reference) for r in results), "numbers differ"
        print("layer", numba.threading_layer(), "ok", len(results))
""")


# Every layer is loaded in a process forked from one that has run parallel regions. A spawned process
# is a fresh interpreter like the script's own (which runs every layer afresh): what spawning adds,
# the pickled arguments and results and the re-imported main module, does not depend on the layer,
# so it runs under the layer that is always there.
START_METHODS = {"workqueue": ("fork", "spawn"), "omp": ("fork",), "tbb": ("fork",)}


@pytest.mark.parametrize("layer", ["workqueue", "omp", "tbb"])
def test_every_threading_layer_gives_the_serial_numbers_from_threads_and_processes(layer, tmp_path):
    script = tmp_path / "run.py"
    script.write_text(_SCRIPT)
    env = dict(os.environ, NUMBA_THREADING_LAYER=layer, NUMBA_NUM_THREADS="2")
    env.pop("LUBBERLINE_THREADS", None)
    root = os.path.dirname(os.path.dirname(os.path.abspath(envs.__file__)))  # a checkout or site-packages
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    # the tbb wheel (pip install tbb) puts libtbb beside the interpreter's prefix, off the loader's path
    env["LD_LIBRARY_PATH"] = os.path.join(sys.prefix, "lib") + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    proc = subprocess.run([sys.executable, str(script), *START_METHODS[layer]], env=env, capture_output=True,
                          text=True, timeout=600, cwd=tmp_path)
    if proc.returncode != 0 and ("No threading layer could be loaded" in proc.stderr
                                 or "TBB is required" in proc.stderr):
        pytest.skip(f"numba cannot load its {layer} layer here (for tbb: pip install tbb)")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"layer {layer} ok" in proc.stdout
