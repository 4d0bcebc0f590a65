"""Batched, pure time stepping of ships: steering gear, yaw (Nomoto), roll and pitch, in waves.

One call of :func:`step` advances N ships (leading axis N, each its own parameters) by the
step dt of their :class:`ShipBatch`. It is the one implementation of the ship's motion:
:func:`plant.simulate` and the environments both call it (the environments' compiled step uses
the matrices and gains computed here, and is tested against this function).

State per ship: x = [psi, r, x3, phi, p, theta, q] (heading, rate of turn, third yaw state
of the second-order Nomoto model (0 for first order), roll, roll rate, pitch, pitch rate)
and the rudder angle delta. The model is

    x' = A x + b delta + B_f (f_const + f_waves(t)) + e_r n_yaw(r) + e_p n_roll(p)

(:func:`continuous_model`), with the rudder command delta_c held over the step (zero-order
hold, as an autopilot or an agent gives it), an optional constant forcing f_const (held over
the step: yaw as an equivalent rudder angle, roll and pitch as equivalent static angles), the
waves' sum of sinusoids f_waves(t) (plant.seaway: integrated exactly) and two nonlinear
accelerations: the Norrbin term n_yaw = -(n3 / T) r^3 and the quadratic roll damping
n_roll = -b_phi |p| p (plant.seaway).

Method
------
Steering gear. The gear's own path over the step is computed exactly (gear.py's model):
with no lag the rudder moves at the rate limit towards the limited command and stops on it,
delta(dt) = clip(sat(delta_c), delta - R dt, delta + R dt); with a lag T_g it is the exact
solution of delta' = sat_R((sat(delta_c) - delta) / T_g): a ramp at the rate limit while
|error| > R T_g, then an exponential. So the angle and rate limits hold exactly at every step.

Hull, linear part: exact. The hull sees the rudder path through a first-order hold: delta
rises linearly from delta(0) to delta(dt) over the step (exact while the gear ramps at its
rate limit, which is how it moves in manoeuvres; where the ramp ends or the lag's exponential
runs inside a step the error is O(dt^2) per event). An ideal gear (no rate limit, no lag)
jumps: delta = delta_c over the whole step. The linear system (yaw, roll and pitch together:
roll is driven by r and delta) is discretised *exactly* for these inputs by the matrix
exponential of the augmented system (scipy.linalg.expm, Van Loan's method), precomputed per
distinct ship, and the waves add Re(sum_j G_j z_j(t)) with the exact gains of plant.seaway: a
linear ship's response to rudder and waves does not depend on dt beyond rounding.

Hull, nonlinear part. The Norrbin and quadratic-damping accelerations enter the same exact
linear step as further inputs held linearly over the substep (first-order hold, the
"exponential trapezoidal rule"), their end value from a predictor (the same step with the
start value held) and one corrector: second order in the substep h. Ships with such a term
are advanced in ceil(dt / h_max) equal substeps with h_max = T_phi / 12
(plant.seaway.max_substep), which keeps the nonlinear part's error far below a per cent; the
substep depends only on the ship and dt, so a ship's result does not depend on its batch.

Reproducibility. A ship's result does not depend on the batch it is stepped in, bit for bit:
the products are padded to a multiple of _PAD rows (BLAS computes rows outside its full row
blocks with other code), the wave sums are row by row (np.vecdot), the rest is elementwise.
The tests check this for batches of 1 to 257 ships and for mixed batches.

Outputs also give the accelerations r', p', q' at the end of the step (the right-hand side
of the model there, waves included), which an inclinometer or accelerometer model needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import seaway
from ._checks import finite_array, real_scalar
from .nomoto import NomotoFirstOrder
from .ship import Ship

N_STATES = 7
"""States x = [psi, r, x3, phi, p, theta, q]."""

STATE_FIELDS = (0, 1, 2, 4, 5, 6, 7)
"""Positions of x's states among the ShipState fields (field 3 is the rudder)."""

SUBSTEP_INPUTS = ("heading", "yaw_rate", "yaw_aux", "roll", "roll_rate", "pitch", "pitch_rate",
                  "rudder_start", "rudder_end", "force_yaw", "force_roll", "force_pitch",
                  "yaw_nonlinear_start", "yaw_nonlinear_end", "roll_nonlinear_start", "roll_nonlinear_end")
"""Columns of a substep matrix (ShipBatch.transition): x, the rudder at the substep's start and end
(first-order hold), the constant forcing (yaw, roll, pitch) and the nonlinear accelerations
(Norrbin, quadratic roll damping) at the substep's start and end (first-order hold)."""

FloatArray = NDArray[np.float64]


