"""The co-simulation's step compiled with numba: loops over a span of ships, stage by stage.

Why compiled. A step of one ship is a few dozen numpy operations on small arrays (the ship, the
waves, three compass readings, the cost, the observation), so numpy's fixed cost per call (about
half a microsecond) dominates a single environment, and at a thousand ships the passes over memory
do. Here a span of ships is stepped by compiled loops, one stage after the other.

What runs, in this order, over a span of ships (the data path of the co-simulation); "vectorised"
marks the loops of plain arithmetic over contiguous numbers that LLVM runs four ships an instruction
(AVX2; eight with AVX-512), the others run ship after ship in scalar code. The sensing runs in tiles of
:data:`_SENSE_TILE` ships, so that its scratch stays in the second-level cache at any batch:

- the gear and the hull (:func:`_hull_tile`, in tiles of :data:`_TILE` ships; its scratch, 19 rows,
  has a fixed shape, so the compiler knows its rows' offsets):
  plant.gear.rudder_end (the gear's exact end point; scalar), then plant.dynamics.advance of the tile,
  each substep the waves' increment of the tile (plant.seaway.wave_increment over the
  :class:`Seaway`'s arrays, ships last, with the gains of plant.wave_response: vectorised), then each
  ship's substep (plant.dynamics.substep: the exact linear step, the nonlinear predictor and
  corrector: vectorised), plant's own functions compiled from their source. No FMA: numba does not
  let LLVM contract a product and a sum, so every ship's numbers are plant.step's bit for bit. The
  waves' stage streams 1.4 kB a ship-step (M = 16: the gains, float32, 0.9 kB; the phasors and
  rotations 0.5 kB) from the caches or memory, and that, not the arithmetic, bounds the hull from a
  thousand ships on;
- the noise (:func:`_draw_span`, envs.streams.reading_normals): the span's keys and counts gathered
  into rows (scalar: indexed), then one loop over the ships (vectorised): each ship's two blocks of
  its counter-based stream (Philox4x64-10 keyed by its seed, counted by episode and reading, its
  128-bit products from 32-bit halves: AVX2's vpmuludq), the words' doubles by their bits and
  Box-Muller's normals (envs.elementary's log and sin_cos); then the normals into the ships' rows
  of the (N, 6) noise (scalar: strided stores);
- the compass's angles (:func:`_levelling`): the inclinometer's measured and noise-free angles
  (:func:`inclinometer_angles`: compass.sensors.inclinometer_errors; an accelerometer's angles come
  precomputed by compass.sensors; scalar), then the cosines and sines of the heading and of the
  roll and pitch of each reading (compass.elementary.sin_cos_reduced: vectorised, libm's beyond its
  range as compass.elementary.sin_cos), written into the compass chain's scratch;
- the compass's readings (:func:`_components_at`): the magnetometer's normals and the Poisson terms
  gathered into the chain's scratch (scalar: strided and indexed loads), then the horizontal
  components of the measured, the noise-free and the upright reading (compass.readings.
  components_of_levelling: the earth's field in body axes, Poisson's equations, the magnetometer's
  errors, the levelling of the mode; vectorised). That loop reads and writes one array only, the
  scratch of a fixed shape (:data:`_C_ROWS` x :data:`_SENSE_WIDTH`), so LLVM knows every row's offset
  and vectorises it without run-time checks of overlap (the packed multiplications, ``vmulpd``, in
  the sensing's machine code went from 96 to 209); over arrays of their own it gave up, "too
  many memory checks needed" (LLVM's remarks: llvmlite's
  ``set_option("", "-pass-remarks-missed=loop-vectorize")``). Then their three headings
  (compass.heading.heading_of_finite, fdlibm's atan2 in arithmetic and selects: vectorised;
  heading_of, the same formula with libm's fallback, for non-finite components, run only when a
  vectorised look finds one), the same bits as compass.readings.three_headings;
- the rest (:func:`_outputs`): the ships' state, ordered courses, clocks and memory gathered into
  the rows of a scratch (scalar: indexed), then a loop of its own for each quantity (vectorised: a
  loop over more arrays than LLVM checks for overlap stays scalar): the wrapped angles
  (compass.frames.wrap), the measured rate, the step's cost (envs.reward.step_cost: the Hermite
  integral of e^2 and the rudder's), sin and cos of the compass heading from the measured reading's
  horizontal component (compass.elementary.hypot_finite: glibc's hypot in arithmetic and selects),
  the info rows; then the clipped observations and the next step's memory (scalar: strided and
  indexed stores).

Layout. The rows of every matrix of ships' numbers the step streams (the state, the memory, the
waves' phasors, rotations and gains, the infos, the stages' scratch) are envs.layout.row_width(N)
long, an odd number of 64-byte lines: rows a multiple of 4 kB apart (1024 ships) would put the same
ship of every row into one set of the first-level cache, which holds eight lines a set, and a loop
over many rows would evict its own lines ship after ship.

Named structures. The compiled code works on NamedTuples of numbers and arrays: the waves a
:class:`Seaway`, the hull's matrices a :class:`Hull`, the gear a plant.GearTerms, the compass's
parameters and switches a :class:`Sensing` and :class:`Switches`. The ships' state, the per-ship
memory of the last reading and the info are matrices whose rows are plant.ShipState's,
:class:`Memory`'s and :data:`INFO_FIELDS`' fields, indexed by row numbers (``_S_HEADING``, ...):
numba counts references to every array it takes out of a structure or slices into a view, an atomic
operation each (about 6 ns on the machine of docs/results/benchmarks.md), and a NamedTuple of arrays
or a row's view cost a single ship's step 285 of them, 1.75 us of its 2.9
(benchmarks/reference_counts.py counts them with gdb; 116 now). The drivers take everything but the
action and the outputs in one :class:`Work` (a numba structref holding views of the co-simulation's
arrays), because numba unboxes every argument of a compiled call at every call. Nothing here
restates physics: every formula is plant's, compass's or envs.reward's own, inlined;
tests/envs/test_kernel.py checks the step against plant.step and the compass's numpy API bit for bit.

The drivers (:data:`step`, :data:`sense`, ...) cut a batch into spans of ships and run them one after
the other or (the ``_parallel`` builds) on numba's threads; the ships are independent, so both give
the same numbers bit for bit, and a single environment is the batch of one. numba caches the machine
code (envs.compilation), so only the first process compiles.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba import types as numba_types
from numba.experimental import structref
from numpy.typing import NDArray

from compass import compiled
from compass.elementary import SIN_COS_LIMIT, hypot_finite, sin_cos_reduced
from compass.frames import wrap
from compass.heading import CALIBRATED, TILT_COMPENSATED, heading_of, heading_of_finite
from compass.readings import components_of_levelling
from compass.sensors import inclinometer_errors
from plant import ShipBatch, ShipState
from plant.compiled import inlined
from plant.dynamics import advance
from plant.gear import GearTerms, rudder_end

from . import compilation, reward, streams
from .config import NOISE_CHANNELS
from .layout import row_width

# error_model numpy: a float division by zero gives inf or nan (as numpy) instead of a Python check.
_jit = compilation.njit(nogil=True, error_model="numpy")
# The per-ship functions are inlined into the loops (numba's own inlining: a call would copy the
# parameter tuples for every ship).
_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")
_wrap = compiled.jit(wrap, _inline)
_components = compiled.jit(components_of_levelling, _inline)
_heading_of = compiled.jit(heading_of, _inline)
_heading_of_finite = compiled.jit(heading_of_finite, _inline)
_sin_cos = compiled.jit(sin_cos_reduced, _inline)
_hypot_finite = compiled.jit(hypot_finite, _inline)
_inclinometer = compiled.jit(inclinometer_errors, _inline)
_step_cost = _inline(reward.step_cost)
_rudder_end = inlined(rudder_end, _inline)
_advance = inlined(advance, _inline)

N_NOISE = NOISE_CHANNELS  # standard normals per ship and reading


class Sensing(NamedTuple):
    """The compass chain's and the cost's parameters (SI units; the observation bounds as float64).

    The groups of numbers are tuples of floats: numba keeps them in registers (reading the parameters
    from arrays for every ship costs four times the sensing itself). They reach the compiled code
    inside a :class:`Work`, which numba's parallel loops take whole.
    """

    north: float  # the earth's field, T
    east: float
    down: float
    declination: float  # rad, and its cosine and sine
    cos_declination: float
    sin_declination: float
    mag_noise: float  # magnetometer sigma, range, resolution, T
    mag_limit: float
    mag_resolution: float
    mag_matrix: tuple  # 9 entries of the magnetometer's matrix (row-major)
    mag_bias: tuple  # 3 biases, T
    roll_bias: float  # inclinometer, rad
    pitch_bias: float
    roll_noise: float
    pitch_noise: float
    upright: tuple  # cos, sin of the upright inclinometer reading's roll, then of its pitch
    gyro_bias: float  # rad/s
    gyro_noise: float
    calibration: tuple  # 9 entries of the calibration's inverse (I + S)^-1, then P, Q, R (T)
    dt: float  # s
    weight: float  # lambda
    hermite: tuple  # the Hermite integral's coefficients 22 h, 13 h, 2 h dt, 3 h dt with h = dt / 210
    low: tuple  # 6 lower observation bounds
    high: tuple  # 6 upper observation bounds


class Switches(NamedTuple):
    """Which parts of the compass chain a configuration has."""

    mode: int  # compass.heading.MODE_NUMBERS
    poisson: bool  # ship magnetism present
    mag_matrix: bool
    mag_bias: bool
    inclinometer: bool  # an inclinometer (else the true angles)
    incl_noise: bool
    incl_given: bool  # its angles are given (an accelerometer: computed by compass.sensors)
    biased: bool  # its noise-free reading differs from the truth
    compass_rate: bool  # the rate from the compass heading (else the gyro)
    gyro_noise: bool
    rudder_jumps: bool  # the rudder term held over the step (else a ramp)


class Hull(NamedTuple):
    """The batch's ship's substep (plant.ShipBatch): its matrix and nonlinear coefficients."""

    matrix: np.ndarray  # (7, 16): plant.ShipBatch.transition of the ship
    substeps: int
    bech: float  # the characteristic's n2 / T or n2 / (T1 T2) (plant.dynamics.nonlinear_coefficients)
    cubic: float  # n3 / T or n3 / (T1 T2)
    quintic: float  # n5 / T or n5 / (T1 T2)
    quadratic: float  # b_phi, 1/rad


class Seaway(NamedTuple):
    """The ships' waves: phasors now, their rotation per substep and the gains (plant.WaveResponse), the
    ships last (plant.seaway.wave_increment: its loops over the ships run on contiguous numbers)."""

    z_re: np.ndarray  # (M, >= N) cos, sin of the phases at the next step's start (rows: row_width)
    z_im: np.ndarray
    rot_re: np.ndarray  # (M, >= N) cos, sin of omega_e h
    rot_im: np.ndarray
    gain_re: np.ndarray  # (7, M, >= N) float32 (plant.seaway.GAIN_DTYPE)
    gain_im: np.ndarray
    helm: np.ndarray  # (N,) constant yaw forcing, rad


class Memory(NamedTuple):
    """What the next step's cost and rate need, per ship: the names of the rows of the (5, >= N) memory
    matrix that :class:`Work` holds."""

    error: np.ndarray  # true course error, rad
    heading_true: np.ndarray  # psi, rad (continuous)
    rate: np.ndarray  # r, rad/s
    rudder: np.ndarray  # rad
    heading: np.ndarray  # compass heading referenced to true north, rad


INFO_FIELDS = ("time", "true_heading", "ordered_course", "true_error", "compass_heading", "compass_error",
               "deviation", "heeling_error", "roll", "pitch", "rudder", "cost_error", "cost_rudder", "reward")


# The rows of the state (plant.ShipState's fields), of the memory (:class:`Memory`'s) and of the (14, n) info
# matrix (:data:`INFO_FIELDS`) that the step reads and writes (module constants: numba compiles them in).
(_S_HEADING, _S_YAW_RATE, _S_YAW_AUX, _S_RUDDER, _S_ROLL, _S_ROLL_RATE, _S_PITCH, _S_PITCH_RATE) = (
    ShipState._fields.index(name)
    for name in ("heading", "yaw_rate", "yaw_aux", "rudder", "roll", "roll_rate", "pitch", "pitch_rate"))
_MEM_ERROR, _MEM_HEADING_TRUE, _MEM_RATE, _MEM_RUDDER, _MEM_HEADING = range(len(Memory._fields))
(_I_TIME, _I_TRUE_HEADING, _I_ORDERED_COURSE, _I_TRUE_ERROR, _I_COMPASS_HEADING, _I_COMPASS_ERROR,
 _I_DEVIATION, _I_HEELING_ERROR, _I_ROLL, _I_PITCH, _I_RUDDER, _I_COST_ERROR, _I_COST_RUDDER,
 _I_REWARD) = range(len(INFO_FIELDS))


@structref.register
class WorkType(numba_types.StructRef):
    """numba's type of a :class:`Work` (its fields' types, literals widened)."""

    def preprocess_fields(self, fields):
        """The fields' types as numba infers them, literal values widened to their types."""
        return tuple((name, numba_types.unliteral(typ)) for name, typ in fields)


