"""Tests of the route sentences XTE, APB, RMB and the APB reader (autopilot/io/nmea_route.py).

Truths: every sentence written parses back with pynmea2 (checksum checked) to the record's values
(nautical miles, true bearings, the direction to steer against the side of the track, the flags);
interleaved with a voyage's log each sample's route sentences follow its RMC; the set course read
from an APB log is the heading to steer written (a round trip); malformed lines give one error
naming the file and line.
"""

from __future__ import annotations

import datetime as dt
import io
import math

import numpy as np
import pynmea2
import pytest

from autopilot.io import nmea
from autopilot.io.nmea_route import NAUTICAL_MILE, read_apb, route_sentences, write_route_log

N = 5


def record(n: int = N) -> dict:
    k = np.arange(n, dtype=float)
    return {
        "time_s": 10.0 * k,
        "cross_track_m": np.array([185.2, -92.6, 0.0, 1852.0, -3704.0])[:n],
        "origin_id": "WP1", "destination_id": ["WP2"] * (n - 1) + ["WP3"],
        "destination_latitude_deg": np.full(n, 50.5), "destination_longitude_deg": np.full(n, -1.25),
        "bearing_origin_to_destination_rad": np.full(n, math.radians(45.0)),
        "bearing_to_destination_rad": np.radians(40.0 + k),
        "heading_to_steer_rad": np.radians([350.0, 10.0, 45.0, 359.999, 0.0])[:n],
        "distance_to_destination_m": 1852.0 * (5.0 - k),
        "speed_m_s": np.full(n, 7.0 * nmea.KNOTS),
        "arrived": k >= n - 1, "passed": k >= n - 2,
    }


def test_every_sentence_parses_back_with_pynmea2_to_the_record() -> None:
    r = record()
    sentences = list(route_sentences(r, talker="II"))
    assert [s[3:6] for s in sentences] == ["XTE", "APB", "RMB"] * N
    for k in range(N):
        xte, apb, rmb = (pynmea2.parse(s, check=True) for s in sentences[3 * k: 3 * k + 3])
        miles = abs(r["cross_track_m"][k]) / NAUTICAL_MILE
        steer = "L" if r["cross_track_m"][k] > 0 else "R"  # starboard of the track: steer to port
        assert xte.talker == "II" and xte.warning_flag == "A" and xte.lock_flag == "A"
        assert float(xte.cross_track_err_dist) == pytest.approx(miles, abs=5e-4)
        assert (xte.correction_dir, xte.dist_units) == (steer, "N")
        assert float(apb.cross_track_err_mag) == pytest.approx(miles, abs=5e-4)
        assert (apb.dir_steer, apb.cross_track_unit) == (steer, "N")
        assert apb.arr_circle_entered == ("A" if r["arrived"][k] else "V")
        assert apb.perp_passed == ("A" if r["passed"][k] else "V")
        assert float(apb.bearing_to_dest) == pytest.approx(45.0) and apb.bearing_type == "T"
        assert apb.dest_waypoint_id == r["destination_id"][k]
        assert float(apb.bearing_pres_dest) == pytest.approx(40.0 + k) and apb.bearing_pres_dest_type == "T"
        off = float(apb.heading_to_dest) - math.degrees(r["heading_to_steer_rad"][k])
        assert abs((off + 180.0) % 360.0 - 180.0) <= 0.005  # written to 0.01 deg, 359.999 as 0.00
        assert apb.heading_to_dest_type == "T"
        assert (rmb.status, rmb.cte_correction_dir) == ("A", steer)
        assert float(rmb.cross_track_error) == pytest.approx(miles, abs=5e-4)
        assert (rmb.origin_waypoint_id, rmb.dest_waypoint_id) == ("WP1", r["destination_id"][k])
        destination = (rmb.dest_lat, rmb.dest_lat_dir, rmb.dest_lon, rmb.dest_lon_dir)
        assert destination == ("5030.0000", "N", "00115.0000", "W")
        assert float(rmb.dest_range) == pytest.approx(5.0 - k) and float(rmb.dest_true_bearing) == 40.0 + k
        assert float(rmb.dest_velocity) == pytest.approx(7.0)
        assert rmb.arrival_alarm == ("A" if r["arrived"][k] else "V")