class ShipState(NamedTuple):
    """State of N ships; each field a float64 array of shape (N,).

    States returned by :func:`step` are views into one buffer that the next step reuses
    (after copying it), which saves gathering the fields; build states by hand or with
    ``_replace`` freely, they take the general path.

    Parameters
    ----------
    heading : (N,) array
        psi, rad, continuous (not wrapped).
    yaw_rate : (N,) array
        r, rad/s.
    yaw_aux : (N,) array
        Third state of the second-order Nomoto model, x3 = r' - K T3/(T1 T2) delta, rad/s^2
        (0 for first-order ships).
    rudder : (N,) array
        Actual rudder angle delta, rad.
    roll : (N,) array
        phi (starboard down +), rad.
    roll_rate : (N,) array
        p, rad/s.
    pitch : (N,) array
        theta (bow up +), rad.
    pitch_rate : (N,) array
        q, rad/s.
    yaw_acceleration : (N,) array
        r', rad/s^2.
    roll_acceleration : (N,) array
        p', rad/s^2.
    pitch_acceleration : (N,) array
        q', rad/s^2.
    """

    heading: FloatArray
    yaw_rate: FloatArray
    yaw_aux: FloatArray
    rudder: FloatArray
    roll: FloatArray
    roll_rate: FloatArray
    pitch: FloatArray
    pitch_rate: FloatArray
    yaw_acceleration: FloatArray
    roll_acceleration: FloatArray
    pitch_acceleration: FloatArray


class Forcing(NamedTuple):
    """External forcing of N ships over one step; each field a float64 array (N,).

    Parameters
    ----------
    yaw : (N,) array
        Equivalent rudder angle of the yaw moment (waves, wind, weather helm), rad.
    roll : (N,) array
        Equivalent static roll angle (wave slope), rad.
    pitch : (N,) array
        Equivalent static pitch angle, rad.
    """

    yaw: FloatArray
    roll: FloatArray
    pitch: FloatArray

    @classmethod
    def zeros(cls, n: int) -> Forcing:
        """No forcing for ``n`` ships."""
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        return cls(np.zeros(n), np.zeros(n), np.zeros(n))

    def __add__(self, other: object) -> Forcing:  # type: ignore[override]
        """Sum of two forcings (e.g. waves plus weather helm), field by field."""
        if not isinstance(other, Forcing):
            return NotImplemented
        return Forcing(self.yaw + other.yaw, self.roll + other.roll, self.pitch + other.pitch)


def continuous_model(ship: Ship) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Linear continuous-time model of one ship: x' = A x + b_delta delta + B_f f.

    The states are x = [psi, r, x3, phi, p, theta, q] (rad, rad/s, rad/s^2, rad, rad/s, rad,
    rad/s; x3 is 0 for a first-order ship). The nonlinear terms are not included: the Norrbin
    cubic term adds -n3 r^3 / T to row 1 and the quadratic roll damping -b_phi abs(p) p to row 4
    (plant.seaway.norrbin_acceleration, plant.seaway.roll_quadratic_acceleration).

    Parameters
    ----------
    ship : Ship
        The ship: its steering model, the heel gains of its rudder and turn, and its roll and
        pitch oscillators (plant.ShipMotions).

    Returns
    -------
    A : (7, 7) array
        The state matrix: each entry in 1/s, 1/s^2 or 1/s^3, the units of the row's derivative per
        unit of the column's state.
    b_delta : (7,) array
        The rudder input: each state's derivative per rad of rudder angle.
    B_f : (7, 3) array
        The forcing input [yaw, roll, pitch] (equivalent rudder angle and static roll and pitch
        angles, rad, as in :class:`Forcing`): each state's derivative per rad of forcing.
    """
    a = np.zeros((N_STATES, N_STATES))
    b = np.zeros(N_STATES)
    bf = np.zeros((N_STATES, 3))
    ay, by = ship.steering.linear_coefficients
    k = ay.shape[0]
    a[:k, :k] = ay
    b[:k] = by[:, 0]
    bf[:3, 0] = b[:3]  # a yaw moment acts as an equivalent rudder angle
    m = ship.motions
    w2 = m.roll_frequency**2
    a[3, 4] = 1.0
    a[4, 3] = -w2
    a[4, 4] = -2.0 * m.roll_damping * m.roll_frequency
    a[4, 1] = -w2 * ship.turn_heel_gain
    b[4] = w2 * ship.rudder_heel_gain
    bf[4, 1] = w2
    v2 = m.pitch_frequency**2
    a[5, 6] = 1.0
    a[6, 5] = -v2
    a[6, 6] = -2.0 * m.pitch_damping * m.pitch_frequency
    bf[6, 2] = v2
    return a, b, bf


_clip = np._core.umath.clip  # the ufunc itself: np.clip's Python wrapper costs 1 us per call
_PAD = 4
"""Row padding of the per-group matrix products. With the number of rows a multiple of the
BLAS kernel's row blocking, every ship's row goes through the same kernel code, so a ship's
result does not depend on how many ships are stepped with it (checked bit for bit by the
tests); OpenBLAS computes rows 1, 2, 3 differently from rows in full blocks."""

_N_IN = len(SUBSTEP_INPUTS)
_RUDDER_START, _RUDDER_END, _FORCE = 7, 8, 9
_YAW_NL_END, _ROLL_NL_END = 13, 15


def _padded(n: int) -> int:
    return -(-n // _PAD) * _PAD


def nonlinear_coefficients(ship: Ship) -> tuple[float, float]:
    """The ship's nonlinear acceleration coefficients (n3 / T in s, b_phi in 1/rad); zeros if linear."""
    st = ship.steering
    cubic = st.n3 / st.T if isinstance(st, NomotoFirstOrder) else 0.0
    return cubic, ship.motions.roll_damping_quadratic


