"""The co-simulation's step compiled with numba: one loop over the ships, each ship's step in registers.

Why compiled. A step of one ship is about 25 numpy operations on small arrays (the ship, the waves,
three compass readings, the cost, the observation), so numpy's fixed cost per call (about half a
microsecond) dominates a single environment, and at a thousand ships the ~110 passes over memory
do. Here each ship is stepped by scalar code in one compiled loop: the arithmetic is that of the
numpy functions it stands for, in the same order, only without the temporaries.

What it runs, per ship (the data path of DESIGN.md):

- the waves (:func:`_waves_at`): the forcing from the phases' sines and cosines
  (plant.waves.wave_forcing_from_phase's sums), then the phases rotated by one step (the rotation
  envs.cosim documents);
- the ship (:func:`_ship_at`): the gear's exact end point for a gear without lag (the clips of
  plant.step) and the transition matrix that plant.ShipBatch computed (x(t + dt) = T [x, delta(dt),
  f], by T's nonzero entries). Ships with a lagged gear or a Norrbin term are stepped by plant.step
  itself (envs.cosim);
- the noise (:func:`_draw_span`): six standard normals from the ship's own numpy Generator;
- the compass (:func:`sense_ship`): the inclinometer (bias and noise; an accelerometer's angles come
  precomputed by compass.sensors), the earth's field in body axes and Poisson's equations
  (compass.frames.ned_to_body_xyz, compass.magnetism.poisson_xyz, compiled from their own source),
  the magnetometer (compass.sensors.magnetometer_apply's matrix, bias, noise, range and resolution),
  the levelling of the mode, and -atan2(Yh, Xh), for the measured, the noise-free and the upright
  reading (compass.readings.compass_readings's three); then the wrapped angles, the measured rate,
  the step's cost (the Hermite integral of e^2 and the rudder's), the clipped observation and the
  info, written into preallocated arrays.

The loops run over spans of ships; the drivers (:data:`step`, :data:`sense`, ...) cut a batch into
spans and run them one after the other, or (the ``_parallel`` builds, for large batches) on numba's
threads. The ships are independent, so both give the same numbers bit for bit. A ship's numbers do
not depend on the batch either: a single environment is the batch of one.

The component formulas of the rotations and of Poisson's equations are compiled from compass/'s
functions, so they exist once. tests/envs/test_kernel.py checks every part against the numpy
functions on random states, to the last few bits (sums in another order round differently).

The sines and cosines of the compass heading in the observation come from the levelled components
(sin zeta = -Yh / |H|, cos zeta = Xh / |H|, rotated by the declination) rather than from the wrapped
angle: the same numbers to rounding, without two more transcendental calls per ship.

Compilation takes about 15 s on first use; numba caches the machine code beside this file
(``cache=True``), so later processes load it in a fraction of a second.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from compass.frames import body_to_level_xy, body_to_level_xyz, ned_to_body_xyz
from compass.magnetism import poisson_xyz, remove_magnetism_xyz
from plant import ShipState

from . import compilation
from .config import NOISE_CHANNELS

# error_model numpy: a float division by zero gives inf or nan (as numpy) instead of a Python check.
_jit = compilation.njit(nogil=True, error_model="numpy")
# The per-ship functions are inlined into the loops (numba's own inlining: a call would copy the
# parameter tuples for every ship, which costs a third of the step).
_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")
_ned_to_body = _inline(ned_to_body_xyz)
_body_to_level_xy = _inline(body_to_level_xy)
_body_to_level_xyz = _inline(body_to_level_xyz)
_poisson = _inline(poisson_xyz)
_remove = _inline(remove_magnetism_xyz)

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI

# Heading modes by number (compass.MODES order is not relied on: the names are mapped in cosim).
GIMBALLED, STRAPDOWN, TILT_COMPENSATED, CALIBRATED = 0, 1, 2, 3

# Layout of the float parameters ``par`` of :func:`sense`.
P_NORTH, P_EAST, P_DOWN = 0, 1, 2  # the earth's field, T
P_DECL, P_COS_DECL, P_SIN_DECL = 3, 4, 5  # declination D, rad, and its cosine and sine
P_MAG_NOISE, P_MAG_LIMIT, P_MAG_RES = 6, 7, 8  # magnetometer sigma, range, resolution, T
P_ROLL_BIAS, P_PITCH_BIAS, P_ROLL_NOISE, P_PITCH_NOISE = 9, 10, 11, 12  # inclinometer, rad
P_GYRO_BIAS, P_GYRO_NOISE = 13, 14  # rad/s
P_DT, P_WEIGHT = 15, 16  # s, lambda
P_H22, P_H13, P_K2, P_K3 = 17, 18, 19, 20  # the Hermite integral's coefficients (cosim)
P_UP_CR, P_UP_SR, P_UP_CP, P_UP_SP = 21, 22, 23, 24  # the upright inclinometer reading's cos, sin
P_MAT = 25  # 9 entries of the magnetometer's matrix (row-major)
P_BIAS = 34  # 3 biases of the magnetometer, T
P_INV = 37  # 12 terms of the calibration's inverse (9 matrix entries, then P, Q, R)
P_LOW = 49  # 6 lower observation bounds, then 6 upper
P_HIGH = 55
N_PAR = 61

# Layout of the integer flags ``flag`` of :func:`sense`.
F_MODE = 0  # GIMBALLED .. CALIBRATED
F_POISSON = 1  # ship magnetism present
F_MATRIX, F_BIAS = 2, 3  # magnetometer matrix, bias present
F_INCLINOMETER = 4  # an inclinometer (else the true angles)
F_INCL_NOISE = 5  # the inclinometer has noise
F_INCL_GIVEN = 6  # its angles are given (an accelerometer: computed by compass.sensors)
F_BIASED = 7  # its noise-free reading differs from the truth
F_COMPASS_RATE = 8  # the rate from the compass heading (else the gyro)
F_GYRO_NOISE = 9
F_RUDDER_JUMPS = 10  # the rudder term held over the step (else a ramp)
N_FLAG = 11

# Rows of the info matrix (envs.cosim.INFO_KEYS order), then the reward -(cost_e + cost_d).
I_TIME, I_TRUE_HEADING, I_COURSE, I_TRUE_ERROR, I_HEADING, I_COMPASS_ERROR = 0, 1, 2, 3, 4, 5
I_DEVIATION, I_HEELING, I_ROLL, I_PITCH, I_RUDDER, I_COST_E, I_COST_D = 6, 7, 8, 9, 10, 11, 12
I_REWARD = 13
N_INFO = 14

# Rows of the per-ship memory ``last`` (what the next step's cost and rate need).
L_ERROR, L_HEADING_TRUE, L_RATE, L_RUDDER, L_HEADING = 0, 1, 2, 3, 4
N_LAST = 5

N_NOISE = NOISE_CHANNELS  # standard normals per ship and reading

# Columns of the ship state matrix (plant.ShipState's fields, then delta(dt) and the forcing).
X_HEADING, X_YAW_RATE, X_RUDDER, X_ROLL, X_PITCH = (ShipState._fields.index(name) for name in
                                                    ("heading", "yaw_rate", "rudder", "roll", "pitch"))
N_STATE = len(ShipState._fields)
X_COMMANDED, X_FORCING = N_STATE, N_STATE + 1  # delta(dt), then the yaw, roll and pitch forcing
N_X = N_STATE + 4


@_inline
def wrap(a: float) -> float:
    """compass.frames.wrap_angle on one float: a - 2 pi floor((a + pi) / (2 pi)), moved into [-pi, pi)."""
    w = a - _TWO_PI * np.floor((a + _PI) * _INV_TWO_PI)
    if w < -_PI:
        w += _TWO_PI
    if w >= _PI:
        w -= _TWO_PI
    return w


@_inline
def _magnetometer(bx, by, bz, nx, ny, nz, p, f):
    """compass.sensors.magnetometer_apply: Q(sat(M b + bias + noise)), T."""
    if f[F_MATRIX]:
        m = P_MAT
        bx, by, bz = (p[m] * bx + p[m + 1] * by + p[m + 2] * bz,
                      p[m + 3] * bx + p[m + 4] * by + p[m + 5] * bz,
                      p[m + 6] * bx + p[m + 7] * by + p[m + 8] * bz)
    if f[F_BIAS]:
        bx, by, bz = bx + p[P_BIAS], by + p[P_BIAS + 1], bz + p[P_BIAS + 2]
    bx, by, bz = bx + nx, by + ny, bz + nz
    lim = p[P_MAG_LIMIT]
    bx = lim if bx > lim else (-lim if bx < -lim else bx)
    by = lim if by > lim else (-lim if by < -lim else by)
    bz = lim if bz > lim else (-lim if bz < -lim else bz)
    q = p[P_MAG_RES]
    if q > 0.0:  # round half to even, as Python's round and np.round
        bx, by, bz = np.rint(bx / q) * q, np.rint(by / q) * q, np.rint(bz / q) * q
    return bx, by, bz


@_inline
def _levelled(bx, by, bz, nx, ny, nz, level, cr, sr, cp, sp, p, f):
    """compass.heading.levelled_reading: the magnetometer, then (Xh, Yh) of the mode."""
    mx, my, mz = _magnetometer(bx, by, bz, nx, ny, nz, p, f)
    mode = f[F_MODE]
    if mode == TILT_COMPENSATED or mode == CALIBRATED:
        if mode == CALIBRATED:
            k = P_INV
            inverse = (p[k], p[k + 1], p[k + 2], p[k + 3], p[k + 4], p[k + 5], p[k + 6], p[k + 7], p[k + 8])
            mx, my, mz = _remove(mx, my, mz, inverse, (p[k + 9], p[k + 10], p[k + 11]))
        if level:
            mx, my = _body_to_level_xy(mx, my, mz, cr, sr, cp, sp)
    return mx, my


@_inline
def sense_ship(psi, r, delta, roll, pitch, z, poisson, given, ref, time, last, stepping, p, f, obs, info,
               memory, i, j):
    """Compass, rate, cost, observation and info of one ship (numbers and tuples in, results written out).

    Parameters
    ----------
    psi, r, delta, roll, pitch : float
        Heading (rad), yaw rate (rad/s), rudder, roll and pitch (rad) now.
    z : tuple of 6 floats
        The reading's standard normals (magnetometer x, y, z, inclinometer roll, pitch, gyro).
    poisson : tuple of 12 floats
        The ship's Poisson terms (I + S row-major, then P, Q, R in T); unused without magnetism.
    given : tuple of 4 floats
        Measured and noise-free roll and pitch of an accelerometer (flag F_INCL_GIVEN), rad.
    ref, time : float
        Ordered course (rad) and time (s).
    last : tuple of 5 floats
        The previous reading's L_* quantities.
    stepping : bool
        After a step (the cost integrated, the compass rate differenced); else a reset (zeros).
    p, f : tuples
        The P_* parameters and F_* flags.
    obs, info, memory : arrays
        Where the results go: the clipped observation into obs[j], the info (I_* order) and the
        reward into info[:, j], the next step's L_* quantities into memory[:, i].
    i, j : int
        The ship's index (its memory) and its output column.
    """
    mode = f[F_MODE]
    # The inclinometer: measured and noise-free angles (compass.sensors.inclinometer_model).
    m_roll, m_pitch, l_roll, l_pitch = roll, pitch, roll, pitch
    if f[F_INCLINOMETER]:
        if f[F_INCL_GIVEN]:
            m_roll, m_pitch, l_roll, l_pitch = given
        else:
            if p[P_ROLL_BIAS] != 0.0:
                m_roll = m_roll + p[P_ROLL_BIAS]
            if p[P_PITCH_BIAS] != 0.0:
                m_pitch = m_pitch + p[P_PITCH_BIAS]
            l_roll, l_pitch = m_roll, m_pitch
            if f[F_INCL_NOISE]:
                m_roll, m_pitch = m_roll + p[P_ROLL_NOISE] * z[3], m_pitch + p[P_PITCH_NOISE] * z[4]
    cpsi, spsi = math.cos(psi), math.sin(psi)
    cphi, sphi = math.cos(roll), math.sin(roll)
    cth, sth = math.cos(pitch), math.sin(pitch)
    levelled = f[F_INCLINOMETER] and (mode == TILT_COMPENSATED or mode == CALIBRATED)
    m_cr, m_sr, m_cp, m_sp = cphi, sphi, cth, sth
    l_cr, l_sr, l_cp, l_sp = cphi, sphi, cth, sth
    up_level = False
    u_cr, u_sr, u_cp, u_sp = 1.0, 0.0, 1.0, 0.0
    if levelled:
        m_cr, m_sr, m_cp, m_sp = math.cos(m_roll), math.sin(m_roll), math.cos(m_pitch), math.sin(m_pitch)
        if f[F_BIASED]:
            l_cr, l_sr = math.cos(l_roll), math.sin(l_roll)
            l_cp, l_sp = math.cos(l_pitch), math.sin(l_pitch)
            up_level = True
            u_cr, u_sr, u_cp, u_sp = p[P_UP_CR], p[P_UP_SR], p[P_UP_CP], p[P_UP_SP]
    # compass.heading.sensor_field, heeled and upright.
    north, east, down = p[P_NORTH], p[P_EAST], p[P_DOWN]
    hx, hy, hz = _ned_to_body(north, east, down, cpsi, spsi, cphi, sphi, cth, sth)
    ux, uy, uz = cpsi * north + spsi * east, cpsi * east - spsi * north, down
    if f[F_POISSON]:
        pm = (poisson[0], poisson[1], poisson[2], poisson[3], poisson[4], poisson[5], poisson[6], poisson[7],
              poisson[8])
        pp = (poisson[9], poisson[10], poisson[11])
        hx, hy, hz = _poisson(hx, hy, hz, pm, pp)
        ux, uy, uz = _poisson(ux, uy, uz, pm, pp)
    if mode == GIMBALLED:
        hx, hy, hz = _body_to_level_xyz(hx, hy, hz, cphi, sphi, cth, sth)
    # The three readings: measured (with noise), noise-free, upright (0 + sigma z: as Generator.normal).
    nx = ny = nz = 0.0
    if p[P_MAG_NOISE] > 0.0:
        s = p[P_MAG_NOISE]
        nx, ny, nz = 0.0 + s * z[0], 0.0 + s * z[1], 0.0 + s * z[2]
    mx, my = _levelled(hx, hy, hz, nx, ny, nz, True, m_cr, m_sr, m_cp, m_sp, p, f)
    fx, fy = _levelled(hx, hy, hz, 0.0, 0.0, 0.0, True, l_cr, l_sr, l_cp, l_sp, p, f)
    vx, vy = _levelled(ux, uy, uz, 0.0, 0.0, 0.0, up_level, u_cr, u_sr, u_cp, u_sp, p, f)
    measured, noise_free, upright = -math.atan2(my, mx), -math.atan2(fy, fx), -math.atan2(vy, vx)
    # Angles (envs.cosim): the compass heading referenced to true north by the declination, errors.
    decl = p[P_DECL]
    zc = measured + decl
    heading = wrap(zc)
    compass_error = wrap(zc - ref)
    err = wrap(psi - ref)
    dt = p[P_DT]
    if f[F_COMPASS_RATE]:
        rate = wrap(zc - last[L_HEADING]) / dt if stepping else 0.0
    elif f[F_GYRO_NOISE]:
        rate = r + p[P_GYRO_BIAS] + p[P_GYRO_NOISE] * z[5]
    else:
        rate = r + p[P_GYRO_BIAS]
    cost_e = cost_d = 0.0
    if stepping:
        e0, r0, d0 = last[L_ERROR], last[L_RATE], last[L_RUDDER]
        e1 = e0 + (psi - last[L_HEADING_TRUE])  # continued without a wrap (psi is continuous)
        h22, h13, k2, k3 = p[P_H22], p[P_H13], p[P_K2], p[P_K3]
        cost_e = dt * (e0 * ((13.0 / 35.0) * e0 + (9.0 / 35.0) * e1 + (h22 * r0 - h13 * r))
                       + e1 * ((13.0 / 35.0) * e1 + (h13 * r0 - h22 * r))
                       + (r0 * (k2 * r0 - k3 * r) + k2 * (r * r)))
        if f[F_RUDDER_JUMPS]:
            cost_d = (p[P_WEIGHT] * dt) * (delta * delta)
        else:
            cost_d = (p[P_WEIGHT] * dt / 3.0) * (d0 * d0 + d0 * delta + delta * delta)
    # sin and cos of the compass heading -atan2(my, mx) + D, from the components.
    horizontal = math.hypot(mx, my)
    if horizontal > 0.0:
        s0, c0 = -my / horizontal, mx / horizontal
    else:  # atan2(0, 0) = 0
        s0, c0 = 0.0, 1.0
    cd, sd = p[P_COS_DECL], p[P_SIN_DECL]
    obs[j, 0] = _clip(compass_error, p[P_LOW], p[P_HIGH])
    obs[j, 1] = _clip(rate, p[P_LOW + 1], p[P_HIGH + 1])
    obs[j, 2] = _clip(delta, p[P_LOW + 2], p[P_HIGH + 2])
    obs[j, 3] = _clip(s0 * cd + c0 * sd, p[P_LOW + 3], p[P_HIGH + 3])
    obs[j, 4] = _clip(c0 * cd - s0 * sd, p[P_LOW + 4], p[P_HIGH + 4])
    obs[j, 5] = _clip(m_roll, p[P_LOW + 5], p[P_HIGH + 5])
    info[I_TIME, j], info[I_TRUE_HEADING, j], info[I_COURSE, j] = time, wrap(psi), ref
    info[I_TRUE_ERROR, j] = err
    info[I_HEADING, j], info[I_COMPASS_ERROR, j] = heading, compass_error
    info[I_DEVIATION, j] = wrap((psi - decl) - upright)
    info[I_HEELING, j] = wrap(noise_free - upright)
    info[I_ROLL, j], info[I_PITCH, j], info[I_RUDDER, j] = roll, pitch, delta
    info[I_COST_E, j], info[I_COST_D, j], info[I_REWARD, j] = cost_e, cost_d, -(cost_e + cost_d)
    memory[L_ERROR, i], memory[L_HEADING_TRUE, i], memory[L_RATE, i] = err, psi, r
    memory[L_RUDDER, i], memory[L_HEADING, i] = delta, heading


@_inline
def _clip(v, lo, hi):
    """v clipped to [lo, hi] (the observation bounds, float32 numbers held in float64)."""
    return lo if v < lo else (hi if v > hi else v)


@_inline
def _sense_at(i, j, x, noise, poisson, given, ref, time, p, f, last, stepping, obs, info):
    """:func:`sense_ship` of ship i (state x[i], its standard normals noise[j]) into column j."""
    z = (noise[j, 0], noise[j, 1], noise[j, 2], noise[j, 3], noise[j, 4], noise[j, 5])
    pm = (poisson[i, 0], poisson[i, 1], poisson[i, 2], poisson[i, 3], poisson[i, 4], poisson[i, 5],
          poisson[i, 6], poisson[i, 7], poisson[i, 8], poisson[i, 9], poisson[i, 10], poisson[i, 11])
    g = (given[0, i], given[1, i], given[2, i], given[3, i]) if f[F_INCL_GIVEN] else (0.0, 0.0, 0.0, 0.0)
    before = (last[0, i], last[1, i], last[2, i], last[3, i], last[4, i])
    sense_ship(x[i, X_HEADING], x[i, X_YAW_RATE], x[i, X_RUDDER], x[i, X_ROLL], x[i, X_PITCH], z, pm, g,
               ref[i], time[i], before, stepping, p, f, obs, info, last, i, j)


@_inline
def _waves_at(i, x, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm):
    """Ship i's wave forcing at its mid-step phases into x[i, 12:15], then its phases advanced by dt."""
    roll = pitch = yaw = 0.0
    for k in range(sin_phase.shape[1]):
        sk, ck = sin_phase[i, k], cos_phase[i, k]
        roll += w_roll[i, k] * sk
        pitch += w_pitch[i, k] * sk
        yaw += w_yaw[i, k] * ck
        # the rotation of envs.cosim: [sin, cos] * cos(w dt) + [cos, sin] * [sin(w dt), -sin(w dt)]
        rc, rs = rot_cos[i, k], rot_sin[i, k]
        sin_phase[i, k] = sk * rc + ck * rs
        cos_phase[i, k] = ck * rc + sk * (-rs)
    x[i, X_FORCING] = yaw + helm[i]
    x[i, X_FORCING + 1] = roll
    x[i, X_FORCING + 2] = pitch


