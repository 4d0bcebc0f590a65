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
'Heeling error', docs/theory/heeling-error.md). :func:`three_headings` is the formula of one ship,
the chain of :mod:`compass.heading` (:func:`compass.heading.sensor_field`,
:func:`compass.heading.levelled_xy`) with each cosine and sine taken once and the heeled sensor field
shared between (1) and (2); :func:`compass_readings` runs it over a batch, and the environments'
compiled step inlines it.

The sensors' noise is given as pre-drawn standard normal numbers (one column per ship), so the
caller decides where random numbers come from. :class:`PresampledNormal` hands such numbers to the
sensor functions of compass.sensors in place of a Generator.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compiled import formula, gufunc
from .elementary import sin_cos
from .field import EarthField
from .heading import (
    GIMBALLED,
    MODE_NUMBERS,
    NO_TERMS,
    cos_sin,
    heading_of,
    levelled_xy,
    poisson_row,
    sensor_field,
    switches,
    terms_tuple,
    upright_field,
)
from .magnetism import ShipMagnetism
from .sensors import Inclinometer, Magnetometer, inclinometer_model, inclinometer_reading, sensor_tuple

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
    return math.cos(r), math.sin(r), math.cos(p), math.sin(p)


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
    Each ship's headings are :func:`three_headings` of its numbers, in a compiled loop: a ship's
    headings are the same bits whatever the batch, and those of the environments' compiled step.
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
    m_roll, m_pitch = l_roll, l_pitch = roll, pitch
    upright = (1.0, 0.0, 1.0, 0.0)
    if inclinometer is not None:
        w = (noise[3], noise[4]) if random_incl else None
        m_roll, m_pitch = inclinometer_model(inclinometer, roll, pitch, w, motion)
        biased = bool(inclinometer.is_accelerometer or inclinometer.roll_bias or inclinometer.pitch_bias)
        if biased:
            l_roll, l_pitch = inclinometer_model(inclinometer, roll, pitch, None, motion)
            upright = upright_level(inclinometer)
    levelled = inclinometer is not None and mode in ("tilt-compensated", "calibrated")
    nx = ny = nz = 0.0
    if random_mag:  # as a Generator's normal(0, sigma) would give them: 0 + sigma z
        sigma = magnetometer.noise
        nx, ny, nz = 0.0 + sigma * noise[0], 0.0 + sigma * noise[1], 0.0 + sigma * noise[2]
    poisson, _ = poisson_row(magnetism, np.shape(psi))
    inverse = calibration.inverse_row if mode == "calibrated" else NO_TERMS
    flags = switches(MODE_NUMBERS[mode], not magnetism.is_none, levelled, biased)
    h, f, u = _readings_loop(psi, roll, pitch, m_roll, m_pitch, l_roll, l_pitch, nx, ny, nz, poisson,
                             field.ned, magnetometer.terms, inverse, np.array(upright), flags)
    if one:
        return CompassReadings(float(h), float(f), float(u), m_roll, m_pitch)
    return CompassReadings(h, f, u, m_roll, m_pitch)


@formula
def three_headings(north: float, east: float, down: float, psi: float, roll: float, pitch: float,
                   m_roll: float, m_pitch: float, l_roll: float, l_pitch: float, nx: float, ny: float,
                   nz: float, poisson: tuple, has_poisson: bool, sensor: tuple, mode: int, inverse: tuple,
                   levelled: bool, biased: bool, upright: tuple) -> tuple:
    """The measured, noise-free and upright compass headings of one ship, rad, and the measured (Xh, Yh).

    Parameters
    ----------
    north, east, down : float
        The earth's field in NED, T.
    psi, roll, pitch : float
        True heading, roll and pitch, rad.
    m_roll, m_pitch, l_roll, l_pitch : float
        The inclinometer's measured and noise-free roll and pitch, rad (used when ``levelled``; the
        noise-free ones when ``biased`` too, else the true angles level the noise-free reading).
    nx, ny, nz : float
        The magnetometer's noise, T.
    poisson : tuple of 12 floats
        I + S row-major, then P, Q, R (T); applied when ``has_poisson``.
    sensor : tuple
        The magnetometer (:func:`compass.sensors.magnetometer_errors`).
    mode : int
        compass.heading.GIMBALLED .. CALIBRATED.
    inverse : tuple of 12 floats
        The calibrated mode's (I + S_est)^-1 row-major, then P_est, Q_est, R_est (T).
    levelled : bool
        An inclinometer levels the reading (tilt-compensated and calibrated modes).
    biased : bool
        Its noise-free reading differs from the truth (bias or accelerometer): then the upright reading
        is levelled with ``upright``, the cosines and sines of its reading on the level ship at rest.

    Returns
    -------
    tuple of five floats
        The three headings (rad in [-pi, pi)), then the measured reading's Xh and Yh (T).
    """
    spsi, cpsi = sin_cos(psi)
    true = cos_sin(roll, pitch)
    measured = noise_free = true
    level_upright = False
    if levelled:
        measured = cos_sin(m_roll, m_pitch)
        if biased:
            noise_free = cos_sin(l_roll, l_pitch)
            level_upright = True
    return headings_of_levelling(north, east, down, cpsi, spsi, true, measured, noise_free, nx, ny, nz,
                                 poisson, has_poisson, sensor, mode, inverse, level_upright, upright)


