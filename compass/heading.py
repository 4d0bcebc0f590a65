"""From the ship's attitude to the compass heading: the electronic compass and its heading modes.

The chain (the theory pages 'The earth's magnetic field', 'Ship magnetism: Poisson's equations' and
'From field to compass heading', docs/theory/earth-field.md, docs/theory/poisson.md and
docs/theory/heading.md):

1. the earth's field in body axes, b = R_nb^T m_n, and the ship's magnetism, b' = (I + S) b + p, in
   the sensor's axes (:func:`sensor_field`);
2. the magnetometer's reading m of b' (:func:`compass.sensors.magnetometer_errors`) and the
   horizontal components of the mode (:func:`levelled_xy`):

   - ``"gimballed"``: the sensor sits on a level platform, so it reads b' rotated into the level
     frame with the TRUE roll and pitch; zeta_c = atan2(-m_y, m_x). A magnetic card behaves alike.
   - ``"strapdown"``: a body-fixed sensor without tilt compensation, zeta_c = atan2(-m_y, m_x) of the
     body-axis reading; it errs by the tilt of the vertical field as well.
   - ``"tilt-compensated"``: a body-fixed sensor whose reading is levelled with the roll and pitch of
     an inclinometer: Xh = m_x cos(theta) + (m_y sin(phi) + m_z cos(phi)) sin(theta),
     Yh = m_y cos(phi) - m_z sin(phi), zeta_c = atan2(-Yh, Xh).
   - ``"calibrated"``: an estimated ship magnetism is removed first,
     b = (I + S_est)^-1 (m - p_est), then tilt-compensated;

3. the heading, zeta_c = atan2(-Yh, Xh) (:func:`heading_of`).

Each step is a scalar formula (:mod:`compass.compiled`); :func:`compass_heading` and the per-mode
functions run them over a batch in compiled loops. The compass heading is MAGNETIC: measured from
magnetic north (zeta_c). Deviation is magnetic minus compass heading, zeta - zeta_c with
zeta = psi - D (D the declination, east +); the true heading the compass indicates is zeta_c + D
(:meth:`ElectronicCompass.true_heading`). Headings are returned in [-pi, pi).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import angles, generator
from .compiled import formula, gufunc
from .elementary import atan2, atan2_finite, sin_cos
from .field import EarthField
from .frames import body_to_level_xy, body_to_level_xyz, ned_to_body_xyz, wrap_angle
from .magnetism import ShipMagnetism, poisson_xyz, remove_magnetism_xyz
from .sensors import Inclinometer, Magnetometer, inclinometer_reading, magnetometer_errors, sensor_tuple

#: The heading modes of :class:`ElectronicCompass`.
MODES = ("gimballed", "strapdown", "tilt-compensated", "calibrated")
#: The modes' numbers in the compiled formulas (their places in MODES).
GIMBALLED, STRAPDOWN, TILT_COMPENSATED, CALIBRATED = range(4)
MODE_NUMBERS = {name: k for k, name in enumerate(MODES)}


# --- heading from a reading: one pure function per mode ----------------------------------------------
def heading_gimballed(mx: ArrayLike, my: ArrayLike, mz: ArrayLike | None = None) -> NDArray[np.float64]:
    """Heading from the reading of a level (gimballed) sensor, atan2(-m_y, m_x), rad in [-pi, pi).

    Computed as -atan2(m_y, m_x): the same angle, but it lands on -pi rather than +pi on the branch
    cut, so no wrap is needed.

    Parameters
    ----------
    mx, my, mz : array_like
        The reading in body axes, T (any common unit); ``mz`` is unused (accepted so that every
        mode takes a reading).

    Returns
    -------
    ndarray
        The compass heading zeta_c, rad in [-pi, pi).
    """
    return _heading_loop(my, mx)


def heading_strapdown(mx: ArrayLike, my: ArrayLike, mz: ArrayLike | None = None) -> NDArray[np.float64]:
    """Heading of an uncompensated body-fixed sensor, atan2(-m_y, m_x) of the body-axis reading, rad.

    The formula of :func:`heading_gimballed` applied to a reading that is not level: the tilt error
    of the vertical field stays in it.

    Parameters
    ----------
    mx, my, mz : array_like
        The reading in body axes, T (any common unit); ``mz`` is unused (accepted so that every
        mode takes a reading).

    Returns
    -------
    ndarray
        The compass heading zeta_c, rad in [-pi, pi).
    """
    return _heading_loop(my, mx)


def heading_tilt_compensated(mx: ArrayLike, my: ArrayLike, mz: ArrayLike, roll: ArrayLike,
                             pitch: ArrayLike) -> NDArray[np.float64]:
    """Heading from a body-axis reading levelled with roll and pitch, rad.

    The theory page 'From field to compass heading' (docs/theory/heading.md).

    Parameters
    ----------
    mx, my, mz : array_like
        The reading in body axes, T (any common unit).
    roll, pitch : array_like
        The roll and pitch used for the compensation (measured), rad.

    Returns
    -------
    ndarray
        The compass heading zeta_c = atan2(-Yh, Xh), rad in [-pi, pi).
    """
    return _tilt_compensated_loop(mx, my, mz, roll, pitch)


def heading_calibrated(mx: ArrayLike, my: ArrayLike, mz: ArrayLike, roll: ArrayLike, pitch: ArrayLike,
                       calibration: ShipMagnetism) -> NDArray[np.float64]:
    """Heading after removing an estimated magnetism, b = (I + S_est)^-1 (m - p_est), then levelling.

    Parameters
    ----------
    mx, my, mz : array_like
        The reading in body axes, T.
    roll, pitch : array_like
        The roll and pitch used for the compensation (measured), rad.
    calibration : ShipMagnetism
        The estimated magnetism (S_est dimensionless, p_est in T) to remove.

    Returns
    -------
    ndarray
        The compass heading zeta_c, rad in [-pi, pi).
    """
    x, y, z = remove_magnetism_xyz(mx, my, mz, *calibration.inverse_terms)
    return heading_tilt_compensated(x, y, z, roll, pitch)


# --- the whole chain ------------------------------------------------------------------------------------
def compass_heading(field: EarthField, magnetism: ShipMagnetism, magnetometer: Magnetometer, mode: str,
                    psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike,
                    rng: np.random.Generator | None = None, measured_roll: ArrayLike | None = None,
                    measured_pitch: ArrayLike | None = None,
                    calibration: ShipMagnetism | None = None) -> NDArray[np.float64]:
    """The compass heading for true attitudes: the pure, batched hot path (no input checks).

    Parameters
    ----------
    field : EarthField
        The earth's field.
    magnetism : ShipMagnetism
        The ship's magnetism at the sensor. Any object with ``is_none`` and ``poisson_terms`` (as
        ``ShipMagnetism.poisson_terms``, whose entries may be arrays broadcasting against the
        attitudes: one magnetism per ship) will do.
    magnetometer : Magnetometer
        The sensor.
    mode : str
        One of :data:`MODES` (checked by :class:`ElectronicCompass`, not here).
    psi, roll, pitch : array_like
        True heading, roll and pitch, rad, broadcast together.
    rng : numpy.random.Generator, optional
        Needed when the magnetometer has noise; one ``normal`` call per reading.
    measured_roll, measured_pitch : array_like, optional
        The inclinometer's angles for the tilt-compensated and calibrated modes, rad; the true
        angles when None (a perfect inclinometer).
    calibration : ShipMagnetism, optional
        The estimated magnetism removed in the calibrated mode (any object with ``inverse_terms``).

    Returns
    -------
    ndarray
        The compass (magnetic) heading, rad in [-pi, pi).
    """
    poisson, shape = poisson_row(magnetism, np.shape(psi), np.shape(roll), np.shape(pitch))
    nx = ny = nz = 0.0
    if magnetometer.noise > 0.0:
        nx, ny, nz = rng.normal(0.0, magnetometer.noise, (3, *shape))
    flags = switches(MODE_NUMBERS[mode], not magnetism.is_none)
    inverse = calibration.inverse_row if mode == "calibrated" else NO_TERMS
    return _compass_heading_loop(psi, roll, pitch, roll if measured_roll is None else measured_roll,
                                 pitch if measured_pitch is None else measured_pitch, nx, ny, nz, poisson,
                                 field.ned, magnetometer.terms, inverse, flags)


NO_TERMS = np.zeros(12)
"""Twelve zeros (read-only): the terms of no magnetism, or of no calibration."""
NO_TERMS.setflags(write=False)


@functools.lru_cache(maxsize=64)
def switches(mode: int, has_poisson: bool, levelled: bool = False, biased: bool = False) -> NDArray[np.int64]:
    """The compiled loops' switches as a read-only int64 array: the mode's number, then 1 or 0 for
    ship magnetism, levelling by an inclinometer and a biased inclinometer (compass.readings)."""
    flags = np.array([mode, has_poisson, levelled, biased], dtype=np.int64)
    flags.setflags(write=False)
    return flags


def poisson_row(magnetism: ShipMagnetism, *shapes: tuple[int, ...]) -> tuple:
    """The (..., 12) Poisson terms of ``magnetism`` for the compiled loops, and the broadcast shape of
    ``shapes`` and the terms' own (per-ship terms are arrays)."""
    if magnetism.is_none:
        return NO_TERMS, np.broadcast_shapes(*shapes)
    if isinstance(magnetism, ShipMagnetism):
        return magnetism.poisson_row, np.broadcast_shapes(*shapes)
    terms = magnetism.poisson_terms[0] + magnetism.poisson_terms[1]
    row = np.stack(np.broadcast_arrays(*(np.asarray(t, dtype=np.float64) for t in terms)), axis=-1)
    return row, np.broadcast_shapes(*shapes, row.shape[:-1])


