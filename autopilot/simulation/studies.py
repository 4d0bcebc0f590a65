"""Studies on the co-simulation: what deviation and heeling error do to a ship's steering.

:func:`deviation_impact` sails a ship with a tuned PD autopilot on a set of ordered courses, for
each of the compass's heading modes, through a sea state, and reports per (mode, course):

- the steady true course error. The autopilot holds the COMPASS heading on the ordered course,
  so in the steady state zeta_c + D = psi_ref and the true heading is psi = psi_ref + dev(psi):
  the true course error equals the deviation at the heading steered (envs.CourseKeepingEnv).
  The table gives that deviation beside the measured error, solved from the noise-free level
  compass (compass.ElectronicCompass) by fixed-point iteration psi <- psi_ref + dev(psi);
- RMS true course error, rudder RMS and rudder-rate RMS;
- J = integral (e_true^2 + lambda delta^2) dt and its increase against a perfect compass
  (no ship magnetism, noise-free sensors; same seeds, so the same waves);
- the heeling-error amplitude at the roll period (sqrt(2) x RMS of the noise-free heeling
  error: it follows the roll, a narrow-band oscillation) and its period (zero crossings);
- the compass's static error (mean of compass minus true heading), its dynamic error (what roll
  and pitch do to it: the heeling-error amplitude above, at its period; column
  ``dynamic_heading_error``, equal to ``heeling_amplitude``) and the RMS heading error the
  sensors' noise adds (``heading_noise``),
  judged against the IMO performance standard for
  transmitting heading devices, resolution MSC.116(73), annex 4.3.2: static error within
  +-1.0 deg; dynamic error amplitude within +-1.5 deg, and a dynamic error above +-0.5 deg must
  have a frequency below 0.033 Hz (period of 30 s or more). (The ISO 22090 series holds the
  matching test standards; not checked here.) Roll periods of ships are 8 to 25 s, so a heeling
  error above 0.5 deg at the roll period fails the dynamic requirement. (White sensor noise is
  not a "dynamic error caused by roll, pitch or acceleration" in the resolution's sense, and a
  heading device filters it; it is reported apart, not judged.)

- what the compass's errors do to the rudder: ``rudder_from_compass``, the RMS rudder motion above
  the perfect compass's on the same seeds (sqrt of the difference of the mean square rudder angles;
  the deviation shifts the course, not the rudder, so this is the heeling error's and the noise's
  share), and ``heeling_to_rudder``, that divided by the heeling error's RMS: the gain from the
  heeling error at the roll period to the rudder (given where the heeling error exceeds the sensor
  noise ``heading_noise``, nan otherwise: below it the ratio measures the noise). A plain PD passes
  the heeling error to the rudder through Kp (1 + Td s), far more than the gear's rate limit lets the
  rudder follow; a wave filter that models it (autopilot.HeadingObserver with a heeling error) keeps
  it off the rudder. ``wave_filter`` runs the study with the autopilot behind a filter.

- the bridge's alarms (autopilot.simulation.alarms): ``off_heading_alarm``, the seconds per episode
  during which the off-heading alarm is raised (the compass heading the autopilot steers by against
  the ordered course: the sea and the heeling error sound it), and ``heading_monitor_alarm``, those
  of the heading monitor (the compass against a gyro, true heading plus its own noise: the
  deviation sounds it), both in the steady-state window. They are kept online in the rollout's
  accumulator, like every other statistic of the study, so that no trajectory is stored however
  many episodes a batch holds.

Modes: "gimballed", "strapdown", "tilt-compensated" and "calibrated"; the calibrated compass
removes the magnetism estimated by a simulated swing (:func:`simulated_swing`: readings of the
study's own magnetometer and inclinometer, with their noise, at headings all round with varying
heel and pitch, fitted by compass.least_squares; the theory page 'Estimating ship magnetism from a
swing', docs/theory/swing.md).

Batching. The environments take the ordered course and the heading mode as configuration, so
each (course, mode) is one ``autopilot.simulation.rollout.RolloutGroup`` (one vector environment of
``episodes`` sub-environments). :func:`sweep` cuts the groups' work by candidates and episodes
into at least as many pieces as the executor has workers, packs them (with ``batch_size``) into
batches stepped in lockstep in one process, and spreads the batches over any
``concurrent.futures.Executor``; each sub-environment's numbers depend only on its configuration
and seed, so the results are identical whichever executor runs them and however the work is cut.

Sources: IMO resolution MSC.116(73) (2000), Performance standards for marine transmitting
heading devices (THDs), annex 4.3.2; the theory pages 'Deviation coefficients', 'Heeling error',
'Estimating ship magnetism from a swing' and 'The PD autopilot and its optimal tuning' (docs/theory/).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any, TextIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

import compass
import envs
import plant
from compass.frames import wrap_angle
from plant.atomic import atomic_open

from ..control.controller import PDAutopilot
from ..control.tuning import TuningResult
from ..seaway.filtered import FilteredPD
from ..seaway.notch import NotchFilter
from ..seaway.observer import HeadingObserver
from .alarms import AlarmSettings
from .rollout import (
    ProgressReporter,
    RolloutGroup,
    RolloutStats,
    check_env_kwargs,
    check_seeds,
    episode_seeds,
    run_groups,
)
from .sensing import heading_observer

MODES = envs.HEADING_MODES
"""The heading modes a study may compare."""

IMO_STATIC_LIMIT = math.radians(1.0)
"""MSC.116(73) annex 4.3.2.2: static error less than +-1.0 deg, rad."""

IMO_DYNAMIC_LIMIT = math.radians(1.5)
"""MSC.116(73) annex 4.3.2.3: dynamic error amplitude less than +-1.5 deg, rad."""

IMO_DYNAMIC_SLOW_LIMIT = math.radians(0.5)
"""MSC.116(73) annex 4.3.2.3: above +-0.5 deg the dynamic error's period must be 30 s or more, rad."""

