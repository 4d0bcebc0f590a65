"""The reference rotations of the compass tests: R_nb = Rz(psi) Ry(theta) Rx(phi) as 3x3 numpy matrices.

docs/theory/frames.md: a vector in body axes is v_b = R_nb^T v_n; the level frame is the body frame
rotated back by roll and pitch, b_level = Ry(theta) Rx(phi) b. Stacked: angles of any (common,
broadcast) shape give matrices of shape (..., 3, 3).
"""

import numpy as np


def _stacked(rows):
    return np.stack([np.stack(row, -1) for row in rows], -2)


def rz(a):
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return _stacked([[c, -s, o], [s, c, o], [o, o, i]])


def ry(a):
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return _stacked([[c, o, s], [o, i, o], [-s, o, c]])


def rx(a):
    c, s, o, i = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return _stacked([[i, o, o], [o, c, -s], [o, s, c]])


def r_level(phi, theta):
    """Ry(theta) Rx(phi): body axes to the heading-aligned level frame."""
    phi, theta = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(theta, dtype=float))
    return ry(theta) @ rx(phi)


def r_nb(psi, phi, theta):
    """R_nb = Rz(psi) Ry(theta) Rx(phi)."""
    psi, phi, theta = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (psi, phi, theta)))
    return rz(psi) @ r_level(phi, theta)


def to_body(v_ned, psi, phi, theta):
    """R_nb^T v_n for one NED vector and stacked angles: shape (..., 3)."""
    return np.einsum("...ji,j->...i", r_nb(psi, phi, theta), np.asarray(v_ned, dtype=float))


def to_level(b, phi, theta):
    """Ry(theta) Rx(phi) b for stacked vectors b (..., 3)."""
    return np.einsum("...ij,...j->...i", r_level(phi, theta), b)
