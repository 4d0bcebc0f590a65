"""A ``concurrent.futures.Executor`` that runs each call as a Ray task.

Ray (``pip install "lubberline[ray]"``) has no concurrent.futures executor of its own for plain
tasks, but every task's ``ObjectRef`` gives one through ``ObjectRef.future()``: a
``concurrent.futures.Future`` that completes when the task does. :class:`RayExecutor` is the
few lines between the two, so that anything in lubberline that takes an executor
(:func:`autopilot.simulation.studies.sweep`, :func:`autopilot.simulation.studies.deviation_impact`,
``autopilot.tune(..., method="simulation", executor=...)``) runs on a Ray cluster::

    import ray
    from autopilot.simulation.ray_executor import RayExecutor

    ray.init()                    # or ray.init(address="auto") on a cluster
    with RayExecutor() as pool:
        table = autopilot.simulation.studies.deviation_impact(ship, pd, courses=courses, executor=pool)

Ray is imported when an executor is made, never by ``import autopilot``. The sweep's work
function is a module-level function, so Ray's workers import lubberline themselves: it must be
installed on every node (as for a process pool).

Sources: Ray documentation, "ray.ObjectRef.future" and "Ray Core: Tasks" (Ray 2.x).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future
from typing import Any

__all__ = ["RayExecutor"]


class RayExecutor(Executor):
    """Submit calls as Ray tasks; their futures are Ray's own ``ObjectRef.future()``.

    Parameters
    ----------
    max_workers : int, optional
        How many tasks run at once, as the sweeps read it to cut their work
        (:func:`autopilot.simulation.studies.executor_workers`). Default: the CPUs of the Ray cluster
        (``ray.cluster_resources()["CPU"]``) divided by the CPUs of a task.
    task_options : mapping, optional
        Options of every task (``ray.remote``'s: ``num_cpus``, ``memory``, ``resources``,
        ``max_retries``, ...). Default ``{"num_cpus": 1}``.

    Raises
    ------
    ImportError
        Ray is not installed (the optional extra ``[ray]``).
    RuntimeError
        Ray is not initialised (call ``ray.init()`` first).
    ValueError, TypeError
        A bad max_workers or task_options.
    """

    def __init__(self, max_workers: int | None = None, task_options: Mapping[str, Any] | None = None) -> None:
        try:
            import ray
        except ImportError as exc:  # the [ray] extra is missing
            raise ImportError('RayExecutor needs Ray: pip install "lubberline[ray]"') from exc
        if not ray.is_initialized():
            raise RuntimeError("RayExecutor needs a running Ray: call ray.init() (or ray.init(address=...)) "
                               "first")
        if task_options is not None and not isinstance(task_options, Mapping):
            raise TypeError(f"task_options must be a mapping of ray.remote options, got {task_options!r}")
        self._ray = ray
        self._options = {"num_cpus": 1, **dict(task_options or {})}
        if max_workers is None:
            cpus = float(ray.cluster_resources().get("CPU", 1.0))
            per_task = float(self._options.get("num_cpus") or 1.0)
            max_workers = max(1, int(cpus // per_task))
        elif isinstance(max_workers, bool) or not isinstance(max_workers, int) or max_workers < 1:
            raise ValueError(f"max_workers must be None or an int >= 1, got {max_workers!r}")
        self.max_workers = int(max_workers)
        self._remote: dict[Callable[..., Any], Any] = {}
        self._shutdown = False

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """Run ``fn(*args, **kwargs)`` as a Ray task.

        Parameters
        ----------
        fn : callable
            A picklable callable (a module-level function is pickled by name, so Ray's workers must
            be able to import its module; builtins and partials are wrapped in a function).
        *args, **kwargs
            Its arguments (pickled by Ray).

        Returns
        -------
        concurrent.futures.Future
            The task's future (``ObjectRef.future()``); ``result()`` raises the task's exception.
        """
        if self._shutdown:
            raise RuntimeError("cannot submit to a RayExecutor after shutdown()")
        remote = self._remote.get(fn)
        if remote is None:  # one remote function per callable, not one per call
            target = fn
            if not inspect.isfunction(fn):  # ray.remote takes Python functions only (not builtins, partials)
                def target(*a: Any, **k: Any) -> Any:
                    return fn(*a, **k)
            remote = self._remote[fn] = self._ray.remote(**self._options)(target)
        return remote.remote(*args, **kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Refuse further submissions; Ray itself keeps running (``ray.shutdown()`` is the caller's).

        Parameters
        ----------
        wait : bool
            Accepted for the Executor interface; the futures of submitted tasks stay valid either way.
        cancel_futures : bool
            Ignored: a Ray task is cancelled with ``ray.cancel`` on its ObjectRef.
        """
        self._shutdown = True