# --- the formulas of the chain ------------------------------------------------------------------------------
@formula
def sensor_field(north: float, east: float, down: float, cpsi: float, spsi: float, cphi: float, sphi: float,
                 cth: float, sth: float, poisson: tuple, has_poisson: bool, gimballed: bool) -> tuple:
    """The field the magnetometer senses, in its axes: the first half of the chain.

    Parameters
    ----------
    north, east, down : float
        The earth's field in NED, T.
    cpsi, spsi, cphi, sphi, cth, sth : float
        Cosines and sines of the true heading, roll and pitch.
    poisson : tuple of 12 floats
        The ship's magnetism: I + S row-major (dimensionless), then P, Q, R (T).
    has_poisson : bool
        Whether to apply it (else the earth's field alone).
    gimballed : bool
        The sensor sits on a level platform: the field is rotated into the level frame with the true
        roll and pitch.

    Returns
    -------
    tuple of three floats
        b' = (I + S) R_nb^T m_n + p in the sensor's axes, T.
    """
    bx, by, bz = ned_to_body_xyz(north, east, down, cpsi, spsi, cphi, sphi, cth, sth)
    if has_poisson:
        bx, by, bz = poisson_xyz(bx, by, bz, _matrix(poisson), _offset(poisson))
    if gimballed:
        bx, by, bz = body_to_level_xyz(bx, by, bz, cphi, sphi, cth, sth)
    return bx, by, bz