@_inline
def _ship_at(i, action, x, x_next, t_value, t_index, t_count, rudder_limit, rate_step, time, dt):
    """plant.step of ship i (no gear lag, no Norrbin term) with the forcing in x[i, 12:15], and its clock.

    The gear's clips of the command (``action[i]``, a fraction of the limit, clipped to [-1, 1]) into
    x[i, 11], then x_next[i, :11] = T [x, delta(dt), f] with plant's transition matrix T, by its
    nonzero entries (row ``out`` has t_count[out] of them, values t_value[out, :] at columns
    t_index[out, :]; the zeros add nothing).
    """
    command = min(max(action[i], -1.0), 1.0) * rudder_limit
    d0 = x[i, X_RUDDER]
    limited = min(max(command, -rudder_limit), rudder_limit)
    x[i, X_COMMANDED] = min(max(limited, d0 - rate_step), d0 + rate_step)
    for out in range(N_STATE):
        acc = 0.0
        for m in range(t_count[out]):
            acc += t_value[out, m] * x[i, t_index[out, m]]
        x_next[i, out] = acc
    time[i] += dt


# The loops, over a span [lo, hi) of ships. Each compiles once, with the per-ship functions inlined.
@_jit
def _draw_span(lo, hi, rows, rngs, bounds, skip, noise):
    """The next reading's six standard normals of ships rows[lo:hi] into noise[j] (magnetometer x, y, z,
    inclinometer roll, pitch, rate gyro), from each ship's own Generator; zeros for a ship flagged in
    ``skip`` (about to be reset: it draws nothing).

    ``rngs``: a list of lists of Generators, ship i's Generator at rngs[c][i - bounds[c]] for the chunk
    c with bounds[c] <= i < bounds[c + 1] (a thread then touches its own lists only: their reference
    counts would otherwise be contended). numba's Generator methods are numpy's algorithms on the
    Generator's own bit generator (its state advances as numpy's would), so these are the numbers
    ``rng.standard_normal(6)`` gives.
    """
    c = 0
    chunk = rngs[0]
    for j in range(lo, hi):
        i = rows[j]
        if skip[i]:
            for k in range(N_NOISE):
                noise[j, k] = 0.0
            continue
        if not bounds[c] <= i < bounds[c + 1]:
            c = 0
            while bounds[c + 1] <= i:
                c += 1
            chunk = rngs[c]
        rng = chunk[i - bounds[c]]
        for k in range(N_NOISE):
            noise[j, k] = rng.standard_normal()


