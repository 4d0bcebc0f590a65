"""The earth's magnetic field at the ship: intensities, dip and declination.

Models (the theory page 'The earth's magnetic field' (docs/theory/earth-field.md)): the field in NED is
m_n = (H cos D, H sin D, Z),
with H the horizontal intensity, Z the vertical intensity (down positive) and
D the declination (east positive); the dip I has tan I = Z / H. Two sources of
H, Z, D:

- the dipole approximation, tan I = 2 tan(latitude), Z = H tan I;
- the World Magnetic Model WMM2025 (NOAA NCEI and BGS, epoch 2025.0, valid
  2025.0 to 2030.0), evaluated by the pygeomag package from the model's own
  coefficient file as pygeomag ships it (never a hand-copied table).

All intensities are in tesla, angles in radians (degrees only in argument
names ending in _deg).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import real_scalar
from .frames import ned_to_body

#: The pygeomag coefficient file of the World Magnetic Model 2025 (relative to pygeomag's package).
WMM2025_COEFFICIENTS_FILE = "wmm/WMM_2025.COF"

_NANOTESLA = 1e-9

BLACKOUT_HORIZONTAL = 2e-6
"""Horizontal intensity below which a magnetic compass is unreliable, T: the WMM's "blackout zone"
(H < 2000 nT) round the magnetic poles (Chulliat et al. 2025, NOAA NCEI technical report)."""

CAUTION_HORIZONTAL = 6e-6
"""Horizontal intensity below which a magnetic compass degrades, T: the WMM's "caution zone"
(2000 nT <= H < 6000 nT), same source."""


class MagneticPoleWarning(UserWarning):
    """The horizontal field is in the WMM's caution zone (H < 6 uT): compass headings degrade."""


WMM_ALTITUDE_RANGE = (-1000.0, 850_000.0)
"""Heights above the WGS84 ellipsoid where the WMM is valid, m: 1 km below to 850 km above
(Chulliat et al., The US/UK World Magnetic Model for 2025-2030, NOAA NCEI technical report, 2025)."""