class Work(structref.StructRefProxy):
    """Everything a step of the co-simulation reads and writes but the action and the outputs, named.

    A numba structure (numba.experimental.structref) that the compiled drivers take as ONE argument:
    numba types and unboxes each argument of a compiled call at every call (about half a microsecond
    an array, a NamedTuple field by field), which made four fifths of a call of the step for one ship
    when its thirty arrays and parameter tuples were passed one by one. Its fields
    (:data:`WORK_FIELDS`) are the NamedTuples of this module and plain arrays; the arrays are views of
    the co-simulation's own (no copies), so the co-simulation writes into them (a reset) and the
    step's results are there. Build it with :func:`new_work`.
    """


WORK_FIELDS = ("state", "hull", "gear", "sea", "keys", "episodes", "readings", "noise", "poisson", "given",
               "ref", "time", "sensing", "switches", "memory", "rows")
"""The fields of :class:`Work`: the (11, >= N) state (plant.ShipState's fields as rows), :class:`Hull`, plant
GearTerms, :class:`Seaway`, the streams' keys, episode and reading counts, the readings' normals, the
Poisson terms, an accelerometer's angles, the ordered courses, the clocks, :class:`Sensing`,
:class:`Switches`, the (5, >= N) memory (:class:`Memory`'s fields as rows) and the ships' indices."""