def substep_matrices(ship: Ship, h: float) -> tuple[FloatArray, FloatArray]:
    """The exact substep of length h of the ship's linear part, and its transition matrix.

    Parameters
    ----------
    ship : Ship
    h : float
        Substep, s (> 0).

    Returns
    -------
    transition : (7, 16) array
        x(t + h) as a linear function of the SUBSTEP_INPUTS (x, the rudder at the substep's start
        and end, the constant forcing, the nonlinear accelerations at start and end), in the
        states' units per input unit. An ideal gear's rudder jumps: its start column is zero and
        the end column holds the zero-order hold's.
    phi : (7, 7) array
        exp(A h), for the wave gains (plant.seaway.step_gains).
    """
    a, b, bf = continuous_model(ship)
    n = N_STATES
    # Van Loan: augmented state [x, u, s] for each held input, u' = s (the ramp's slope), s' = 0;
    # the constant forcing f' = 0. Inputs with a ramp: the rudder (b), the Norrbin acceleration (into
    # r', row 1) and the quadratic roll damping (into p', row 4).
    ramps = (b, np.eye(n)[1], np.eye(n)[4])
    size = n + 2 * len(ramps) + 3
    m = np.zeros((size, size))
    m[:n, :n] = a
    for k, col in enumerate(ramps):
        u = n + 2 * k
        m[:n, u] = col
        m[u, u + 1] = 1.0
    m[:n, size - 3:] = bf
    e = scipy.linalg.expm(m * h)
    phi = e[:n, :n]
    rows = np.zeros((n, _N_IN))
    rows[:, :n] = phi
    for k in range(len(ramps)):
        u = n + 2 * k
        start_col = _RUDDER_START if k == 0 else 2 * k + 10
        rows[:, start_col] = e[:n, u] - e[:n, u + 1] / h
        rows[:, start_col + 1] = e[:n, u + 1] / h
    gear = ship.gear
    if math.isinf(gear.rate_limit) and gear.time_constant == 0.0:  # the rudder jumps: zero-order hold
        rows[:, _RUDDER_END] = e[:n, n]
        rows[:, _RUDDER_START] = 0.0
    rows[:, _FORCE:_FORCE + 3] = e[:n, size - 3:]
    return rows, phi


