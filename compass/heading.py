"""From the ship's attitude to the compass heading: the electronic compass and its heading modes.

The chain (all pure batched functions; the theory pages 'The earth's magnetic field',
'Ship magnetism: Poisson's equations' and 'From field to compass heading', docs/theory/earth-field.md,
docs/theory/poisson.md and docs/theory/heading.md):

1. the earth's field in body axes, b = R_nb^T m_n (:func:`compass.field.body_field_xyz`);
2. the ship's magnetism, b' = (I + S) b + p (:func:`compass.magnetism.poisson_xyz`);
3. the magnetometer's reading m of b' in its own axes (:func:`compass.sensors.magnetometer_xyz`);
4. the heading from the reading, by mode:

   - ``"gimballed"``: the sensor sits on a level platform, so it reads b' rotated into the level
     frame with the TRUE roll and pitch; zeta_c = atan2(-m_y, m_x). A magnetic card behaves alike.
   - ``"strapdown"``: a body-fixed sensor without tilt compensation, zeta_c = atan2(-m_y, m_x) of the
     body-axis reading; it errs by the tilt of the vertical field as well.
   - ``"tilt-compensated"``: a body-fixed sensor whose reading is levelled with the roll and pitch of
     an inclinometer: Xh = m_x cos(theta) + (m_y sin(phi) + m_z cos(phi)) sin(theta),
     Yh = m_y cos(phi) - m_z sin(phi), zeta_c = atan2(-Yh, Xh).
   - ``"calibrated"``: an estimated ship magnetism is removed first,
     b = (I + S_est)^-1 (m - p_est), then tilt-compensated.

The compass heading is MAGNETIC: measured from magnetic north (zeta_c). Deviation is
magnetic minus compass heading, zeta - zeta_c with zeta = psi - D (D the declination, east +); the
true heading the compass indicates is zeta_c + D (:meth:`ElectronicCompass.true_heading`).
Headings are returned in [-pi, pi).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import angles, generator
from ._fastpath import columns, size, small_shape, terms_columns
from .field import EarthField
from .frames import body_to_level_xy, body_to_level_xyz, ned_to_body_xyz, wrap_angle
from .magnetism import ShipMagnetism, poisson_xyz, remove_magnetism_xyz
from .sensors import Inclinometer, Magnetometer, inclinometer_reading, magnetometer_apply, magnetometer_xyz

#: The heading modes of :class:`ElectronicCompass`.
MODES = ("gimballed", "strapdown", "tilt-compensated", "calibrated")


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
    return -np.arctan2(my, mx)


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
    return -np.arctan2(my, mx)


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
    xh, yh = body_to_level_xy(mx, my, mz, np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch))
    return -np.arctan2(yh, xh)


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
    poisson = None if magnetism.is_none else magnetism.poisson_terms[0] + magnetism.poisson_terms[1]
    inverse = calibration.inverse_terms[0] + calibration.inverse_terms[1] if mode == "calibrated" else None
    shape = small_shape(psi, roll, pitch, measured_roll, measured_pitch)
    if shape is not None:
        heading = _small_batch(shape, field, poisson, magnetometer, mode, psi, roll, pitch, rng,
                               measured_roll, measured_pitch, inverse)
        if heading is not None:
            return heading
    # A large batch: numpy arithmetic on whole arrays.
    cphi, sphi, cth, sth = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    level = (cphi, sphi, cth, sth)
    if measured_roll is not None or measured_pitch is not None:
        level = (cphi if measured_roll is None else np.cos(measured_roll),
                 sphi if measured_roll is None else np.sin(measured_roll),
                 cth if measured_pitch is None else np.cos(measured_pitch),
                 sth if measured_pitch is None else np.sin(measured_pitch))
    mx, my = _heading_chain(field, poisson, magnetometer, mode, np.cos(psi), np.sin(psi), cphi, sphi, cth,
                            sth, level, inverse, None, rng)
    # -atan2(y, x) is atan2(-y, x) but lands on -pi, not +pi, on the branch cut: [-pi, pi), no wrap.
    return -np.arctan2(my, mx)


def _small_batch(shape, field, poisson, magnetometer, mode, psi, roll, pitch, rng, measured_roll,
                 measured_pitch, inverse):
    """compass_heading for a small batch: element by element on Python floats (see compass._fastpath).

    The trigonometry runs in numpy on the stacked angles of the whole batch and the final arctan2 on
    the stacked components, so every number is the one the large-batch path computes, bit for bit
    (Python's float arithmetic and numpy's elementwise arithmetic round alike). The magnetometer's
    noise is drawn in the same single call as for a large batch. None when an input does not fit.
    """
    n = size(shape)
    given = [v for v in (psi, roll, pitch, measured_roll, measured_pitch) if v is not None]
    if n == 1:
        # small_shape has checked that every array holds one number.
        flat = [v.item() if type(v) is np.ndarray else float(v) for v in given]
    else:
        cols = [columns(v, shape, n) for v in given]
        if None in cols:
            return None
        flat = [x for c in cols for x in c]
    per_poisson = None if poisson is None else terms_columns(poisson, shape, n)
    per_inverse = None if inverse is None else terms_columns(inverse, shape, n)
    if (poisson is not None and per_poisson is None) or (inverse is not None and per_inverse is None):
        return None
    # One numpy call each for all the cosines and sines: the same loops as on a large batch.
    stacked = np.array(flat)
    cosines, sines = np.cos(stacked).tolist(), np.sin(stacked).tolist()
    noise = None
    if magnetometer.noise > 0.0:
        noise = rng.normal(0.0, magnetometer.noise, (3, *shape)).reshape(3, n).tolist()
    # Offsets of roll and pitch for the levelling: the measured angles when given, else the true.
    k_roll = 3 * n if measured_roll is not None else n
    k_pitch = ((4 if measured_roll is not None else 3) * n) if measured_pitch is not None else 2 * n
    mx, my = [0.0] * n, [0.0] * n
    for i in range(n):
        level = (cosines[k_roll + i], sines[k_roll + i], cosines[k_pitch + i], sines[k_pitch + i])
        mx[i], my[i] = _heading_chain(
            field, None if per_poisson is None else per_poisson[i], magnetometer, mode, cosines[i],
            sines[i], cosines[n + i], sines[n + i], cosines[2 * n + i], sines[2 * n + i], level,
            None if per_inverse is None else per_inverse[i],
            None if noise is None else (noise[0][i], noise[1][i], noise[2][i]), None)
    if n == 1:
        heading = -np.arctan2(my[0], mx[0])
        return np.array((heading,)).reshape(shape) if shape else heading
    return (-np.arctan2(np.array(my), np.array(mx))).reshape(shape)


def _heading_chain(field, poisson, magnetometer, mode, cpsi, spsi, cphi, sphi, cth, sth, level, inverse,
                   noise, rng) -> tuple:
    """The chain of :func:`compass_heading` from the attitude's cosines and sines to (Xh, Yh).

    One element on Python floats (noise given) or whole arrays (noise drawn from ``rng``).
    ``poisson`` and ``inverse`` are the 12 terms (9 matrix entries, then P, Q, R) or None; ``level``
    holds the cosines and sines of the roll and pitch used for tilt compensation.
    """
    b = sensor_field((field.north, field.east, field.vertical), poisson, mode, cpsi, spsi, cphi, sphi, cth,
                     sth)
    return levelled_reading(magnetometer, mode, *b, level, inverse, noise, rng)


def sensor_field(ned, poisson, mode, cpsi, spsi, cphi, sphi, cth, sth) -> tuple:
    """First half of the chain: the field the magnetometer senses, in its axes (floats or arrays).

    The earth's field ``ned`` (north, east, down components, T) in body axes for the attitude's
    cosines and sines, plus the ship's magnetism (``poisson``: 12 terms or None), rotated into the
    level frame with the true roll and pitch in the gimballed mode. The noise-free and the measured
    reading of one attitude share it. ``cphi`` None stands for the level ship (roll = pitch = 0):
    the rotations by roll and pitch are then skipped (they are the identity; the result equals the
    full formula's with cos = 1, sin = 0 except for the sign of an exact zero).
    """
    north, east, down = ned
    if cphi is None:
        bx, by, bz = cpsi * north + spsi * east, cpsi * east - spsi * north, down
    else:
        bx, by, bz = ned_to_body_xyz(north, east, down, cpsi, spsi, cphi, sphi, cth, sth)
    if poisson is not None:
        bx, by, bz = poisson_xyz(bx, by, bz, poisson[:9], poisson[9:])
    if mode == "gimballed" and cphi is not None:
        # The platform keeps the sensor level: it reads the total field in the level frame.
        bx, by, bz = body_to_level_xyz(bx, by, bz, cphi, sphi, cth, sth)
    return bx, by, bz


def levelled_reading(magnetometer, mode, bx, by, bz, level, inverse, noise, rng) -> tuple:
    """Second half of the chain: the magnetometer's reading of (bx, by, bz) and (Xh, Yh) of the mode.

    ``noise`` (three floats or arrays, T, or None) is added as given; else, when ``rng`` is given,
    drawn from it in one call. The calibrated mode removes ``inverse`` (12 terms) before levelling
    with ``level`` (cosines and sines of the roll and pitch used for tilt compensation; None: level
    already, no rotation).
    """
    if rng is not None:
        mx, my, mz = magnetometer_xyz(magnetometer, bx, by, bz, rng)
    else:
        mx, my, mz = magnetometer_apply(magnetometer, bx, by, bz, noise)
    if mode == "tilt-compensated" or mode == "calibrated":
        if mode == "calibrated":
            mx, my, mz = remove_magnetism_xyz(mx, my, mz, inverse[:9], inverse[9:])
        if level is not None:
            mx, my = body_to_level_xy(mx, my, mz, *level)
    return mx, my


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