@formula
def upright_field(north: float, east: float, down: float, cpsi: float, spsi: float, poisson: tuple,
                  has_poisson: bool) -> tuple:
    """:func:`sensor_field` of the level ship, roll = pitch = 0 (no gimbal then either).

    The rotations by roll and pitch are the identity and skipped: the result equals the full
    formula's but for the sign of an exact zero.

    Parameters
    ----------
    north, east, down : float
        The earth's field in NED, T.
    cpsi, spsi : float
        Cosine and sine of the true heading.
    poisson : tuple of 12 floats
        I + S row-major, then P, Q, R (T).
    has_poisson : bool
        Whether to apply it.

    Returns
    -------
    tuple of three floats
        The field at the sensor of the level ship, body axes, T.
    """
    bx, by, bz = cpsi * north + spsi * east, cpsi * east - spsi * north, down
    if has_poisson:
        bx, by, bz = poisson_xyz(bx, by, bz, _matrix(poisson), _offset(poisson))
    return bx, by, bz


@formula
def levelled_xy(bx: float, by: float, bz: float, nx: float, ny: float, nz: float, sensor: tuple, mode: int,
                inverse: tuple, level: bool, angles: tuple) -> tuple:
    """The second half of the chain: the magnetometer's reading and the (Xh, Yh) of the mode.

    Parameters
    ----------
    bx, by, bz : float
        The sensed field (:func:`sensor_field`), T.
    nx, ny, nz : float
        The magnetometer's noise, T.
    sensor : tuple
        The magnetometer (:func:`compass.sensors.magnetometer_errors`).
    mode : int
        GIMBALLED .. CALIBRATED.
    inverse : tuple of 12 floats
        The calibrated mode's (I + S_est)^-1 row-major, then P_est, Q_est, R_est (T).
    level : bool
        Whether the tilt-compensated and calibrated modes level the reading (False: the ship is
        level, no rotation).
    angles : tuple of 4 floats
        (cos phi, sin phi, cos theta, sin theta) of the roll and pitch that level it.

    Returns
    -------
    tuple of two floats
        Xh, Yh, T: the reading's x and y (the gimballed and strapdown modes), else the levelled ones.
    """
    mx, my, mz = magnetometer_errors(bx, by, bz, nx, ny, nz, sensor)
    if mode == TILT_COMPENSATED or mode == CALIBRATED:
        if mode == CALIBRATED:
            mx, my, mz = remove_magnetism_xyz(mx, my, mz, _matrix(inverse), _offset(inverse))
        if level:
            mx, my = body_to_level_xy(mx, my, mz, angles[0], angles[1], angles[2], angles[3])
    return mx, my


