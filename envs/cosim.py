"""The batched co-simulation of N ships, each steered by a policy that reads its compass.

One step of the co-simulation, the leading axis the ship:

    rudder command --> gear and ship in the waves (plant.step: the exact linear step, the waves'
                       exact gains of plant.wave_response, the nonlinear corrector)
                   --> attitude (psi, phi, theta), true rate of turn
                   --> compass (compass.readings.compass_readings: inclinometer; field in body axes,
                       Poisson, magnetometer, heading of the mode)
                   --> observation and the step's cost

The step runs compiled (envs/kernel.py: one loop over the ships, in numba's threads for large
batches) with plant's own substep matrices, wave gains and nonlinear accelerations and compass/'s
component formulas; an accelerometer's angles come from compass.sensors.inclinometer_model.
tests/envs/test_kernel.py checks the compiled step against those numpy functions. This module keeps
the per-episode parameters, the state arrays and the ships' random streams, and draws the episodes at the
resets.

Heading reference. The heading the policy steers by is the compass (magnetic) heading plus
the field's known declination D, zeta_c + D, referenced to true north like the ordered
course; the deviation is not corrected. Info quantities per ship (rad):

- deviation = (psi - D) - zeta_c,upright: magnetic minus compass heading of the noise-free
  compass on the level ship at the same heading (east positive; the theory page 'Deviation
  coefficients', docs/theory/deviation.md);
- heeling_error = zeta_c,heeled - zeta_c,upright: what roll and pitch add to the noise-free
  compass heading, so compass heading = psi - deviation + heeling_error + noise (in the terms of
  the theory page 'Heeling error', docs/theory/heeling-error.md, -(dev_heeled - dev), about
  +J phi cos z for roll).

Turns. With a turn (envs.turns.TurnReference) the ordered course of each ship is, each step, the
reference psi_d(t) from its initial heading to its set course (and along the later changes of a course
schedule), evaluated in closed form before the step; the compiled step's error cost, which holds the
ordered course over the step, is then replaced by the same Hermite integral of e = psi - psi_d with
the slopes r - r_d (:meth:`CoSim._moving_cost`). The waves' reference course stays the scenario's set
course.

Waves. The sea's sinusoids are integrated exactly over each step (plant.seaway, plant.wave_response)
with the directional factors and encounter frequencies of the ordered course (the reference
course of the sampled sea: exact while the ship holds its course). The components' phasors
z_j = exp(i theta_j) advance by exact rotations (two products and a sum each per substep),
re-anchored on the exact phase every ANCHOR steps so that rounding cannot accumulate.

Cost of a step from t to t + dt (J = integral of e^2 + lambda delta^2: the theory page 'The PD
autopilot and its optimal tuning', docs/theory/autopilot.md):
e = psi - psi_ref is integrated with the cubic Hermite interpolant through its values and
slopes (e' = r, the true rate of turn) at both ends (exact for a cubic heading); the rudder
term along the rudder path plant.step assumes within the step (a linear ramp from delta(t) to
delta(t + dt); for a gear without rate limit or lag the command held over the step). In the rare
step where the error crosses +-pi (the ship 180 deg off course) e is integrated along its
continuous continuation, which overstates that step's cost by at most 2 pi |d psi| dt.

Random numbers. Each ship (sub-environment) has its own counter-based stream (envs.streams:
Philox4x64-10 keyed by the ship's seed, counted by episode and reading). At its reset it takes the
episode's uniforms, in this order: the scenario (3), the randomisation (8) and its wave components
(2 M: plant.waves_from_uniforms); each reading (the reset's and every step's) takes 6 standard
normals (magnetometer x, y, z, inclinometer roll and pitch, rate gyro), drawn in the compiled step.
A number depends only on the seed, the episode and its place in the episode, so a ship's stream is
the same whether it is stepped alone or in a batch of any size, and a reset of many ships costs
no generator objects.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import replace
from numbers import Integral

import numpy as np
from numpy.typing import NDArray

import plant
from compass.frames import wrap_angle
from compass.heading import MODE_NUMBERS
from compass.readings import upright_level
from compass.sensors import inclinometer_model

from . import kernel, reward, streams, threads
from .config import NOISE_CHANNELS, CourseKeepingConfig, Randomisation
from .episode_sea import EpisodeSeas
from .layout import row_width
from .turns import REFERENCE_INFO_KEYS, CourseReferences

PARALLEL_MIN = threads.PARALLEL_MIN
"""Ships from which a step may run on numba's threads (envs.threads: the choice is timed as it runs)."""

