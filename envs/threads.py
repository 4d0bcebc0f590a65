"""When the compiled step runs on numba's threads: a choice measured as the simulation runs.

A step of a large batch can run on numba's threads (the ships are independent: the same numbers
either way). On an idle machine two threads nearly halve a step of a thousand ships. But a
parallel region is a fork and a join: when another process keeps a core busy (the learner of an
RL loop, a second simulation, a test runner), the thread that waits for that core holds up the
join for a scheduler time slice, and the step takes milliseconds instead of a fraction of one
(measured on two cores with one busy process: twenty times slower than serial). So the choice is
not made once:

- :class:`ThreadChoice` runs one kind and keeps the mean time of its steps since the last
  decision; now and then it tries the other kind for :data:`PROBE_STEPS` steps in a row (fewer
  once they have lasted :data:`PROBE_SECONDS`) and switches when their mean is clearly lower
  (below :data:`SWITCH_BELOW` times the current kind's). Means over several steps, not single
  timings: under load a parallel step is usually quick and now and then several milliseconds long
  (a thread preempted in the middle of its share), so one lucky step would choose the kind that
  is slower on average. The tries come at intervals that double while the choice holds (64
  steps at first, then up to 4096), so that a load that comes or goes is noticed within a few
  thousand steps and trying costs little.
- A parallel region is entered only by one Python thread at a time (a process-wide lock, tried
  without waiting): a simulation stepped from a second thread while the first is in a parallel
  region runs serially instead. numba's ``workqueue`` threading layer (the one numba falls back
  to without a system OpenMP or TBB) aborts the process when two threads enter it at once, and
  two parallel regions at once would only oversubscribe the cores.
- The number of threads is at most the cores this process may run on (``os.sched_getaffinity``).

Environment variables. ``LUBBERLINE_THREADS``: ``auto`` (the default, as above), ``serial`` (never
threads) or ``parallel`` (threads for every batch of at least :data:`PARALLEL_MIN` ships, no
timing). numba's own ``NUMBA_NUM_THREADS`` caps the threads and ``NUMBA_THREADING_LAYER`` picks the
layer (``omp``, ``tbb`` or ``workqueue``); the numbers are the same under all of them. The
scaling guide of the documentation tabulates the step's time under each, idle and beside a busy process.
"""

from __future__ import annotations

import math
import os
import threading
import time

import numba

PARALLEL_MIN = 256
"""Ships from which a step may run on numba's threads."""

MODES = ("auto", "serial", "parallel")

PROBE_FIRST = 64
"""Steps of the current kind before the other is tried again, after a change of choice."""

PROBE_MAX = 4096
"""The longest interval between tries of the other kind, steps."""

PROBE_STEPS = 16
"""Consecutive steps of a try of the other kind (their mean time decides), at most."""

PROBE_SECONDS = 0.01
"""A try ends early once its steps have taken this long, s: a large batch's step lasts longer than a
scheduler's time slice, so one or a few of them measure it well, and a longer try of the slower kind
would cost more than it tells."""

SWITCH_BELOW = 0.9
"""A try switches the choice when its mean step time is below this fraction of the current kind's."""

parallel_lock = threading.Lock()
"""Held while a simulation runs a parallel region (see the module docstring)."""


def mode_from_environment() -> str:
    """The thread mode ``LUBBERLINE_THREADS`` asks for (default ``auto``).

    Returns
    -------
    str
        One of MODES.

    Raises
    ------
    ValueError
        If the variable holds anything else.
    """
    value = os.environ.get("LUBBERLINE_THREADS", "auto").strip().lower() or "auto"
    if value not in MODES:
        raise ValueError(f"LUBBERLINE_THREADS must be one of {', '.join(MODES)}, got {value!r}")
    return value


def usable_threads() -> int:
    """numba's thread count, capped by the cores this process may run on."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(numba.get_num_threads(), cores))


class ThreadChoice:
    """Serial or parallel, chosen by timing the steps (module docstring).

    Parameters
    ----------
    ships : int
        The batch's size N.
    mode : str, optional
        One of MODES; default from ``LUBBERLINE_THREADS``.
    """

    def __init__(self, ships: int, mode: str | None = None) -> None:
        self.mode = mode_from_environment() if mode is None else mode
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        self.threads = usable_threads()
        self.possible = ships >= PARALLEL_MIN and self.threads > 1 and self.mode != "serial"
        self.parallel = self.possible  # the current choice
        # time (s) and count of the current kind's steps since the last decision, and of the running try
        self._current = [0.0, 0]
        self._probe = [0.0, 0]
        self._interval = PROBE_FIRST
        self._countdown = PROBE_STEPS  # the first try comes early: the choice is still a guess

    def next(self) -> bool:
        """Whether the next step should run in parallel (the other kind while a try is running)."""
        if not self.possible:
            return False
        if self.mode == "parallel":
            return True
        if self._probe[1] > 0 or self._countdown <= 0:
            return not self.parallel
        self._countdown -= 1
        return self.parallel

    def record(self, parallel: bool, seconds: float) -> None:
        """Take the time of a step that ran ``parallel`` (s); at the end of a try, choose again."""
        if not self.possible or self.mode == "parallel":
            return
        if parallel == self.parallel:
            self._current[0] += seconds
            self._current[1] += 1
            return
        self._probe[0] += seconds
        self._probe[1] += 1
        if self._probe[1] < PROBE_STEPS and self._probe[0] < PROBE_SECONDS:
            return
        tried = self._probe[0] / self._probe[1]
        current = self._current[0] / self._current[1] if self._current[1] else math.inf
        if tried < SWITCH_BELOW * current:
            self.parallel = parallel
            self._current = self._probe  # the try's steps are the new kind's first measurements
            self._interval = PROBE_FIRST
        else:
            self._current = [0.0, 0]  # the next decision compares the steps from here on
            self._interval = min(2 * self._interval, PROBE_MAX)
        self._probe = [0.0, 0]
        self._countdown = self._interval

    def leave(self) -> None:
        """Never run in parallel again (a forked child: see envs.cosim)."""
        self.possible = False
        self.parallel = False


def run(parallel_driver, serial_driver, choice: ThreadChoice, chunks: int, *args,
        timing: bool = True) -> None:
    """Run a compiled driver over ``chunks`` spans: the parallel build or the serial one, as ``choice`` says.

    The parallel build is taken only with :data:`parallel_lock` free; otherwise (and when serial is
    chosen) the serial build runs the same spans one after the other. With ``timing`` the run's time
    goes to the choice (for the steps; resets and sensing alone run the current choice untimed).
    """
    parallel = choice.next() if timing else choice.parallel
    if parallel and parallel_lock.acquire(blocking=False):
        try:
            start = time.perf_counter()
            parallel_driver(chunks, *args)
            if timing:
                choice.record(True, time.perf_counter() - start)
        finally:
            parallel_lock.release()
        return
    start = time.perf_counter()
    serial_driver(chunks, *args)
    if timing:
        choice.record(False, time.perf_counter() - start)
