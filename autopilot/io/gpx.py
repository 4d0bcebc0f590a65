"""Routes in GPX files (GPS Exchange Format 1.0 and 1.1), read and written with gpxpy.

A route is a sequence of waypoints (latitude, longitude on WGS84, deg; a name each). Read from a GPX
file it is the first ``<rte>`` with points (its ``<rtept>`` points, what chart plotters export as a
route), else the points of the first ``<trk>`` (its segments in order), else the file's ``<wpt>``
points in the order written.

Source: TopoGrafix, GPX 1.1 Schema Documentation (https://www.topografix.com/GPX/1/1/).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from plant.atomic import atomic_open

__all__ = ["GpxRoute", "read_route", "route_on_plane", "write_route"]


@dataclass(frozen=True)
class GpxRoute:
    """A route read from a GPX file.

    Parameters
    ----------
    names : tuple of str
        The waypoints' names (the file's, else "WP1", "WP2", ...).
    latitude_deg, longitude_deg : ndarray
        The waypoints, deg (read-only arrays, one number each).
    source : str
        Where the points came from: "rte", "trk" or "wpt".
    """

    names: tuple[str, ...]
    latitude_deg: NDArray[np.float64]
    longitude_deg: NDArray[np.float64]
    source: str = "rte"


def _points(gpx) -> tuple[list, str]:
    for route in gpx.routes:
        if route.points:
            return list(route.points), "rte"
    for track in gpx.tracks:
        points = [p for segment in track.segments for p in segment.points]
        if points:
            return points, "trk"
    return list(gpx.waypoints), "wpt"


def read_route(path: str | os.PathLike[str]) -> GpxRoute:
    """The route in the GPX file ``path`` (the module's docstring says which points).

    Raises
    ------
    ValueError
        Naming the file and the problem: not readable as GPX, no route (no route, track or
        waypoints), a single point, coordinates that are not numbers or lie outside +-90 deg
        latitude or +-180 deg longitude, two consecutive points that are the same.
    """
    import gpxpy  # (the dependency is needed only where a GPX file is read or written)
    import gpxpy.gpx

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{os.fspath(path)}: cannot read the GPX file: {exc}") from exc
    try:
        gpx = gpxpy.parse(text)
    except (gpxpy.gpx.GPXException, ValueError, TypeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{os.fspath(path)}: not a GPX file (or bad coordinates in it): {first}") from exc
    points, source = _points(gpx)
    if not points:
        raise ValueError(f"{os.fspath(path)}: no route in the GPX file (no <rte>, <trk> or <wpt> points)")
    if len(points) < 2:
        raise ValueError(f"{os.fspath(path)}: the route has one point only; a route needs two or more")
    lat = np.array([_coordinate(path, p.latitude, "latitude", 90.0, i) for i, p in enumerate(points)])
    lon = np.array([_coordinate(path, p.longitude, "longitude", 180.0, i) for i, p in enumerate(points)])
    same = np.flatnonzero((np.diff(lat) == 0.0) & (np.diff(lon) == 0.0))
    if same.size:
        k = int(same[0])
        raise ValueError(f"{os.fspath(path)}: points {k + 1} and {k + 2} of the route are the same "
                         f"({lat[k]!r}, {lon[k]!r}): every leg needs a length")
    names = tuple(p.name.strip() if p.name and p.name.strip() else f"WP{i + 1}" for i, p in enumerate(points))
    for a in (lat, lon):
        a.setflags(write=False)
    return GpxRoute(names, lat, lon, source)


def route_on_plane(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], NDArray[np.float64], Any,
                                                         GpxRoute]:
    """The GPX file's route on the tangent plane at its first waypoint.

    ``envs.Route(north_m, east_m, gpx.names)`` is the route the environments sail.

    Returns
    -------
    (north_m, east_m, plane, gpx)
        The waypoints in metres north and east of the first (ndarrays), the plane
        (autopilot.io.geodesy.LocalTangentPlane) and the route as read (GpxRoute).

    Raises
    ------
    ValueError
        As :func:`read_route`.
    """
    from .geodesy import LocalTangentPlane

    gpx = read_route(path)
    plane = LocalTangentPlane(float(gpx.latitude_deg[0]), float(gpx.longitude_deg[0]))
    north, east = plane.to_north_east(gpx.latitude_deg, gpx.longitude_deg)
    return np.asarray(north), np.asarray(east), plane, gpx


def _coordinate(path: str | os.PathLike[str], value: object, what: str, limit: float, index: int) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and abs(x) <= limit):
        raise ValueError(f"{os.fspath(path)}: bad coordinates: point {index + 1} has {what} {value!r} "
                         f"(a number within +-{limit:g} deg)")
    return x


def write_route(path: str | os.PathLike[str], latitude_deg: ArrayLike, longitude_deg: ArrayLike,
                names: list[str] | tuple[str, ...] | None = None, route_name: str | None = None) -> None:
    """Write a route as a GPX 1.1 ``<rte>`` (atomically: the file is replaced only when complete).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    latitude_deg, longitude_deg : array_like
        The waypoints, deg.
    names : sequence of str, optional
        Their names (default "WP1", "WP2", ...).
    route_name : str, optional
        The route's ``<name>``.

    Raises
    ------
    ValueError
        Coordinates of different lengths, fewer than two, or outside +-90 / +-180 deg; names of another
        length.
    """
    import gpxpy.gpx

    lat = np.asarray(latitude_deg, dtype=np.float64).ravel()
    lon = np.asarray(longitude_deg, dtype=np.float64).ravel()
    if lat.shape != lon.shape or lat.size < 2:
        raise ValueError(f"latitude_deg and longitude_deg must hold two or more points each, got {lat.size} "
                         f"and {lon.size}")
    if not (np.isfinite(lat).all() and np.isfinite(lon).all() and (np.abs(lat) <= 90).all()
            and (np.abs(lon) <= 180).all()):
        raise ValueError("latitude_deg and longitude_deg must be finite, within +-90 and +-180 deg")
    if names is None:
        names = [f"WP{i + 1}" for i in range(lat.size)]
    if len(names) != lat.size:
        raise ValueError(f"names must hold one name per point ({lat.size}), got {len(names)}")
    gpx = gpxpy.gpx.GPX()
    route = gpxpy.gpx.GPXRoute(name=route_name)
    for a, b, name in zip(lat, lon, names, strict=True):
        route.points.append(gpxpy.gpx.GPXRoutePoint(float(a), float(b), name=str(name)))
    gpx.routes.append(route)
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(gpx.to_xml(version="1.1"))