structref.define_proxy(Work, WorkType, list(WORK_FIELDS))


@_inline
def _outputs(lo, hi, rows, c, state, noise, ref, time, stepping, p, f, obs, info, memory):
    """Rate, cost, observation and info of ships rows[lo:hi] from their compass readings (written out).

    Each quantity has a loop of its own over the span, reading and writing few rows, so that LLVM
    vectorises it (a loop over more arrays than it checks for overlap stays scalar); the ships' numbers
    are gathered into a scratch matrix first, and the observation and the memory scattered last (scalar:
    strided and indexed stores). Each ship's numbers are the same operations in the same order as one
    ship's alone: the same bits at any span.

    Parameters
    ----------
    lo, hi : int
        The span: ship rows[j] for lo <= j < hi, its results in obs[j] and column j of the info.
    rows : (n,) int array
        The ships' indices.
    c : (:data:`_C_ROWS`, >= hi - lo) array
        The sensing's scratch (the chain's), ship rows[lo + t] in column t: Xh, Yh of the measured
        reading in rows :data:`_C_XY` and :data:`_C_XY` + 1 (T), the measured, the noise-free and the
        upright heading in rows :data:`_C_HEADING` .. + 2 (rad), :func:`_levelling`'s angles from row
        :data:`_C_ANGLE` (rad); its rows ``_G_PSI`` .. ``_G_COS`` are this function's own.
    state, noise, ref, time : (11, >= N) array, (N, 6) array, (N,) arrays
        The ships' state now (plant.ShipState's fields as rows), the reading's standard normals (the
        rate gyro's in column 5), the ordered courses (rad) and the clocks (s).
    stepping : bool
        After a step (the cost integrated, the compass rate differenced); else a reset (zeros).
    p, f : Sensing, Switches
    obs, info, memory : (n, 6) float32 array, (14, >= n) array, (5, >= N) array
        Where the results go: the clipped observation (envs.cosim: compass course error, rate, rudder,
        sin and cos of the compass heading, measured roll), the info (:data:`INFO_FIELDS` as rows), the
        next step's memory (:class:`Memory`'s fields as rows).
    """
    m = hi - lo  # (2-D indexing below: no views, each of which costs an atomic reference count)
    for t in range(m):  # scalar: the ships' numbers gathered
        i, j = rows[lo + t], lo + t
        c[_G_PSI, t], c[_G_R, t] = state[_S_HEADING, i], state[_S_YAW_RATE, i]
        c[_G_DELTA, t], c[_G_ROLL, t] = state[_S_RUDDER, i], state[_S_ROLL, i]
        c[_G_PITCH, t] = state[_S_PITCH, i]
        c[_G_REF, t], c[_G_TIME, t], c[_G_GYRO, t] = ref[i], time[i], noise[j, 5]
        c[_G_ERROR, t], c[_G_HEADING_TRUE, t] = memory[_MEM_ERROR, i], memory[_MEM_HEADING_TRUE, i]
        c[_G_RATE, t], c[_G_RUDDER, t] = memory[_MEM_RATE, i], memory[_MEM_RUDDER, i]
        c[_G_HEADING, t] = memory[_MEM_HEADING, i]
    decl, dt = p.declination, p.dt
    # Angles (envs.cosim): the compass heading referenced to true north by the declination, the errors.
    for t in range(m):
        info[_I_COMPASS_HEADING, lo + t] = _wrap(c[_C_HEADING, t] + decl)
    for t in range(m):
        info[_I_COMPASS_ERROR, lo + t] = _wrap((c[_C_HEADING, t] + decl) - c[_G_REF, t])
    for t in range(m):
        info[_I_TRUE_ERROR, lo + t] = _wrap(c[_G_PSI, t] - c[_G_REF, t])
    if f.compass_rate:
        if stepping:
            for t in range(m):
                c[_G_OUT_RATE, t] = _wrap((c[_C_HEADING, t] + decl) - c[_G_HEADING, t]) / dt
        else:
            for t in range(m):
                c[_G_OUT_RATE, t] = 0.0
    elif f.gyro_noise:
        bias, sigma = p.gyro_bias, p.gyro_noise
        for t in range(m):
            c[_G_OUT_RATE, t] = c[_G_R, t] + bias + sigma * c[_G_GYRO, t]
    else:
        bias = p.gyro_bias
        for t in range(m):
            c[_G_OUT_RATE, t] = c[_G_R, t] + bias
    # The step's cost: the error continued without a wrap (psi is continuous).
    if stepping:
        weight, hermite, jumps = p.weight, p.hermite, f.rudder_jumps
        for t in range(m):  # (the rudder's half of each call is dead code, dropped)
            e0, e1 = c[_G_ERROR, t], c[_G_ERROR, t] + (c[_G_PSI, t] - c[_G_HEADING_TRUE, t])
            info[_I_COST_ERROR, lo + t] = _step_cost(e0, e1, c[_G_RATE, t], c[_G_R, t], c[_G_RUDDER, t],
                                                     c[_G_DELTA, t], dt, weight, hermite, jumps)[0]
        for t in range(m):
            e0, e1 = c[_G_ERROR, t], c[_G_ERROR, t] + (c[_G_PSI, t] - c[_G_HEADING_TRUE, t])
            info[_I_COST_RUDDER, lo + t] = _step_cost(e0, e1, c[_G_RATE, t], c[_G_R, t], c[_G_RUDDER, t],
                                                      c[_G_DELTA, t], dt, weight, hermite, jumps)[1]
        for t in range(m):
            info[_I_REWARD, lo + t] = -(info[_I_COST_ERROR, lo + t] + info[_I_COST_RUDDER, lo + t])
    else:
        for t in range(m):
            info[_I_COST_ERROR, lo + t], info[_I_COST_RUDDER, lo + t] = 0.0, 0.0
            info[_I_REWARD, lo + t] = -(0.0 + 0.0)
    # sin and cos of the compass heading -atan2(my, mx) + D, from the components.
    for t in range(m):  # vectorised
        c[_G_HORIZONTAL, t] = _hypot_finite(c[_C_XY, t], c[_C_XY + 1, t])
    for t in range(m):
        if not (abs(c[_C_XY, t]) < math.inf and abs(c[_C_XY + 1, t]) < math.inf):
            # (compass.elementary.hypot's fallback)
            c[_G_HORIZONTAL, t] = math.hypot(c[_C_XY, t], c[_C_XY + 1, t])
    cd, sd = p.cos_declination, p.sin_declination
    for t in range(m):
        h = c[_G_HORIZONTAL, t]
        s0, c0 = (-c[_C_XY + 1, t] / h, c[_C_XY, t] / h) if h > 0.0 else (0.0, 1.0)  # atan2(0, 0) = 0
        c[_G_SIN, t] = s0 * cd + c0 * sd
    for t in range(m):
        h = c[_G_HORIZONTAL, t]
        s0, c0 = (-c[_C_XY + 1, t] / h, c[_C_XY, t] / h) if h > 0.0 else (0.0, 1.0)
        c[_G_COS, t] = c0 * cd - s0 * sd
    for t in range(m):
        info[_I_TIME, lo + t] = c[_G_TIME, t]
    for t in range(m):
        info[_I_TRUE_HEADING, lo + t] = _wrap(c[_G_PSI, t])
    for t in range(m):
        info[_I_ORDERED_COURSE, lo + t] = c[_G_REF, t]
    for t in range(m):
        info[_I_DEVIATION, lo + t] = _wrap((c[_G_PSI, t] - decl) - c[_C_HEADING + 2, t])
    for t in range(m):
        info[_I_HEELING_ERROR, lo + t] = _wrap(c[_C_HEADING + 1, t] - c[_C_HEADING + 2, t])
    for t in range(m):
        info[_I_ROLL, lo + t], info[_I_PITCH, lo + t] = c[_G_ROLL, t], c[_G_PITCH, t]
    for t in range(m):
        info[_I_RUDDER, lo + t] = c[_G_DELTA, t]
    low, high = p.low, p.high
    for t in range(m):  # scalar: the observation's strided and the memory's indexed stores
        i, j = rows[lo + t], lo + t
        obs[j, 0] = _clip(info[_I_COMPASS_ERROR, j], low[0], high[0])
        obs[j, 1] = _clip(c[_G_OUT_RATE, t], low[1], high[1])
        obs[j, 2] = _clip(c[_G_DELTA, t], low[2], high[2])
        obs[j, 3] = _clip(c[_G_SIN, t], low[3], high[3])
        obs[j, 4] = _clip(c[_G_COS, t], low[4], high[4])
        obs[j, 5] = _clip(c[_C_ANGLE + _M_ROLL, t], low[5], high[5])
        memory[_MEM_ERROR, i], memory[_MEM_HEADING_TRUE, i] = info[_I_TRUE_ERROR, j], c[_G_PSI, t]
        memory[_MEM_RATE, i], memory[_MEM_RUDDER, i] = c[_G_R, t], c[_G_DELTA, t]
        memory[_MEM_HEADING, i] = info[_I_COMPASS_HEADING, j]