def test_interleaved_with_the_voyage_each_sample_is_followed_by_its_route(tmp_path) -> None:
    r = record()
    voyage = io.StringIO()
    t = r["time_s"]
    nmea.write_log(voyage, t, np.zeros(N), np.zeros(N), np.zeros(N), 0.0, np.zeros(N), np.zeros(N),
                   start=dt.datetime(2026, 6, 1, 12, 0, 0), position=(50.0, -1.0), speed=7.0 * nmea.KNOTS)
    path = tmp_path / "route.nmea"
    count = write_route_log(path, r, voyage=voyage.getvalue().splitlines())
    lines = path.read_text().splitlines()
    assert count == len(lines) == N * (5 + 3)
    assert [s[3:6] for s in lines[:8]] == ["RMC", "HDT", "HDG", "ROT", "RSA", "XTE", "APB", "RMB"]
    # the set course read back from the log: the heading to steer, each at its RMC's time
    time_s, course = read_apb(path)
    np.testing.assert_allclose(time_s, t)
    np.testing.assert_allclose(np.cos(course - r["heading_to_steer_rad"]), 1.0, atol=1e-8)
    # the voyage's own reader still reads the log (the route sentences counted as unused)
    log = nmea.read_log(path)
    assert len(log.true_heading) == N and log.counts["unused_sentence"] == {"XTE": N, "APB": N, "RMB": N}
    with pytest.raises(ValueError, match="voyage has 4 samples"):
        write_route_log(io.StringIO(), r, voyage=voyage.getvalue().splitlines()[:-5])


def _apb(heading: str, flag: str = "T", bearing: str = "45.00") -> str:
    return pynmea2.APB("GP", "APB", ("A", "A", "0.100", "L", "N", "V", "V", bearing, "T", "WP2", "44.00", "T",
                                     heading, flag, "S")).render()


def _rmc(hhmmss: str = "120000.00", variation: str = "2.00,W") -> str:
    body = f"GPRMC,{hhmmss},A,5000.0000,N,00100.0000,W,7.00,0.00,010626,{variation},A"
    return f"${body}*{pynmea2.NMEASentence.checksum(body):02X}"


def test_apb_reader_takes_the_bearing_without_a_heading_and_makes_magnetic_true() -> None:
    lines = [_rmc(), _apb(""), _rmc("120001.00"), _apb("100.00", "M"), ""]
    t, course = read_apb(lines)
    np.testing.assert_allclose(t, [0.0, 1.0])
    np.testing.assert_allclose(np.degrees(course), [45.0, 98.0])  # 100 M with 2 deg W variation


@pytest.mark.parametrize("lines, match", [
    ([_rmc(), _apb("10.0")[:-3]], r"<lines>, line 2: not a whole NMEA sentence"),
    ([_rmc(), _apb("10.0")[:-2] + "00"], r"line 2: the checksum does not match"),
    ([_apb("10.0")], r"line 1: an APB before any RMC or ZDA"),
    ([_rmc(), _apb("400.0")], r"line 2: .*outside 0-360"),
    ([_rmc(), _apb("10.0", "X")], r"line 2: .*flag must be T or M"),
    ([_rmc(variation=","), _apb("10.0", "M")], r"line 2: .*no RMC variation"),
    ([_rmc("120005.00"), _rmc("120001.00")], r"line 2: the time goes back"),
    (["hello"], r"line 1: not a whole NMEA sentence"),
    ([_rmc()], r"<lines>: no APB sentence"),
])
def test_apb_reader_names_the_file_and_line_of_a_malformed_log(lines: list[str], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        read_apb(lines)


def test_apb_reader_names_the_file(tmp_path) -> None:
    path = tmp_path / "bad.nmea"
    path.write_text(f"{_rmc()}\n$GPAPB,broken\n")
    with pytest.raises(ValueError, match=r"bad.nmea, line 2: not a whole NMEA sentence"):
        read_apb(path)
    with pytest.raises(ValueError, match="cannot read the NMEA log"):
        read_apb(tmp_path / "missing.nmea")


@pytest.mark.parametrize("change, match", [
    ({"cross_track_m": np.zeros(3)}, r"record\['cross_track_m'\] must have the length"),
    ({"speed_m_s": np.full(N, math.nan)}, r"record\['speed_m_s'\] must be finite"),
    ({"destination_id": ["W,1"] * N}, "without , \\*"),
    ({"destination_latitude_deg": np.full(N, 91.0)}, "must lie in \\[-90, 90\\]"),
    ({"distance_to_destination_m": np.full(N, -1.0)}, "must be >= 0"),
    ({"time_s": np.zeros(N)}, "must increase"),
])
def test_a_bad_record_is_a_clear_error(change: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        list(route_sentences({**record(), **change}))
    r = record()
    del r["passed"]
    with pytest.raises(ValueError, match="record must hold passed"):
        list(route_sentences(r))
    with pytest.raises(ValueError, match="talker must be two upper-case letters"):
        list(route_sentences(record(), talker="gps"))