@dataclass(frozen=True)
class EarthField:
    """The geomagnetic field at one place and time.

    Parameters
    ----------
    horizontal : float
        Horizontal intensity H, T (> 0: on a magnetic pole a compass has no heading).
    vertical : float
        Vertical intensity Z, T, down positive (> 0 in the northern magnetic hemisphere).
    declination : float, optional
        Declination (magnetic variation) D, rad, east positive: magnetic heading = true heading - D.

    Examples
    --------
    >>> f = EarthField.dipole(49.2, 18e-6)
    >>> round(float(np.degrees(f.inclination)), 1)
    66.6
    """

    horizontal: float
    vertical: float
    declination: float = 0.0

    def __post_init__(self) -> None:
        h = real_scalar("horizontal", self.horizontal, positive=True)
        z = real_scalar("vertical", self.vertical)
        d = real_scalar("declination", self.declination)
        if not -math.pi <= d <= math.pi:
            raise ValueError(f"declination must lie in [-pi, pi] rad, got {self.declination!r}")
        object.__setattr__(self, "horizontal", h)
        object.__setattr__(self, "vertical", z)
        object.__setattr__(self, "declination", d)

    # -- constructors ----------------------------------------------------------------------------------
    @classmethod
    def dipole(cls, latitude_deg: float, horizontal: float, declination: float = 0.0) -> EarthField:
        """The dipole approximation: tan I = 2 tan(latitude), Z = H tan I = 2 H tan(latitude).

        Parameters
        ----------
        latitude_deg : float
            Magnetic latitude, degrees, in (-90, 90).
        horizontal : float
            Horizontal intensity H, T (> 0).
        declination : float, optional
            Declination, rad, east positive.
        """
        lat = real_scalar("latitude_deg", latitude_deg)
        if not -90.0 < lat < 90.0:
            raise ValueError(f"latitude_deg must lie in (-90, 90) degrees, got {latitude_deg!r}")
        h = real_scalar("horizontal", horizontal, positive=True)
        return cls(h, 2.0 * h * math.tan(math.radians(lat)), declination)

    @classmethod
    def from_wmm(cls, latitude_deg: float, longitude_deg: float, date: _dt.date | float,
                 altitude_m: float = 0.0, allow_outside_model: bool = False) -> EarthField:
        """The field of the World Magnetic Model WMM2025 through pygeomag.

        Parameters
        ----------
        latitude_deg, longitude_deg : float
            Geodetic latitude in [-90, 90] and longitude in [-180, 360], degrees (east positive).
        date : datetime.date, datetime.datetime or float
            The date, or a decimal year such as 2027.5.
        altitude_m : float, optional
            Height above the WGS84 ellipsoid, m (0 at sea level), within the model's domain
            WMM_ALTITUDE_RANGE (-1 km to 850 km).
        allow_outside_model : bool, optional
            WMM2025 is valid from 2025.0 to 2030.0. Outside that a ValueError is raised unless this
            is True, in which case the model is extrapolated (its error grows quickly with time).

        Raises
        ------
        ValueError
            For a date outside the model's life (unless allowed), a position off the globe, an
            altitude outside the model's domain, or a point where the model's horizontal intensity
            is zero.
        """
        lat = real_scalar("latitude_deg", latitude_deg)
        lon = real_scalar("longitude_deg", longitude_deg)
        alt = real_scalar("altitude_m", altitude_m)
        if not -90.0 <= lat <= 90.0:
            raise ValueError(f"latitude_deg must lie in [-90, 90] degrees, got {latitude_deg!r}")
        if not -180.0 <= lon <= 360.0:
            raise ValueError(f"longitude_deg must lie in [-180, 360] degrees, got {longitude_deg!r}")
        low, high = WMM_ALTITUDE_RANGE
        if not low <= alt <= high:
            raise ValueError(f"altitude_m must lie in the WMM's domain [{low:g}, {high:g}] m (1 km below to "
                             f"850 km above the WGS84 ellipsoid), got {altitude_m!r}")
        if not isinstance(allow_outside_model, bool):
            raise TypeError(f"allow_outside_model must be a bool, got {allow_outside_model!r}")
        year = decimal_year(date)
        model = _wmm2025()
        start, end = model.life_span
        if not start <= year <= end and not allow_outside_model:
            raise ValueError(
                f"date {date!r} (decimal year {year:.4f}) lies outside the life of WMM2025 "
                f"[{start}, {end}]; pass allow_outside_model=True to extrapolate the model anyway")
        result = model.calculate(glat=lat, glon=lon, alt=alt / 1000.0, time=year,
                                 allow_date_outside_lifespan=True)
        h = math.hypot(result.x, result.y) * _NANOTESLA
        if not h > 0.0:
            raise ValueError(f"the horizontal field is zero at latitude_deg={lat}, longitude_deg={lon}")
        return cls(h, result.z * _NANOTESLA, math.atan2(result.y, result.x))

    # -- derived quantities ----------------------------------------------------------------------------
    @property
    def in_blackout_zone(self) -> bool:
        """True when H < BLACKOUT_HORIZONTAL (2 uT): a magnetic compass is unusable here."""
        return self.horizontal < BLACKOUT_HORIZONTAL

    @property
    def in_caution_zone(self) -> bool:
        """True when BLACKOUT_HORIZONTAL <= H < CAUTION_HORIZONTAL (2 to 6 uT): headings degrade."""
        return BLACKOUT_HORIZONTAL <= self.horizontal < CAUTION_HORIZONTAL

    @property
    def inclination(self) -> float:
        """Dip I, rad, tan I = Z / H (positive when the field points down)."""
        return math.atan2(self.vertical, self.horizontal)

    @property
    def tan_dip(self) -> float:
        """tan I = Z / H, the tangent of the dip, dimensionless."""
        return self.vertical / self.horizontal

    @property
    def total(self) -> float:
        """Total intensity F = sqrt(H^2 + Z^2), T."""
        return math.hypot(self.horizontal, self.vertical)

    @property
    def north(self) -> float:
        """North component X = H cos D, T."""
        return self.horizontal * math.cos(self.declination)

    @property
    def east(self) -> float:
        """East component Y = H sin D, T."""
        return self.horizontal * math.sin(self.declination)

    @property
    def down(self) -> float:
        """Down component Z, T (the same as ``vertical``)."""
        return self.vertical

    @cached_property
    def ned(self) -> NDArray[np.float64]:
        """The field vector m_n = (H cos D, H sin D, Z) in NED, T, shape (3,) (read-only)."""
        v = np.array([self.north, self.east, self.vertical])
        v.setflags(write=False)
        return v

    def body(self, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike) -> NDArray[np.float64]:
        """The field in body axes, b = R_nb^T m_n, for attitudes psi, roll, pitch (rad), shape (..., 3)."""
        return ned_to_body(self.ned, psi, roll, pitch)


