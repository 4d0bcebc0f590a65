"""Tests of compass.field: the dipole approximation and WMM2025 against NOAA's published test values."""

import datetime as dt
import math

import numpy as np
import pytest

from compass import EarthField, decimal_year, ned_to_body

# NOAA NCEI, "WMM2025 test values" (WMM2025_TEST_VALUES.txt, distributed with the model,
# https://www.ncei.noaa.gov/sites/default/files/2025-02/WMM2025_TEST_VALUES.txt, and the table of
# WMM2025testvalues.pdf): decimal year, height above the WGS84 ellipsoid (km), geodetic latitude and
# longitude (deg), X, Y, Z (nT) and declination D (deg), as published (rounded to 0.1 nT, 0.01 deg).
NOAA_WMM2025 = [
    (2025.0, 0, 80, 0, 6521.6, 145.9, 54791.5, 1.28),
    (2025.0, 0, 0, 120, 39677.8, -109.6, -10580.2, -0.16),
    (2025.0, 0, -80, 240, 6117.5, 15751.9, -52022.5, 68.78),
    (2025.0, 100, 80, 0, 6216.0, 92.4, 52598.8, 0.85),
    (2025.0, 100, 0, 120, 37688.6, -96.2, -10152.1, -0.15),
    (2025.0, 100, -80, 240, 5907.6, 14780.3, -49540.7, 68.21),
    (2027.5, 0, 80, 0, 6500.8, 294.5, 54869.4, 2.59),
    (2027.5, 0, 0, 120, 39701.6, -167.4, -10381.8, -0.24),
    (2027.5, 0, -80, 240, 6200.7, 15730.3, -51783.7, 68.49),
    (2027.5, 100, 80, 0, 6196.7, 233.8, 52670.5, 2.16),
    (2027.5, 100, 0, 120, 37711.5, -148.7, -9969.8, -0.23),
    (2027.5, 100, -80, 240, 5984.0, 14760.1, -49317.7, 67.93),
]


@pytest.mark.parametrize(("year", "alt_km", "lat", "lon", "x", "y", "z", "dec"), NOAA_WMM2025)
def test_wmm2025_against_noaa_test_values(year, alt_km, lat, lon, x, y, z, dec):
    f = EarthField.from_wmm(lat, lon, year, altitude_m=alt_km * 1000.0)
    nt = 1e-9
    # Published values are rounded to 0.1 nT and 0.01 deg.
    assert f.north == pytest.approx(x * nt, abs=0.051 * nt)
    assert f.east == pytest.approx(y * nt, abs=0.051 * nt)
    assert f.vertical == pytest.approx(z * nt, abs=0.051 * nt)
    assert math.degrees(f.declination) == pytest.approx(dec, abs=0.0051)
    assert f.horizontal == pytest.approx(math.hypot(x, y) * nt, abs=0.1 * nt)
    # Longitude 240 E is -120 E.
    if lon == 240:
        g = EarthField.from_wmm(lat, -120.0, year, altitude_m=alt_km * 1000.0)
        assert g.horizontal == pytest.approx(f.horizontal, rel=1e-12)


def test_wmm_accepts_dates_and_refuses_outside_life():
    a = EarthField.from_wmm(50.0, -4.0, dt.date(2027, 7, 2))
    b = EarthField.from_wmm(50.0, -4.0, decimal_year(dt.date(2027, 7, 2)))
    c = EarthField.from_wmm(50.0, -4.0, dt.datetime(2027, 7, 2, 0, 0))
    assert a == b == c
    assert decimal_year(dt.date(2027, 1, 1)) == 2027.0
    assert decimal_year(dt.datetime(2026, 1, 1, 12)) == pytest.approx(2026 + 0.5 / 365)
    for far in (dt.date(9999, 12, 31), dt.datetime(9999, 12, 31, 12), dt.date(1, 1, 1)):
        with pytest.raises(ValueError, match="date must lie in the years 1000 to 3000"):  # not OverflowError
            decimal_year(far)
    with pytest.raises(ValueError, match="outside the life of WMM2025"):
        EarthField.from_wmm(50.0, -4.0, 2031.0)
    with pytest.raises(ValueError, match="allow_outside_model"):
        EarthField.from_wmm(50.0, -4.0, dt.date(2024, 6, 1))
    old = EarthField.from_wmm(50.0, -4.0, 2024.5, allow_outside_model=True)
    assert 15e-6 < old.horizontal < 25e-6
    with pytest.raises(TypeError, match="date must be"):
        EarthField.from_wmm(50.0, -4.0, "2027-01-01")
    with pytest.raises(ValueError, match="latitude_deg"):
        EarthField.from_wmm(91.0, 0.0, 2027.0)
    with pytest.raises(ValueError, match="longitude_deg"):
        EarthField.from_wmm(0.0, 400.0, 2027.0)
    with pytest.raises(TypeError, match="allow_outside_model"):
        EarthField.from_wmm(0.0, 0.0, 2027.0, allow_outside_model=1)


def test_dipole_and_derived_quantities():
    f = EarthField.dipole(49.2, 18e-6, declination=0.1)
    assert math.degrees(f.inclination) == pytest.approx(66.6, abs=0.1)  # docs/theory/earth-field.md: 66.6 deg
    assert f.vertical == pytest.approx(2 * 18e-6 * math.tan(math.radians(49.2)), rel=1e-15)
    assert f.tan_dip == pytest.approx(f.vertical / f.horizontal)
    assert f.total == pytest.approx(math.hypot(f.horizontal, f.vertical))
    np.testing.assert_allclose(f.ned, [18e-6 * math.cos(0.1), 18e-6 * math.sin(0.1), f.vertical])
    assert not f.ned.flags.writeable
    south = EarthField.dipole(-30.0, 30e-6)
    assert south.vertical < 0 and south.inclination < 0
    # body() is R_nb^T m_n.
    psi, roll, pitch = np.array([0.3, -2.0]), np.array([0.1, -0.2]), np.array([0.05, 0.0])
    np.testing.assert_allclose(f.body(psi, roll, pitch), ned_to_body(f.ned, psi, roll, pitch), rtol=0,
                               atol=1e-20)


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    (dict(horizontal=0.0, vertical=1e-5), ValueError, "horizontal must be > 0"),
    (dict(horizontal=-1e-5, vertical=1e-5), ValueError, "horizontal must be > 0"),
    (dict(horizontal=float("nan"), vertical=1e-5), ValueError, "horizontal must be a finite"),
    (dict(horizontal=1e-5, vertical=float("inf")), ValueError, "vertical must be a finite"),
    (dict(horizontal=1e-5, vertical=1e-5, declination=4.0), ValueError, "declination must lie"),
    (dict(horizontal="1e-5", vertical=1e-5), TypeError, "horizontal must be a real number"),
])
def test_bad_fields(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        EarthField(**kwargs)


def test_bad_dipole():
    with pytest.raises(ValueError, match="latitude_deg must lie in"):
        EarthField.dipole(90.0, 18e-6)
    with pytest.raises(ValueError, match="horizontal must be > 0"):
        EarthField.dipole(10.0, 0.0)
