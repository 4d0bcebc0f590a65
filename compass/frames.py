"""Frames, rotations and the one angle-wrap function of the project.

Conventions (the theory page 'Frames, angles and signs', docs/theory/frames.md): NED earth
frame (x north, y east, z down); body frame x forward, y starboard, z down; ZYX Euler angles with
R_nb = Rz(psi) Ry(theta) Rx(phi), so that a vector in body axes is v_b = R_nb^T v_n. Roll phi is
positive starboard side down, pitch theta positive bow up, heading psi clockwise from north.

The rotations and the wrap are scalar formulas (:mod:`compass.compiled`); the array functions run
them over a batch in compiled loops. Every heading and course error in lubberline is wrapped by
:func:`wrap_angle` (or, in compiled code, its formula ``compass.frames.wrap``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compiled import formula, gufunc

_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI


@formula
def wrap(angle: float) -> float:
    """One angle wrapped to [-pi, pi): a - 2 pi floor((a + pi) / (2 pi)).

    Parameters
    ----------
    angle : float
        rad.

    Returns
    -------
    float
        The angle shifted by whole turns into [-pi, pi), rad (nan for inf or nan). The quotient is
        taken as a product with 1 / (2 pi); where rounding puts the result a hair outside the interval
        it is moved back by 2 pi. Exact for angles already in [-pi, pi).
    """
    if not abs(angle) < math.inf:  # inf or nan (without the invalid operation inf - inf)
        return math.nan
    # np.floor, not math.floor: numba's math.floor converts to an integer (which overflows)
    q = np.floor((angle + math.pi) * _INV_TWO_PI)
    w = angle - _TWO_PI * q
    if w < -math.pi:
        w += _TWO_PI
    if w >= math.pi:
        w -= _TWO_PI
    return w


@gufunc(["void(f8, f8[:])"], "()->()")
def _wrap_loop(angle, out):
    out[0] = wrap(angle)


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval [-pi, pi).

    Parameters
    ----------
    angle : array_like
        Angles in rad.

    Returns
    -------
    float or ndarray
        ``angle`` shifted by a multiple of 2 pi into [-pi, pi) (``wrap`` of each); a Python float
        for scalar input (non-finite input gives nan).
    """
    w = _wrap_loop(angle)
    return float(w) if np.ndim(w) == 0 else w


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
    return _ned_to_body_loop(_vectors("vector_ned", vector_ned), psi, phi, theta)


@formula
def ned_to_body_at(north: float, east: float, down: float, psi: float, phi: float, theta: float) -> tuple:
    """One NED vector in body axes, v_b = R_nb^T v_n.

    Parameters
    ----------
    north, east, down : float
        The vector in NED (any unit).
    psi, phi, theta : float
        Heading, roll and pitch, rad.

    Returns
    -------
    tuple of three floats
        Its body components (:func:`ned_to_body_xyz` of the cosines and sines).
    """
    return ned_to_body_xyz(north, east, down, math.cos(psi), math.sin(psi), math.cos(phi), math.sin(phi),
                           math.cos(theta), math.sin(theta))


@gufunc(["void(f8[:], f8, f8, f8, f8[:])"], "(k),(),(),()->(k)")
def _ned_to_body_loop(v, psi, phi, theta, out):
    x, y, z = ned_to_body_at(v[0], v[1], v[2], psi, phi, theta)
    out[0], out[1], out[2] = x, y, z


@gufunc(["void(f8[:], f8, f8, f8[:])"], "(k),(),()->(k)")
def _level_to_body_loop(v, phi, theta, out):
    x, y, z = level_to_body_xyz(v[0], v[1], v[2], math.cos(phi), math.sin(phi), math.cos(theta),
                                math.sin(theta))
    out[0], out[1], out[2] = x, y, z


@gufunc(["void(f8[:], f8, f8, f8[:])"], "(k),(),()->(k)")
def _body_to_level_loop(v, phi, theta, out):
    x, y, z = body_to_level_xyz(v[0], v[1], v[2], math.cos(phi), math.sin(phi), math.cos(theta),
                                math.sin(theta))
    out[0], out[1], out[2] = x, y, z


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
    return _level_to_body_loop(_vectors("vector_level", vector_level), phi, theta)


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
    return _body_to_level_loop(_vectors("vector_body", vector_body), phi, theta)


def _vectors(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """``value`` as float64 vectors of shape (..., 3), or a ValueError naming ``name``."""
    v = np.asarray(value, dtype=np.float64)
    if v.ndim == 0 or v.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got shape {v.shape}")
    return v


# --- Component forms: the formulas ------------------------------------------------------------------------
# Three components in, three out, from precomputed cosines and sines (a reading takes each once). Their
# arithmetic is elementwise, so numpy arrays pass through them as well as floats, with the same bits.


@formula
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
    # Rz(psi)^T into the level frame, then (Ry(theta) Rx(phi))^T.
    return level_to_body_xyz(cpsi * north + spsi * east, cpsi * east - spsi * north, down,
                             cphi, sphi, cth, sth)


@formula
def level_to_body_xyz(x: ArrayLike, y: ArrayLike, z: ArrayLike, cphi: ArrayLike, sphi: ArrayLike,
                      cth: ArrayLike, sth: ArrayLike) -> tuple:
    """Component form of :func:`level_to_body`, (Ry(theta) Rx(phi))^T v, from cosines and sines.

    Parameters
    ----------
    x, y, z : array_like
        Level-frame components of the vectors, in any unit (T for fields).
    cphi, sphi : array_like
        Cosine and sine of the roll phi (dimensionless).
    cth, sth : array_like
        Cosine and sine of the pitch theta (dimensionless).

    Returns
    -------
    tuple of three arrays (or floats)
        Body x, y, z components, in the unit of the input.
    """
    # Ry(theta)^T first (pitch), then Rx(phi)^T (roll).
    x1 = cth * x - sth * z
    z1 = sth * x + cth * z
    return x1, cphi * y + sphi * z1, cphi * z1 - sphi * y


@formula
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


@formula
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