@dataclass(frozen=True, eq=False)
class ShipBatch:
    """N ships with their parameters as arrays (leading axis N) and the step's matrices.

    Build with :meth:`from_ships` or :meth:`from_ship`; the arrays are precomputed for the
    step ``dt`` and must not be modified.

    Parameters
    ----------
    ships : tuple of Ship
        The N ships.
    dt : float
        Step, s.
    transition : (N, 7, 16) array
        Each ship's substep matrix (``plant.dynamics.substep_matrices``, columns SUBSTEP_INPUTS).
    phi : (N, 7, 7) array
        Each ship's exp(A h) for its substep h.
    substeps : (N,) int array
        Substeps per step (1 for a linear ship; plant.seaway.substeps).
    rudder_limit : (N,) array
        rad.
    rate_step : (N,) array
        Rudder rate limit times dt, rad.
    lag_index : (M,) int array
        Ships whose gear has a lag.
    nonlinear_index : (K,) int array
        Ships with a Norrbin term or quadratic roll damping.
    _neg_limit : (N,) array
        Internal: minus ``rudder_limit``, rad (the lower bound of the rudder clip).
    _continuous : tuple of arrays
        Internal: each ship's continuous model (:func:`continuous_model`: A (N, 7, 7), b_delta
        (N, 7), B_f (N, 7, 3)) and its nonlinear coefficients (N, 2): n3 / T in s, b_phi in 1/rad.
    _groups : tuple
        Internal: one group per distinct ship (its transposed substep matrix, its rows in the
        batch, its substeps and nonlinear coefficients), stepped by one matrix product.
    _lag : dict
        Internal: the lagged gears' precomputed constants (1 / T_g in 1/s, the rate limit times
        dt in rad, its inverse in s/rad, the switch error in rad, exp(-dt / T_g)); empty if no
        ship's gear has a lag.
    """

    ships: tuple[Ship, ...]
    dt: float
    transition: FloatArray = field(repr=False)
    phi: FloatArray = field(repr=False)
    substeps: NDArray[np.int64] = field(repr=False)
    rudder_limit: FloatArray = field(repr=False)
    _neg_limit: FloatArray = field(repr=False)
    rate_step: FloatArray = field(repr=False)
    lag_index: NDArray[np.intp] = field(repr=False)
    nonlinear_index: NDArray[np.intp] = field(repr=False)
    _continuous: tuple = field(repr=False)
    _groups: tuple = field(repr=False)
    _lag: dict = field(repr=False)

    @classmethod
    def from_ships(cls, ships: Sequence[Ship], dt: float) -> ShipBatch:
        """Batch of different ships, stepped with ``dt`` (s, > 0).

        Parameters
        ----------
        ships : sequence of Ship
            At least one.
        dt : float
            Step, s (> 0).

        Returns
        -------
        ShipBatch
        """
        dt = real_scalar("dt", dt, positive=True)
        ships = tuple(ships)
        if not ships:
            raise ValueError("ships must contain at least one Ship, got an empty sequence")
        for i, s in enumerate(ships):
            if not isinstance(s, Ship):
                raise TypeError(f"ships[{i}] must be a Ship, got {type(s).__name__}")
        n = len(ships)
        # Equal ships (frozen dataclasses compare by value) share one expm.
        cache: dict[Ship, tuple] = {}
        members: dict[Ship, list[int]] = {}
        for i, s in enumerate(ships):
            if s not in cache:
                cubic, quad = nonlinear_coefficients(s)
                count = seaway.substeps(dt, cubic != 0.0 or quad != 0.0, s.motions.roll_period)
                rows, phi = substep_matrices(s, dt / count)
                cache[s] = (rows, phi, count, continuous_model(s), (cubic, quad))
            members.setdefault(s, []).append(i)
        per_ship = [cache[s] for s in ships]
        transition = np.array([c[0] for c in per_ship])
        phi = np.array([c[1] for c in per_ship])
        counts = np.array([c[2] for c in per_ship], dtype=np.int64)
        a_c = np.array([c[3][0] for c in per_ship])
        b_c = np.array([c[3][1] for c in per_ship])
        bf_c = np.array([c[3][2] for c in per_ship])
        nl = np.array([c[4] for c in per_ship]).reshape(n, 2)
        rudder_limit = np.array([s.gear.rudder_limit for s in ships])
        rate = np.array([s.gear.rate_limit for s in ships])
        lag = np.array([s.gear.time_constant for s in ships])
        lag_index = np.flatnonzero(lag > 0.0)
        lagd = {}
        if lag_index.size:
            tg = lag[lag_index]
            r = rate[lag_index]
            finite = np.isfinite(r)
            lagd = dict(
                all=lag_index.size == n,
                inv_tg=1.0 / tg,
                rate_dt=np.where(finite, r, 0.0) * dt,
                inv_rate=np.where(finite, 1.0 / np.where(finite, r, 1.0), 0.0),
                # error below which the lag, not the rate limit, governs; huge for no rate limit
                switch=np.where(finite, np.where(finite, r, 0.0) * tg, 1e300),
                decay=np.exp(-dt / tg),
            )
            keys = ("switch", "decay", "inv_rate", "rate_dt", "inv_tg")
            lagd["scalar"] = tuple(float(lagd[k][0]) for k in keys)
        nonlinear_index = np.flatnonzero(np.any(nl != 0.0, axis=1))
        # One group per distinct ship: its rows are stepped by one product with the transposed
        # matrix, padded to a multiple of _PAD rows (see step).
        groups = []
        for key, idx in members.items():
            rows, _, count, _, (cubic, quad) = cache[key]
            gt = np.ascontiguousarray(rows.T)
            gt.setflags(write=False)
            ix = np.array(idx, dtype=np.intp)
            ix.setflags(write=False)
            gear = key.gear
            jumps = math.isinf(gear.rate_limit) and gear.time_constant == 0.0
            groups.append(_Group(gt, None if len(members) == 1 else ix, _padded(len(idx)), int(count),
                                 cubic, quad, cubic != 0.0 or quad != 0.0, jumps))
        for arr in (transition, phi, counts, rudder_limit, rate, lag_index, nonlinear_index, a_c, b_c, bf_c,
                    nl):
            arr.setflags(write=False)
        neg = -rudder_limit
        neg.setflags(write=False)
        rate_step = rate * dt
        rate_step.setflags(write=False)
        return cls(ships, dt, transition, phi, counts, rudder_limit, neg, rate_step, lag_index,
                   nonlinear_index, (a_c, b_c, bf_c, nl), tuple(groups), lagd)

    @classmethod
    def from_ship(cls, ship: Ship, n: int, dt: float) -> ShipBatch:
        """Batch of ``n`` copies of one ship, stepped with ``dt`` (s).

        Parameters
        ----------
        ship : Ship
        n : int
            Number of copies (>= 1).
        dt : float
            Step, s (> 0).

        Returns
        -------
        ShipBatch
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        if not isinstance(ship, Ship):
            raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
        return cls.from_ships([ship] * int(n), dt)

    @property
    def n(self) -> int:
        """Number of ships N."""
        return len(self.ships)

    def __len__(self) -> int:
        return len(self.ships)


class _Group(NamedTuple):
    """The ships of one distinct kind in a batch: what :func:`step` needs to advance them together."""

    transposed: FloatArray  # (16, 7) substep matrix, transposed for the row-wise product
    rows: NDArray[np.intp] | None  # their indices in the batch (None: the whole batch)
    padded: int  # rows of the padded product
    substeps: int
    cubic: float  # n3 / T, s
    quadratic: float  # b_phi, 1/rad
    nonlinear: bool
    jumps: bool  # an ideal gear: the rudder is delta(dt) over the whole step


def initial_state(
    batch: ShipBatch, heading: ArrayLike = 0.0, yaw_rate: ArrayLike = 0.0, rudder: ArrayLike = 0.0
) -> ShipState:
    """State of ``batch``'s ships at rest in roll and pitch, on a steady (linear) turn.

    The second-order model's x3 is set for r' = 0 (x3 = -K T3 / (T1 T2) delta).

    Parameters
    ----------
    batch : ShipBatch
        The N ships.
    heading : float or (N,) array
        psi, rad.
    yaw_rate : float or (N,) array
        r, rad/s. Roll starts at its static heel for this rate and rudder.
    rudder : float or (N,) array
        Rudder angle, rad, within each ship's rudder limit.

    Returns
    -------
    ShipState
        Heading psi (rad), yaw rate r (rad/s), x3 (rad/s^2), rudder (rad), the static heel phi
        (rad), zero roll rate, pitch and pitch rate, and the accelerations r', p', q' (rad/s^2)
        of the model at that state with the rudder held and no forcing.
    """
    if not isinstance(batch, ShipBatch):
        raise TypeError(f"batch must be a ShipBatch, got {type(batch).__name__}")
    n = batch.n
    out = []
    for name, value in (("heading", heading), ("yaw_rate", yaw_rate), ("rudder", rudder)):
        arr = finite_array(name, value)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        elif arr.shape != (n,):
            raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
        out.append(arr.copy())
    psi, r, delta = out
    if np.any(np.abs(delta) > batch.rudder_limit):
        raise ValueError(f"rudder must be within each ship's rudder limit {batch.rudder_limit}, got {delta}")
    x3 = np.zeros(n)
    phi = np.zeros(n)
    for i, s in enumerate(batch.ships):
        st = s.steering
        if not isinstance(st, NomotoFirstOrder):
            x3[i] = -st.K * st.T3 / (st.T1 * st.T2) * delta[i]
        phi[i] = s.rudder_heel_gain * delta[i] - s.turn_heel_gain * r[i]
    zero = np.zeros(n)
    state = ShipState(psi, r, x3, delta, phi, zero.copy(), zero.copy(), zero.copy(),
                      zero.copy(), zero.copy(), zero.copy())
    # consistent accelerations: one zero-length evaluation of the right-hand side
    acc = _derivative_end(batch, state)
    return state._replace(yaw_acceleration=acc[:, 0], roll_acceleration=acc[:, 1],
                          pitch_acceleration=acc[:, 2])


def _derivative_end(batch: ShipBatch, state: ShipState) -> FloatArray:
    """r', p', q' (n, 3) of ``state`` with its own rudder held and no forcing."""
    x = np.array([state[k] for k in STATE_FIELDS], dtype=np.float64).T
    return _accelerations(batch, x, np.asarray(state.rudder, dtype=np.float64), np.zeros((batch.n, 3)),
                          None, None, None)