@_inline
def _clip(v, lo, hi):
    """v clipped to [lo, hi] (the observation bounds, float32 numbers held in float64)."""
    return lo if v < lo else (hi if v > hi else v)


@_inline
def inclinometer_angles(roll, pitch, z3, z4, given, p, f):
    """The inclinometer's measured and noise-free roll and pitch of a ship, rad
    (compass.sensors.inclinometer_model; the true angles without one; an accelerometer's as given)."""
    m_roll, m_pitch, l_roll, l_pitch = roll, pitch, roll, pitch
    if f.inclinometer:
        if f.incl_given:
            m_roll, m_pitch, l_roll, l_pitch = given
        else:
            rb, pb, rn, pn = p.roll_bias, p.pitch_bias, p.roll_noise, p.pitch_noise
            l_roll, l_pitch = _inclinometer(roll, pitch, rb, pb, rn, pn, 0.0, 0.0, False)
            m_roll, m_pitch = _inclinometer(roll, pitch, rb, pb, rn, pn, z3, z4, f.incl_noise)
    return m_roll, m_pitch, l_roll, l_pitch


# The angles whose cosines and sines the compass takes, rows of a span's scratch array.
_PSI, _ROLL, _PITCH, _M_ROLL, _M_PITCH, _L_ROLL, _L_PITCH = range(7)


