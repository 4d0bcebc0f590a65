"""Frames, rotations and the one angle-wrap function of the project.

Conventions (the theory page 'Frames, angles and signs', docs/theory/frames.md): NED earth
frame (x north, y east, z down); body frame x forward, y starboard, z down; ZYX Euler angles with
R_nb = Rz(psi) Ry(theta) Rx(phi), so that a vector in body axes is
v_b = R_nb^T v_n. Roll phi is positive starboard side down, pitch theta
positive bow up, heading psi clockwise from north.

Every heading and course error in lubberline is wrapped by :func:`wrap_angle`;
envs/ and autopilot/ import it from here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI


def _numpy_trig_is_libm() -> bool:
    """Whether numpy's float64 cos and sin give the C library's (math's) bits on this build.

    numpy calls the C library's cos and sin for float64 on most builds; a build that vectorises them
    with its own approximations differs in the last bit for a good fraction of arguments (as its
    arctan2 does from math.atan2), which 4096 arguments over several periods reveal.
    """
    x = np.random.default_rng(0).uniform(-20.0, 20.0, 4096)
    x[:64] = np.linspace(-1e-3, 1e-3, 64)
    xs = x.tolist()
    return (np.cos(x).tolist() == [math.cos(v) for v in xs]
            and np.sin(x).tolist() == [math.sin(v) for v in xs])


NUMPY_TRIG_IS_LIBM = _numpy_trig_is_libm()
"""True when math.cos and math.sin give numpy's float64 bits (checked at import): then the Python-float
paths use them, 10 to 20 times faster than numpy on a few numbers."""


def cos_sin(angles: list[float]) -> tuple[list[float], list[float]]:
    """numpy's float64 cosines and sines of Python floats, as two lists of floats.

    With math's functions when they are numpy's (NUMPY_TRIG_IS_LIBM), else one numpy call each on the
    stacked angles; either way the bits of np.cos and np.sin on an array holding them, so a one-ship
    float path equals a batch.
    """
    if NUMPY_TRIG_IS_LIBM:
        return [math.cos(v) for v in angles], [math.sin(v) for v in angles]
    a = np.array(angles)
    return np.cos(a).tolist(), np.sin(a).tolist()


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval [-pi, pi).

    Parameters
    ----------
    angle : array_like
        Angles in rad.

    Returns
    -------
    float or ndarray
        ``angle`` shifted by a multiple of 2 pi into [-pi, pi); a Python float
        for scalar input (non-finite input gives nan).

    Notes
    -----
    Computed as ``a - 2 pi floor((a + pi) / (2 pi))`` (the quotient as a product with
    1 / (2 pi)), which is exact for angles already in [-pi, pi) and about three times faster
    than np.mod; where rounding puts the result a hair outside the interval it is moved back
    by 2 pi. A Python float takes the same IEEE operations without numpy, so it gives the
    same bits as an array holding it.
    """
    if isinstance(angle, float):
        if type(angle) is not float:
            angle = float(angle)  # numpy.float64: return a Python float
        try:
            w = angle - _TWO_PI * math.floor((angle + math.pi) * _INV_TWO_PI)
        except (OverflowError, ValueError):  # inf or nan
            return math.nan
        if w < -math.pi:
            w += _TWO_PI
        if w >= math.pi:
            w -= _TWO_PI
        return w
    a = np.asarray(angle, dtype=np.float64)
    if a.ndim == 0:
        return wrap_angle(float(a))
    w = a - _TWO_PI * np.floor((a + np.pi) * _INV_TWO_PI)
    if not (w.min(initial=0.0) >= -np.pi and w.max(initial=0.0) < np.pi):  # rare: rounding at the ends
        w = np.where(w < -np.pi, w + _TWO_PI, w)
        w = np.where(w >= np.pi, w - _TWO_PI, w)
    return w


def ned_to_body(vector_ned: ArrayLike, psi: ArrayLike, phi: ArrayLike, theta: ArrayLike
                ) -> NDArray[np.float64]:
    """Express NED vectors in body axes, v_b = R_nb^T v_n, batched.

    Parameters
    ----------
    vector_ned : array_like, shape (..., 3)
        Vectors in the NED frame (any unit).
    psi, phi, theta : array_like
        Heading, roll and pitch in rad; broadcast against ``vector_ned[..., 0]``.

    Returns
    -------
    ndarray, shape (broadcast, 3)
        The same vectors in body axes.
    """
    v = np.asarray(vector_ned, dtype=np.float64)
    n, e, d = v[..., 0], v[..., 1], v[..., 2]
    cpsi, spsi = np.cos(psi), np.sin(psi)
    # Undo the heading: rotate the horizontal components into the heading-aligned level frame.
    x_level = cpsi * n + spsi * e
    y_level = -spsi * n + cpsi * e
    return level_to_body(np.stack(np.broadcast_arrays(x_level, y_level, d), axis=-1), phi, theta)


def level_to_body(vector_level: ArrayLike, phi: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """Rotate vectors from the heading-aligned level frame into body axes.

    This is (Ry(theta) Rx(phi))^T applied to the vector: the heel and pitch
    part of R_nb^T: the heeled and pitched field components of the theory page
    'The earth's magnetic field' (docs/theory/earth-field.md) combined.

    Parameters
    ----------
    vector_level : array_like, shape (..., 3)
        Vectors in the level frame (x forward-horizontal, y starboard-horizontal, z down), in any
        unit (T for fields).
    phi, theta : array_like
        Roll and pitch in rad.

    Returns
    -------
    ndarray, shape (..., 3)
        The vectors in body axes, in the unit of ``vector_level``.
    """
    v = np.asarray(vector_level, dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    # Ry(theta)^T first (pitch), then Rx(phi)^T (roll).
    x1 = cth * x - sth * z
    z1 = sth * x + cth * z
    yb = cphi * y + sphi * z1
    zb = -sphi * y + cphi * z1
    return np.stack(np.broadcast_arrays(x1, yb, zb), axis=-1)


def body_to_level(vector_body: ArrayLike, phi: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:
    """Rotate body-axis vectors into the level frame, b_level = Ry(theta) Rx(phi) b.

    The inverse of :func:`level_to_body`; the horizontal components Xh, Yh of the theory page
    'From field to compass heading' (docs/theory/heading.md) are the first two components of the
    result.

    Parameters
    ----------
    vector_body : array_like, shape (..., 3)
        Vectors in body axes, in any unit (T for fields).
    phi, theta : array_like
        Roll and pitch in rad.

    Returns
    -------
    ndarray, shape (..., 3)
        The vectors in the level frame, in the unit of ``vector_body``.
    """
    v = np.asarray(vector_body, dtype=np.float64)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    y1 = cphi * y - sphi * z
    z1 = sphi * y + cphi * z
    xh = cth * x + sth * z1
    zh = -sth * x + cth * z1
    return np.stack(np.broadcast_arrays(xh, y1, zh), axis=-1)


# --- Component forms for the hot path -------------------------------------------------------------------
# The functions above take and return stacked (..., 3) arrays. The compass pipeline runs once per
# environment step, often for one ship, where every np.stack and every extra temporary costs more than
# the arithmetic itself; these versions take and return the three components separately and let the
# caller pass precomputed cosines and sines, so a step computes each trigonometric function once.


def ned_to_body_xyz(north: ArrayLike, east: ArrayLike, down: ArrayLike,
                    cpsi: ArrayLike, spsi: ArrayLike, cphi: ArrayLike, sphi: ArrayLike,
                    cth: ArrayLike, sth: ArrayLike) -> tuple:
    """Component form of :func:`ned_to_body`, from the cosines and sines of psi, phi, theta.

    Parameters
    ----------
    north, east, down : array_like
        NED components of the vectors, in any unit (T for fields).
    cpsi, spsi : array_like
        Cosine and sine of the heading psi (dimensionless).
    cphi, sphi : array_like
        Cosine and sine of the roll phi (dimensionless).
    cth, sth : array_like
        Cosine and sine of the pitch theta (dimensionless).

    Returns
    -------
    tuple of three arrays (or floats)
        Body x, y, z components, v_b = R_nb^T v_n, in the unit of the input.
    """
    x = cpsi * north + spsi * east
    y = cpsi * east - spsi * north
    x1 = cth * x - sth * down
    z1 = sth * x + cth * down
    return x1, cphi * y + sphi * z1, cphi * z1 - sphi * y


def body_to_level_xy(x: ArrayLike, y: ArrayLike, z: ArrayLike, cphi: ArrayLike, sphi: ArrayLike,
                     cth: ArrayLike, sth: ArrayLike) -> tuple:
    """Horizontal components (Xh, Yh) of Ry(theta) Rx(phi) b, from cosines and sines.

    Xh = x cos(theta) + (y sin(phi) + z cos(phi)) sin(theta),  Yh = y cos(phi) - z sin(phi)
    (the theory page 'From field to compass heading', docs/theory/heading.md).

    Parameters
    ----------
    x, y, z : array_like
        Body-axis components of the vectors, in any unit (T for fields).
    cphi, sphi : array_like
        Cosine and sine of the roll phi (dimensionless).
    cth, sth : array_like
        Cosine and sine of the pitch theta (dimensionless).

    Returns
    -------
    tuple of two arrays (or floats)
        Xh and Yh, in the unit of the input.
    """
    return cth * x + sth * (sphi * y + cphi * z), cphi * y - sphi * z


def body_to_level_xyz(x: ArrayLike, y: ArrayLike, z: ArrayLike, cphi: ArrayLike, sphi: ArrayLike,
                      cth: ArrayLike, sth: ArrayLike) -> tuple:
    """Component form of :func:`body_to_level`, Ry(theta) Rx(phi) b, from cosines and sines.

    Parameters
    ----------
    x, y, z : array_like
        Body-axis components of the vectors, in any unit (T for fields).
    cphi, sphi : array_like
        Cosine and sine of the roll phi (dimensionless).
    cth, sth : array_like
        Cosine and sine of the pitch theta (dimensionless).

    Returns
    -------
    tuple of three arrays (or floats)
        Level-frame x, y, z components, in the unit of the input.
    """
    z1 = sphi * y + cphi * z
    return cth * x + sth * z1, cphi * y - sphi * z, cth * z1 - sth * x
