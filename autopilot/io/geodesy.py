"""Latitude and longitude to metres north and east: a local tangent plane on the WGS84 ellipsoid.

A route's waypoints (latitude, longitude on the ellipsoid's surface) are mapped onto the plane that
touches the ellipsoid at an origin (the route's first waypoint): the point's earth-centred position
minus the origin's, in the origin's east-north-up axes, the up component dropped (an orthographic
projection onto the tangent plane). The inverse puts the plane's point back on the ellipsoid along
the origin's vertical (a quadratic in the up component) and reads its geodetic latitude exactly
(on the surface tan(lat) = z / ((1 - e^2) p)).

Why a plane suffices: a point at the distance d from the origin lands at about d (1 - d^2 / (6 R^2))
on the plane (R the earth's radius), a scale error of 1e-5 (0.5 m) at 50 km and 4e-5 at 100 km, and
the bearings are those of the geodesics to a few 1e-6 rad there, so for routes of tens of nautical
miles the plane's distances, bearings and cross-track errors are those of the ellipsoid's geodesics
to well under a metre. The plane's north is the origin's meridian: Dlon east of it the local
meridian is turned by the convergence, about Dlon sin(lat) (0.4 deg 20 nautical miles east of the
origin at 51 N); headings and bearings in the simulation are referred to the plane's north.
For ocean passages (hundreds of miles), sail each leg on the plane of its own
start or use geodesics. tests/autopilot/test_geodesy.py checks the plane against geographiclib's
geodesics (Karney 2013).

Sources: NIMA TR8350.2, Department of Defense World Geodetic System 1984 (2000), 3.2 (a, 1/f);
C. F. F. Karney, Algorithms for geodesics, J. Geodesy 87 (2013) 43-55 (the test's truth).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._checks import real_scalar

__all__ = ["WGS84_A", "WGS84_F", "LocalTangentPlane"]

WGS84_A = 6378137.0
"""WGS84 semi-major axis, m (NIMA TR8350.2)."""

WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening (NIMA TR8350.2)."""

_E2 = WGS84_F * (2.0 - WGS84_F)
_B = WGS84_A * (1.0 - WGS84_F)


def _degrees(name: str, value: ArrayLike, limit: float) -> NDArray[np.float64]:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numbers (deg), got {value!r}") from exc
    if not np.isfinite(a).all() or (np.abs(a) > limit).any():
        raise ValueError(f"{name} must be finite and within [-{limit:g}, {limit:g}] deg, got {value!r}")
    return a


def _surface(lat: NDArray[np.float64], lon: NDArray[np.float64]) -> NDArray[np.float64]:
    """Earth-centred, earth-fixed position of points on the ellipsoid (rad in), m, shape (3, ...)."""
    s = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - _E2 * s * s)
    c = np.cos(lat)
    return np.array([n * c * np.cos(lon), n * c * np.sin(lon), (1.0 - _E2) * n * s])


def _out(value: NDArray[np.float64]) -> NDArray[np.float64] | float:
    return float(value) if value.ndim == 0 else value


class LocalTangentPlane:
    """The plane tangent to the WGS84 ellipsoid at an origin, in metres north and east of it.

    Parameters
    ----------
    origin_latitude_deg, origin_longitude_deg : float
        The origin, deg (latitude within +-90, longitude within +-180).

    Examples
    --------
    >>> plane = LocalTangentPlane(51.0, 1.5)
    >>> n, e = plane.to_north_east(51.01, 1.5)
    >>> round(n, 1), round(e, 6)
    (1112.6, 0.0)
    >>> [round(v, 9) for v in plane.to_latitude_longitude(n, e)]
    [51.01, 1.5]
    """

    def __init__(self, origin_latitude_deg: float, origin_longitude_deg: float) -> None:
        lat = real_scalar("origin_latitude_deg", origin_latitude_deg)
        lon = real_scalar("origin_longitude_deg", origin_longitude_deg)
        if abs(lat) > 90.0 or abs(lon) > 180.0:
            raise ValueError(f"the origin must lie within +-90 deg latitude and +-180 deg longitude, got "
                             f"({origin_latitude_deg!r}, {origin_longitude_deg!r})")
        self.origin_latitude_deg = lat
        self.origin_longitude_deg = lon
        p, q = math.radians(lat), math.radians(lon)
        self._origin = _surface(np.array(p), np.array(q))
        sp, cp, sq, cq = math.sin(p), math.cos(p), math.sin(q), math.cos(q)
        # the origin's east, north and up unit vectors, earth-centred axes (rows)
        self._axes = np.array([[-sq, cq, 0.0], [-sp * cq, -sp * sq, cp], [cp * cq, cp * sq, sp]])

    def __repr__(self) -> str:
        return f"LocalTangentPlane({self.origin_latitude_deg!r}, {self.origin_longitude_deg!r})"

    def to_north_east(self, latitude_deg: ArrayLike, longitude_deg: ArrayLike
                      ) -> tuple[NDArray[np.float64] | float, NDArray[np.float64] | float]:
        """Points on the ellipsoid (deg) as (north_m, east_m) on the plane (floats for numbers)."""
        lat = np.radians(_degrees("latitude_deg", latitude_deg, 90.0))
        lon = np.radians(_degrees("longitude_deg", longitude_deg, 180.0))
        lat, lon = np.broadcast_arrays(lat, lon)
        d = _surface(lat, lon) - self._origin.reshape((3,) + (1,) * lat.ndim)
        east = np.tensordot(self._axes[0], d, axes=1)
        north = np.tensordot(self._axes[1], d, axes=1)
        return _out(north), _out(east)

    def to_latitude_longitude(self, north_m: ArrayLike, east_m: ArrayLike
                              ) -> tuple[NDArray[np.float64] | float, NDArray[np.float64] | float]:
        """Points of the plane (m) back on the ellipsoid, as (latitude_deg, longitude_deg).

        Raises
        ------
        ValueError
            Non-finite coordinates, or a point so far from the origin (thousands of km) that the
            origin's vertical through it misses the ellipsoid.
        """
        try:
            n = np.asarray(north_m, dtype=np.float64)
            e = np.asarray(east_m, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"north_m and east_m must be numbers (m), got {north_m!r}, {east_m!r}") from exc
        if not (np.isfinite(n).all() and np.isfinite(e).all()):
            raise ValueError(f"north_m and east_m must be finite (m), got {north_m!r}, {east_m!r}")
        n, e = np.broadcast_arrays(n, e)
        shape = (3,) + (1,) * n.ndim
        ax = self._axes
        p = self._origin.reshape(shape) + e * ax[0].reshape(shape) + n * ax[1].reshape(shape)
        up = ax[2].reshape(shape)
        w = np.array([1.0 / WGS84_A**2, 1.0 / WGS84_A**2, 1.0 / _B**2]).reshape(shape)
        a = np.sum(w * up * up, axis=0)
        b = 2.0 * np.sum(w * p * up, axis=0)
        c = np.sum(w * p * p, axis=0) - 1.0
        disc = b * b - 4.0 * a * c
        if (disc < 0.0).any():
            raise ValueError(f"points too far from the origin for its tangent plane: north_m={north_m!r}, "
                             f"east_m={east_m!r}")
        u = -2.0 * c / (b + np.sqrt(disc))  # the root near the plane (stable form)
        x = p + u * up
        lat = np.degrees(np.arctan2(x[2], (1.0 - _E2) * np.hypot(x[0], x[1])))
        lon = np.degrees(np.arctan2(x[1], x[0]))
        return _out(lat), _out(lon)