@formula
def heading_of(x: float, y: float) -> float:
    """The heading zeta_c = atan2(-Yh, Xh) of horizontal components.

    Parameters
    ----------
    x, y : float
        Xh and Yh (any common unit).

    Returns
    -------
    float
        zeta_c, rad in [-pi, pi): computed as -atan2(Yh, Xh), the same angle but -pi rather than
        +pi on the branch cut, so no wrap is needed (compass.elementary.atan2: plain arithmetic within
        1 ulp of libm's, libm's for infinities and nan).
    """
    return -atan2(y, x)


@formula
def heading_of_finite(x: float, y: float) -> float:
    """:func:`heading_of` of finite components, in arithmetic and selects only (a compiled loop of it
    vectorises; compass.elementary.atan2_finite).

    Parameters
    ----------
    x, y : float
        Xh and Yh, finite (any common unit).

    Returns
    -------
    float
        zeta_c, rad in [-pi, pi): the same bits as :func:`heading_of`.
    """
    return -atan2_finite(y, x)


@formula
def cos_sin(roll: float, pitch: float) -> tuple:
    """The levelling's numbers (compass.elementary.sin_cos of each angle).

    Parameters
    ----------
    roll, pitch : float
        rad.

    Returns
    -------
    tuple of four floats
        (cos roll, sin roll, cos pitch, sin pitch).
    """
    sr, cr = sin_cos(roll)
    sp, cp = sin_cos(pitch)
    return cr, sr, cp, sp


@formula
def _matrix(terms: tuple) -> tuple:
    t = terms
    return t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8]


@formula
def _offset(terms: tuple) -> tuple:
    return terms[9], terms[10], terms[11]


@formula
def terms_tuple(row) -> tuple:
    """The 12 numbers of a row of terms as a tuple.

    Parameters
    ----------
    row : sequence of 12 floats
        e.g. :attr:`compass.ShipMagnetism.poisson_row`.

    Returns
    -------
    tuple of 12 floats
    """
    r = row
    return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11]


# --- the compiled loops of the numpy API --------------------------------------------------------------------
@gufunc(["void(f8, f8, f8[:])"], "(),()->()")
def _heading_loop(y, x, out):
    out[0] = heading_of(x, y)


@gufunc(["void(f8, f8, f8, f8, f8, f8[:])"], "(),(),(),(),()->()")
def _tilt_compensated_loop(mx, my, mz, roll, pitch, out):
    c = cos_sin(roll, pitch)
    x, y = body_to_level_xy(mx, my, mz, c[0], c[1], c[2], c[3])
    out[0] = heading_of(x, y)


@gufunc(["void(f8, f8, f8, f8, f8, f8, f8, f8, f8[:], f8[:], f8[:], f8[:], i8[:], f8[:])"],
        "(),(),(),(),(),(),(),(),(t),(f),(s),(t),(w)->()")
