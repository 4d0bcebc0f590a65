"""A route of waypoints on the local north/east plane: its legs, bearings, cross- and along-track errors.

Leg k runs from waypoint k to waypoint k + 1 (straight lines on a local tangent plane, metres north and
east of an origin; latitudes and longitudes are turned into these at the user's edge,
autopilot.io.geodesy). With chi_k the leg's bearing (NED, north 0, east pi / 2) and p_k its start,
the ship at p has

    along-track  s = (p - p_k) . (cos chi_k, sin chi_k)
    cross-track  e = (p - p_k) . (-sin chi_k, cos chi_k)    (positive: the ship to starboard of the track)

Wheel-over. A ship that turns from leg k - 1 onto leg k on a circle of radius R meets both legs
tangentially: the circle touches leg k - 1 at R tan(abs(dchi) / 2) before waypoint k, dchi the course change
there. A ship does not enter the circle the moment the rudder is put over: it runs on for its reach
(the advance before it turns, a property of the ship and its autopilot), so the wheel-over point lies
R tan(abs(dchi) / 2) + reach before the waypoint.

Sources: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed. (2021),
12.4 (path-following: the path-tangential frame, cross-track error, circle of acceptance and the
turn of radius R between straight legs); IMO MSC.74(69) annex 2 (track control systems: the wheel-over
point before each waypoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from compass._checks import real_scalar
from compass.frames import wrap_angle

__all__ = ["Route"]


def _coordinates(name: str, value: ArrayLike) -> NDArray[np.float64]:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a sequence of numbers (m), got {value!r}") from exc
    if a.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional (one number per waypoint), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite (m), got {value!r}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Route:
    """Waypoints on the local north/east plane, joined by straight legs.

    Parameters
    ----------
    north_m, east_m : array_like
        The waypoints' coordinates, m (one number each; at least two waypoints, finite, no two
        consecutive ones equal).
    names : sequence of str, optional
        The waypoints' names (default "WP1", "WP2", ...).

    Raises
    ------
    ValueError, TypeError
        Fewer than two waypoints, lengths that differ, non-finite coordinates, a leg of zero length,
        names that are not strings.

    Examples
    --------
    >>> r = Route([0.0, 1000.0, 1000.0], [0.0, 0.0, 1000.0])
    >>> r.legs, round(math.degrees(r.bearing(1)), 6)
    (2, 90.0)
    >>> float(r.cross_track(0, 500.0, 20.0))  # 20 m east of a northbound leg: to starboard
    20.0
    """

    north_m: NDArray[np.float64]
    east_m: NDArray[np.float64]
    names: tuple[str, ...] | None = None
    _bearings: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _lengths: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = _coordinates("north_m", self.north_m)
        e = _coordinates("east_m", self.east_m)
        if n.shape != e.shape:
            raise ValueError(f"north_m and east_m must have one number per waypoint each, got {n.size} and "
                             f"{e.size}")
        if n.size < 2:
            raise ValueError(f"a route needs at least two waypoints, got {n.size}")
        dn, de = np.diff(n), np.diff(e)
        lengths = np.hypot(dn, de)
        if not (lengths > 0.0).all():
            k = int(np.flatnonzero(~(lengths > 0.0))[0])
            raise ValueError(f"waypoints {k} and {k + 1} are equal ({n[k]!r}, {e[k]!r}): every leg must have "
                             "a length")
        if self.names is None:
            names = tuple(f"WP{i + 1}" for i in range(n.size))
        else:
            names = tuple(self.names)
            if len(names) != n.size or not all(isinstance(s, str) for s in names):
                raise ValueError(f"names must be {n.size} strings (one per waypoint), got {self.names!r}")
        bearings = np.arctan2(de, dn)
        for a in (bearings, lengths):
            a.setflags(write=False)
        object.__setattr__(self, "north_m", n)
        object.__setattr__(self, "east_m", e)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "_bearings", bearings)
        object.__setattr__(self, "_lengths", lengths)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Route):
            return NotImplemented
        return (np.array_equal(self.north_m, other.north_m) and np.array_equal(self.east_m, other.east_m)
                and self.names == other.names)

    def __hash__(self) -> int:
        return hash((self.north_m.tobytes(), self.east_m.tobytes(), self.names))

    @property
    def waypoints(self) -> int:
        """The number of waypoints."""
        return int(self.north_m.size)

    @property
    def legs(self) -> int:
        """The number of legs (waypoints - 1); leg k runs from waypoint k to k + 1."""
        return int(self.north_m.size) - 1

    @property
    def bearings(self) -> NDArray[np.float64]:
        """Every leg's bearing, rad in (-pi, pi] (read-only)."""
        return self._bearings

    @property
    def lengths(self) -> NDArray[np.float64]:
        """Every leg's length, m (read-only)."""
        return self._lengths

    def _leg(self, leg: object) -> int:
        if isinstance(leg, bool) or not isinstance(leg, int | np.integer) or not 0 <= leg < self.legs:
            raise ValueError(f"leg must be an int in [0, {self.legs - 1}], got {leg!r}")
        return int(leg)

    def bearing(self, leg: int) -> float:
        """The bearing of leg ``leg`` (true, rad in (-pi, pi], NED)."""
        return float(self._bearings[self._leg(leg)])

    def length(self, leg: int) -> float:
        """The length of leg ``leg``, m."""
        return float(self._lengths[self._leg(leg)])

    def course_change(self, waypoint: int) -> float:
        """The course change at the inner waypoint ``waypoint`` (1 .. waypoints - 2), rad in (-pi, pi],
        positive to starboard."""
        if isinstance(waypoint, bool) or not isinstance(waypoint, int | np.integer) \
                or not 1 <= waypoint <= self.waypoints - 2:
            raise ValueError(f"waypoint must be an inner waypoint, an int in [1, {self.waypoints - 2}], got "
                             f"{waypoint!r}")
        return float(wrap_angle(self._bearings[waypoint] - self._bearings[waypoint - 1]))

    def cross_track(self, leg: int, north: ArrayLike, east: ArrayLike) -> NDArray[np.float64]:
        """The cross-track error from leg ``leg``, m (positive: to starboard of the track)."""
        k = self._leg(leg)
        chi = self._bearings[k]
        dn = np.asarray(north, dtype=np.float64) - self.north_m[k]
        de = np.asarray(east, dtype=np.float64) - self.east_m[k]
        return -dn * math.sin(chi) + de * math.cos(chi)

    def along_track(self, leg: int, north: ArrayLike, east: ArrayLike) -> NDArray[np.float64]:
        """The distance along leg ``leg`` from its start, m (negative before it)."""
        k = self._leg(leg)
        chi = self._bearings[k]
        dn = np.asarray(north, dtype=np.float64) - self.north_m[k]
        de = np.asarray(east, dtype=np.float64) - self.east_m[k]
        return dn * math.cos(chi) + de * math.sin(chi)

    def turn_distance(self, waypoint: int, radius: float) -> float:
        """R tan(abs(dchi) / 2): where a turn of radius R at the inner waypoint ``waypoint`` meets the legs, m
        before (and after) the waypoint."""
        r = real_scalar("radius", radius, nonnegative=True)
        return r * math.tan(0.5 * abs(self.course_change(waypoint)))

    def wheel_over_distance(self, waypoint: int, radius: float, reach: float = 0.0) -> float:
        """The wheel-over point's distance before the inner waypoint ``waypoint``, m:
        R tan(abs(dchi) / 2) + reach (the module's docstring)."""
        return self.turn_distance(waypoint, radius) + real_scalar("reach", reach, nonnegative=True)

    def wheel_over_along_track(self, radius: float, reach: float = 0.0) -> NDArray[np.float64]:
        """For every leg the along-track distance at which the next leg becomes active, m: the leg's
        length less the wheel-over distance at its end waypoint (+inf on the last leg)."""
        out = np.full(self.legs, math.inf)
        for k in range(self.legs - 1):
            out[k] = self._lengths[k] - self.wheel_over_distance(k + 1, radius, reach)
        return out