IMO_DYNAMIC_MIN_PERIOD = 30.0
"""MSC.116(73) annex 4.3.2.3: frequency below 0.033 Hz, i.e. a period of at least 30 s."""

DEFAULT_COURSES = tuple(math.radians(c) for c in range(0, 360, 45))
"""Ordered courses of a study by default: every 45 deg, rad."""

DEFAULT_BATCH_SIZE = 2048
"""Largest number of sub-environments of one group's chunk when ``batch_size`` is None."""


# ----------------------------------------------------------------------------- the table
UNIT_SUFFIXES = {"rad": ("rad", "deg"), "rad/s": ("rad_s", "deg_s"), "s": ("s", "s"),
                 "rad^2 s": ("rad2_s", "rad2_s"), "1": ("", ""), "": ("", "")}
"""The column-name suffixes of each unit of a table: (in SI, with angles in degrees).

The convention of every table the project writes (study CSVs, ``to_pandas`` frames, the ship
files and trial CSVs it reads): ``<quantity>_<unit>``, the unit's factors joined by ``_`` and its
powers as digits, a rate's ``_s`` read "per second" (``deg_s`` deg/s, ``rad_s`` rad/s, ``m_s``
m/s) and the cost's ``rad2_s`` rad^2 s; no suffix for a dimensionless ratio, a text or a flag."""


def column_name(name: str, unit: str, degrees: bool = False) -> str:
    """A column's name with its unit (:data:`UNIT_SUFFIXES`), e.g. ``("cost", "rad^2 s") -> "cost_rad2_s"``.

    Parameters
    ----------
    name : str
        The quantity, e.g. "course".
    unit : str
        Its unit, a key of UNIT_SUFFIXES ("rad", "rad/s", "s", "rad^2 s", "1", "").
    degrees : bool, optional
        True: angles in degrees (the CSV), False (default): SI (radians).

    Returns
    -------
    str
        ``name``, with ``_`` and the unit's suffix unless the unit is dimensionless or none.

    Raises
    ------
    ValueError
        An unknown unit.
    """
    if unit not in UNIT_SUFFIXES:
        raise ValueError(f"unit must be one of {sorted(UNIT_SUFFIXES)}, got {unit!r} (column {name!r})")
    suffix = UNIT_SUFFIXES[unit][1 if degrees else 0]
    return f"{name}_{suffix}" if suffix else name