def _compass_heading_loop(psi, roll, pitch, m_roll, m_pitch, nx, ny, nz, poisson, ned, terms, inverse, flags,
                          out):
    mode = flags[0]
    t = cos_sin(roll, pitch)
    spsi, cpsi = sin_cos(psi)
    b = sensor_field(ned[0], ned[1], ned[2], cpsi, spsi, t[0], t[1], t[2], t[3],
                     terms_tuple(poisson), flags[1] != 0, mode == GIMBALLED)
    x, y = levelled_xy(b[0], b[1], b[2], nx, ny, nz, sensor_tuple(terms), mode, terms_tuple(inverse), True,
                       cos_sin(m_roll, m_pitch))
    out[0] = heading_of(x, y)


def _broadcast_shape(**arrays: ArrayLike) -> tuple[int, ...]:
    """The broadcast shape of the named arrays, or a ValueError naming them and their shapes."""
    shapes = {name: np.shape(a) for name, a in arrays.items()}
    first, *rest = shapes.values()
    if all(s == first for s in rest):
        return first
    try:
        return np.broadcast_shapes(*shapes.values())
    except ValueError:
        raise ValueError(f"{', '.join(shapes)} must broadcast together, got shapes {shapes}") from None


class CompassReading(NamedTuple):
    """One reading of an :class:`ElectronicCompass`: arrays of the broadcast shape, rad.

    Parameters
    ----------
    heading : ndarray
        Compass (magnetic) heading zeta_c in [-pi, pi), rad.
    roll : ndarray
        Roll as the inclinometer measured it (the true roll when there is no inclinometer), rad.
    pitch : ndarray
        Pitch as the inclinometer measured it (the true pitch when there is no inclinometer), rad.
    """

    heading: NDArray[np.float64]
    """Compass (magnetic) heading zeta_c in [-pi, pi)."""
    roll: NDArray[np.float64]
    """Roll as the inclinometer measured it (the true roll when there is no inclinometer)."""
    pitch: NDArray[np.float64]
    """Pitch as the inclinometer measured it (the true pitch when there is no inclinometer)."""