@_jit
def _sense_span(lo, hi, rows, x, noise, poisson, given, ref, time, par, flag, last, stepping, obs, info):
    """Sensing of the ships rows[lo:hi]: ship rows[j] with its standard normals noise[j], into obs[j] and
    info[:, j]."""
    p = to_fixed_tuple(par, N_PAR)
    f = to_fixed_tuple(flag, N_FLAG)
    for j in range(lo, hi):
        _sense_at(rows[j], j, x, noise, poisson, given, ref, time, p, f, last, stepping, obs, info)


@_jit
def _waves_span(lo, hi, x, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm):
    """The wave forcing of ships lo..hi - 1 into x[:, 12:15], their phases advanced (before plant.step)."""
    for i in range(lo, hi):
        _waves_at(i, x, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm)


@_jit
def _step_span(lo, hi, rows, action, x, x_next, t_value, t_index, t_count, rudder_limit, rate_step, sin_phase,
               cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm, rngs, bounds, skip, noise, poisson,
               given, ref, time, par, flag, last, obs, info):
    """One whole step of ships lo..hi - 1 (linear ships only; ``rows`` = 0 .. N - 1): waves, gear, ship
    (the state at t + dt into x_next), clock; then their noise, compass, cost, observation and info."""
    dt = par[P_DT]
    for i in range(lo, hi):
        _waves_at(i, x, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm)
        _ship_at(i, action, x, x_next, t_value, t_index, t_count, rudder_limit, rate_step, time, dt)
    _draw_span(lo, hi, rows, rngs, bounds, skip, noise)
    stepping = dt > 0.0  # True, as a value: a literal True would compile _sense_span a second time
    _sense_span(lo, hi, rows, x_next, noise, poisson, given, ref, time, par, flag, last, stepping, obs, info)