@_inline
def _levelling(lo, hi, rows, state, noise, given, p, f, chain):
    """The angles of ships rows[lo:hi] into rows :data:`_C_ANGLE` + k of the chain's scratch (column t: ship
    rows[lo + t]), their sines and cosines into rows :data:`_C_SIN` + k and :data:`_C_COS` + k.

    Angles k = :data:`_PSI` .. :data:`_L_PITCH`: the heading, roll and pitch and
    :func:`inclinometer_angles`.
    The sines and cosines are compass.elementary.sin_cos's, computed in loops over contiguous
    numbers of arithmetic only, which LLVM vectorises, then libm's for angles beyond its range, as
    compass.elementary.sin_cos does it.
    """
    m = hi - lo
    for t in range(m):  # scalar: an indexed gather, the inclinometer's branches
        j = lo + t
        i = rows[j]
        roll, pitch = state[_S_ROLL, i], state[_S_PITCH, i]
        g = (given[0, i], given[1, i], given[2, i], given[3, i]) if f.incl_given else (0.0, 0.0, 0.0, 0.0)
        a = inclinometer_angles(roll, pitch, noise[j, 3], noise[j, 4], g, p, f)
        q = _C_ANGLE
        chain[q + _PSI, t], chain[q + _ROLL, t], chain[q + _PITCH, t] = state[_S_HEADING, i], roll, pitch
        chain[q + _M_ROLL, t], chain[q + _M_PITCH, t], chain[q + _L_ROLL, t], chain[q + _L_PITCH, t] = a
    for k in range(7):  # (2-D indexing: a row's view costs an atomic reference count, see above)
        for t in range(m):  # vectorised
            chain[_C_SIN + k, t], chain[_C_COS + k, t] = _sin_cos(chain[_C_ANGLE + k, t])
    for k in range(7):
        for t in range(m):
            x = chain[_C_ANGLE + k, t]
            if not abs(x) < SIN_COS_LIMIT:
                chain[_C_SIN + k, t], chain[_C_COS + k, t] = math.sin(x), math.cos(x)


@_inline
def _components_at(t, c, p, f):
    """compass.readings.components_of_levelling of the ship in column t of the chain's scratch ``c`` (its
    angles' cosines and sines, its magnetometer's standard normals and its Poisson terms, gathered):
    Xh, Yh of its measured, noise-free and upright readings."""
    mode = f.mode
    # the magnetometer's noise 0 + sigma z, as Generator.normal
    nx = ny = nz = 0.0
    if p.mag_noise > 0.0:
        s = p.mag_noise
        nx, ny, nz = 0.0 + s * c[_C_NOISE, t], 0.0 + s * c[_C_NOISE + 1, t], 0.0 + s * c[_C_NOISE + 2, t]
    q = _C_POISSON
    pm = (c[q, t], c[q + 1, t], c[q + 2, t], c[q + 3, t], c[q + 4, t], c[q + 5, t], c[q + 6, t], c[q + 7, t],
          c[q + 8, t], c[q + 9, t], c[q + 10, t], c[q + 11, t])
    true = (c[_C_COS + _ROLL, t], c[_C_SIN + _ROLL, t], c[_C_COS + _PITCH, t], c[_C_SIN + _PITCH, t])
    measured = noise_free = true
    levelled = f.inclinometer and (mode == TILT_COMPENSATED or mode == CALIBRATED)
    if levelled:
        measured = (c[_C_COS + _M_ROLL, t], c[_C_SIN + _M_ROLL, t], c[_C_COS + _M_PITCH, t],
                    c[_C_SIN + _M_PITCH, t])
        if f.biased:
            noise_free = (c[_C_COS + _L_ROLL, t], c[_C_SIN + _L_ROLL, t], c[_C_COS + _L_PITCH, t],
                          c[_C_SIN + _L_PITCH, t])
    sensor = (p.mag_matrix, f.mag_matrix, p.mag_bias, f.mag_bias, p.mag_limit, p.mag_resolution)
    return _components(p.north, p.east, p.down, c[_C_COS + _PSI, t], c[_C_SIN + _PSI, t], true, measured,
                       noise_free, nx, ny, nz, pm, f.poisson, sensor, mode, p.calibration,
                       levelled and f.biased, p.upright)


