"""Batched, pure time stepping of ships: steering gear, yaw (Nomoto), roll and pitch, in waves.

One call of :func:`step` advances N ships (leading axis N, each its own parameters) by the step dt
of their :class:`ShipBatch`. State per ship: x = [psi, r, x3, phi, p, theta, q] (heading, rate of
turn, third yaw state of the second-order Nomoto model (0 for first order), roll, roll rate, pitch,
pitch rate) and the rudder angle delta (plant.state). The model is

    x' = A x + b delta + B_f (f_const + f_waves(t)) + e_r n_yaw(r) + e_p n_roll(p)

(:func:`continuous_model`; Nomoto, Norrbin: Fossen, Handbook of Marine Craft Hydrodynamics and
Motion Control (2011), ch. 7), with the rudder command held over the step, a constant forcing
f_const, the waves' sum of sinusoids (plant.seaway, integrated exactly), the nonlinear part of the
steering characteristic n_yaw = -(n2 abs(r) r + n3 r^3 + n5 r^5) / T (into r'; a second-order model's into its
third state, over T1 T2: plant.nomoto) and the quadratic roll damping n_roll = -b_phi abs(p) p.

Method. The gear's end point is exact (plant.gear.rudder_end). The hull sees the rudder through a
first-order hold (a linear ramp from delta(t) to delta(t + dt): exact while the gear ramps at its
rate limit; an ideal gear's rudder jumps, a zero-order hold). The linear part is discretised
exactly for these inputs by the matrix exponential of the augmented system (Van Loan, IEEE Trans.
Automatic Control 23 (1978) 395-404), :func:`substep_matrices`. The nonlinear accelerations enter
as further inputs held linearly over the substep (the exponential trapezoidal rule), their end
value from a predictor and one corrector (:func:`substep`): second order in the substep, which is
dt / ceil(dt / (T_phi / 12)) for a ship with a nonlinear term (plant.seaway.substeps).

:func:`substep` and :func:`advance` are plain Python on floats and arrays; :func:`step` runs them in a loop
over the ships compiled by numba on first use (plant.compiled), and so do the environments.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from . import compiled, seaway
from ._checks import finite_array, real_scalar
from .gear import GearTerms, rudder_end
from .nomoto import NomotoFirstOrder
from .seaway import WaveResponse, norrbin_acceleration, roll_quadratic_acceleration, wave_increment
from .ship import Ship
from .state import Forcing, ShipState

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


def continuous_model(ship: Ship) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Linear continuous-time model of one ship: x' = A x + b_delta delta + B_f f.

    The states are x = [psi, r, x3, phi, p, theta, q] (rad, rad/s, rad/s^2, rad, rad/s, rad,
    rad/s; x3 is 0 for a first-order ship). The nonlinear terms are not included: the steering
    characteristic adds -(n2 abs(r) r + n3 r^3 + n5 r^5) / T to row 1 (a second-order model: over T1 T2 to row
    2, :func:`plant.dynamics.yaw_nonlinear_row`) and the quadratic roll damping -b_phi abs(p) p to row 4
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


_N_IN = len(SUBSTEP_INPUTS)
_RUDDER_START, _RUDDER_END, _FORCE = 7, 8, 9
_YAW_NL_END, _ROLL_NL_END = 13, 15


def nonlinear_coefficients(ship: Ship) -> tuple[float, float, float, float]:
    """The ship's nonlinear acceleration coefficients; zeros if linear.

    Returns
    -------
    bech, cubic, quintic : float
        n2 / T, n3 / T and n5 / T of a first-order model, the same over T1 T2 of a second-order
        one: plant.seaway.norrbin_acceleration's coefficients for the row
        :func:`plant.dynamics.yaw_nonlinear_row`.
    quadratic : float
        b_phi, 1/rad.
    """
    st = ship.steering
    scale = st.T if isinstance(st, NomotoFirstOrder) else st.T1 * st.T2
    return st.n2 / scale, st.n3 / scale, st.n5 / scale, ship.motions.roll_damping_quadratic


def yaw_nonlinear_row(ship: Ship) -> int:
    """The state the characteristic's nonlinear term drives: 1 (r) for first order, 2 (x3) for second."""
    return 1 if isinstance(ship.steering, NomotoFirstOrder) else 2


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
    # the constant forcing f' = 0. Inputs with a ramp: the rudder (b), the characteristic's nonlinear
    # term (into r', row 1, or the second order's x3', row 2) and the quadratic roll damping (p', row 4).
    ramps = (b, np.eye(n)[yaw_nonlinear_row(ship)], np.eye(n)[4])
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
    if ship.gear.rudder_jumps:  # zero-order hold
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
    continuous : tuple of 3 arrays
        Each ship's continuous model (:func:`continuous_model`): A (N, 7, 7), b_delta (N, 7),
        B_f (N, 7, 3).
    nonlinear : (N, 4) array
        Each ship's ``plant.dynamics.nonlinear_coefficients``: the characteristic's abs(r) r, cubic and
        quintic coefficients and b_phi in 1/rad.
    gear : tuple of N plant.gear.GearTerms
        Each ship's gear constants for the step (SteeringGear.terms(dt)).
    rudder_jumps : (N,) bool array
        SteeringGear.rudder_jumps of each ship: its rudder is held at its end value over the step.
    _gear_table : (N, 9) array
        Internal: ``gear`` as numbers (the compiled loop's input; flags as 0.0 and 1.0).
    yaw_nonlinear_row : (N,) int array
        Each ship's :func:`plant.dynamics.yaw_nonlinear_row`.
    """

    ships: tuple[Ship, ...]
    dt: float
    transition: FloatArray = field(repr=False)
    phi: FloatArray = field(repr=False)
    substeps: NDArray[np.int64] = field(repr=False)
    rudder_limit: FloatArray = field(repr=False)
    rate_step: FloatArray = field(repr=False)
    lag_index: NDArray[np.intp] = field(repr=False)
    nonlinear_index: NDArray[np.intp] = field(repr=False)
    continuous: tuple[FloatArray, FloatArray, FloatArray] = field(repr=False)
    nonlinear: FloatArray = field(repr=False)
    gear: tuple[GearTerms, ...] = field(repr=False)
    rudder_jumps: NDArray[np.bool_] = field(repr=False)
    _gear_table: FloatArray = field(repr=False)
    yaw_nonlinear_row: NDArray[np.intp] = field(repr=False)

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
        for s in ships:
            if s not in cache:
                coefficients = nonlinear_coefficients(s)
                count = seaway.substeps(dt, any(c != 0.0 for c in coefficients), s.motions.roll_period)
                rows, phi = substep_matrices(s, dt / count)
                cache[s] = (rows, phi, count, continuous_model(s), coefficients, s.gear.terms(dt))
        per_ship = [cache[s] for s in ships]
        transition = np.array([c[0] for c in per_ship])
        phi = np.array([c[1] for c in per_ship])
        counts = np.array([c[2] for c in per_ship], dtype=np.int64)
        a_c = np.array([c[3][0] for c in per_ship])
        b_c = np.array([c[3][1] for c in per_ship])
        bf_c = np.array([c[3][2] for c in per_ship])
        nl = np.array([c[4] for c in per_ship]).reshape(n, 4)
        gear = tuple(c[5] for c in per_ship)
        table = np.array(gear, dtype=np.float64).reshape(n, len(GearTerms._fields))
        rudder_limit = table[:, GearTerms._fields.index("limit")].copy()
        rate_step = table[:, GearTerms._fields.index("rate_step")].copy()
        lag_index = np.flatnonzero([g.lagged for g in gear])
        jumps = np.array([g.jumps for g in gear], dtype=np.bool_)
        nonlinear_index = np.flatnonzero(np.any(nl != 0.0, axis=1))
        rows_nl = np.array([yaw_nonlinear_row(s) for s in ships], dtype=np.intp)
        for arr in (transition, phi, counts, rudder_limit, rate_step, lag_index, nonlinear_index, a_c, b_c,
                    bf_c, nl, table, jumps, rows_nl):
            arr.setflags(write=False)
        return cls(ships, dt, transition, phi, counts, rudder_limit, rate_step, lag_index, nonlinear_index,
                   (a_c, b_c, bf_c), nl, gear, jumps, table, rows_nl)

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
    f_const, z_re, z_im = _forcing_inputs(n, forcing, waves, time)
    if waves is None:
        z_re = z_im = rot_re = rot_im = np.empty((n, 0))
        gain_re = gain_im = np.empty((n, N_STATES, 0), dtype=seaway.GAIN_DTYPE)
    else:
        rot_re, rot_im, gain_re, gain_im = waves.rotation_re, waves.rotation_im, waves.gain_re, waves.gain_im
    x = np.array(state[:8], dtype=np.float64)  # (8, n): the states and the rudder, in ShipState's order
    out = np.empty((len(ShipState._fields), n))
    # the waves ships last (plant.seaway.wave_increment): views, so the phasors z_re, z_im advance in place
    _loop()(x, u, f_const, batch.transition, batch.substeps, batch.nonlinear, batch._gear_table, z_re.T,
            z_im.T, rot_re.T, rot_im.T, gain_re.transpose(1, 2, 0), gain_im.transpose(1, 2, 0), out)
    out[8:] = _accelerations(batch, out[list(STATE_FIELDS)].T, out[3], f_const, waves, z_re, z_im).T
    return ShipState(*out)


def _linear_row(t, s, x, rs, re, f, n_yaw, n_roll):
    """Row s of the substep matrix t (7, 16) times its inputs (SUBSTEP_INPUTS): the states x, the rudder at
    the substep's start and end, the forcing f and the nonlinear accelerations at the start (the end's
    columns are the corrector's)."""
    return (t[s, 0] * x[0] + t[s, 1] * x[1] + t[s, 2] * x[2] + t[s, 3] * x[3] + t[s, 4] * x[4]
            + t[s, 5] * x[5] + t[s, 6] * x[6] + t[s, 7] * rs + t[s, 8] * re + t[s, 9] * f[0]
            + t[s, 10] * f[1] + t[s, 11] * f[2] + t[s, 12] * n_yaw + t[s, 14] * n_roll)


def substep(t, x, rs, re, f, w, bech, cubic, quintic, quadratic):
    """One substep of one ship: the exact linear step, the waves' increment, the nonlinear corrector.

    Parameters
    ----------
    t : (7, 16) array
        The ship's substep matrix (ShipBatch.transition, columns SUBSTEP_INPUTS).
    x : tuple of 7 floats
        [psi, r, x3, phi, p, theta, q] at the substep's start (rad, rad/s, rad/s^2, ...).
    rs, re : float
        The rudder angle at the substep's start and end, rad.
    f : tuple of 3 floats
        The constant forcing: yaw (equivalent rudder angle), roll and pitch (equivalent static
        angles), rad.
    w : tuple of 7 floats
        The waves' increment over the substep (plant.seaway.wave_increment's, of this ship).
    bech, cubic, quintic, quadratic : float
        :func:`nonlinear_coefficients`: the characteristic's (into the row that ``t``'s nonlinear
        columns drive) and b_phi (1/rad); all 0 for a linear ship.

    Returns
    -------
    tuple of 7 floats
        The state at the substep's end. With a nonlinear term its accelerations enter as inputs held
        linearly over the substep: the end value from a predictor (the start value held), then one
        corrector with the predicted end.
    """
    nonlinear = bech != 0.0 or cubic != 0.0 or quintic != 0.0 or quadratic != 0.0
    n_yaw0 = norrbin_acceleration(x[1], bech, cubic, quintic) if nonlinear else 0.0
    n_roll0 = roll_quadratic_acceleration(x[4], quadratic) if nonlinear else 0.0
    y0 = w[0] + _linear_row(t, 0, x, rs, re, f, n_yaw0, n_roll0)
    y1 = w[1] + _linear_row(t, 1, x, rs, re, f, n_yaw0, n_roll0)
    y2 = w[2] + _linear_row(t, 2, x, rs, re, f, n_yaw0, n_roll0)
    y3 = w[3] + _linear_row(t, 3, x, rs, re, f, n_yaw0, n_roll0)
    y4 = w[4] + _linear_row(t, 4, x, rs, re, f, n_yaw0, n_roll0)
    y5 = w[5] + _linear_row(t, 5, x, rs, re, f, n_yaw0, n_roll0)
    y6 = w[6] + _linear_row(t, 6, x, rs, re, f, n_yaw0, n_roll0)
    if not nonlinear:
        return y0, y1, y2, y3, y4, y5, y6
    # predictor (the accelerations held at their start values), then the corrector (at the predicted end)
    ye, yr = _YAW_NL_END, _ROLL_NL_END
    e0, e1, e2, e3, e4, e5, e6 = t[0, ye], t[1, ye], t[2, ye], t[3, ye], t[4, ye], t[5, ye], t[6, ye]
    g0, g1, g2, g3, g4, g5, g6 = t[0, yr], t[1, yr], t[2, yr], t[3, yr], t[4, yr], t[5, yr], t[6, yr]
    n_yaw1 = norrbin_acceleration(y1 + e1 * n_yaw0 + g1 * n_roll0, bech, cubic, quintic)
    n_roll1 = roll_quadratic_acceleration(y4 + e4 * n_yaw0 + g4 * n_roll0, quadratic)
    return (y0 + (e0 * n_yaw1 + g0 * n_roll1), y1 + (e1 * n_yaw1 + g1 * n_roll1),
            y2 + (e2 * n_yaw1 + g2 * n_roll1), y3 + (e3 * n_yaw1 + g3 * n_roll1),
            y4 + (e4 * n_yaw1 + g4 * n_roll1), y5 + (e5 * n_yaw1 + g5 * n_roll1),
            y6 + (e6 * n_yaw1 + g6 * n_roll1))


def advance(lo, hi, x, d0, d1, f, t, substeps, bech, cubic, quintic, quadratic, jumps, z_re, z_im, rot_re,
            rot_im, gain_re, gain_im, w):
    """Ships lo..hi - 1 of one kind over one step: their substeps, with the rudder's path cut into them
    and the waves.

    Column c of the span's arrays (x, d0, d1, f, w) is ship lo + c of the wave arrays. Each substep
    computes the waves' increments of the span at once (plant.seaway.wave_increment), then each ship's
    :func:`substep`; a ship's numbers do not depend on the span it is stepped in.

    Parameters
    ----------
    lo, hi : int
        The ships' columns in the wave arrays.
    x : (7, >= hi - lo) array
        [psi, r, x3, phi, p, theta, q] of each ship at the step's start; overwritten with those at its end.
    d0, d1 : (>= hi - lo,) arrays
        The rudder angle at the step's start and end (plant.gear.rudder_end), rad.
    f : (3, >= hi - lo) array
        The constant forcing (yaw, roll, pitch), rad.
    t : (7, 16) array
        The ships' substep matrix.
    substeps : int
        Substeps per step.
    bech, cubic, quintic, quadratic : float
        :func:`nonlinear_coefficients`.
    jumps : bool
        SteeringGear.rudder_jumps: the rudder is d1 over the whole step (else a ramp from d0).
    z_re, z_im, rot_re, rot_im, gain_re, gain_im : arrays
        The waves, ships last (plant.seaway.wave_increment; M = 0 components for calm water); the
        phasors of the span are advanced to the step's end.
    w : (7, >= hi - lo) array
        Scratch: the waves' increments of a substep.
    """
    n = substeps
    nonlinear = bech != 0.0 or cubic != 0.0 or quintic != 0.0 or quadratic != 0.0
    for k in range(n):
        wave_increment(lo, hi, z_re, z_im, rot_re, rot_im, gain_re, gain_im, w)
        # The same loop in both branches: in each, the compiler knows which way substep's own test of the
        # coefficients goes, and the loop's body has no branch left (compiled, it runs four ships at once).
        if nonlinear:
            for c in range(hi - lo):
                _substep_at(c, k, n, x, d0, d1, f, w, t, jumps, bech, cubic, quintic, quadratic)
        else:
            for c in range(hi - lo):
                _substep_at(c, k, n, x, d0, d1, f, w, t, jumps, bech, cubic, quintic, quadratic)


def _substep_at(c, k, n, x, d0, d1, f, w, t, jumps, bech, cubic, quintic, quadratic):
    """Substep k of n of the ship in column c of :func:`advance`'s arrays, its state x[:, c] overwritten."""
    a0, a1 = d0[c], d1[c]
    start = a1 if jumps else a0
    dd = a1 - start
    rs = a0 if n == 1 else start + dd * (k / n)  # the rudder's ramp, cut into the substeps
    re = a1 if n == 1 or k == n - 1 else start + dd * ((k + 1) / n)
    y = substep(t, (x[0, c], x[1, c], x[2, c], x[3, c], x[4, c], x[5, c], x[6, c]), rs, re,
                (f[0, c], f[1, c], f[2, c]), (w[0, c], w[1, c], w[2, c], w[3, c], w[4, c], w[5, c], w[6, c]),
                bech, cubic, quintic, quadratic)
    x[0, c], x[1, c], x[2, c], x[3, c], x[4, c], x[5, c], x[6, c] = y


def _step_ships(x, command, force, transition, substeps, nonlinear, gear, z_re, z_im, rot_re, rot_im, gain_re,
                gain_im, out):
    """plant.step's loop over the ships (compiled by :func:`_loop`): the gear, then :func:`advance` of the
    ship alone (a span of one).

    x (8, N): the states and rudder in ShipState's order; out (11, N): the same at the step's end (the
    accelerations are filled in by the caller); gear (N, 9): GearTerms per ship; the waves ships last
    (plant.seaway.wave_increment).
    """
    span = np.empty((N_STATES + N_STATES + 3 + 2, 1))  # one ship's states, increments, forcing, rudder
    y, w, f, d = span[:N_STATES], span[N_STATES:2 * N_STATES], span[2 * N_STATES:2 * N_STATES + 3], span[-2:]
    for i in range(x.shape[1]):
        g = gear[i]
        terms = GearTerms(g[0], g[1], g[2] != 0.0, g[3], g[4], g[5], g[6], g[7], g[8] != 0.0)
        d[0, 0] = x[3, i]
        d[1, 0] = rudder_end(x[3, i], command[i], terms)
        y[0, 0], y[1, 0], y[2, 0], y[3, 0] = x[0, i], x[1, i], x[2, i], x[4, i]
        y[4, 0], y[5, 0], y[6, 0] = x[5, i], x[6, i], x[7, i]
        f[0, 0], f[1, 0], f[2, 0] = force[i, 0], force[i, 1], force[i, 2]
        advance(i, i + 1, y, d[0], d[1], f, transition[i], substeps[i], nonlinear[i, 0], nonlinear[i, 1],
                nonlinear[i, 2], nonlinear[i, 3], terms.jumps, z_re, z_im, rot_re, rot_im, gain_re, gain_im,
                w)
        out[0, i], out[1, i], out[2, i], out[3, i] = y[0, 0], y[1, 0], y[2, 0], d[1, 0]
        out[4, i], out[5, i], out[6, i], out[7, i] = y[3, 0], y[4, 0], y[5, 0], y[6, 0]


@functools.cache
def _loop():
    """:func:`_step_ships` compiled (on first use: ``import plant`` does not load numba)."""
    return compiled.cached_loop(_step_ships)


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
    a, b, bf = batch.continuous
    nl = batch.nonlinear
    f = f_const
    if waves is not None:
        w = waves.weights
        f = f_const + np.stack([np.vecdot(w[:, 0], z_re), np.vecdot(w[:, 1], z_im),
                                np.vecdot(w[:, 2], z_im)], axis=1)
    d = np.matmul(a, x[:, :, None])[:, :, 0] + b * rudder[:, None] + np.matmul(bf, f[:, :, None])[:, :, 0]
    rows = np.arange(batch.n)
    d[rows, batch.yaw_nonlinear_row] += norrbin_acceleration(x[:, 1], nl[:, 0], nl[:, 1], nl[:, 2])
    d[:, 4] += roll_quadratic_acceleration(x[:, 4], nl[:, 3])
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
        if not isinstance(waves, WaveResponse):
            raise TypeError(f"waves must be a plant.WaveResponse or None, got {type(waves).__name__}")
        if waves.frequency.shape[0] != n or not np.array_equal(waves.substep, batch.dt / batch.substeps):
            raise ValueError("waves must be the WaveResponse of this batch (plant.wave_response(batch, "
                             f"...)): it holds {waves.frequency.shape[0]} ships with substeps "
                             f"{waves.substep}, the batch {n} with {batch.dt / batch.substeps}")
        t = np.asarray(time, dtype=np.float64) if not isinstance(time, str) else None
        if t is None or t.shape not in ((), shape) or not np.isfinite(t).all():
            raise ValueError(f"time must be a finite number or an array of shape ({n},), got {time!r}")