# The drivers: the batch cut into ``chunks`` spans, run one after the other (compiled serially) or on
# numba's threads (compiled with parallel=True; the ships are independent, so the numbers are the same).
def _draw_chunks(chunks, rows, rngs, bounds, skip, noise):
    """:func:`_draw_span` over the ships ``rows`` in ``chunks`` spans."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _draw_span(c * n // chunks, (c + 1) * n // chunks, rows, rngs, bounds, skip, noise)


def _sense_chunks(chunks, rows, x, noise, poisson, given, ref, time, par, flag, last, stepping, obs, info):
    """:func:`_sense_span` over the ships ``rows`` in ``chunks`` spans."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _sense_span(c * n // chunks, (c + 1) * n // chunks, rows, x, noise, poisson, given, ref, time, par,
                    flag, last, stepping, obs, info)


def _waves_chunks(chunks, x, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm):
    """:func:`_waves_span` over all ships in ``chunks`` spans."""
    n = x.shape[0]
    for c in numba.prange(chunks):
        _waves_span(c * n // chunks, (c + 1) * n // chunks, x, sin_phase, cos_phase, rot_cos, rot_sin,
                    w_roll, w_pitch, w_yaw, helm)


def _step_chunks(chunks, rows, action, x, x_next, t_value, t_index, t_count, rudder_limit, rate_step,
                 sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw, helm, rngs, bounds, skip,
                 noise, poisson, given, ref, time, par, flag, last, obs, info):
    """:func:`_step_span` over all ships in ``chunks`` spans."""
    n = x.shape[0]
    for c in numba.prange(chunks):
        _step_span(c * n // chunks, (c + 1) * n // chunks, rows, action, x, x_next, t_value, t_index, t_count,
                   rudder_limit, rate_step, sin_phase, cos_phase, rot_cos, rot_sin, w_roll, w_pitch, w_yaw,
                   helm, rngs, bounds, skip, noise, poisson, given, ref, time, par, flag, last, obs, info)