@dataclass(frozen=True)
class StudyTable:
    """Rows of named columns, values in SI units (rad, rad/s, s, rad^2 s), degrees only when shown.

    Parameters
    ----------
    columns : tuple of str
        Column names.
    rows : tuple of tuple
        The rows, in column order.
    units : dict
        Unit of each column ("rad", "rad/s", "s", "rad^2 s", "1", "" for text and flags).
    metadata : dict
        How the table was made (ship, autopilot, field, sea state, episodes, seeds, ...).

    Notes
    -----
    ``to_rows()`` gives dicts (SI); ``to_csv(path)`` writes the table with angles in degrees
    and every column named for its quantity and unit (:func:`column_name`: ``course_deg``,
    ``rudder_rate_rms_deg_s``, ``cost_rad2_s``, ``heeling_period_s``); ``to_edge_rows()`` gives
    those rows as dicts; ``to_pandas()`` a DataFrame in SI units, named the same way
    (``course_rad``, ...); ``str(table)`` is a readable table in degrees. Iterating gives the row
    dicts; ``table[i]`` a row dict, ``table[name]`` a column as an array.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    units: dict[str, str]
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(f"every row must have {len(self.columns)} values (columns {self.columns}), "
                                 f"got {len(r)}")
        missing = set(self.columns) - set(self.units)
        if missing:
            raise ValueError(f"units missing for columns {sorted(missing)}")
        for c in self.columns:
            column_name(c, self.units[c])  # a unit the CSV and pandas names know

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.to_rows())

    def __getitem__(self, key: int | str) -> dict[str, Any] | NDArray[Any]:
        if isinstance(key, str):
            if key not in self.columns:
                raise KeyError(f"no column {key!r}; columns: {list(self.columns)}")
            i = self.columns.index(key)
            return np.array([r[i] for r in self.rows])
        return dict(zip(self.columns, self.rows[key], strict=True))

    def to_rows(self) -> list[dict[str, Any]]:
        """The rows as dicts {column: value}, SI units."""
        return [dict(zip(self.columns, r, strict=True)) for r in self.rows]

    def where(self, **equal: Any) -> StudyTable:
        """The rows whose columns equal the given values, e.g. ``table.where(mode="gimballed")``."""
        for k in equal:
            if k not in self.columns:
                raise KeyError(f"no column {k!r}; columns: {list(self.columns)}")
        idx = [self.columns.index(k) for k in equal]
        rows = tuple(r for r in self.rows if all(r[i] == v for i, v in zip(idx, equal.values(), strict=True)))
        return StudyTable(self.columns, rows, self.units, self.metadata)

    def mode_summary(self, mode: str) -> dict[str, Any]:
        """The figures of one heading mode over the table's courses (SI units).

        Parameters
        ----------
        mode : str
            A heading mode of the table's ``mode`` column.

        Returns
        -------
        dict
            ``max_abs_steady_error`` (rad), ``max_abs_steady_error_minus_deviation`` (rad: how far the
            measured steady error is from the deviation that predicts it), ``mean_cost_increase``
            (rad^2 s, over the perfect compass), ``imo_pass`` (courses within the IMO static limit) and
            ``courses``, ``rudder_from_compass`` (rad: the RMS over the courses of the rudder motion the
            compass adds) and ``heeling_to_rudder`` (that per RMS heeling error, rad/rad; None where the
            heeling error does not exceed the compass's noise, whose ratio it would then measure).
        """
        sub = self.where(mode=mode)
        if not len(sub):
            raise ValueError(f"mode must be one of the table's modes {sorted(set(self['mode']))}, "
                             f"got {mode!r}")
        added = float(np.sqrt(np.mean(sub["rudder_from_compass"] ** 2)))
        heel = float(np.sqrt(np.mean((sub["heeling_amplitude"] / math.sqrt(2.0)) ** 2)))  # RMS of a sinusoid
        noise = float(np.sqrt(np.mean(sub["heading_noise"] ** 2)))
        gap = np.abs(sub["steady_error"] - sub["deviation"])
        return {
            "max_abs_steady_error": float(np.max(np.abs(sub["steady_error"]))),
            "max_abs_steady_error_minus_deviation": float(np.max(gap)),
            "mean_cost_increase": float(np.mean(sub["cost_increase"])),
            "imo_pass": int(np.sum(sub["imo"])),
            "courses": len(sub),
            "rudder_from_compass": added,
            "heeling_to_rudder": added / heel if heel > noise else None,
        }

    def _edge(self) -> tuple[list[str], list[list[Any]]]:
        """Column names and rows in the user's units: angles in degrees."""
        names = [column_name(c, self.units[c], degrees=True) for c in self.columns]
        conv = [math.degrees if self.units[c] in ("rad", "rad/s") else None for c in self.columns]
        rows = [[f(v) if f is not None and isinstance(v, Real) else v for f, v in zip(conv, r, strict=True)]
                for r in self.rows]
        return names, rows

    def to_edge_rows(self) -> list[dict[str, Any]]:
        """The rows as dicts in the CSV's names and units (angles in degrees, :func:`column_name`)."""
        names, rows = self._edge()
        return [dict(zip(names, r, strict=True)) for r in rows]

    def to_csv(self, path: str | os.PathLike[str] | TextIO) -> None:
        """Write the table as CSV: a header row of :func:`column_name` names, angles in degrees.

        ``path`` is a file (written whole or not at all: plant.atomic) or an open text stream.
        """
        names, rows = self._edge()
        with (atomic_open(path, "w", newline="", encoding="utf-8") if isinstance(path, str | os.PathLike)
              else contextlib.nullcontext(path)) as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for r in rows:
                w.writerow([repr(v) if isinstance(v, float) else v for v in r])

    def to_pandas(self) -> Any:
        """The table as a pandas DataFrame: one row per result, SI units in the column names.

        Columns are :func:`column_name` of each column in SI (``mode``, ``course_rad``, ...,
        ``rudder_rate_rms_rad_s``, ``cost_rad2_s``, ``heeling_period_s``, ``imo``), as
        envs.Evaluation.to_pandas names its own (``cost_rad2_s``, ``true_error_rms_rad``, ...). The
        table's scalar metadata (title, ship, gain, ...) and the units of the columns (``units``:
        name -> unit) are in ``DataFrame.attrs``.

        Returns
        -------
        pandas.DataFrame
            One row per row of the table, in its order.

        Raises
        ------
        ImportError
            When pandas is not installed (it is optional: ``pip install "lubberline[pandas]"``).
        """
        pd = envs.evaluation.import_pandas("StudyTable.to_pandas")
        names = [column_name(c, self.units[c]) for c in self.columns]
        frame = pd.DataFrame([list(r) for r in self.rows], columns=names)
        frame.attrs.update({k: v for k, v in self.metadata.items() if isinstance(v, str | Real)})
        frame.attrs["units"] = {n: self.units[c] for n, c in zip(names, self.columns, strict=True)}
        return frame

    def __str__(self) -> str:
        names, rows = self._edge()

        def fmt(v: Any) -> str:
            if isinstance(v, bool | np.bool_):
                return "yes" if v else "NO"
            if isinstance(v, float):
                return "nan" if math.isnan(v) else f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
            return str(v)

        cells = [[fmt(v) for v in r] for r in rows]
        widths = [max(len(n), *(len(c[i]) for c in cells)) if cells else len(n) for i, n in enumerate(names)]
        head = "  ".join(n.rjust(w) for n, w in zip(names, widths, strict=True))
        body = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
        title = self.metadata.get("title")
        return "\n".join(([title] if title else []) + [head, "-" * len(head), *body])


# ----------------------------------------------------------------------------- sweeps
TICKS_PER_BATCH = 20
"""Progress units per batch (reported as the batch's episodes advance, when run in this process)."""

Piece = tuple[RolloutGroup, int, int]
"""Part of a group's work: the group cut to some of its candidates, and its episodes [start, stop)."""


def _run_batch(batch: Sequence[Piece], seeds: tuple[int, ...],
               settle_time: float | None, on_tick: Any = None) -> list[RolloutStats]:
    """The work function of a sweep (module level, so that it pickles for a process pool)."""
    return run_groups([g for g, _, _ in batch], seeds, group_seeds=[seeds[a:b] for _, a, b in batch],
                      settle_time=settle_time, on_tick=on_tick,
                      ticks=TICKS_PER_BATCH if on_tick is not None else 0)


def executor_workers(executor: Executor | None) -> int:
    """How many tasks ``executor`` runs at once, where it says; else the machine's CPU count.

    Reads ``max_workers`` or ``_max_workers`` (concurrent.futures' pools, loky,
    :class:`autopilot.simulation.ray_executor.RayExecutor`) or, for a Dask ``distributed`` ClientExecutor, the
    number of threads of its cluster's workers.

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
        None: the work runs in this process, one task at a time.

    Returns
    -------
    int
        >= 1.
    """
    if executor is None:
        return 1
    for name in ("max_workers", "_max_workers"):
        n = getattr(executor, name, None)
        if isinstance(n, Integral) and not isinstance(n, bool) and n >= 1:
            return int(n)
    client = getattr(executor, "_client", None)  # distributed.client.ClientExecutor
    nthreads = getattr(client, "nthreads", None)
    if callable(nthreads):
        try:
            total = sum(nthreads().values())
        except Exception:  # a client that cannot answer now: fall back to the CPU count
            total = 0
        if total >= 1:
            return int(total)
    return os.cpu_count() or 1


def plan_sweep(groups: Sequence[RolloutGroup], episodes: int, batch_size: int | None = None,
               min_tasks: int = 1) -> tuple[list[list[Piece]], list[list[tuple[int, int, int]]]]:
    """Cut the groups' work into pieces by candidates AND episodes, and the pieces into batches.

    A group of M candidates and E episodes is M x E sub-environments; each piece is a rectangle of
    them (some candidates x some episodes) of at most P sub-environments, P = min(batch_size or
    DEFAULT_BATCH_SIZE, ceil(total / min_tasks)): a group that fits stays whole, a larger one is cut
    into runs of whole-episode candidates, and a single candidate with more than P episodes into
    runs of episodes. So there are at least about ``min_tasks`` pieces whenever the sub-environments
    are that many, and a sweep of few groups still keeps every worker busy. With ``batch_size``
    given, consecutive pieces are packed into batches of at most ``batch_size`` sub-environments
    (None: each piece is its own batch).

    Parameters
    ----------
    groups : sequence of RolloutGroup
        The configurations of the sweep, each with its M candidate controllers.
    episodes : int
        Episodes of every group (the sweep's seeds).
    batch_size : int or None, optional
        Largest number of sub-environments per batch.
    min_tasks : int, optional
        Number of pieces to aim for (the executor's workers), >= 1.

    Returns
    -------
    batches : list of list of (RolloutGroup, int, int)
        The pieces of each batch: the group cut to the piece's candidates, and its episodes
        [start, stop).
    where : list of list of (int, int, int)
        For each piece: the group's index, its first candidate and its first episode.
    """
    pack = batch_size is not None
    cap = DEFAULT_BATCH_SIZE if batch_size is None else int(batch_size)
    total = sum(g.candidates for g in groups) * episodes
    size = max(1, min(cap, -(-total // max(1, int(min_tasks)))))
    pieces: list[tuple[int, int, int, Piece]] = []
    for gi, g in enumerate(groups):
        if size >= episodes:
            per, ep_runs = max(1, size // episodes), [(0, episodes)]
        else:
            per, ep_runs = 1, [(a, min(a + size, episodes)) for a in range(0, episodes, size)]
        for c0 in range(0, g.candidates, per):
            c1 = min(c0 + per, g.candidates)
            chunk = g if (c0, c1) == (0, g.candidates) else dataclasses.replace(
                g, gains=g.gains[c0:c1], derivative_times=g.derivative_times[c0:c1])
            for e0, e1 in ep_runs:
                pieces.append((gi, c0, e0, (chunk, e0, e1)))
    batches: list[list[Piece]] = []
    where: list[list[tuple[int, int, int]]] = []
    used = cap + 1
    for gi, c0, e0, piece in pieces:
        n = piece[0].candidates * (piece[2] - piece[1])
        if not pack or used + n > cap:
            batches.append([])
            where.append([])
            used = 0
        batches[-1].append(piece)
        where[-1].append((gi, c0, e0))
        used += n
    return batches, where


def check_groups(groups: Sequence[RolloutGroup]) -> list[envs.CourseKeepingConfig]:
    """Validate every group's environment keywords without building an environment.

    Parameters
    ----------
    groups : sequence of RolloutGroup
        The configurations whose ``env_kwargs`` are checked.

    Returns
    -------
    list of envs.CourseKeepingConfig
        Each group's resolved configuration.

    Raises
    ------
    ValueError, TypeError
        The first bad keyword, named (``env_kwargs: ...``).
    """
    return [check_env_kwargs(g.env_kwargs) for g in groups]


def sweep(groups: Sequence[RolloutGroup], seeds: Sequence[int], *, batch_size: int | None = None,
          executor: Executor | None = None, settle_time: float | None = None,
          progress: object = None, min_tasks: int | None = None) -> list[RolloutStats]:
    """Run many configurations x candidate controllers x episodes, in batches, on any executor.

    Each group (a configuration of the co-simulation and its candidate PD gains, see
    ``autopilot.simulation.rollout.RolloutGroup``) sails every episode of ``seeds``. The work is cut by
    candidates and by episodes (:func:`plan_sweep`) into at least about ``min_tasks`` pieces (the
    executor's workers, :func:`executor_workers`), so that a sweep of one large group uses every
    worker too; with ``batch_size`` given, consecutive pieces are packed into batches of at most
    that many sub-environments (None: every piece of at most DEFAULT_BATCH_SIZE sub-environments
    is its own batch, which spreads best over an executor: each configuration is its own vector
    environment anyway, so packing saves nothing but the number of tasks). Each batch is one call
    of a module-level work function, run in this process (``executor=None``) or submitted to
    ``executor``; results are collected as they complete (the progress advances as they do).
    Every sub-environment's numbers depend only on its configuration and seed, so the results are
    identical whichever executor runs them and however the work is cut.

    The configurations are validated here, before any work is sent, from their keywords alone
    (:func:`check_groups`; no environment is built).

    Parameters
    ----------
    groups : sequence of RolloutGroup
        The configurations (environment keywords and candidate gains).
    seeds : sequence of int
        One seed per episode, shared by all candidates (common random numbers).
    batch_size : int or None, optional
        Largest number of sub-environments per batch (>= 1); default None (see above).
    executor : concurrent.futures.Executor, optional
        Where to run the batches: None (in this process, one after the other), a
        ProcessPoolExecutor, or any Executor, e.g. a Dask cluster's
        ``distributed.Client(...).get_executor()`` or :class:`autopilot.simulation.ray_executor.RayExecutor`.
        The groups and results are pickled.
    settle_time : float, optional
        Start of the steady-state window of the statistics, s (default: half the episode).
    progress : callable or tqdm-like, optional
        ``progress(done, total)``, or an object with ``update(n)``; counted in ticks,
        TICKS_PER_BATCH per batch (spread over its episodes in this process, as each batch
        completes on an executor).
    min_tasks : int, optional
        Number of pieces to cut the work into at least (>= 1); default: the executor's worker
        count (:func:`executor_workers`), 1 without an executor.

    Returns
    -------
    list of RolloutStats
        One per group, in order, arrays of shape (candidates, episodes).

    Raises
    ------
    ValueError, TypeError
        No groups, bad seeds, batch_size or min_tasks < 1, an executor that is not an Executor, a
        bad configuration (named), or (when packing) groups of different dt or episode length.
    """
    groups = list(groups)
    if not groups:
        raise ValueError("groups must hold at least one RolloutGroup, got none")
    for g in groups:
        if not isinstance(g, RolloutGroup):
            raise TypeError(f"groups must hold RolloutGroup objects, got {type(g).__name__}")
    seeds = check_seeds(seeds)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, Integral)
                                   or batch_size < 1):
        raise ValueError(f"batch_size must be None or an int >= 1 (sub-environments per batch), "
                         f"got {batch_size!r}")
    if executor is not None and not isinstance(executor, Executor):
        raise TypeError(f"executor must be None or a concurrent.futures.Executor, "
                        f"got {type(executor).__name__}")
    if min_tasks is None:
        min_tasks = executor_workers(executor)
    elif isinstance(min_tasks, bool) or not isinstance(min_tasks, Integral) or min_tasks < 1:
        raise ValueError(f"min_tasks must be None or an int >= 1 (pieces to cut the work into), "
                         f"got {min_tasks!r}")
    # Validate every configuration here, in the caller's process, before any work is sent away.
    configs = check_groups(groups)
    if batch_size is not None:
        timing = {(c.dt, c.episode_steps) for c in configs}
        if len(timing) > 1:
            raise ValueError(f"packed batches (batch_size={batch_size!r}) step their groups in lockstep: "
                             "the groups must share dt and the episode length, got (dt, steps) "
                             f"{sorted(timing)}; pass batch_size=None")
    batches, where = plan_sweep(groups, len(seeds), None if batch_size is None else int(batch_size),
                                int(min_tasks))
    reporter = ProgressReporter(progress, len(batches) * TICKS_PER_BATCH)
    results: list[list[RolloutStats] | None] = [None] * len(batches)
    if executor is None:
        for k, b in enumerate(batches):
            tick = reporter.advance if progress is not None else None
            results[k] = _run_batch(b, seeds, settle_time, tick)
    else:
        futures = {executor.submit(_run_batch, b, seeds, settle_time): k for k, b in enumerate(batches)}
        try:
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                reporter.advance(TICKS_PER_BATCH)
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    e = len(seeds)
    merged: list[dict[str, NDArray[np.float64]]] = [
        {k: np.empty((g.candidates, e)) for k in RolloutStats.__dataclass_fields__} for g in groups]
    for out, locs, batch in zip(results, where, batches, strict=True):
        for st, (gi, c0, e0), (chunk, _, _) in zip(out, locs, batch, strict=True):
            for k, block in merged[gi].items():
                value = getattr(st, k)
                block[c0:c0 + chunk.candidates, e0:e0 + value.shape[1]] = value
    return [RolloutStats(**m) for m in merged]


# ----------------------------------------------------------------------------- the swing
def simulated_swing(field_: compass.EarthField, magnetism: compass.ShipMagnetism,
                    magnetometer: compass.Magnetometer, inclinometer: compass.Inclinometer | None,
                    rng: np.random.Generator, *, headings: int = 24, heel: float = math.radians(5.0),
                    pitch: float = math.radians(2.0)) -> compass.SwingFit:
    """Swing the ship and estimate its magnetism by least squares.

    The theory page 'Estimating ship magnetism from a swing' (docs/theory/swing.md).

    The ship is turned through ``headings`` equally spaced true headings, heeled alternately
    +-``heel`` and pitched by ``pitch`` in a pattern that varies with heading (so the earth-field
    samples do not lie in one plane); a reference heading (gyro) gives psi exactly, the
    inclinometer (with its noise and biases) the attitude, the magnetometer (with its noise) the
    field. compass.least_squares fits Poisson's twelve parameters.

    Parameters
    ----------
    field_ : compass.EarthField
        The earth's field where the ship is swung (T).
    magnetism : compass.ShipMagnetism
        The ship's true magnetism.
    magnetometer : compass.Magnetometer
        The sensor (noise and bias in T).
    inclinometer : compass.Inclinometer or None
        None: the attitude is known exactly.
    rng : numpy.random.Generator
        For the sensors' noise.
    headings : int
        Number of headings (>= 8).
    heel, pitch : float
        Heel and pitch amplitudes of the swing, rad.

    Returns
    -------
    compass.SwingFit
        The estimated magnetism (S dimensionless, p in T) and its covariance.
    """
    if isinstance(headings, bool) or not isinstance(headings, Integral) or headings < 8:
        raise ValueError(f"headings must be an int >= 8, got {headings!r}")
    psi = np.linspace(0.0, 2.0 * math.pi, int(headings), endpoint=False)
    k = np.arange(int(headings))
    roll = heel * (-1.0) ** k
    pitch_ = pitch * np.cos(0.5 * math.pi * k)
    measured_field = magnetometer.measure(magnetism.apply(field_.body(psi, roll, pitch_)), rng)
    if inclinometer is None:
        m_roll, m_pitch = roll, pitch_
    else:
        m_roll, m_pitch = inclinometer.measure(roll, pitch_, rng)
    return compass.least_squares(field_.body(psi, m_roll, m_pitch), measured_field)


# ----------------------------------------------------------------------------- the study
def _steady_deviation(cmp: compass.ElectronicCompass, course: float) -> float:
    """The deviation at the heading the autopilot steers on ``course``: psi = course + dev(psi)."""
    psi = course
    for _ in range(60):
        new = course + float(cmp.deviation(psi, 0.0, 0.0))
        if abs(wrap_angle(new - psi)) < 1e-14:
            psi = new
            break
        psi = new
    return float(wrap_angle(psi - course))


def _controller(autopilot: object) -> PDAutopilot:
    if isinstance(autopilot, TuningResult):
        autopilot = autopilot.controller
    if isinstance(autopilot, FilteredPD):
        autopilot = autopilot.controller
    if not isinstance(autopilot, PDAutopilot):
        raise TypeError(f"autopilot must be a PDAutopilot or a TuningResult, got {type(autopilot).__name__}")
    if autopilot.shape != ():
        raise ValueError(f"autopilot must be one controller (scalar gains), got parameter shape "
                         f"{autopilot.shape}")
    return autopilot


def _courses(courses: object) -> tuple[float, ...]:
    if isinstance(courses, Real) and not isinstance(courses, bool):
        courses = [courses]
    try:
        arr = np.asarray(courses, dtype=np.float64).ravel()
    except (TypeError, ValueError) as exc:
        raise TypeError(f"courses must be a sequence of ordered courses in rad, got {courses!r}") from exc
    if arr.size == 0:
        raise ValueError("courses must hold at least one ordered course (rad), got an empty sequence")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"courses must be finite (rad), got {courses!r}")
    return tuple(float(c) for c in wrap_angle(arr))


def _modes(modes: object) -> tuple[str, ...]:
    if isinstance(modes, str):
        modes = (modes,)
    try:
        out = tuple(modes)  # type: ignore[arg-type]
    except TypeError as exc:
        raise TypeError(f"modes must be a sequence of heading modes {list(MODES)}, got {modes!r}") from exc
    if not out:
        raise ValueError(f"modes must hold at least one of {list(MODES)}, got an empty sequence")
    for m in out:
        if m not in MODES:
            raise ValueError(f"modes must hold heading modes from {list(MODES)}, got {m!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"modes must not repeat, got {out!r}")
    return out


WAVE_FILTER_KINDS = ("kalman", "notch")
"""The wave filters a study designs per configuration and course (see :func:`deviation_impact`)."""


def _filter_name(wave_filter: object) -> str:
    if wave_filter is None:
        return "no wave filter"
    if isinstance(wave_filter, str):
        return {"kalman": "Kalman heading observer", "notch": "notch filter"}[wave_filter]
    return type(wave_filter).__name__


def _group_filter(wave_filter: object, env_kwargs: Mapping[str, Any], course: float) -> object:
    """The wave filter of one study group: designed for its configuration and course, or as given."""
    if wave_filter is None or isinstance(wave_filter, HeadingObserver | NotchFilter):
        return wave_filter
    config = envs.CourseKeepingConfig.from_keywords(**env_kwargs)
    if config.sea_state.significant_height == 0.0:
        raise ValueError(f"wave_filter={wave_filter!r} needs a sea with waves; the study's sea_state has "
                         "none")
    if wave_filter == "notch":
        return NotchFilter(config.ship, config.sea_state, config.dt, course)
    return heading_observer(config, course)


COLUMNS = (
    ("mode", ""), ("course", "rad"), ("deviation", "rad"), ("steady_error", "rad"),
    ("steady_error_std", "rad"), ("rms_error", "rad"), ("rudder_rms", "rad"), ("rudder_rate_rms", "rad/s"),
    ("cost", "rad^2 s"), ("cost_low", "rad^2 s"), ("cost_high", "rad^2 s"), ("cost_perfect", "rad^2 s"),
    ("cost_increase", "rad^2 s"), ("cost_increase_relative", "1"), ("heeling_amplitude", "rad"),
    ("heeling_period", "s"), ("static_heading_error", "rad"), ("dynamic_heading_error", "rad"),
    ("heading_noise", "rad"),
    ("imo_static", ""), ("imo_dynamic", ""), ("imo", ""),
    ("rudder_from_compass", "rad"), ("heeling_to_rudder", "1"),
    ("off_heading_alarm", "s"), ("heading_monitor_alarm", "s"),
)
"""The columns of a deviation-impact table and their units (see :func:`deviation_impact`)."""


def imo_dynamic_ok(amplitude: float, period: float) -> bool:
    """Whether a heading oscillation meets IMO MSC.116(73) 4.3.2.3 for transmitting heading devices.

    Parameters
    ----------
    amplitude : float
        Amplitude of the heading error's oscillation, rad.
    period : float
        Its period, s (nan or inf when there is none).

    Returns
    -------
    bool
        True when amplitude <= 1.5 deg, and <= 0.5 deg unless the period is >= 30 s.
    """
    if not amplitude <= IMO_DYNAMIC_LIMIT:
        return False
    slow = math.isfinite(period) and period >= IMO_DYNAMIC_MIN_PERIOD
    return bool(amplitude <= IMO_DYNAMIC_SLOW_LIMIT or slow)


def deviation_impact(
    ship: plant.Ship | str,
    autopilot: PDAutopilot | TuningResult,
    *,
    courses: ArrayLike = DEFAULT_COURSES,
    modes: Sequence[str] = MODES,
    magnetism: compass.ShipMagnetism | None = None,
    deviation_card: Mapping[str, float] | Sequence[float] | None = None,
    field: compass.EarthField | None = None,
    sea_state: plant.SeaState | None = None,
    episodes: int = 4,
    seed: int = 0,
    seeds: Sequence[int] | None = None,
    duration: float = 600.0,
    settle_time: float | None = None,
    dt: float = 1.0,
    weight: float | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    swing_headings: int = 24,
    batch_size: int | None = None,
    executor: Executor | None = None,
    progress: object = None,
    wave_filter: str | HeadingObserver | NotchFilter | None = None,
    alarms: AlarmSettings | None = None,
) -> StudyTable:
    """The deviation-impact study: steering errors and costs per heading mode and ordered course.

    Every (mode, course) sails ``episodes`` episodes of ``duration`` s, starting on the ordered
    course with the rudder amidships (``envs.Scenario.fixed(course, 0)``), through ``sea_state``;
    a perfect compass (no ship magnetism, noise-free magnetometer and inclinometer, tilt
    compensated) sails the same courses with the same seeds. Statistics of the steady state are
    taken after ``settle_time``. See the module docstring for what each column means.

    Parameters
    ----------
    ship : plant.Ship, str or os.PathLike
        The ship, a preset name or the path of a ship file (plant.as_ship).
    autopilot : PDAutopilot or TuningResult
        The tuned autopilot (scalar gains; its derivative filter and integral action are used).
    courses : array_like, optional
        Ordered courses, rad (true, clockwise from north). Default every 45 deg.
    modes : sequence of str, optional
        Heading modes to compare, from ``MODES``. Default all four; "calibrated" uses the
        magnetism estimated by :func:`simulated_swing` (seeded from ``seed``).
    magnetism : compass.ShipMagnetism, optional
        The ship's magnetism (S dimensionless, p in T). Neither this nor ``deviation_card``: the
        environments' default card.
    deviation_card : mapping or sequence of float, optional
        Instead of ``magnetism``: A..E in deg and J as a ratio (see envs.CourseKeepingEnv).
    field : compass.EarthField, optional
        The earth's field (default: the environments' WMM field at their default position and
        date; or pass ``position``/``date`` in ``env_kwargs``).
    sea_state : plant.SeaState, optional
        Default: the environments' moderate sea (Hs 2.5 m, Tp 8 s, from 045 deg).
    episodes : int, optional
        Episodes per (mode, course) (>= 1). Default 4.
    seed : int, optional
        First seed: episode e uses ``seed + e`` (the swing uses ``seed`` too).
    seeds : sequence of int, optional
        Instead of ``seed``: the episodes' seeds (then ``episodes`` is their number).
    duration : float, optional
        Episode length, s. Default 600.
    settle_time : float, optional
        Start of the steady-state window, s. Default: half of ``duration``.
    dt : float, optional
        Control period, s. Default 1.
    weight : float, optional
        lambda of J. Default: the TuningResult's, else 0.1.
    env_kwargs : mapping, optional
        Further keywords of envs.CourseKeepingVectorEnv (magnetometer, inclinometer, gyro,
        rate_source, position, date, wave_components, ...).
    swing_headings : int, optional
        Headings of the simulated swing for the calibrated mode. Default 24.
    batch_size : int or None, optional
        Largest number of sub-environments per batch (see :func:`sweep`); default None: one
        batch per (mode, course) and per perfect-compass course.
    executor : concurrent.futures.Executor, optional
        Spread the batches over processes or a cluster (see :func:`sweep`); results identical.
    progress : callable or tqdm-like, optional
        ``progress(done, total)``, or an object with ``update(n)`` (see :func:`sweep`).
    wave_filter : {"kalman", "notch"}, HeadingObserver, NotchFilter or None, optional
        The autopilot steers behind a wave filter (autopilot.FilteredPD): "kalman" designs a
        HeadingObserver for each heading mode's (and the perfect compass's) configuration and course
        (autopilot.simulation.heading_observer: the noise and the heeling error of that compass on that
        course), "notch" a NotchFilter per course; an instance is used as given (redesigned per course
        by the policy). Default None: the plain PD (or ``autopilot``'s own filter if it is a
        FilteredPD).
    alarms : autopilot.simulation.alarms.AlarmSettings, optional
        The off-heading alarm's and the heading monitor's limits and delays and the monitor's
        true-heading noise (default ``AlarmSettings()``: the defaults of
        autopilot.simulation.alarms), watched after ``settle_time``.

    Returns
    -------
    StudyTable
        One row per (mode, course), modes outer; columns :data:`COLUMNS` (SI units); metadata
        with the configuration, the swing's fit (calibrated mode) and the seeds.

    Raises
    ------
    ValueError, TypeError
        Unknown mode, empty course list, episodes < 1, both magnetism and deviation_card, a
        controller with array gains, or any invalid environment keyword.
    """
    if wave_filter is None and isinstance(autopilot, FilteredPD):
        wave_filter = autopilot.wave_filter
    known = wave_filter is None or isinstance(wave_filter, HeadingObserver | NotchFilter)
    if not (known or (isinstance(wave_filter, str) and wave_filter in WAVE_FILTER_KINDS)):
        raise ValueError(f"wave_filter must be None, one of {list(WAVE_FILTER_KINDS)}, a HeadingObserver or "
                         f"a NotchFilter, got {wave_filter!r}")
    ctrl = _controller(autopilot)
    if alarms is None:
        alarms = AlarmSettings()
    elif not isinstance(alarms, AlarmSettings):
        raise TypeError(f"alarms must be None or an autopilot.simulation.alarms.AlarmSettings, got "
                        f"{type(alarms).__name__}")
    courses_ = _courses(courses)
    modes_ = _modes(modes)
    seeds_ = episode_seeds(None if seeds is not None else episodes, seed, seeds)
    if weight is None:
        weight = autopilot.cost.weight if isinstance(autopilot, TuningResult) else envs.config.DEFAULT_WEIGHT
    if magnetism is not None and deviation_card is not None:
        raise ValueError("give either magnetism or deviation_card, not both")
    base: dict[str, Any] = dict(env_kwargs or {})
    for name in ("ship", "heading_mode", "calibration", "scenario", "magnetism", "deviation_card", "field",
                 "sea_state", "dt", "episode_duration", "episode_steps", "weight", "num_envs", "randomise"):
        if name in base:
            raise ValueError(f"env_kwargs must not hold {name!r}: it is an argument of deviation_impact or "
                             f"set by the study, got {name}={base[name]!r}")
    base.update(ship=ship, dt=dt, episode_duration=duration, weight=weight)
    if field is not None:
        base["field"] = field
    if sea_state is not None:
        base["sea_state"] = sea_state
    if magnetism is not None:
        base["magnetism"] = magnetism
    if deviation_card is not None:
        base["deviation_card"] = deviation_card
    try:
        config = envs.CourseKeepingConfig.from_keywords(**base)
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"deviation_impact: {exc}") from exc
    if settle_time is None:
        settle_time = 0.5 * config.episode_duration
    settle_time = float(settle_time)
    if not 0.0 <= settle_time < config.episode_duration:
        raise ValueError(f"settle_time must lie in [0, duration) = [0, {config.episode_duration!r}) s, got "
                         f"{settle_time!r}")
    magnetism_ = config.magnetism
    mode_kwargs: dict[str, dict[str, Any]] = {}
    swing_fit = None
    for m in modes_:
        mode_kwargs[m] = {"heading_mode": m}
        if m == "calibrated":
            swing_fit = simulated_swing(config.field, magnetism_, config.magnetometer, config.inclinometer,
                                        np.random.default_rng(seeds_[0]), headings=swing_headings)
            mode_kwargs[m]["calibration"] = swing_fit.magnetism
    perfect = dict(base)
    perfect.pop("deviation_card", None)
    perfect.update(magnetism=compass.ShipMagnetism.none(), magnetometer=compass.Magnetometer.perfect(),
                   inclinometer=compass.Inclinometer(), heading_mode="tilt-compensated")
    opts = {"derivative_filter": ctrl.derivative_filter, "integral_time": ctrl.integral_time}
    kp, td = np.array([float(ctrl.gain)]), np.array([float(ctrl.derivative_time)])
    groups, labels = [], []
    for course in courses_:
        scen = envs.Scenario.fixed(course, 0.0)
        kw = dict(perfect, scenario=scen)
        groups.append(RolloutGroup(kw, kp, td, opts, _group_filter(wave_filter, kw, course)))
        labels.append(("perfect", course))
        for m in modes_:
            kw = dict(base, scenario=scen, **mode_kwargs[m])
            groups.append(RolloutGroup(kw, kp, td, opts, _group_filter(wave_filter, kw, course), alarms))
            labels.append((m, course))
    stats = sweep(groups, seeds_, batch_size=batch_size, executor=executor, settle_time=settle_time,
                  progress=progress)
    by_label = dict(zip(labels, stats, strict=True))
    nf_mag = dataclasses.replace(config.magnetometer, noise=0.0)
    nf_inc = dataclasses.replace(config.inclinometer, roll_noise=0.0, pitch_noise=0.0)
    rows = []
    for m in modes_:
        cmp = compass.ElectronicCompass(config.field, magnetism_, nf_mag, nf_inc, m,
                                        mode_kwargs[m].get("calibration"))
        for course in courses_:
            s, p = by_label[(m, course)], by_label[("perfect", course)]
            j, jp = s.cost.ravel(), p.cost.ravel()
            mean, low, high = envs.mean_interval(j)
            inc = float(np.mean(j - jp))
            periods = s.heeling_error_period.ravel()
            periods = periods[np.isfinite(periods)]
            period = float(np.mean(periods)) if periods.size else math.nan
            static = float(np.mean(s.heading_error_mean))
            heel_var = float(np.mean(s.heeling_error_rms ** 2))
            dynamic = math.sqrt(2.0 * heel_var)
            noise = float(np.sqrt(np.mean(s.heading_noise_rms ** 2)))
            ok_static = bool(abs(static) <= IMO_STATIC_LIMIT)
            ok_dynamic = imo_dynamic_ok(dynamic, period)
            steady = s.true_error_mean.ravel()
            # what the compass's errors add to the rudder's motion: the rudder variance above the perfect
            # compass's on the same seeds (the same waves), and per unit of heeling error
            excess = math.sqrt(max(float(np.mean(s.rudder_rms ** 2) - np.mean(p.rudder_rms ** 2)), 0.0))
            heel_rms = math.sqrt(heel_var)
            rows.append((
                m, course, _steady_deviation(cmp, course), float(np.mean(steady)),
                float(np.std(steady, ddof=1)) if steady.size > 1 else 0.0,
                float(np.sqrt(np.mean(s.true_error_rms ** 2))), float(np.sqrt(np.mean(s.rudder_rms ** 2))),
                float(np.sqrt(np.mean(s.rudder_rate_rms ** 2))), mean, low, high, float(np.mean(jp)), inc,
                inc / float(np.mean(jp)) if np.mean(jp) > 0 else math.nan,
                dynamic, period, static, dynamic, noise, ok_static, ok_dynamic, ok_static and ok_dynamic,
                excess, excess / heel_rms if heel_rms > noise else math.nan,
                float(np.mean(s.off_heading_alarm)), float(np.mean(s.heading_monitor_alarm)),
            ))
    metadata = {
        "title": (f"Deviation impact: {config.ship.name or 'ship'}, Kp = {float(ctrl.gain):.4g}, "
                  f"Td = {float(ctrl.derivative_time):.4g} s, {_filter_name(wave_filter)}, "
                  f"Hs = {config.sea_state.significant_height:g} m, {len(seeds_)} episodes of "
                  f"{config.episode_duration:g} s (steady after {settle_time:g} s)"),
        "ship": config.ship.name, "gain": float(ctrl.gain), "derivative_time": float(ctrl.derivative_time),
        "weight": float(weight), "field": config.field, "magnetism": magnetism_,
        "deviation_card": config.deviation_card, "sea_state": config.sea_state, "dt": config.dt,
        "duration": config.episode_duration, "settle_time": settle_time, "seeds": seeds_,
        "swing": swing_fit,
        "wave_filter": _filter_name(wave_filter),
        "imo": ("IMO MSC.116(73) annex 4.3.2: static <= 1.0 deg; dynamic amplitude <= 1.5 deg, "
                "and <= 0.5 deg unless its period is >= 30 s"),
        "alarms": alarms,
        "alarm_window": config.episode_duration - settle_time,
    }
    return StudyTable(tuple(c for c, _ in COLUMNS), tuple(rows), dict(COLUMNS), metadata)