def lagged_rudder_end(rudder: float, target: float, switch: float, decay: float, inv_rate: float,
                      rate_dt: float, inv_tg: float, dt: float) -> float:
    """The rudder angle after dt of a gear with lag T_g and rate limit R, from ``rudder`` towards ``target``.

    Parameters
    ----------
    rudder, target : float
        The rudder angle now and the (angle-limited) command, rad.
    switch : float
        R T_g, rad: the error below which the lag, not the rate limit, governs (1e300 without a
        rate limit).
    decay : float
        exp(-dt / T_g).
    inv_rate, rate_dt, inv_tg : float
        1 / R (s/rad; 0 without a rate limit), R dt (rad), 1 / T_g (1/s).
    dt : float
        Step, s.

    Returns
    -------
    float
        The rudder angle at t + dt, rad: the pure lag e(dt) = e0 exp(-dt / T_g) while |e0| <= R T_g;
        else a ramp at the rate limit until |e| = R T_g at t1 = (|e0| - R T_g) / R, then the lag.
        Written for numbers (the environments' compiled step uses this very function).
    """
    e0 = target - rudder
    ae = abs(e0)
    if ae <= switch:
        e1 = e0 * decay
    else:
        sg = 1.0 if e0 > 0 else -1.0
        t1 = (ae - switch) * inv_rate
        if t1 >= dt:
            e1 = e0 - sg * rate_dt
        else:
            e1 = sg * switch * np.exp((min(max(t1, 0.0), dt) - dt) * inv_tg)
    return target - e1