@dataclass(frozen=True)
class ElectronicCompass:
    """A three-axis electronic compass on a ship.

    Parameters
    ----------
    field : EarthField
        The earth's field where the ship is.
    magnetism : ShipMagnetism
        The ship's magnetism at the sensor (``ShipMagnetism.none()`` for none).
    magnetometer : Magnetometer
        The magnetometer.
    inclinometer : Inclinometer, optional
        The roll and pitch reference of the tilt-compensated and calibrated modes; None means a
        perfect one (the true angles).
    mode : str, optional
        "gimballed", "strapdown", "tilt-compensated" (default) or "calibrated".
    calibration : ShipMagnetism, optional
        The estimated magnetism the calibrated mode removes; required in that mode, refused otherwise.

    Notes
    -----
    :meth:`heading` is the MAGNETIC compass heading zeta_c; add :attr:`declination` (or call
    :meth:`true_heading`) for the true heading the compass indicates.
    """

    field: EarthField
    magnetism: ShipMagnetism
    magnetometer: Magnetometer
    inclinometer: Inclinometer | None = None
    mode: str = "tilt-compensated"
    calibration: ShipMagnetism | None = None

    def __post_init__(self) -> None:
        kinds = (("field", EarthField), ("magnetism", ShipMagnetism), ("magnetometer", Magnetometer))
        for name, cls in kinds:
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        if self.inclinometer is not None and not isinstance(self.inclinometer, Inclinometer):
            raise TypeError("inclinometer must be an Inclinometer or None, got "
                            f"{type(self.inclinometer).__name__}")
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if self.mode == "calibrated":
            if not isinstance(self.calibration, ShipMagnetism):
                raise TypeError("calibration must be a ShipMagnetism (the estimated magnetism) in mode "
                                f"'calibrated', got {type(self.calibration).__name__}")
        elif self.calibration is not None:
            raise ValueError(f"calibration is used only in mode 'calibrated', got mode {self.mode!r} "
                             "with a calibration")

    @property
    def declination(self) -> float:
        """The field's declination D, rad (east +): true heading = magnetic heading + D."""
        return self.field.declination

    @property
    def uses_inclinometer(self) -> bool:
        """True when the mode levels the reading with measured angles and an inclinometer is fitted."""
        return self.inclinometer is not None and self.mode in ("tilt-compensated", "calibrated")

    def read(self, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike, rng: np.random.Generator | None = None,
             *, speed: ArrayLike = 0.0, yaw_rate: ArrayLike = 0.0, yaw_acceleration: ArrayLike = 0.0,
             roll_acceleration: ArrayLike = 0.0, pitch_acceleration: ArrayLike = 0.0) -> CompassReading:
        """One reading of the compass and its inclinometer for true attitudes (batched, broadcast).

        Parameters
        ----------
        psi, roll, pitch : array_like
            True heading, roll and pitch, rad.
        rng : numpy.random.Generator, optional
            Required when a sensor has noise. The inclinometer draws first, then the magnetometer.
        speed, yaw_rate, yaw_acceleration, roll_acceleration, pitch_acceleration : array_like
            The ship's motion (m/s, rad/s, rad/s^2), for an accelerometer-based inclinometer only.

        Returns
        -------
        CompassReading
            (heading, measured roll, measured pitch), rad, float64 arrays of the broadcast shape.
        """
        psi, roll, pitch = angles("psi", psi), angles("roll", roll), angles("pitch", pitch)
        shape = _broadcast_shape(psi=psi, roll=roll, pitch=pitch)
        incl = self.inclinometer
        if incl is not None and incl.is_random and np.shape(roll) != shape:
            # The inclinometer draws one noise value per attitude, so it needs the full shape.
            roll = np.broadcast_to(roll, shape)
        rng = generator("rng", rng, self.magnetometer.is_random or (incl is not None and incl.is_random))
        if incl is None:
            m_roll, m_pitch = roll, pitch
        else:
            motion = {}
            if incl.is_accelerometer:
                motion = {n: angles(n, v, unit) for n, v, unit in (
                    ("speed", speed, "m/s"), ("yaw_rate", yaw_rate, "rad/s"),
                    ("yaw_acceleration", yaw_acceleration, "rad/s^2"),
                    ("roll_acceleration", roll_acceleration, "rad/s^2"),
                    ("pitch_acceleration", pitch_acceleration, "rad/s^2"))}
            m_roll, m_pitch = inclinometer_reading(incl, roll, pitch, rng, **motion)
        levelled = self.uses_inclinometer
        heading = compass_heading(self.field, self.magnetism, self.magnetometer, self.mode, psi, roll, pitch,
                                  rng, m_roll if levelled else None, m_pitch if levelled else None,
                                  self.calibration)
        return CompassReading(*(np.array(v, dtype=np.float64) if np.shape(v) == shape
                                else np.array(np.broadcast_to(v, shape), dtype=np.float64)
                                for v in (heading, m_roll, m_pitch)))

    def heading(self, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike,
                rng: np.random.Generator | None = None, **motion: ArrayLike) -> NDArray[np.float64] | float:
        """The compass (magnetic) heading zeta_c, rad in [-pi, pi), batched and broadcast.

        ``motion`` takes the keyword arguments of :meth:`read` (speed, yaw_rate, ...). A Python float
        for scalar input.
        """
        h = self.read(psi, roll, pitch, rng, **motion).heading
        return float(h) if np.ndim(h) == 0 else h

    def true_heading(self, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike,
                     rng: np.random.Generator | None = None,
                     **motion: ArrayLike) -> NDArray[np.float64] | float:
        """The true heading the compass indicates, zeta_c + D, wrapped to [-pi, pi), rad."""
        return wrap_angle(self.read(psi, roll, pitch, rng, **motion).heading + self.declination)

    def deviation(self, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike,
                  rng: np.random.Generator | None = None,
                  **motion: ArrayLike) -> NDArray[np.float64] | float:
        """Deviation, magnetic minus compass heading, (psi - D) - zeta_c wrapped to [-pi, pi), rad, east +."""
        zeta_c = self.read(psi, roll, pitch, rng, **motion).heading
        return wrap_angle(np.asarray(psi, dtype=np.float64) - self.declination - zeta_c)