@formula
def components_of_levelling(north: float, east: float, down: float, cpsi: float, spsi: float, true: tuple,
                            measured: tuple, noise_free: tuple, nx: float, ny: float, nz: float,
                            poisson: tuple, has_poisson: bool, sensor: tuple, mode: int, inverse: tuple,
                            level_upright: bool, upright: tuple) -> tuple:
    """The horizontal components of :func:`three_headings`'s three readings, from the cosines and sines of
    its angles (which a compiled loop over ships computes beforehand, vectorised:
    compass.elementary.sin_cos_reduced, the same bits).

    Parameters
    ----------
    north, east, down : float
        The earth's field in NED, T.
    cpsi, spsi : float
        cos and sin of the true heading.
    true, measured, noise_free : tuple of 4 floats
        :func:`compass.heading.cos_sin` of the true roll and pitch, of the inclinometer's measured ones
        and of its noise-free ones (as :func:`three_headings` chooses them: the true ones where not
        levelled, not biased).
    nx, ny, nz, poisson, has_poisson, sensor, mode, inverse : as :func:`three_headings`
    level_upright : bool
        The upright reading is levelled with ``upright`` (levelled and biased).
    upright : tuple of 4 floats
        As :func:`three_headings`.

    Returns
    -------
    tuple of six floats
        Xh and Yh (T) of the measured, the noise-free and the upright reading; their headings are
        compass.heading.heading_of of each pair (:func:`headings_of_levelling`).
    """
    hx, hy, hz = sensor_field(north, east, down, cpsi, spsi, true[0], true[1], true[2], true[3], poisson,
                              has_poisson, mode == GIMBALLED)
    ux, uy, uz = upright_field(north, east, down, cpsi, spsi, poisson, has_poisson)
    mx, my = levelled_xy(hx, hy, hz, nx, ny, nz, sensor, mode, inverse, True, measured)
    fx, fy = levelled_xy(hx, hy, hz, 0.0, 0.0, 0.0, sensor, mode, inverse, True, noise_free)
    vx, vy = levelled_xy(ux, uy, uz, 0.0, 0.0, 0.0, sensor, mode, inverse, level_upright, upright)
    return mx, my, fx, fy, vx, vy


@formula
def headings_of_levelling(north: float, east: float, down: float, cpsi: float, spsi: float, true: tuple,
                          measured: tuple, noise_free: tuple, nx: float, ny: float, nz: float, poisson: tuple,
                          has_poisson: bool, sensor: tuple, mode: int, inverse: tuple, level_upright: bool,
                          upright: tuple) -> tuple:
    """:func:`three_headings` from the cosines and sines of its angles: the headings of
    :func:`components_of_levelling`'s three readings.

    Parameters
    ----------
    north, east, down, cpsi, spsi, true, measured, noise_free, nx, ny, nz, poisson, has_poisson, sensor,
    mode, inverse, level_upright, upright
        As :func:`components_of_levelling`.

    Returns
    -------
    tuple of five floats
        As :func:`three_headings`.
    """
    mx, my, fx, fy, vx, vy = components_of_levelling(
        north, east, down, cpsi, spsi, true, measured, noise_free, nx, ny, nz, poisson, has_poisson, sensor,
        mode, inverse, level_upright, upright)
    return heading_of(mx, my), heading_of(fx, fy), heading_of(vx, vy), mx, my


@gufunc(["void(" + "f8, " * 10 + "f8[:], f8[:], f8[:], f8[:], f8[:], i8[:], f8[:], f8[:], f8[:])"],
        "(),(),(),(),(),(),(),(),(),(),(t),(f),(s),(t),(u),(w)->(),(),()")
def _readings_loop(psi, roll, pitch, m_roll, m_pitch, l_roll, l_pitch, nx, ny, nz, poisson, ned, terms,
                   inverse, upright, flags, heading, noise_free, heading_upright):
    h, f, u, _, _ = three_headings(ned[0], ned[1], ned[2], psi, roll, pitch, m_roll, m_pitch, l_roll, l_pitch,
                                   nx, ny, nz, terms_tuple(poisson), flags[1] != 0, sensor_tuple(terms),
                                   flags[0], terms_tuple(inverse), flags[2] != 0, flags[3] != 0,
                                   (upright[0], upright[1], upright[2], upright[3]))
    heading[0], noise_free[0], heading_upright[0] = h, f, u