def _lagged_gear(batch: ShipBatch, rudder: FloatArray, target: FloatArray, d1: FloatArray) -> FloatArray:
    """Rudder at the end of the step for the ships whose gear has a lag (exact path).

    |error| <= R T_g: pure lag, e(dt) = e0 exp(-dt / T_g); otherwise a ramp at the rate limit
    until |error| = R T_g at t1 = (|e0| - R T_g) / R, then the lag: e(dt) = sign(e0) R T_g
    exp(-(dt - t1) / T_g) if t1 < dt. A batch of one ship takes a Python-float path with the
    same IEEE operations (np.exp for the exponential), so it gives the same bits, faster.
    """
    lg = batch._lag
    dt = batch.dt
    if d1.shape[0] == 1:
        return np.array([lagged_rudder_end(float(rudder[0]), float(target[0]), *lg["scalar"], dt)])
    if lg["all"]:
        c, d0 = target, rudder
    else:
        idx = batch.lag_index
        c, d0 = target[idx], rudder[idx]
    e0 = c - d0
    ae = np.abs(e0)
    sw = lg["switch"]
    e1 = e0 * lg["decay"]
    ramp = ae > sw
    if ramp.any():
        sg = np.sign(e0)
        t1 = (ae - sw) * lg["inv_rate"]
        e_ramp = e0 - sg * lg["rate_dt"]
        e_tail = sg * sw * np.exp((_clip(t1, 0.0, dt) - dt) * lg["inv_tg"])
        e1 = np.where(ramp, np.where(t1 >= dt, e_ramp, e_tail), e1)
    if lg["all"]:
        return c - e1
    d1 = d1.copy()
    d1[idx] = c - e1
    return d1