def body_field_xyz(field: EarthField, psi: ArrayLike, roll: ArrayLike, pitch: ArrayLike) -> tuple:
    """The earth's field in body axes, component form (:meth:`EarthField.body`'s components).

    Parameters
    ----------
    field : EarthField
        The field.
    psi, roll, pitch : array_like
        True heading, roll (starboard down +) and pitch (bow up +), rad; broadcast together.

    Returns
    -------
    tuple of three arrays
        (bx, by, bz) in T: R_nb^T m_n with R_nb = Rz(psi) Ry(pitch) Rx(roll).
    """
    b = ned_to_body(field.ned, psi, roll, pitch)
    return b[..., 0], b[..., 1], b[..., 2]


def decimal_year(date: _dt.date | float) -> float:
    """A date (datetime.date or datetime.datetime) or a decimal year as a decimal year (float).

    The fraction counts whole days from 1 January over the days of that year, as NOAA's WMM
    software does (a datetime's time of day adds its fraction of a day).

    Parameters
    ----------
    date : datetime.date, datetime.datetime or float
        The date, or a decimal year (returned as it is).

    Returns
    -------
    float
        The decimal year, e.g. 2026.5 for 2 July 2026.

    Raises
    ------
    ValueError
        A date or decimal year outside the years 1000 to 3000.
    """
    if isinstance(date, _dt.date) and not 1000 <= date.year <= 3000:
        raise ValueError(f"date must lie in the years 1000 to 3000, got {date.isoformat()}")
    if isinstance(date, _dt.datetime):
        start = _dt.datetime(date.year, 1, 1, tzinfo=date.tzinfo)
        length = _dt.datetime(date.year + 1, 1, 1, tzinfo=date.tzinfo) - start
        return date.year + (date - start) / length
    if isinstance(date, _dt.date):
        days = (_dt.date(date.year + 1, 1, 1) - _dt.date(date.year, 1, 1)).days
        return date.year + (date - _dt.date(date.year, 1, 1)).days / days
    if isinstance(date, bool) or not isinstance(date, int | float | np.integer | np.floating):
        raise TypeError(f"date must be a datetime.date, datetime.datetime or a decimal year, got {date!r}")
    year = real_scalar("date", date)
    if not 1000.0 <= year <= 3000.0:
        raise ValueError(f"date as a decimal year must lie in [1000, 3000], got {date!r}")
    return year


@lru_cache(maxsize=1)
def wmm_life_span() -> tuple[float, float]:
    """The decimal years (start, end) within which WMM2025 is valid (from its coefficient file).

    Returns
    -------
    (float, float)
        2025.0 and 2030.0.
    """
    start, end = _wmm2025().life_span
    return float(start), float(end)


def _wmm2025():
    """The pygeomag WMM2025 model, loaded once (reading the coefficient file costs milliseconds)."""
    from pygeomag import GeoMag  # imported here: only from_wmm needs it

    # high_resolution=True would select WMMHR, which this coefficient file is not.
    return GeoMag(coefficients_file=WMM2025_COEFFICIENTS_FILE)
