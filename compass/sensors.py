"""The compass's sensors: a three-axis magnetometer and an inclinometer.

Magnetometer model (per axis, T):

    m = Q( sat( M b' + bias + w ) ),   w ~ N(0, noise^2 I)

with M the scale-and-misalignment matrix (identity for a perfect sensor),
sat the clipping of each axis to [-limit, limit] (the sensor's range; default
+-100 uT, about twice the strongest geomagnetic field), and Q the rounding to
the sensor's resolution (its least significant bit; 0 = no quantisation).
Noise is added before clipping because the analogue signal is noisy before
the converter saturates.

Inclinometer model: measured roll and pitch are the true angles (or, for an
accelerometer-based inclinometer, the angles of the apparent gravity the
accelerometer senses) plus a constant bias and white noise. An accelerometer
measures the specific force f = a - g, so the ship's own accelerations tilt
the apparent vertical: the centripetal acceleration U r of a turn and the
tangential and centripetal accelerations of the sensor's lever arm about the
ship's centre of rotation (angular acceleration x lever arm, yaw rate^2 x lever
arm). With f in body axes the measured angles are

    roll_m = atan2(-f_y, -f_z),   pitch_m = atan2(f_x, sqrt(f_y^2 + f_z^2)),

exact for a ship at rest (f = -g_b). All randomness comes from a numpy
Generator the caller passes.

The errors of both sensors are scalar formulas (:func:`magnetometer_errors`,
:func:`inclinometer_errors`, :mod:`compass.compiled`); the array functions run them over a batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import angles, finite_array, generator, real_scalar
from .compiled import formula, gufunc

#: Default magnetometer range, T (+-100 uT).
DEFAULT_MAGNETOMETER_LIMIT = 100e-6
#: Standard gravity, m/s^2.
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True, eq=False)
class Magnetometer:
    """A three-axis magnetometer fixed to its mounting (the ship, or a gimballed level platform).

    Parameters
    ----------
    noise : float, optional
        Standard deviation of the white noise on each axis, T (>= 0; 0 = noise-free).
    bias : array_like, shape (3,), optional
        Constant offset of each axis, T.
    matrix : array_like, shape (3, 3), optional
        Scale-factor and misalignment matrix M (reading = M b + ...), dimensionless; identity by
        default. Its diagonal holds 1 + scale errors, its off-diagonal the cross-axis couplings.
    limit : float, optional
        Range: each axis saturates at +-limit, T (> 0, may be inf); 100 uT by default.
    resolution : float, optional
        Quantisation step, T (>= 0; 0 = no quantisation).
    """

    noise: float = 0.0
    bias: NDArray[np.float64] | tuple = (0.0, 0.0, 0.0)
    matrix: NDArray[np.float64] | None = None
    limit: float = DEFAULT_MAGNETOMETER_LIMIT
    resolution: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", real_scalar("noise", self.noise, nonnegative=True))
        bias = finite_array("bias", self.bias, shape=(3,)).copy()
        if self.matrix is None:
            matrix = np.eye(3)
        else:
            matrix = finite_array("matrix", self.matrix, shape=(3, 3)).copy()
        if abs(np.linalg.det(matrix)) < 1e-12:
            raise ValueError(f"matrix must be invertible (a sensor axis is lost), got {matrix.tolist()}")
        object.__setattr__(self, "limit", real_scalar("limit", self.limit, positive=True, allow_inf=True))
        object.__setattr__(self, "resolution", real_scalar("resolution", self.resolution, nonnegative=True))
        bias.setflags(write=False)
        matrix.setflags(write=False)
        object.__setattr__(self, "bias", bias)
        object.__setattr__(self, "matrix", matrix)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Magnetometer):
            return NotImplemented
        return (self.noise == other.noise and self.limit == other.limit
                and self.resolution == other.resolution and bool(np.array_equal(self.bias, other.bias))
                and bool(np.array_equal(self.matrix, other.matrix)))

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def perfect(cls) -> Magnetometer:
        """A noise-free, unbiased, aligned sensor of unlimited range and resolution."""
        return cls(limit=math.inf)

    @cached_property
    def matrix_terms(self) -> tuple[float, ...] | None:
        """Row-major entries of M as Python floats, or None when M is the identity (skipped)."""
        if np.array_equal(self.matrix, np.eye(3)):
            return None
        return tuple(float(v) for v in self.matrix.ravel())

    @cached_property
    def bias_terms(self) -> tuple[float, float, float] | None:
        """The bias as Python floats, or None when it is zero (skipped)."""
        return None if not np.any(self.bias) else tuple(float(v) for v in self.bias)

    @cached_property
    def terms(self) -> NDArray[np.float64]:
        """The (16,) vector the compiled readings take (read-only): M row-major, bias (T), limit (T),
        resolution (T), then 1.0 or 0.0 for whether M is applied and whether the bias is."""
        row = np.concatenate((self.matrix.ravel(), self.bias, (self.limit, self.resolution,
                                                               float(self.matrix_terms is not None),
                                                               float(self.bias_terms is not None))))
        row.setflags(write=False)
        return row

    @property
    def is_random(self) -> bool:
        """True when a reading draws random numbers (noise > 0)."""
        return self.noise > 0.0

    def measure(self, b: ArrayLike, rng: np.random.Generator | None = None) -> NDArray[np.float64]:
        """Read the field ``b`` (shape (..., 3), T, in the sensor's axes); returns shape (..., 3), T.

        ``rng`` is required when ``noise`` > 0.
        """
        arr = finite_array("b", b, last_dim=3)
        rng = generator("rng", rng, self.is_random)
        return np.stack(magnetometer_xyz(self, arr[..., 0], arr[..., 1], arr[..., 2], rng), axis=-1)


def magnetometer_xyz(sensor: Magnetometer, bx: ArrayLike, by: ArrayLike, bz: ArrayLike,
                     rng: np.random.Generator | None) -> tuple:
    """A magnetometer reading in component form (the hot path; no input checks).

    Parameters
    ----------
    sensor : Magnetometer
        The sensor.
    bx, by, bz : array_like
        The field in the sensor's axes, T.
    rng : numpy.random.Generator or None
        Source of the noise; all three axes' noise comes from one ``rng.normal`` call of shape
        (3,) + broadcast shape, axis 0 being x, y, z. Unused (may be None) when ``sensor.noise`` is 0.

    Returns
    -------
    tuple of three arrays
        The reading (mx, my, mz), T.
    """
    noise = None
    if sensor.noise > 0.0:
        shape = np.broadcast_shapes(np.shape(bx), np.shape(by), np.shape(bz))
        noise = rng.normal(0.0, sensor.noise, (3, *shape))
    return magnetometer_apply(sensor, bx, by, bz, noise)


def magnetometer_apply(sensor: Magnetometer, bx: ArrayLike, by: ArrayLike, bz: ArrayLike,
                       noise: ArrayLike | None) -> tuple:
    """The magnetometer's error model with given noise (the deterministic part of :func:`magnetometer_xyz`).

    Parameters
    ----------
    sensor : Magnetometer
        The sensor.
    bx, by, bz : float or array_like
        The field in the sensor's axes, T.
    noise : sequence of three (floats or arrays), or None
        The noise of the x, y and z axes, T (None: none).

    Returns
    -------
    tuple of three
        The reading, Q(sat(M b + bias + noise)) (:func:`magnetometer_errors` of each element), T.
    """
    nx, ny, nz = (0.0, 0.0, 0.0) if noise is None else noise
    return _magnetometer_loop(bx, by, bz, nx, ny, nz, sensor.terms)


@formula
def saturate(value: float, limit: float) -> float:
    """A sensor's range: ``value`` clipped to [-limit, limit].

    Parameters
    ----------
    value : float
        Any unit.
    limit : float
        The range, > 0 (may be inf), in the unit of ``value``.

    Returns
    -------
    float
    """
    return limit if value > limit else (-limit if value < -limit else value)


@formula
def quantise(value: float, step: float) -> float:
    """A converter's resolution: ``value`` rounded to a multiple of ``step``, halves to even.

    Parameters
    ----------
    value : float
        Any unit.
    step : float
        The resolution, > 0, in the unit of ``value``.

    Returns
    -------
    float
        round(value / step) * step.
    """
    return np.rint(value / step) * step  # (np.rint: numba's round converts to an integer)


@formula
def magnetometer_errors(bx: float, by: float, bz: float, nx: float, ny: float, nz: float,
                        sensor: tuple) -> tuple:
    """A magnetometer's reading of one field, Q(sat(M b + bias + noise)), T.

    Parameters
    ----------
    bx, by, bz : float
        The field in the sensor's axes, T.
    nx, ny, nz : float
        The noise of each axis, T (0.0 for none).
    sensor : tuple
        (M row-major (9 floats), whether M is applied, the bias (3 floats, T), whether it is, the
        range (T, may be inf), the resolution (T, 0: none)); see :func:`sensor_tuple`.

    Returns
    -------
    tuple of three floats
        The reading, T.
    """
    matrix, has_matrix, bias, has_bias, limit, resolution = sensor
    if has_matrix:
        m = matrix
        bx, by, bz = (m[0] * bx + m[1] * by + m[2] * bz, m[3] * bx + m[4] * by + m[5] * bz,
                      m[6] * bx + m[7] * by + m[8] * bz)
    if has_bias:
        bx, by, bz = bx + bias[0], by + bias[1], bz + bias[2]
    bx, by, bz = bx + nx, by + ny, bz + nz
    bx, by, bz = saturate(bx, limit), saturate(by, limit), saturate(bz, limit)
    if resolution > 0.0:
        bx, by, bz = quantise(bx, resolution), quantise(by, resolution), quantise(bz, resolution)
    return bx, by, bz


@formula
def sensor_tuple(terms) -> tuple:
    """The ``sensor`` tuple of :func:`magnetometer_errors`.

    Parameters
    ----------
    terms : sequence of 16 floats
        :attr:`Magnetometer.terms`.

    Returns
    -------
    tuple
        (M row-major, whether M is applied, the bias, whether it is, the range, the resolution).
    """
    t = terms
    return ((t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]), t[14] != 0.0, (t[9], t[10], t[11]),
            t[15] != 0.0, t[12], t[13])


@gufunc(["void(f8, f8, f8, f8, f8, f8, f8[:], f8[:], f8[:], f8[:])"], "(),(),(),(),(),(),(s)->(),(),()")
def _magnetometer_loop(bx, by, bz, nx, ny, nz, terms, x, y, z):
    x[0], y[0], z[0] = magnetometer_errors(bx, by, bz, nx, ny, nz, sensor_tuple(terms))


@dataclass(frozen=True)
class Inclinometer:
    """Measured roll and pitch for tilt compensation.

    Parameters
    ----------
    roll_noise, pitch_noise : float, optional
        Standard deviation of white noise on each angle, rad (>= 0).
    roll_bias, pitch_bias : float, optional
        Constant errors, rad.
    lever_arm : array_like, shape (3,), optional
        For an accelerometer-based inclinometer: the sensor's position in body axes relative to the
        ship's centre of rotation (x forward, y starboard, z down; m; a sensor on the bridge above the
        roll axis has z < 0). None (default) models an ideal vertical reference that the ship's
        accelerations do not disturb.
    gravity : float, optional
        Gravitational acceleration, m/s^2.
    """

    roll_noise: float = 0.0
    pitch_noise: float = 0.0
    roll_bias: float = 0.0
    pitch_bias: float = 0.0
    lever_arm: tuple[float, float, float] | None = None
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        for name in ("roll_noise", "pitch_noise"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name), nonnegative=True))
        for name in ("roll_bias", "pitch_bias"):
            object.__setattr__(self, name, real_scalar(name, getattr(self, name)))
        if self.lever_arm is not None:
            arm = finite_array("lever_arm", self.lever_arm, shape=(3,))
            object.__setattr__(self, "lever_arm", tuple(float(v) for v in arm))
        object.__setattr__(self, "gravity", real_scalar("gravity", self.gravity, positive=True))

    @property
    def is_random(self) -> bool:
        """True when a reading draws random numbers."""
        return self.roll_noise > 0.0 or self.pitch_noise > 0.0

    @property
    def is_accelerometer(self) -> bool:
        """True for an accelerometer-based inclinometer (lever_arm given)."""
        return self.lever_arm is not None

    def measure(self, roll: ArrayLike, pitch: ArrayLike, rng: np.random.Generator | None = None, *,
                speed: ArrayLike = 0.0, yaw_rate: ArrayLike = 0.0, yaw_acceleration: ArrayLike = 0.0,
                roll_acceleration: ArrayLike = 0.0, pitch_acceleration: ArrayLike = 0.0) -> tuple:
        """Measured (roll, pitch), rad, batched and broadcast.

        Parameters
        ----------
        roll, pitch : array_like
            True roll (starboard down +) and pitch (bow up +), rad.
        rng : numpy.random.Generator, optional
            Required when a noise is > 0.
        speed, yaw_rate, yaw_acceleration, roll_acceleration, pitch_acceleration : array_like
            The ship's motion (m/s, rad/s, rad/s^2), used only by an accelerometer-based inclinometer.
        """
        roll, pitch = angles("roll", roll), angles("pitch", pitch)
        rng = generator("rng", rng, self.is_random)
        motion = {}
        if self.is_accelerometer:
            motion = {n: finite_array(n, v) for n, v in (
                ("speed", speed), ("yaw_rate", yaw_rate), ("yaw_acceleration", yaw_acceleration),
                ("roll_acceleration", roll_acceleration), ("pitch_acceleration", pitch_acceleration))}
        return inclinometer_reading(self, roll, pitch, rng, **motion)


def accelerometer_attitude(roll: ArrayLike, pitch: ArrayLike, lever_arm: tuple[float, float, float],
                           speed: ArrayLike = 0.0, yaw_rate: ArrayLike = 0.0,
                           yaw_acceleration: ArrayLike = 0.0, roll_acceleration: ArrayLike = 0.0,
                           pitch_acceleration: ArrayLike = 0.0, gravity: float = STANDARD_GRAVITY) -> tuple:
    """Roll and pitch as an accelerometer on a moving ship senses them (pure, batched).

    Parameters
    ----------
    roll, pitch : array_like
        True roll and pitch, rad.
    lever_arm : tuple of 3 floats
        Sensor position relative to the centre of rotation, body axes, m.
    speed : array_like
        Forward speed U, m/s.
    yaw_rate : array_like
        Rate of turn r, rad/s.
    yaw_acceleration, roll_acceleration, pitch_acceleration : array_like
        Angular accelerations r', p', q', rad/s^2.
    gravity : float
        Gravitational acceleration g, m/s^2.

    Returns
    -------
    roll_measured, pitch_measured : tuple of arrays
        The roll and pitch the accelerometer indicates, rad: the true ones tilted by the ship's own
        accelerations (turn, angular accelerations at the lever arm).

    Notes
    -----
    The sensor's acceleration in body axes is the centripetal acceleration of the ship's path U r,
    horizontal towards the centre of the turn (rotated into body axes by roll), plus
    alpha x l + omega x (omega x l) for the lever arm l with alpha = (p', q', r') and omega = (0, 0, r)
    (body rates taken equal to Euler rates and the roll and pitch rates' centripetal terms neglected:
    both are second order in the small roll and pitch). Gravity in body axes is
    g (-sin(theta), sin(phi) cos(theta), cos(phi) cos(theta)) and f = a - g_b.
    """
    lx, ly, lz = lever_arm
    cphi, sphi = np.cos(roll), np.sin(roll)
    cth, sth = np.cos(pitch), np.sin(pitch)
    u_r = speed * yaw_rate
    r2 = yaw_rate * yaw_rate
    ax = pitch_acceleration * lz - yaw_acceleration * ly - r2 * lx
    ay = cphi * u_r + yaw_acceleration * lx - roll_acceleration * lz - r2 * ly
    az = -sphi * u_r + roll_acceleration * ly - pitch_acceleration * lx
    fx = ax + gravity * sth
    fy = ay - gravity * sphi * cth
    fz = az - gravity * cphi * cth
    return np.arctan2(-fy, -fz), np.arctan2(fx, np.hypot(fy, fz))


def inclinometer_reading(sensor: Inclinometer, roll: ArrayLike, pitch: ArrayLike,
                         rng: np.random.Generator | None, **motion: ArrayLike) -> tuple:
    """Measured (roll, pitch) in rad: the hot path of :meth:`Inclinometer.measure` (no input checks).

    The noise of both angles comes from one ``rng.normal`` call of shape (2,) + broadcast shape
    (roll first).

    Parameters
    ----------
    sensor : Inclinometer
        The sensor (noise, bias, optional accelerometer lever arm).
    roll, pitch : array_like
        True roll and pitch, rad.
    rng : numpy.random.Generator or None
        The noise's source (None only for a noise-free sensor).
    **motion : array_like
        The keyword arguments of :func:`accelerometer_attitude` (speed m/s, yaw_rate rad/s,
        accelerations rad/s^2), used only when ``sensor.lever_arm`` is set.

    Returns
    -------
    tuple of two arrays
        Measured roll and pitch, rad.
    """
    w = None
    if sensor.is_random:
        w = rng.normal(0.0, 1.0, (2, *np.broadcast_shapes(*(np.shape(v) for v in (roll, pitch,
                                                                                  *motion.values())))))
    return inclinometer_model(sensor, roll, pitch, w, motion)


def inclinometer_model(sensor: Inclinometer, roll, pitch, w, motion) -> tuple:
    """The inclinometer's model for floats or arrays, with given standard-normal draws ``w`` (a pair, or
    None for the noise-free reading); ``motion`` a dict of :func:`accelerometer_attitude`'s keywords."""
    if sensor.lever_arm is not None:
        roll, pitch = accelerometer_attitude(roll, pitch, sensor.lever_arm, gravity=sensor.gravity, **motion)
    w_roll, w_pitch = (0.0, 0.0) if w is None else w
    return inclinometer_errors(roll, pitch, sensor.roll_bias, sensor.pitch_bias, sensor.roll_noise,
                               sensor.pitch_noise, w_roll, w_pitch, w is not None)


@formula
def inclinometer_errors(roll: float, pitch: float, roll_bias: float, pitch_bias: float, roll_noise: float,
                        pitch_noise: float, w_roll: float, w_pitch: float, noisy: bool) -> tuple:
    """Measured roll and pitch, rad: the angles plus their biases, plus sigma w when ``noisy``.

    Parameters
    ----------
    roll, pitch : float
        The angles the sensor senses (the true ones, or an accelerometer's), rad.
    roll_bias, pitch_bias : float
        Constant errors, rad (a zero bias is not added: the angle keeps its bits, -0.0 included).
    roll_noise, pitch_noise : float
        Standard deviations of the noise, rad.
    w_roll, w_pitch : float
        Standard normal numbers.
    noisy : bool
        Whether the noise is added.

    Returns
    -------
    tuple of two floats
        The measured roll and pitch, rad. (Only arithmetic and branches on the parameters: arrays
        pass through elementwise as well.)
    """
    if roll_bias != 0.0:
        roll = roll + roll_bias
    if pitch_bias != 0.0:
        pitch = pitch + pitch_bias
    if noisy:
        roll, pitch = roll + roll_noise * w_roll, pitch + pitch_noise * w_pitch
    return roll, pitch
