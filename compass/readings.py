"""Three readings of the compass in one batched call: what the co-simulation's step computes.

A simulation that reports the compass's errors needs, at each step and for each ship, three
compass headings at the same true heading psi:

1. the MEASURED heading: the ship's attitude (psi, roll, pitch), the magnetometer's and the
   inclinometer's noise;
2. the NOISE-FREE heading at the same attitude (the sensors' noise set to zero; their biases,
   scale errors, range and resolution kept);
3. the NOISE-FREE UPRIGHT heading: the level ship (roll = pitch = 0, at rest) at the same psi.

(3) gives the deviation now, magnetic minus compass heading (the theory page 'Deviation
coefficients', docs/theory/deviation.md), and (2) minus (3) the heeling error now (the theory page
'Heeling error', docs/theory/heeling-error.md). :func:`compass_readings` computes all three with THE
chain of :mod:`compass.heading` (its two halves, :func:`compass.heading.sensor_field`: the earth's
field in body axes and Poisson's equations; :func:`compass.heading.levelled_reading`: the
magnetometer and the heading of the mode), taking each cosine and sine once and sharing the heeled
sensor field between (1) and (2). Arrays (one element per ship) and Python floats (one ship) run the
same code; floats take numpy's trigonometry on the stacked angles, so a ship's readings are the same
bit for bit whether it is computed alone or in a batch of any size.

The environments run these readings compiled (envs/kernel.py, for speed); this function is the numpy
form that the compiled step is tested against, and the one to call from numpy code.

The sensors' noise is given as pre-drawn standard normal numbers (one column per ship), so the
caller decides where random numbers come from (a vectorised environment draws them per ship
from that ship's own Generator). :class:`PresampledNormal` hands them to the sensor
functions of compass.sensors in place of a Generator: they draw all their noise in one
``normal(loc, scale, size)`` call, which it answers as numpy's Generator does (the magnetometer's
noise, sigma z, goes to compass.sensors.magnetometer_apply directly).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .field import EarthField
from .frames import cos_sin
from .heading import levelled_reading, sensor_field
from .magnetism import ShipMagnetism
from .sensors import Inclinometer, Magnetometer, inclinometer_model, inclinometer_reading

#: Standard-normal inputs per ship: magnetometer x, y, z, inclinometer roll, pitch.
NOISE_ROWS = 5


class PresampledNormal:
    """Pre-drawn standard normal numbers in place of a numpy Generator, for compass.sensors.

    compass.sensors.magnetometer_xyz and inclinometer_reading draw all their noise in ONE
    ``rng.normal(loc, scale, size)`` call. This object answers it with ``loc + scale * z``, as
    numpy's Generator computes a normal draw from a standard normal one, so a reading made with
    these numbers equals, bit for bit, one made with a Generator whose standard normal draws
    they are.

    Parameters
    ----------
    z : ndarray
        Standard normal numbers, of the shape the sensor function will ask for.
    """

    __slots__ = ("z",)

    def __init__(self, z: NDArray[np.float64]) -> None:
        self.z = z

    def normal(self, loc: float, scale: float, size: Sequence[int] | int) -> NDArray[np.float64]:
        """``loc + scale * z``; ``size`` must be the shape of ``z``."""
        shape = (size,) if isinstance(size, int) else tuple(size)
        if shape != self.z.shape:
            raise ValueError(f"size {shape} asked of a PresampledNormal holding shape {self.z.shape}")
        return loc + scale * self.z


class CompassReadings(NamedTuple):
    """The three compass headings (magnetic, rad in [-pi, pi)) and the measured attitude, each (N,)."""

    heading: NDArray[np.float64]
    """Measured compass heading zeta_c (with the sensors' noise)."""
    heading_noise_free: NDArray[np.float64]
    """Compass heading at the same attitude without the sensors' noise."""
    heading_upright: NDArray[np.float64]
    """Compass heading of the level ship at rest at the same true heading, without noise."""
    roll: NDArray[np.float64]
    """Roll as the inclinometer measured it (the true roll without an inclinometer)."""
    pitch: NDArray[np.float64]
    """Pitch as the inclinometer measured it."""


@functools.lru_cache(maxsize=64)
def upright_angles(inclinometer: Inclinometer | None) -> tuple[float, float]:
    """The noise-free (roll, pitch) reading of an inclinometer on a level ship at rest, rad: its biases."""
    if inclinometer is None:
        return 0.0, 0.0
    rng = PresampledNormal(np.zeros(2)) if inclinometer.is_random else None
    r, p = inclinometer_reading(inclinometer, 0.0, 0.0, rng)
    return float(r), float(p)


@functools.lru_cache(maxsize=64)
def upright_level(inclinometer: Inclinometer | None) -> tuple[float, float, float, float]:
    """Cosines and sines (roll, then pitch) of :func:`upright_angles`: the levelling of the upright case."""
    r, p = upright_angles(inclinometer)
    return float(np.cos(r)), float(np.sin(r)), float(np.cos(p)), float(np.sin(p))


def compass_readings(field: EarthField, magnetism: ShipMagnetism, magnetometer: Magnetometer,
                     inclinometer: Inclinometer | None, mode: str, psi: NDArray[np.float64] | float,
                     roll: NDArray[np.float64] | float, pitch: NDArray[np.float64] | float,
                     noise: NDArray[np.float64] | Sequence[float] | None = None,
                     calibration: ShipMagnetism | None = None, **motion: ArrayLike) -> CompassReadings:
    """Measured, noise-free and noise-free upright compass headings of N ships (pure, batched).

    Parameters
    ----------
    field : EarthField
        The earth's field.
    magnetism : ShipMagnetism
        The ship's magnetism; or any object with ``is_none`` and ``poisson_terms`` whose entries
        are all floats, or all arrays of shape (N,) (one magnetism per ship).
    magnetometer : Magnetometer
    inclinometer : Inclinometer or None
        The roll and pitch reference of the tilt-compensated and calibrated modes (None: a
        perfect one, the true angles). Its reading is returned in every mode.
    mode : str
        One of compass.MODES (not checked here: the hot path).
    psi, roll, pitch : ndarray, shape (N,), or Python floats
        True heading, roll and pitch, rad. Python floats (one ship) take the same arithmetic on
        floats and return floats, equal bit for bit to a one-element array's results.
    noise : ndarray, shape (5, N), or a sequence of (at least) 5 floats for float input, optional
        Standard normal numbers for the magnetometer's x, y, z and the inclinometer's roll and
        pitch noise; required when a sensor has noise, unused otherwise.
    calibration : ShipMagnetism, optional
        The estimated magnetism the calibrated mode removes.
    **motion : array_like
        speed, yaw_rate, yaw_acceleration, roll_acceleration, pitch_acceleration for an
        accelerometer-based inclinometer (floats or (N,) arrays); the upright case is at rest.

    Returns
    -------
    CompassReadings
        heading and heading_noise_free equal compass_heading(field, magnetism, magnetometer, mode,
        psi, roll, pitch, rng, measured_roll, measured_pitch, calibration) with and without the
        noise (and with the inclinometer's reading with and without its noise); heading_upright
        equals it at roll = pitch = 0 without noise, the inclinometer reading its biases.

    Notes
    -----
    The three cases run compass.heading's chain (:func:`compass.heading.sensor_field`, then
    :func:`compass.heading.levelled_reading`): the measured and the noise-free reading share the
    heeled sensor field, and every cosine and sine is taken once. For float input the
    cosines and sines are numpy's (:func:`compass.frames.cos_sin`) and the arctangents numpy's on
    the stacked components, so that floats and arrays give the same bits whatever the batch (a
    vectorised environment's ships equal single ones).
    """
    one = type(psi) is float
    n = 1 if one else psi.shape[0]
    random_mag = magnetometer.noise > 0.0
    random_incl = inclinometer is not None and inclinometer.is_random
    if random_mag or random_incl:
        ok = (noise is not None and len(noise) >= NOISE_ROWS) if one else np.shape(noise) == (NOISE_ROWS, n)
        if not ok:
            raise ValueError(f"noise must be an array of shape ({NOISE_ROWS}, {n}) of standard normal "
                             f"numbers (or {NOISE_ROWS} floats for float input) when a sensor has noise, got "
                             f"{None if noise is None else np.shape(noise)}")
    # The inclinometer: the measured reading, and the noise-free one where it differs from the truth.
    biased = False
    if inclinometer is None:
        m_roll, m_pitch = roll, pitch
    else:
        w = (noise[3], noise[4]) if random_incl else None
        m_roll, m_pitch = inclinometer_model(inclinometer, roll, pitch, w, motion)
        biased = bool(inclinometer.is_accelerometer or inclinometer.roll_bias or inclinometer.pitch_bias)
        if biased:
            l_roll, l_pitch = inclinometer_model(inclinometer, roll, pitch, None, motion)
    levelled = inclinometer is not None and mode in ("tilt-compensated", "calibrated")
    angles = [psi, roll, pitch]
    if levelled:
        angles += [m_roll, m_pitch, l_roll, l_pitch] if biased else [m_roll, m_pitch]
    if one:  # numpy's cos and sin of the angles: the numbers of an array, bit for bit
        cos, sin = cos_sin(angles)
    else:
        cos, sin = [np.cos(v) for v in angles], [np.sin(v) for v in angles]
    true_level = (cos[1], sin[1], cos[2], sin[2])
    if levelled:
        level_m = (cos[3], sin[3], cos[4], sin[4])
        level_nf = (cos[5], sin[5], cos[6], sin[6]) if biased else true_level
        level_up = upright_level(inclinometer) if biased else None  # None: level, no rotation
    else:
        level_m = level_nf = true_level
        level_up = None
    poisson = None
    if not magnetism.is_none:
        poisson = magnetism.poisson_terms[0] + magnetism.poisson_terms[1]
        if one and type(poisson[0]) is np.ndarray:
            poisson = tuple(v.item() if type(v) is np.ndarray else v for v in poisson)
    inverse = calibration.inverse_terms[0] + calibration.inverse_terms[1] if mode == "calibrated" else None
    ned = (field.north, field.east, field.vertical)
    heeled = sensor_field(ned, poisson, mode, cos[0], sin[0], cos[1], sin[1], cos[2], sin[2])
    upright = sensor_field(ned, poisson, mode, cos[0], sin[0], None, None, None, None)  # the level ship
    w = None
    if random_mag:  # as a Generator's normal(0, sigma) would give them: 0 + sigma z
        sigma = magnetometer.noise
        w = (0.0 + sigma * noise[0], 0.0 + sigma * noise[1], 0.0 + sigma * noise[2])
    mx, my = levelled_reading(magnetometer, mode, *heeled, level_m, inverse, w, None)
    fx, fy = levelled_reading(magnetometer, mode, *heeled, level_nf, inverse, None, None)
    ux, uy = levelled_reading(magnetometer, mode, *upright, level_up, inverse, None, None)
    # -atan2(y, x) as compass_heading: [-pi, pi) without a wrap
    if one:  # numpy's arctan2 (math.atan2 differs in the last bit for some arguments)
        h = np.arctan2(np.array((my, fy, uy)), np.array((mx, fx, ux))).tolist()
        return CompassReadings(-h[0], -h[1], -h[2], m_roll, m_pitch)
    return CompassReadings(-np.arctan2(my, mx), -np.arctan2(fy, fx), -np.arctan2(uy, ux), m_roll, m_pitch)