_forked = False
"""Whether this process was forked from another. numba's threads run on GNU OpenMP here, which
terminates a forked child that starts threads if its parent had started them (a process pool of
studies, SB3's SubprocVecEnv): simulations in a forked child step serially."""


def _mark_forked() -> None:
    global _forked
    _forked = True


os.register_at_fork(after_in_child=_mark_forked)

ANCHOR = 1024
"""Steps between exact re-evaluations of the wave phases (per ship)."""

INFO_KEYS = (
    "time", "true_heading", "ordered_course", "true_error", "compass_heading", "compass_error",
    "deviation", "heeling_error", "roll", "pitch", "rudder", "cost_error", "cost_rudder",
)
"""The keys of the info dict, in order (floats: s, rad, or rad^2 s for the costs)."""

OBS_SIZE = 6
"""Observation length: error, rate, rudder, sin, cos, roll."""

EPISODE_UNIFORMS = 11
"""Uniforms an episode takes before its waves' 2 M: the scenario's 3, then the randomisation's 8."""


_INFO_ROWS = len(kernel.INFO_FIELDS)
_REWARD = kernel.INFO_FIELDS.index("reward")
_COST_E = kernel.INFO_FIELDS.index("cost_error")
_COST_D = kernel.INFO_FIELDS.index("cost_rudder")
assert kernel.INFO_FIELDS[:_REWARD] == INFO_KEYS


def _info_dict(v: Sequence[float]) -> dict[str, float]:
    """The info dict of one ship from its values in INFO_KEYS order (a dict display: a single environment
    builds one every step, and this takes half the time of dict(zip(INFO_KEYS, v)))."""
    return {"time": v[0], "true_heading": v[1], "ordered_course": v[2], "true_error": v[3],
            "compass_heading": v[4], "compass_error": v[5], "deviation": v[6], "heeling_error": v[7],
            "roll": v[8], "pitch": v[9], "rudder": v[10], "cost_error": v[11], "cost_rudder": v[12]}


if _info_dict(INFO_KEYS) != dict(zip(INFO_KEYS, INFO_KEYS, strict=True)):  # each key at its place
    raise ImportError("envs.cosim._info_dict must follow INFO_KEYS")


class StepOutput:
    """What a batched step or reset returns, leading axis the ships concerned.

    ``observation`` float32 (n, 6); ``info`` a dict of float64 (n,) arrays (rows of one new
    matrix each call, INFO_KEYS order, then the ``extra`` arrays, REFERENCE_INFO_KEYS of a turn or a
    course schedule: the caller may keep or modify them); ``reward`` (n,), minus the step's cost.
    ``floats``: the info of the first ship as a new dict of Python floats (for one ship).
    """

    __slots__ = ("_info", "extra", "matrix", "observation")

    def __init__(self, observation: NDArray[np.float32], matrix: NDArray[np.float64],
                 extra: dict[str, NDArray[np.float64]] | None = None) -> None:
        self.observation = observation
        self.matrix = matrix
        self.extra = extra
        self._info = None

    @property
    def info(self) -> dict[str, NDArray[np.float64]]:
        """The info arrays, (n,) each."""
        if self._info is None:
            self._info = dict(zip(INFO_KEYS, self.matrix[:_REWARD], strict=True))
            if self.extra is not None:
                self._info.update(self.extra)
        return self._info

    @property
    def floats(self) -> dict[str, float]:
        """The first ship's info as Python floats (a new dict)."""
        m = self.matrix
        out = _info_dict(m[:, 0].tolist())  # (a column view: ravel would copy it)
        if self.extra is not None:
            out.update({k: float(v[0]) for k, v in self.extra.items()})
        return out

    @property
    def reward(self) -> NDArray[np.float64]:
        """-(cost_error + cost_rudder), (n,)."""
        return self.matrix[_REWARD]

    @property
    def cost_error(self) -> NDArray[np.float64]:
        """The step's integral of e_true^2, rad^2 s, (n,)."""
        return self.matrix[_COST_E]

    @property
    def cost_rudder(self) -> NDArray[np.float64]:
        """The step's integral of lambda delta^2, rad^2 s, (n,)."""
        return self.matrix[_COST_D]