def step(
    batch: ShipBatch,
    state: ShipState,
    rudder_command: ArrayLike,
    forcing: Forcing | None = None,
    *,
    waves: object | None = None,
    time: ArrayLike = 0.0,
    check: bool = True,
) -> ShipState:
    """Advance N ships by one step of ``batch.dt``. Pure: returns new arrays.

    Parameters
    ----------
    batch : ShipBatch
        The ships and their precomputed step matrices.
    state : ShipState
        Current state, fields of shape (N,).
    rudder_command : (N,) array or float
        Commanded rudder angle, rad, held over the step (limited by the gear).
    forcing : Forcing, optional
        A constant forcing held over the step: yaw (equivalent rudder, rad), roll and pitch
        (equivalent static angles, rad). None for none.
    waves : plant.WaveResponse, optional
        The waves of these ships (plant.wave_response(batch, components)), integrated exactly
        over the step; their weather helm is added to the yaw forcing. None for calm water.
    time : float or (N,) array, optional
        Time at the start of the step, s: the waves' phases are omega_e t + eps.
    check : bool, optional
        Validate shapes and finiteness of the inputs (default True). Callers that have
        validated their inputs once (e.g. an environment clipping its actions) may pass
        False.

    Returns
    -------
    ShipState
        The state at t + dt, with the accelerations at t + dt.
    """
    n = len(batch.ships)
    u = rudder_command
    if type(u) is not np.ndarray or u.dtype != np.float64:
        u = np.asarray(u, dtype=np.float64)
    if u.ndim == 0:
        u = np.full(n, float(u))
    if check:
        _check_inputs(batch, state, u, forcing, waves, time)
    # gear: exact end point of its path (limits hold exactly)
    d0 = np.asarray(state.rudder, dtype=np.float64)
    target = _clip(u, batch._neg_limit, batch.rudder_limit)
    d1 = _clip(target, d0 - batch.rate_step, d0 + batch.rate_step)
    if batch.lag_index.size:
        d1 = _lagged_gear(batch, d0, target, d1)
    f_const, z_re, z_im = _forcing_inputs(n, forcing, waves, time)
    x = np.array([state[k] for k in STATE_FIELDS], dtype=np.float64).T  # (n, 7)
    for g in batch._groups:
        idx = g.rows
        xg = x if idx is None else x[idx]
        sl = slice(None) if idx is None else idx
        zr = None if z_re is None else (z_re if idx is None else z_re[idx])
        zi = None if z_im is None else (z_im if idx is None else z_im[idx])
        x_new, zr, zi = _advance_group(g, xg, d0[sl], d1[sl], f_const[sl], waves, sl, zr, zi)
        if idx is None:
            x = x_new
            z_re, z_im = zr, zi
        else:
            x[idx] = x_new
            if z_re is not None:
                z_re[idx], z_im[idx] = zr, zi
    out = np.empty((n, len(ShipState._fields)))
    out[:, STATE_FIELDS] = x
    out[:, 3] = d1
    out[:, 8:] = _accelerations(batch, x, d1, f_const, waves, z_re, z_im)
    return ShipState(*out.T)


def _advance_group(g: _Group, x: FloatArray, d0: FloatArray, d1: FloatArray, f_const: FloatArray,
                   waves: object | None, sl, z_re: FloatArray | None, z_im: FloatArray | None):
    """The substeps of one group of equal ships: exact linear step, waves, nonlinear corrector."""
    k = x.shape[0]
    rows = g.padded
    zin = np.zeros((rows, _N_IN))
    zin[k:] = 0.0
    gt = g.transposed
    if waves is not None:
        g_re, g_im = waves.gain_re[sl], waves.gain_im[sl]
        r_re, r_im = waves.rotation_re[sl], waves.rotation_im[sl]
    for j in range(g.substeps):
        zin[:k, :N_STATES] = x
        if g.substeps == 1:
            zin[:k, _RUDDER_START], zin[:k, _RUDDER_END] = d0, d1
        else:  # the rudder's ramp, cut into the substeps (an ideal gear's rudder is delta(dt) throughout)
            start = d1 if g.jumps else d0
            dd = d1 - start
            zin[:k, _RUDDER_START] = start + dd * (j / g.substeps)
            zin[:k, _RUDDER_END] = d1 if j == g.substeps - 1 else start + dd * ((j + 1) / g.substeps)
        zin[:k, _FORCE:_FORCE + 3] = f_const
        if g.nonlinear:
            n_yaw0 = seaway.norrbin_acceleration(x[:, 1], g.cubic)
            n_roll0 = seaway.roll_quadratic_acceleration(x[:, 4], g.quadratic)
            zin[:k, _YAW_NL_END - 1], zin[:k, _ROLL_NL_END - 1] = n_yaw0, n_roll0
        base = (zin @ gt)[:k]
        if waves is not None:
            base += (np.vecdot(g_re, z_re[:, None, :]) - np.vecdot(g_im, z_im[:, None, :]))
            z_re, z_im = z_re * r_re - z_im * r_im, z_re * r_im + z_im * r_re
        if g.nonlinear:
            # predictor: the accelerations held at their start values; corrector: at the predicted end
            col_y, col_r = gt[_YAW_NL_END], gt[_ROLL_NL_END]
            pred = base + n_yaw0[:, None] * col_y + n_roll0[:, None] * col_r
            n_yaw1 = seaway.norrbin_acceleration(pred[:, 1], g.cubic)
            n_roll1 = seaway.roll_quadratic_acceleration(pred[:, 4], g.quadratic)
            base = base + n_yaw1[:, None] * col_y + n_roll1[:, None] * col_r
        x = base
    return x, z_re, z_im