# Ships per tile of the sensing: its scratch (the angles, the compass chain's, the headings, the outputs'
# gathered numbers: 62 rows, 131 kB) stays in the second-level cache whatever the batch, where a scratch
# the batch's width (25 MB at 65,536 ships) streamed each of its loops from main memory.
_SENSE_TILE = 256
# The compass chain's scratch (:func:`_components_at`): a fixed shape, so that the compiler knows its rows'
# offsets. Its loop reads and writes this one array only, and LLVM then vectorises it without checks of
# overlap (on arrays of their own, the chain's inputs and outputs needed more checks than it makes: the
# loop stayed scalar, at 68 to 76 ns a ship-step; one array: about 10 ns, benchmarks/kernel_stages.py).
_SENSE_WIDTH = row_width(_SENSE_TILE)
# its rows: the 7 angles' cosines and sines, the magnetometer's 3 normals, the 12 Poisson terms, and the
# results, Xh and Yh of the measured, the noise-free and the upright reading, then their headings; then the
# 7 angles themselves (:func:`_levelling`) and the rows of :func:`_outputs` (_G_...)
_C_COS, _C_SIN, _C_NOISE, _C_POISSON, _C_XY, _C_HEADING, _C_ANGLE = 0, 7, 14, 17, 29, 35, 38
# _outputs' rows: the per-ship numbers it reads, gathered (the state, the ordered course, the clock, the
# memory of the last reading, the rate gyro's normal), then what it computes on the way (the measured rate,
# the measured reading's horizontal component, sin and cos of the compass heading)
(_G_PSI, _G_R, _G_DELTA, _G_ROLL, _G_PITCH, _G_REF, _G_TIME, _G_ERROR, _G_HEADING_TRUE, _G_RATE, _G_RUDDER,
 _G_HEADING, _G_GYRO, _G_OUT_RATE, _G_HORIZONTAL, _G_SIN, _G_COS) = range(_C_ANGLE + 7, _C_ANGLE + 7 + 17)
_C_ROWS = _G_COS + 1  # 62


@_jit
def _sense_span(lo, hi, work, rows, stepping, obs, info):
    """The sensing of ships rows[lo:hi] (ship rows[j] with its standard normals noise[j]) into obs[j] and
    column j of the (14, n) info matrix, tile after tile of :data:`_SENSE_TILE` ships
    (:func:`_sense_full`)."""
    for a in range(lo, hi, _SENSE_TILE):
        _sense_full(a, min(a + _SENSE_TILE, hi), work, rows, stepping, obs, info)


@_jit
def _sense_full(lo, hi, work, rows, stepping, obs, info):
    """:func:`_sense_tile` of ships rows[lo:hi] (at most :data:`_SENSE_TILE`) in a chain scratch of the
    fixed shape (:data:`_C_ROWS`, :data:`_SENSE_WIDTH`); inlined here, not in the tile loop, for the
    compilation's time (the comment before :func:`_hull_full`)."""
    _sense_tile(lo, hi, work, rows, stepping, obs, info, np.empty((_C_ROWS, _SENSE_WIDTH)))


@_inline
def _sense_tile(lo, hi, work, rows, stepping, obs, info, chain):
    """The sensing of ships rows[lo:hi] (at most :data:`_SENSE_TILE`) stage by stage over the span: their
    angles' cosines and sines (:func:`_levelling`, vectorised), their readings' horizontal components
    (:func:`_components_at`, vectorised, in the ``chain`` scratch), the three headings of each
    (compass.heading.heading_of_finite, vectorised; heading_of for non-finite components), then their
    rates, costs, observations and infos (:func:`_outputs`)."""
    state, noise, poisson, given = work.state, work.noise, work.poisson, work.given
    ref, time, p, f, memory = work.ref, work.time, work.sensing, work.switches, work.memory
    _levelling(lo, hi, rows, state, noise, given, p, f, chain)
    m = hi - lo
    for t in range(m):  # scalar: strided and indexed gathers
        i, j = rows[lo + t], lo + t
        for k in range(3):
            chain[_C_NOISE + k, t] = noise[j, k]
        for k in range(12):
            chain[_C_POISSON + k, t] = poisson[i, k]
    for t in range(m):  # vectorised
        c = _components_at(t, chain, p, f)
        chain[_C_XY, t], chain[_C_XY + 1, t], chain[_C_XY + 2, t] = c[0], c[1], c[2]
        chain[_C_XY + 3, t], chain[_C_XY + 4, t], chain[_C_XY + 5, t] = c[3], c[4], c[5]
    for k in range(3):  # the headings of the measured, noise-free and upright reading's Xh, Yh
        for t in range(m):  # vectorised
            x, y = chain[_C_XY + 2 * k, t], chain[_C_XY + 2 * k + 1, t]
            chain[_C_HEADING + k, t] = _heading_of_finite(x, y)
    # Non-finite components (a saturated or broken magnetometer): heading_of's libm fallback. Looked for
    # first in a loop of its own (vectorised), the fallback's loop run only when one is found: as one loop,
    # LLVM vectorised it by computing the fallback's atan2 for every ship (40 ns a ship-step).
    finite = True
    for k in range(6):
        for t in range(m):
            finite &= abs(chain[_C_XY + k, t]) < math.inf
    if not finite:
        for k in range(3):
            for t in range(m):
                x, y = chain[_C_XY + 2 * k, t], chain[_C_XY + 2 * k + 1, t]
                if not (abs(x) < math.inf and abs(y) < math.inf):
                    chain[_C_HEADING + k, t] = _heading_of(x, y)
    _outputs(lo, hi, rows, chain, state, noise, ref, time, stepping, p, f, obs, info, memory)