def _renamed(func, suffix):
    """``func`` under another name: numba caches a compiled function by its qualified name, so the
    parallel build of a driver needs a name of its own."""
    clone = types.FunctionType(func.__code__, func.__globals__, func.__name__ + suffix, func.__defaults__,
                               func.__closure__)
    clone.__qualname__ = func.__qualname__ + suffix
    clone.__doc__ = func.__doc__
    return clone


draw = _jit(_draw_chunks)
sense = _jit(_sense_chunks)
step_waves = _jit(_waves_chunks)
step = _jit(_step_chunks)
_parallel = compilation.njit(nogil=True, error_model="numpy", parallel=True)
draw_parallel = _parallel(_renamed(_draw_chunks, "_parallel"))
sense_parallel = _parallel(_renamed(_sense_chunks, "_parallel"))
step_waves_parallel = _parallel(_renamed(_waves_chunks, "_parallel"))
step_parallel = _parallel(_renamed(_step_chunks, "_parallel"))


def sparse_rows(transition):
    """The nonzero entries of the transition matrix's state rows, as :func:`_ship_at` takes them.

    Parameters
    ----------
    transition : (15, 15) array
        plant.ShipBatch.transition of one ship.

    Returns
    -------
    values : (11, 15) float64, index : (11, 15) int64, count : (11,) int64
        Row ``out``'s nonzero values and their columns (in column order), and how many.
    """
    rows = np.asarray(transition, dtype=np.float64)[:N_STATE]
    values = np.zeros((N_STATE, N_X))
    index = np.zeros((N_STATE, N_X), dtype=np.int64)
    count = np.zeros(N_STATE, dtype=np.int64)
    for out in range(N_STATE):
        cols = np.flatnonzero(rows[out])
        count[out] = cols.size
        index[out, :cols.size] = cols
        values[out, :cols.size] = rows[out, cols]
    return values, index, count