def accelerations(batch: ShipBatch, state: ShipState, forcing: Forcing | None = None, *,
                  waves: object | None = None, time: ArrayLike = 0.0) -> FloatArray:
    """The accelerations r', p', q' of ``state``: the model's right-hand side with its own rudder.

    Parameters
    ----------
    batch : ShipBatch
        The ships (N of them) whose model's right-hand side is evaluated.
    state : ShipState
        Its accelerations are not used.
    forcing : Forcing, optional
        A constant forcing (as :func:`step` takes it), rad.
    waves : plant.WaveResponse, optional
        The waves, evaluated at ``time`` (their weather helm included).
    time : float or (N,) array, optional
        s.

    Returns
    -------
    (N, 3) array
        r', p', q', rad/s^2.
    """
    x = np.array([state[k] for k in STATE_FIELDS], dtype=np.float64).T
    f_const, z_re, z_im = _forcing_inputs(batch.n, forcing, waves, time)
    return _accelerations(batch, x, np.asarray(state.rudder, dtype=np.float64), f_const, waves, z_re, z_im)


def _forcing_inputs(n: int, forcing: Forcing | None, waves: object | None, time: ArrayLike
                    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """The constant forcing (n, 3), the weather helm of ``waves`` added, and the waves' phasors at
    ``time`` as real and imaginary parts (n, M) (None without waves), new arrays."""
    f_const = np.zeros((n, 3))
    if forcing is not None:
        f_const[:] = np.array(forcing, dtype=np.float64).T
    if waves is None:
        return f_const, None, None
    f_const[:, 0] += waves.weather_helm
    t = np.asarray(time, dtype=np.float64)
    z = seaway.phasor_at(waves.frequency, waves.phase, t[:, None] if t.ndim == 1 else t)
    return f_const, z.real.copy(), z.imag.copy()


def _accelerations(batch: ShipBatch, x: FloatArray, rudder: FloatArray, f_const: FloatArray,
                   waves: object | None, z_re: FloatArray | None, z_im: FloatArray | None) -> FloatArray:
    """r', p', q' (n, 3) at the state x: the model's right-hand side with the forcing at that time."""
    a, b, bf, nl = batch._continuous
    f = f_const
    if waves is not None:
        w = waves.weights
        f = f_const + np.stack([np.vecdot(w[:, 0], z_re), np.vecdot(w[:, 1], z_im),
                                np.vecdot(w[:, 2], z_im)], axis=1)
    d = np.matmul(a, x[:, :, None])[:, :, 0] + b * rudder[:, None] + np.matmul(bf, f[:, :, None])[:, :, 0]
    d[:, 1] += seaway.norrbin_acceleration(x[:, 1], nl[:, 0])
    d[:, 4] += seaway.roll_quadratic_acceleration(x[:, 4], nl[:, 1])
    return d[:, [1, 4, 6]]


def _check_inputs(batch: ShipBatch, state: ShipState, u: FloatArray, forcing: Forcing | None,
                  waves: object | None, time: ArrayLike) -> None:
    n = batch.n
    shape = (n,)
    if not isinstance(state, ShipState):
        raise TypeError(f"state must be a ShipState, got {type(state).__name__}")
    for name, value in zip(ShipState._fields, state, strict=True):
        if getattr(value, "shape", None) != shape or getattr(value, "dtype", None) != np.float64:
            raise ValueError(
                f"state.{name} must be a float64 array of shape ({n},), got {np.shape(value)} {value!r}"
            )
        if not np.isfinite(value).all():
            raise ValueError(f"state.{name} must be finite, got {value}")
    if u.shape != shape:
        raise ValueError(f"rudder_command must be a scalar or have shape ({n},), got shape {u.shape}")
    if not np.isfinite(u).all():
        raise ValueError(f"rudder_command must be finite, got {u}")
    if forcing is not None:
        if not isinstance(forcing, Forcing):
            raise TypeError(f"forcing must be a Forcing or None, got {type(forcing).__name__}")
        for name, value in zip(Forcing._fields, forcing, strict=True):
            if getattr(value, "shape", None) != shape:
                raise ValueError(
                    f"forcing.{name} must be an array of shape ({n},), got shape {np.shape(value)}"
                )
            if not np.isfinite(value).all():
                raise ValueError(f"forcing.{name} must be finite, got {value}")
    if waves is not None:
        from .waves import WaveResponse  # waves.py imports this module

        if not isinstance(waves, WaveResponse):
            raise TypeError(f"waves must be a plant.WaveResponse or None, got {type(waves).__name__}")
        if waves.frequency.shape[0] != n or not np.array_equal(waves.substep, batch.dt / batch.substeps):
            raise ValueError("waves must be the WaveResponse of this batch (plant.wave_response(batch, "
                             f"...)): it holds {waves.frequency.shape[0]} ships with substeps "
                             f"{waves.substep}, the batch {n} with {batch.dt / batch.substeps}")
        t = np.asarray(time, dtype=np.float64) if not isinstance(time, str) else None
        if t is None or t.shape not in ((), shape) or not np.isfinite(t).all():
            raise ValueError(f"time must be a finite number or an array of shape ({n},), got {time!r}")