# Ships per tile of the hull: its scratch (the states, the waves' increments, the forcing and the rudder,
# 19 rows, 76 kB) stays in the second-level cache, and each row of the gains is read in runs of 2 kB
# (float32), of the phasors and rotations 4 kB, long enough for the hardware's prefetching.
_TILE = 512
_TILE_WIDTH = row_width(_TILE)  # the scratch's row (a constant: the compiler knows the rows' offsets)
_SMALL = 8  # ships: spans below it step in a scratch of their own width (:func:`_hull_span`)


@_inline
def _hull_tile(lo, hi, action, work, scratch):
    """plant.step of ships lo..hi - 1 (hi - lo <= the scratch's columns): plant.gear.rudder_end, then
    plant.dynamics.advance of the tile in its waves; their state advanced in place, and their clocks.
    (The work's arrays are taken out here, once a tile, not passed in: each array passed into an
    inlined function is a reference count more, see the module docstring.)"""
    state, hull, gear, sea, time = work.state, work.hull, work.gear, work.sea, work.time
    x, w, f, d0, d1 = scratch[0:7], scratch[7:14], scratch[14:17], scratch[17], scratch[18]
    limit = gear.limit
    for c in range(hi - lo):
        i = lo + c
        d0[c] = state[_S_RUDDER, i]
        d1[c] = _rudder_end(d0[c], min(max(action[i], -1.0), 1.0) * limit, gear)
        x[0, c], x[1, c], x[2, c] = state[_S_HEADING, i], state[_S_YAW_RATE, i], state[_S_YAW_AUX, i]
        x[3, c], x[4, c] = state[_S_ROLL, i], state[_S_ROLL_RATE, i]
        x[5, c], x[6, c] = state[_S_PITCH, i], state[_S_PITCH_RATE, i]
        f[0, c], f[1, c], f[2, c] = sea.helm[i], 0.0, 0.0
    _advance(lo, hi, x, d0, d1, f, hull.matrix, hull.substeps, hull.bech, hull.cubic, hull.quintic,
             hull.quadratic, gear.jumps, sea.z_re, sea.z_im, sea.rot_re, sea.rot_im, sea.gain_re, sea.gain_im,
             w)
    dt = gear.dt
    for c in range(hi - lo):
        i = lo + c
        state[_S_HEADING, i], state[_S_YAW_RATE, i], state[_S_YAW_AUX, i] = x[0, c], x[1, c], x[2, c]
        state[_S_RUDDER, i], state[_S_ROLL, i], state[_S_ROLL_RATE, i] = d1[c], x[3, c], x[4, c]
        state[_S_PITCH, i], state[_S_PITCH_RATE, i] = x[5, c], x[6, c]
        time[i] += dt


# numba's inlining copies the callee's IR block by block, each block's copy with the whole variable scope,
# and inlined into a function with loops of its own a tile costs several times more than inlined into a
# function that only calls it. So each tile is inlined into a compiled function of that call alone, the
# tile loops call it, and its scratch, allocated there, has a fixed shape (the compiler knows its rows'
# offsets, and the loops over the tile vectorise). benchmarks/compile_time.py, this layout against the
# tiles inlined into the tile loops (the hull's at two places), the two at once, one on each core: the
# hull's span 35 s against 92 s of compilation, every build 142 s against 213. A call costs the
# references of the arrays it passes (benchmarks/reference_counts.py: 116 a single ship's step against
# 104), yet the smaller functions compile to faster code: a single environment's compiled step 1.5 us
# against 1.7 (benchmarks/compiled_step.py, the two versions in turn).
@_jit
def _hull_full(lo, hi, work, action):
    """:func:`_hull_tile` of ships lo..hi - 1 (at most :data:`_TILE`) in a scratch of the tile's fixed
    shape."""
    _hull_tile(lo, hi, action, work, np.empty((19, _TILE_WIDTH)))


@_jit
def _hull_few(lo, hi, work, action):
    """:func:`_hull_tile` of a span of fewer than :data:`_SMALL` ships in a scratch of its width (a single
    environment's ship: the fixed shape's loops cost more than they save there)."""
    _hull_tile(lo, hi, action, work, np.empty((19, hi - lo)))


@_jit
def _hull_span(lo, hi, work, action):
    """The gear and hull of ships lo..hi - 1 (their state advanced in place), and their clocks: tile
    after tile (:func:`_hull_full`), or :func:`_hull_few` for fewer than :data:`_SMALL` ships."""
    if hi - lo < _SMALL:
        _hull_few(lo, hi, work, action)
        return
    for a in range(lo, hi, _TILE):
        _hull_full(a, min(a + _TILE, hi), work, action)


# The next reading's six standard normals of ships rows[lo:hi] into noise[j] (magnetometer x, y, z,
# inclinometer roll, pitch, rate gyro), from each ship's stream (its key, episode and reading count,
# which then advances by one): envs.streams' own compiled loop, (lo, hi, rows, keys, episodes, readings,
# noise).
_draw_span = streams.reading_normals