class CoSim:
    """N co-simulated ships: their state arrays, per-episode parameters and random streams.

    Both environments drive one of these: the single environment with N = 1, the vector
    environment with N = num_envs. :meth:`reset` starts new episodes for chosen ships,
    :meth:`step` advances all ships by one control period.

    Parameters
    ----------
    config : CourseKeepingConfig
        The validated configuration, shared by the N ships (randomised quantities are drawn per
        ship at its reset).
    n : int
        Number of ships N.
    """

    def __init__(self, config: CourseKeepingConfig, n: int) -> None:
        c = config
        self.config = c
        self.n = n
        self.dt = c.dt
        self.batch = plant.ShipBatch.from_ship(c.ship, n, c.dt)
        b = self.batch
        gear = c.ship.gear
        self.rudder_limit = gear.rudder_limit
        self._gear = b.gear[0]
        self._hull = kernel.hull_of(b)
        # The compiled step covers every ship; an accelerometer's angles come from compass.sensors
        # between the hull and the sensing (_step_split).
        self._accelerometer = c.inclinometer is not None and c.inclinometer.is_accelerometer
        self._use_threads()
        self._randomised_magnetism = c.randomise.randomises_deviation
        self._randomised_sea = c.randomise.randomises_sea
        self._par, self._flag = _parameters(c)
        # Finite observation bounds: error, rate, rudder, sin, cos, roll.
        self.obs_high = np.array(self._par.high, dtype=np.float32)
        self.obs_low = -self.obs_high
        # The state at rest, heading 0 (a ship's initial state does not depend on its heading).
        self._rest = np.array(plant.initial_state(plant.ShipBatch.from_ship(c.ship, 1, c.dt)))[:, 0]
        # plant.ShipState's fields as the rows of a matrix (the compiled step names them), advanced in place
        # by the compiled step; its rows row_width(n) long (_state is the view of the n ships)
        self._width = row_width(n)
        self._state_rows = np.zeros((len(plant.ShipState._fields), self._width))
        self._state_rows[:, :n] = self._rest[:, None]
        self.time = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.ordered_course = np.zeros(n)
        # A course change along a reference (a turn) or set courses changed later (envs.turns): the
        # ordered course each step is the reference's, and the info says the set course and r_d, rdot_d.
        self._references = (CourseReferences(c.turn, c.course_schedule, n)
                            if c.turn is not None or c.course_schedule else None)
        self.info_keys = INFO_KEYS + (REFERENCE_INFO_KEYS if self._references is not None else ())
        m = c.wave_components
        self._episode_seas = EpisodeSeas(self.batch)
        self.response = _calm_response(n, m, c.dt / float(self.batch.substeps[0]))  # until the first reset
        # the phasors at the next step's start, advanced by the compiled step
        self._z_re, self._z_im = np.ones((n, m)), np.zeros((n, m))
        self._lay_out_ships_last()
        # kernel.Memory's fields as rows (_memory: the view of the n ships)
        self._memory_rows = np.zeros((len(kernel.Memory._fields), self._width))
        self._view_rows()
        self._poisson = np.zeros((n, 12))
        if not c.magnetism.is_none:
            mm, pp = c.magnetism.poisson_terms
            self._poisson[:] = np.concatenate((mm, pp))
        self._given = np.zeros((4, n if self._accelerometer else 1))
        # The step's standard normals (kernel.N_NOISE per ship, drawn in the compiled step), and each
        # ship's stream (envs.streams): its key (the seed's low and high words), its episodes since the
        # seed and its readings since the episode's reset; keyed says which ships have a seed yet.
        self._noise = np.zeros((n, NOISE_CHANNELS))
        self._keys = np.zeros((2, n), dtype=np.uint64)
        self._episodes = np.zeros(n, dtype=np.uint64)
        self._readings = np.zeros(n, dtype=np.uint64)
        self._keyed = np.zeros(n, dtype=np.bool_)
        self._uniforms = np.empty((n, EPISODE_UNIFORMS + 2 * m))  # a reset's draws (envs.streams), scratch
        self._uniform, self._k = True, 0
        self._all = np.arange(n)
        # The arrays above are never replaced (only written into): the compiled step's kernel.Work holds
        # views of them.
        self._work = self._new_work()

    def _view_rows(self) -> None:
        """``_state`` and ``_memory``: the n ships' columns of the matrices the compiled step works on."""
        self._state = self._state_rows[:, :self.n]
        self._memory = self._memory_rows[:, :self.n]

    def _use_threads(self) -> None:
        """Set up the choice between the serial and the threaded drivers (the same numbers either way)."""
        n = self.n
        self._choice = threads.ThreadChoice(n)
        if _forked:
            self._choice.leave()
        # the compiled drivers cut the batch into this many spans (the serial build runs them in turn)
        self._chunks = self._choice.threads if self._choice.possible else 1

    def _lay_out_ships_last(self) -> None:
        """Hold the phasors, rotations and gains in memory with the ships on the last axis (kernel.Seaway's
        layout, rows row_width(N) long), the (N, ...) arrays of plant.WaveResponse and of the
        phasors being views of them: whoever writes a ship's waves (a reset, envs.episode_sea) writes the
        compiled step's numbers."""
        r = self.response
        (z_re, self._z_re), (z_im, self._z_im) = _ships_last(self._z_re), _ships_last(self._z_im)
        (rot_re, rotation_re), (rot_im, rotation_im) = _ships_last(r.rotation_re), _ships_last(r.rotation_im)
        (g_re, gain_re), (g_im, gain_im) = _ships_last(r.gain_re), _ships_last(r.gain_im)
        self.response = replace(r, gain_re=gain_re, gain_im=gain_im, rotation_re=rotation_re,
                                rotation_im=rotation_im)
        self._sea_rows = (z_re, z_im, rot_re, rot_im, g_re, g_im)  # kernel.Seaway's arrays

    def _new_work(self) -> kernel.Work:
        """The compiled step's kernel.Work: views of this simulation's arrays and its parameters."""
        sea = kernel.Seaway(*self._sea_rows, self.response.weather_helm)
        return kernel.new_work(self._state_rows, self._hull, self._gear, sea, self._keys, self._episodes,
                               self._readings, self._noise, self._poisson, self._given, self.ordered_course,
                               self.time, self._par, self._flag, self._memory_rows)

    # Pickling and copying (gymnasium users deep-copy environments): the arrays are copied, the compiled
    # step's view of them is made anew, and the copy times its own choice of threads (the original's
    # timings belong to its process).
    # (A pickle or a copy holds a view apart from its matrix: the views are made anew from the matrices.)
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for name in ("_work", "_state", "_memory", "_sea_rows"):
            del state[name]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._view_rows()
        self._lay_out_ships_last()  # (a pickle holds the arrays in the views' order)
        self._work = self._new_work()
        self._use_threads()

    @property
    def ship(self) -> plant.ShipState:
        """The ships' state now, accelerations included (new arrays)."""
        s = plant.ShipState(*self._state.copy())
        acc = plant.accelerations(self.batch, s, waves=self.response, time=self.time)
        return s._replace(yaw_acceleration=acc[:, 0], roll_acceleration=acc[:, 1],
                          pitch_acceleration=acc[:, 2])

    # -- random numbers --------------------------------------------------------------------------------
    def _seed(self, rows: NDArray[np.int64], seeds: int | Sequence[int | None] | None) -> None:
        """Key the streams of ships ``rows`` for the episodes they start (envs.streams).

        A ship given a seed s is keyed by s and starts its episode 0; a ship given None starts its
        next episode, or, never seeded, is keyed by fresh entropy (the ships seeded together so by
        consecutive values). ``seeds``: None (None for all), an int s (ship i gets s + i) or a
        sequence indexed by ship of ints or None. Nothing changes if a seed is refused.
        """
        if seeds is None:
            given = np.zeros(len(rows), dtype=np.bool_)
        elif isinstance(seeds, Integral) and not isinstance(seeds, bool):
            first = streams.check_seed("seed", seeds)
            given = np.ones(len(rows), dtype=np.bool_)
            keys = streams.consecutive_keys(first, rows)
        else:
            if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence) or len(seeds) != self.n:
                raise TypeError(f"seeds must be None, an int or a sequence of {self.n} ints or None, "
                                f"got {type(seeds).__name__}")
            chosen = [seeds[i] for i in rows]
            given = np.array([v is not None for v in chosen], dtype=np.bool_)
            keys = np.zeros((2, len(rows)), dtype=np.uint64)
            for j in np.flatnonzero(given):
                keys[:, j] = streams.consecutive_keys(streams.check_seed(f"seeds[{rows[j]}]", chosen[j]),
                                                      np.zeros(1, dtype=np.int64))[:, 0]
        if given.any():
            self._keys[:, rows[given]] = keys[:, given]
        started = rows[given]
        continuing = rows[~given & self._keyed[rows]]
        fresh = rows[~given & ~self._keyed[rows]]
        if fresh.size:
            self._keys[:, fresh] = streams.consecutive_keys(streams.fresh_seed(), np.arange(fresh.size))
        self._episodes[continuing] += np.uint64(1)
        self._episodes[started] = 0
        self._episodes[fresh] = 0
        self._keyed[rows] = True
        self._readings[rows] = 0

    def _to_arrays(self) -> None:
        """Leave the uniform bookkeeping: per-ship step counts from here on."""
        if self._uniform:
            self.steps[:] = self._k
            self._uniform = False

    # -- episodes --------------------------------------------------------------------------------------
    def reset(self, rows: NDArray[np.intp], seeds: int | Sequence[int | None] | None = None) -> StepOutput:
        """Start a new episode for the ships ``rows`` (sorted indices).

        ``seeds``: None (each ship starts its stream's next episode; a ship never seeded is seeded
        from fresh entropy), an int s (ship i is seeded s + i) or a sequence indexed by ship of ints
        (0 <= s < 2**128) or None. Returns the first observations, zero costs and the infos of the
        reset ships (leading axis len(rows)).
        """
        if self._choice.possible and _forked:
            self._use_threads()
        c = self.config
        sc, rand = c.scenario, c.randomise
        rows = np.asarray(rows, dtype=np.int64)
        k = len(rows)
        self._seed(rows, seeds)
        if k != self.n:
            self._to_arrays()
        u = self._uniforms[:k]  # (a scratch buffer: a fresh one of a large batch costs its page faults)
        threads.run(streams.episode_uniforms_parallel, streams.episode_uniforms_chunks, self._choice,
                    self._chunks, self._keys, self._episodes, rows, u, timing=False)
        heading0 = sc.initial_heading[0] + (sc.initial_heading[1] - sc.initial_heading[0]) * u[:, 0]
        ch = sc.course_change[0] + (sc.course_change[1] - sc.course_change[0]) * u[:, 1]
        change = np.where(u[:, 2] < 0.5, -ch, ch) if sc.either_side else ch
        v = u[:, 3:EPISODE_UNIFORMS]  # the randomisation's: 5 deviation coefficients, then 3 of the sea
        seas = ([replace(c.sea_state, **_drawn_sea(rand, v[j, 5:])) for j in range(k)] if self._randomised_sea
                else c.sea_state)
        if self._randomised_magnetism:
            for j, i in enumerate(rows):
                mm, pp = c.magnetism_for(rand.deviation * (2.0 * v[j, :5] - 1.0)).poisson_terms
                self._poisson[i] = (*mm, *pp)
        heading0 = wrap_angle(heading0)
        course = wrap_angle(heading0 + change)
        # the waves (plant.waves_from_uniforms, then plant.wave_response, compiled) and their phasors at t = 0
        self._episode_seas.draw(rows, seas, course, u[:, EPISODE_UNIFORMS:], self.response, self._z_re,
                                self._z_im, self._choice, self._chunks)
        self._state[:, rows] = self._rest[:, None]
        self._state[0, rows] = heading0
        self.time[rows] = 0.0
        if k == self.n:
            self._uniform, self._k = True, 0
        self.steps[rows] = 0
        if self._references is None:
            self.ordered_course[rows] = course
        else:  # (course is the scenario's set course, the waves' reference course)
            self.ordered_course[rows] = self._references.reset(rows, heading0, change)
        return self._sense(rows, stepping=False)

    def _anchor_phases(self, rows: NDArray[np.intp]) -> None:
        """The phasors of ships ``rows`` at their present time, evaluated exactly."""
        r = self.response
        theta = r.frequency[rows] * self.time[rows][:, None] + r.phase[rows]
        self._z_re[rows] = np.cos(theta)
        self._z_im[rows] = np.sin(theta)

    # -- stepping --------------------------------------------------------------------------------------
    def step(self, action: NDArray[np.float64]) -> StepOutput:
        """Advance every ship by dt with rudder commands ``action`` (fractions of the limit, float64 (N,))."""
        if self._choice.possible and _forked:
            self._use_threads()
        moving = self._references is not None and self._references.turn is not None
        if moving:  # the references at the step's end, and what the step's cost needs from its start
            before = (self._memory[:3].copy(), self._references.heading.copy(), self._references.rate.copy())
        if self._references is not None:
            self.ordered_course[:] = self._references.advance(self.time + self.dt)
        if self._accelerometer:
            out = self._step_split(action)
        else:
            obs = np.empty((self.n, OBS_SIZE), dtype=np.float32)
            matrix = np.empty((_INFO_ROWS, self._width))
            if self._choice.possible:
                threads.run(kernel.step_parallel, kernel.step, self._choice, self._chunks, self._work, action,
                            obs, matrix)
            else:  # a small batch (a single environment): serial, nothing to time
                kernel.step(1, self._work, action, obs, matrix)
            out = StepOutput(obs, matrix if self._width == self.n else matrix[:, :self.n])
        if moving:
            self._moving_cost(out, *before)
        if self._references is not None:
            out.extra = self._references.info(None)
        if self._uniform:
            self._k += 1
            if self._k % ANCHOR == 0:
                self._anchor_phases(self._all)
        else:
            self.steps += 1
            anchor = self.steps % ANCHOR == 0
            if anchor.any():
                self._anchor_phases(np.flatnonzero(anchor))
        return out

    def _moving_cost(self, out: StepOutput, memory: NDArray[np.float64], heading: NDArray[np.float64],
                     rate: NDArray[np.float64]) -> None:
        """The step's error cost against a moving reference, in place of the compiled step's.

        The compiled step integrates e = psi - psi_ref with psi_ref held over the step (e' = r); along a
        turn e' = r - r_d and e grows by the change of psi less that of psi_d. The same Hermite integral
        (envs.reward.step_cost) with those ends and slopes; ``memory`` holds the error, heading and rate
        at the step's start, ``heading`` and ``rate`` the reference's there.
        """
        ref = self._references
        e0 = memory[0]
        e1 = e0 + (self._state[0] - memory[1]) - (ref.heading - heading)
        m = out.matrix
        c = self.config
        m[_COST_E], _ = reward.step_cost(e0, e1, memory[2] - rate, self._state[1] - ref.rate, 0.0, 0.0, c.dt,
                                         c.weight, self._par.hermite, True)
        m[_REWARD] = -(m[_COST_E] + m[_COST_D])

    def _step_split(self, action: NDArray[np.float64]) -> StepOutput:
        """A step whose sensing needs the accelerations (an accelerometer): the compiled gear, hull and
        clock, then compass.sensors for the inclinometer, then the compiled sensing."""
        threads.run(kernel.step_hull_parallel, kernel.step_hull, self._choice, self._chunks, self._work,
                    action)
        return self._sense(None, stepping=True)

    @property
    def common_steps(self) -> int | None:
        """Steps since the reset when all ships were reset together (always so for N = 1), else None."""
        return self._k if self._uniform else None

    def truncated(self, max_steps: int) -> NDArray[np.bool_]:
        """Which ships have run ``max_steps`` steps since their reset, shape (N,)."""
        if self._uniform:  # (np.ones and np.zeros: half the time of np.full)
            return (np.ones if self._k >= max_steps else np.zeros)(self.n, dtype=np.bool_)
        return self.steps >= max_steps

    def _sense(self, rows: NDArray[np.int64] | None, stepping: bool) -> StepOutput:
        """Noise, sensors, observation, cost and info of all ships (``rows`` None) or of ships ``rows``."""
        if rows is None:
            rows = self._all
        k = len(rows)
        threads.run(kernel.draw_parallel, kernel.draw, self._choice, self._chunks, rows, self._keys,
                    self._episodes, self._readings, self._noise, timing=False)
        if self._accelerometer:
            self._inclinometer_angles(rows)
        obs = np.empty((k, OBS_SIZE), dtype=np.float32)
        matrix = np.empty((_INFO_ROWS, row_width(k)))  # (row_width: the rows' cache sets)
        threads.run(kernel.sense_parallel, kernel.sense, self._choice, self._chunks, self._work, rows,
                    stepping, obs, matrix, timing=False)
        if not stepping and self._references is not None:  # (a step adds them in step)
            return StepOutput(obs, matrix[:, :k], self._references.info(rows))
        return StepOutput(obs, matrix[:, :k])

    def _inclinometer_angles(self, rows: NDArray[np.int64]) -> None:
        """An accelerometer's measured and noise-free roll and pitch of the ships ``rows`` into
        ``self._given`` (by compass.sensors.inclinometer_model: the reading depends on the ship's
        accelerations, which the compiled step does not keep), with the drawn noise."""
        sensor = self.config.inclinometer
        whole = self.ship
        s = plant.ShipState(*(f[rows] for f in whole))
        motion = {"speed": self.config.ship.speed, "yaw_rate": s.yaw_rate,
                  "yaw_acceleration": s.yaw_acceleration, "roll_acceleration": s.roll_acceleration,
                  "pitch_acceleration": s.pitch_acceleration}
        z = self._noise[:len(rows)]
        w = (z[:, 3], z[:, 4]) if sensor.is_random else None
        g = self._given
        g[0, rows], g[1, rows] = inclinometer_model(sensor, s.roll, s.pitch, w, motion)
        g[2, rows], g[3, rows] = inclinometer_model(sensor, s.roll, s.pitch, None, motion)


