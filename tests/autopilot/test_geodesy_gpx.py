"""autopilot.io.geodesy against geographiclib's geodesics and by round trips; autopilot.io.gpx
reading, writing and refusing bad files."""

import math

import numpy as np
import pytest

from autopilot.io.geodesy import LocalTangentPlane
from autopilot.io.gpx import read_route, write_route


@pytest.mark.parametrize("origin", [(51.0, 1.5), (-33.9, 151.2), (70.0, -179.9), (0.0, 0.0)])
def test_plane_distances_and_bearings_are_the_geodesics_within_a_metre(origin):
    geodesic = pytest.importorskip("geographiclib.geodesic").Geodesic.WGS84
    plane = LocalTangentPlane(*origin)
    rng = np.random.default_rng(1)
    for _ in range(30):
        azimuth, distance = rng.uniform(-180, 180), rng.uniform(100.0, 60e3)  # up to 32 nm
        g = geodesic.Direct(origin[0], origin[1], azimuth, distance)
        north, east = plane.to_north_east(g["lat2"], g["lon2"])
        assert math.hypot(north, east) == pytest.approx(distance, abs=1.0)
        assert math.degrees(math.atan2(east, north)) == pytest.approx(azimuth, abs=2e-4)


def test_legs_away_from_the_origin_keep_their_length_and_bearing():
    geodesic = pytest.importorskip("geographiclib.geodesic").Geodesic.WGS84
    plane = LocalTangentPlane(51.0, 1.5)
    a, b = (51.2, 1.8), (51.25, 1.95)
    g = geodesic.Inverse(*a, *b)
    na, ea = plane.to_north_east(*a)
    nb, eb = plane.to_north_east(*b)
    assert math.hypot(nb - na, eb - ea) == pytest.approx(g["s12"], rel=1e-4)
    # the plane's north is the origin's meridian: the meridian at a is turned from it by the
    # convergence, about (lon_a - lon_0) sin(lat)
    convergence = (a[1] - 1.5) * math.sin(math.radians(0.5 * (a[0] + 51.0)))
    grid = math.degrees(math.atan2(eb - ea, nb - na))
    assert grid + convergence == pytest.approx(g["azi1"], abs=0.005)


def test_round_trips_to_and_from_latitude_longitude():
    plane = LocalTangentPlane(51.0, 1.5)
    rng = np.random.default_rng(2)
    lat = 51.0 + rng.uniform(-0.5, 0.5, 100)
    lon = 1.5 + rng.uniform(-0.8, 0.8, 100)
    n, e = plane.to_north_east(lat, lon)
    back = plane.to_latitude_longitude(n, e)
    np.testing.assert_allclose(back[0], lat, atol=1e-10)
    np.testing.assert_allclose(back[1], lon, atol=1e-10)
    n2, e2 = plane.to_north_east(*plane.to_latitude_longitude(n, e))
    np.testing.assert_allclose(n2, n, atol=1e-6)
    np.testing.assert_allclose(e2, e, atol=1e-6)
    assert plane.to_north_east(51.0, 1.5) == (0.0, 0.0)


def test_bad_coordinates_name_themselves():
    with pytest.raises(ValueError, match="latitude_deg"):
        LocalTangentPlane(0.0, 0.0).to_north_east(91.0, 0.0)
    with pytest.raises(ValueError, match="origin"):
        LocalTangentPlane(0.0, 200.0)
    with pytest.raises(ValueError, match="far"):
        LocalTangentPlane(0.0, 0.0).to_latitude_longitude(0.0, 2e7)


def test_write_then_read_a_route(tmp_path):
    path = tmp_path / "r.gpx"
    write_route(path, [51.0, 51.05, 51.05], [1.5, 1.5, 1.6], names=["A", "B", "C"])
    r = read_route(path)
    assert r.names == ("A", "B", "C") and r.source == "rte"
    np.testing.assert_array_equal(r.latitude_deg, [51.0, 51.05, 51.05])
    np.testing.assert_array_equal(r.longitude_deg, [1.5, 1.5, 1.6])


def _gpx(body):
    return ('<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1">'
            f"{body}</gpx>")


def test_a_track_or_waypoints_serve_when_there_is_no_route(tmp_path):
    path = tmp_path / "t.gpx"
    path.write_text(_gpx('<trk><trkseg><trkpt lat="50" lon="1"/><trkpt lat="50.1" lon="1"/></trkseg></trk>'
                         '<wpt lat="10" lon="1"/><wpt lat="11" lon="1"/>'))
    r = read_route(path)
    assert r.source == "trk" and r.names == ("WP1", "WP2")
    path.write_text(_gpx('<wpt lat="10" lon="1"><name>X</name></wpt><wpt lat="11" lon="1"/>'))
    assert read_route(path).names == ("X", "WP2")


@pytest.mark.parametrize(("text", "message"), [
    ("this is not xml", "not a GPX file"),
    (_gpx(""), "no route"),
    (_gpx('<rte><rtept lat="50" lon="1"/></rte>'), "one point"),
    (_gpx('<rte><rtept lat="95" lon="1"/><rtept lat="50" lon="1"/></rte>'), "bad coordinates"),
    (_gpx('<rte><rtept lat="abc" lon="1"/><rtept lat="50" lon="1"/></rte>'), "coordinates"),
    (_gpx('<rte><rtept lat="50" lon="1"/><rtept lat="50" lon="1"/></rte>'), "same"),
])
def test_malformed_files_give_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "bad.gpx"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as caught:
        read_route(path)
    assert "bad.gpx" in str(caught.value) and "\n" not in str(caught.value)