# The stages over a span [lo, hi) of ships (_hull_span, _draw_span, _sense_span) are compiled functions
# of their own, each with its per-ship functions inlined, and the whole step calls them: the three calls
# cost a single environment 0.1 to 0.3 us a step, where inlining the stages into the step (numba's
# inline="always" copies the callee's IR block by block, each block with the whole variable scope: a
# time that grows with the square of the function's size) made the step's first compilation take twice
# as long (benchmarks/compile_time.py).
@_jit
def _step_span(lo, hi, work, action, obs, info):
    """One whole step of ships lo..hi - 1: gear, hull and waves (the state at t + dt, in place), clock;
    then their noise, compass, cost, observation and info."""
    _hull_span(lo, hi, work, action)
    rows = work.rows  # rows[j] = j
    _draw_span(lo, hi, rows, work.keys, work.episodes, work.readings, work.noise)
    _sense_span(lo, hi, work, rows, work.sensing.dt > 0.0, obs, info)


# The drivers: the batch cut into ``chunks`` spans, run one after the other (compiled serially) or on
# numba's threads (compiled with parallel=True; the ships are independent, so the numbers are the same).
def _draw_chunks(chunks, rows, keys, episodes, readings, noise):
    """:func:`_draw_span` over the ships ``rows`` in ``chunks`` spans."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _draw_span(c * n // chunks, (c + 1) * n // chunks, rows, keys, episodes, readings, noise)


def _sense_chunks(chunks, work, rows, stepping, obs, info):
    """:func:`_sense_span` over the ships ``rows`` in ``chunks`` spans."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _sense_span(c * n // chunks, (c + 1) * n // chunks, work, rows, stepping, obs, info)


def _hull_chunks(chunks, work, action):
    """:func:`_hull_span` over all ships in ``chunks`` spans."""
    n = action.shape[0]
    for c in numba.prange(chunks):
        _hull_span(c * n // chunks, (c + 1) * n // chunks, work, action)


def _step_chunks(chunks, work, action, obs, info):
    """:func:`_step_span` over all ships in ``chunks`` spans."""
    n = action.shape[0]
    for c in numba.prange(chunks):
        _step_span(c * n // chunks, (c + 1) * n // chunks, work, action, obs, info)


draw = _jit(_draw_chunks)
sense = _jit(_sense_chunks)
step_hull = _jit(_hull_chunks)
step = _jit(_step_chunks)
_parallel = compilation.njit(nogil=True, error_model="numpy", parallel=True)
draw_parallel = _parallel(compilation.renamed(_draw_chunks, "_parallel"))
sense_parallel = _parallel(compilation.renamed(_sense_chunks, "_parallel"))
step_hull_parallel = _parallel(compilation.renamed(_hull_chunks, "_parallel"))
step_parallel = _parallel(compilation.renamed(_step_chunks, "_parallel"))


@_jit
def all_finite(values):
    """Whether every number of a 1-D float array is finite (the check of a step's actions before anything
    moves: one pass, without the temporary arrays of numpy's ``isfinite(values).all()``)."""
    bad = False
    for v in values:  # (no early exit: the loop vectorises)
        bad |= not abs(v) < math.inf
    return not bad


@_jit
def _new_work(state, hull, gear, sea, keys, episodes, readings, noise, poisson, given, ref, time, sensing,
              switches, memory, rows):
    """:class:`Work` built in compiled code (its constructor is then cached with the other functions)."""
    return Work(state, hull, gear, sea, keys, episodes, readings, noise, poisson, given, ref, time, sensing,
                switches, memory, rows)


def new_work(state: NDArray[np.float64], hull: Hull, gear: GearTerms, sea: Seaway, keys: NDArray[np.uint64],
             episodes: NDArray[np.uint64], readings: NDArray[np.uint64], noise: NDArray[np.float64],
             poisson: NDArray[np.float64], given: NDArray[np.float64], ref: NDArray[np.float64],
             time: NDArray[np.float64], sensing: Sensing, switches: Switches, memory: NDArray[np.float64]
             ) -> Work:
    """The :class:`Work` of a co-simulation: its arrays (shared, not copied) and parameters, named.

    Parameters
    ----------
    state : (11, >= N) float64 array
        plant.ShipState's fields as rows (rad, rad/s, ...), the ships in the first N columns (the rows may
        be longer: :func:`row_width`); the step advances it in place.
    hull, gear, sea : Hull, plant.gear.GearTerms, Seaway
        The ships' substep, steering gear (SteeringGear.terms) and waves.
    keys : (2, N) uint64 array
        The ships' stream keys (envs.streams).
    episodes, readings : (N,) uint64 arrays
        Their episode and reading counts.
    noise : (N, 6) float64 array
        The readings' standard normals (drawn in the step).
    poisson : (N, 12) float64 array
        Per ship I + S (row-major), then P, Q, R (T).
    given : (4, N or 1) float64 array
        An accelerometer's measured and noise-free roll and pitch, rad.
    ref, time : (N,) float64 arrays
        Ordered courses (rad) and clocks (s).
    sensing, switches : Sensing, Switches
        The compass chain's parameters and parts.
    memory : (5, >= N) float64 array
        :class:`Memory`'s fields as rows (the ships in the first N columns).

    Returns
    -------
    Work
        Holds views of these arrays: what the co-simulation writes into them, the compiled step sees,
        and the reverse.
    """
    rows = np.arange(ref.shape[0])
    return _new_work(state, hull, gear, sea, keys, episodes, readings, noise, poisson, given, ref, time,
                     sensing, switches, memory, rows)


def hull_of(batch: ShipBatch) -> Hull:
    """The :class:`Hull` of the first ship of ``batch`` (plant.ShipBatch: its substep matrix, substeps and
    nonlinear coefficients)."""
    bech, cubic, quintic, quadratic = batch.nonlinear[0]
    matrix = np.array(batch.transition[0])  # a writable copy: numba types read-only arrays apart
    return Hull(matrix, int(batch.substeps[0]), float(bech), float(cubic), float(quintic), float(quadratic))