def _ships_last(a: NDArray[np.floating]) -> tuple[NDArray[np.floating], NDArray[np.floating]]:
    """A copy of ``a`` (N, ...) whose memory holds the ships on the last axis: the C-contiguous array
    (..., row_width(N)) of ``a``'s type (its columns from N on zero), and the view of its N ships in
    ``a``'s shape."""
    n = a.shape[0]
    rows = np.zeros((*a.shape[1:], row_width(n)), dtype=a.dtype)
    rows[..., :n] = np.moveaxis(a, 0, -1)
    return rows, np.moveaxis(rows[..., :n], -1, 0)


def _calm_response(n: int, m: int, substep: float) -> plant.WaveResponse:
    """The wave response of a calm sea for n ships of m components (zero weights and gains)."""
    zeros = np.zeros((n, m))
    # (the type plant.wave_response gives them)
    gains = np.zeros((2, n, plant.seaway.N_STATES, m), dtype=plant.seaway.GAIN_DTYPE)
    return plant.WaveResponse(zeros, zeros.copy(), np.zeros((n, 3, m)), np.zeros(n), np.full(n, substep),
                              gains[0], gains[1], np.ones((n, m)), zeros.copy())


def _parameters(c: CourseKeepingConfig) -> tuple[kernel.Sensing, kernel.Switches]:
    """The compiled step's parameters and switches of a configuration."""
    f = c.field
    d = f.declination
    mag = c.magnetometer
    incl = c.inclinometer
    roll_bias = pitch_bias = roll_noise = pitch_noise = 0.0
    upright = (1.0, 0.0, 1.0, 0.0)
    if incl is not None:
        roll_bias, pitch_bias, roll_noise, pitch_noise = (incl.roll_bias, incl.pitch_bias, incl.roll_noise,
                                                          incl.pitch_noise)
        upright = upright_level(incl)
    calibration = np.zeros(12)
    if c.heading_mode == "calibrated":
        inverse = c.calibration.inverse_terms
        calibration[:] = (*inverse[0], *inverse[1])
    gear = c.ship.gear
    rate_bound = math.pi / c.dt  # the largest rate a wrapped heading difference shows
    # Clipped in float64 to the float32 bounds, then rounded: the same as rounding, then clipping
    # (rounding is monotonic and the bounds are float32 numbers).
    high = np.array([math.pi, rate_bound, gear.rudder_limit, 1.0, 1.0, 0.5 * math.pi],
                    dtype=np.float32).astype(np.float64)
    par = kernel.Sensing(
        north=float(f.north), east=float(f.east), down=float(f.vertical),
        declination=float(d), cos_declination=math.cos(d), sin_declination=math.sin(d),
        mag_noise=float(mag.noise), mag_limit=float(mag.limit), mag_resolution=float(mag.resolution),
        mag_matrix=_floats(np.zeros(9) if mag.matrix_terms is None else mag.matrix_terms),
        mag_bias=_floats(np.zeros(3) if mag.bias_terms is None else mag.bias_terms),
        roll_bias=float(roll_bias), pitch_bias=float(pitch_bias), roll_noise=float(roll_noise),
        pitch_noise=float(pitch_noise), upright=_floats(upright),
        gyro_bias=float(c.gyro.bias), gyro_noise=float(c.gyro.noise), calibration=_floats(calibration),
        dt=float(c.dt), weight=float(c.weight),
        hermite=_floats(reward.hermite_coefficients(c.dt)),
        low=_floats(-high), high=_floats(high),
    )
    flag = kernel.Switches(
        mode=MODE_NUMBERS[c.heading_mode],
        poisson=bool(not c.magnetism.is_none or c.randomise.randomises_deviation),
        mag_matrix=mag.matrix_terms is not None, mag_bias=mag.bias_terms is not None,
        inclinometer=incl is not None,
        incl_noise=bool(incl is not None and incl.is_random),
        incl_given=bool(incl is not None and incl.is_accelerometer),
        biased=bool(incl is not None and (incl.is_accelerometer or incl.roll_bias or incl.pitch_bias)),
        compass_rate=c.rate_source == "compass",
        gyro_noise=c.gyro.noise != 0.0,
        # plant.step holds the command over the step for a gear that jumps, else ramps linearly.
        rudder_jumps=gear.rudder_jumps,
    )
    return par, flag


def _floats(values) -> tuple[float, ...]:
    """``values`` flattened into a tuple of Python floats (the compiled step keeps those in registers)."""
    return tuple(np.asarray(values, dtype=np.float64).ravel().tolist())




def _drawn_sea(rand: Randomisation, v: NDArray[np.float64]) -> dict[str, float]:
    """The sea-state fields that the randomisation draws from the three uniforms ``v``."""
    out = {}
    names = (("significant_wave_height", "significant_height"), ("peak_period", "peak_period"),
             ("wave_direction", "direction"))
    for (name, key), u in zip(names, v, strict=True):
        bounds = getattr(rand, name)
        if bounds is not None:
            out[key] = float(bounds[0] + (bounds[1] - bounds[0]) * u)
    return out
