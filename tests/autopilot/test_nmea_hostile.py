"""Hostile NMEA logs (issue: logs read as a navigator reads them): mis-ordered, lost and corrupt
sentences, several heading sources, glitches, malformed and out-of-range fields, a date that does
not advance at midnight, and a track across the pole (autopilot/io/nmea.py)."""

from __future__ import annotations

import datetime as dt
import functools
import io
import math
import warnings

import noisy_zigzag
import numpy as np
import pynmea2
import pytest
from noisy_zigzag import SHIP, sentence

import compass
import plant
from autopilot.io import nmea


def _field(line: str, i: int) -> str:
    return line.split("*")[0].split(",")[i]


def _fit(lines) -> plant.IdentificationResult:
    log = nmea.read_log(list(lines))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", plant.PoorlyExcitedTrialWarning)
        return plant.identify(log.trial())


@functools.lru_cache(maxsize=1)
def _clean_fit() -> plant.IdentificationResult:
    return _fit(noisy_zigzag.nmea_lines())


def test_the_clean_log_reads_without_a_problem():
    log = nmea.read_log(list(noisy_zigzag.nmea_lines()))
    assert not log.has_problems, log.report()
    res = _clean_fit()
    assert res.value("K") == pytest.approx(SHIP.steering.K, rel=2e-3)


@pytest.mark.parametrize("how", ["lost", "corrupt"])
def test_lost_or_corrupt_time_marks_leave_k_and_t_within_the_clean_fits_interval(how):
    lines = list(noisy_zigzag.nmea_lines())
    rmc = [i for i, line in enumerate(lines) if "RMC" in line][20::40]
    if how == "lost":
        lines = [line for i, line in enumerate(lines) if i not in set(rmc)]
    else:  # one character changed: the checksum no longer matches
        for i in rmc:
            lines[i] = lines[i].replace(",A,", ",V,", 1)
    log = nmea.read_log(lines)
    assert log.counts["mark_lost"] == 4 * len(rmc)  # HDT, HDG, ROT, RSA of each lost second
    assert "lost or corrupt RMC/ZDA" in log.report()
    clean, res = _clean_fit(), _fit(lines)
    for name in ("K", "T"):
        assert abs(res.value(name) - clean.value(name)) < 1.96 * clean.std(name), name


def test_no_second_takes_the_time_of_the_second_before_it():
    lines = list(noisy_zigzag.nmea_lines())
    rmc = [i for i, line in enumerate(lines) if "RMC" in line]
    gone = rmc[50]
    log = nmea.read_log(lines[:gone] + lines[gone + 1:])
    truth = nmea.read_log(lines)
    # every heading read is the one of its own second in the complete log
    at = {t: v for t, v in zip(truth.true_heading.time, truth.true_heading.value, strict=True)}
    assert all(at[t] == v for t, v in zip(log.true_heading.time, log.true_heading.value, strict=True))
    assert len(log.true_heading) == len(truth.true_heading) - 1


def test_hdt_after_hdg_in_the_same_second_gives_the_right_card():
    """Multiplexed logs send HDG before HDT within a second: pair by time mark, not by line order."""
    n = 720
    psi = np.radians(0.5) * np.arange(n)  # a slow swing, 0.5 deg/s
    dev = np.radians(1.0) + np.radians(2.0) * np.sin(psi)
    lines = []
    for k in range(n):
        when = dt.datetime(2026, 3, 1, 8, 0, 0) + dt.timedelta(seconds=k)
        lines.append(sentence(f"GPZDA,{when:%H%M%S}.00,01,03,2026,00,00"))
        d = math.degrees(dev[k])
        lines.append(sentence(f"HCHDG,{math.degrees(psi[k] - dev[k]) % 360:.2f},{abs(d):.2f},"
                               f"{'E' if d >= 0 else 'W'},0.00,E"))
        lines.append(sentence(f"HEHDT,{math.degrees(psi[k]) % 360:.2f},T"))
    z, deviation, sources = nmea.read_log(lines).deviation_table()
    assert sources["unpaired"] == 0 and z.size == n
    card = compass.analyse_deviation(z, deviation)
    assert math.degrees(card["A"]) == pytest.approx(1.0, abs=0.01)  # the old pairing gave 0.5
    assert math.degrees(card["B"]) == pytest.approx(2.0, abs=0.01)


def test_a_compass_sentence_without_hdt_in_its_second_takes_the_interpolated_heading():
    lines = [sentence("GPZDA,120000.00,01,06,2026,00,00"), sentence("HEHDT,359.00,T"),
             sentence("GPZDA,120001.00,01,06,2026,00,00"), sentence("HCHDG,0.00,0.0,E,0.0,E"),
             sentence("GPZDA,120002.00,01,06,2026,00,00"), sentence("HEHDT,3.00,T")]
    _, deviation, sources = nmea.read_log(lines).deviation_table()
    assert sources["unpaired"] == 0 and math.degrees(deviation[0]) == pytest.approx(1.0, abs=1e-9)
    # beyond max_age on either side there is nothing to pair with
    with pytest.raises(ValueError, match="no compass sentence has an HDT"):
        nmea.read_log(lines).deviation_table(max_age=0.5)


def test_two_true_heading_talkers_are_never_merged():
    lines = []
    for line in noisy_zigzag.nmea_lines():
        lines.append(line)
        if "HEHDT" in line:
            lines.append(sentence(f"GPHDT,{(float(_field(line, 1)) + 3.0) % 360:.2f},T"))
    log = nmea.read_log(lines)
    gyro = nmea.read_log(list(noisy_zigzag.nmea_lines()))
    assert log.heading_source == "HE" and log.heading_sources == {"HE": 237, "GP": 237}
    np.testing.assert_array_equal(log.true_heading.value, gyro.true_heading.value)
    assert "true heading (HDT) from HE (237); not used: GP 237" in log.report()
    satellite = nmea.read_log(lines, heading_source="GP")
    diff = np.degrees(np.angle(np.exp(1j * (satellite.true_heading.value - gyro.true_heading.value))))
    assert np.allclose(diff, 3.0, atol=0.006)
    with pytest.raises(ValueError, match=r"no HDT sentence from heading_source 'GN'.*GP \(237\), HE \(237\)"):
        nmea.read_log(lines, heading_source="GN")
    with pytest.raises(ValueError, match="heading_source must be an NMEA talker"):
        nmea.read_log(lines, heading_source="gyro")


def test_the_talker_with_more_sentences_is_chosen():
    lines = [sentence("GPZDA,120000.00,01,06,2026,00,00"), sentence("GPHDT,10.00,T"),
             sentence("HEHDT,11.00,T"), sentence("GPZDA,120001.00,01,06,2026,00,00"),
             sentence("HEHDT,11.00,T")]
    assert nmea.read_log(lines).heading_source == "HE"


def test_a_180_degree_glitch_is_dropped_with_a_warning_and_leaves_the_fit_alone():
    lines = list(noisy_zigzag.nmea_lines())
    i = [k for k, line in enumerate(lines) if "HDT" in line][100]
    lines[i] = sentence(f"HEHDT,{(float(_field(lines[i], 1)) + 180.0) % 360:.2f},T")
    with pytest.warns(nmea.LogWarning, match=rf"1 heading\(s\) dropped as outliers.*line {i + 1}"):
        log = nmea.read_log(lines)
    assert log.counts["outliers"] == 1 and len(log.true_heading) == 236
    assert "1 headings dropped as outliers" in log.report()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", nmea.LogWarning)
        res = _fit(lines)
    clean = _clean_fit()
    assert abs(res.value("K") - clean.value("K")) < clean.std("K")


def test_a_glitch_on_the_first_heading_is_dropped_too():
    lines = [sentence("GPZDA,120000.00,01,06,2026,00,00"), sentence("HEHDT,190.00,T")]
    for k in range(1, 6):
        lines += [sentence(f"GPZDA,12000{k}.00,01,06,2026,00,00"), sentence(f"HEHDT,{10 + k:.2f},T")]
    with pytest.warns(nmea.LogWarning):
        log = nmea.read_log(lines)
    assert np.allclose(np.degrees(log.true_heading.value), [11, 12, 13, 14, 15])


def test_a_real_fast_turn_is_not_an_outlier():
    lines = []
    for k in range(10):
        lines += [sentence(f"GPZDA,12000{k}.00,01,06,2026,00,00"),
                  sentence(f"HEHDT,{(15.0 * k) % 360:.2f},T")]
    with warnings.catch_warnings():
        warnings.simplefilter("error", nmea.LogWarning)
        log = nmea.read_log(lines)
    assert len(log.true_heading) == 10


@pytest.mark.parametrize("body,why", [
    ("HEHDT,1_0.5,T", "not a number: '1_0.5'"),  # float() takes it as 10.5
    ("HEHDT,1e2,T", "not a number"),
    ("HEHDT,nan,T", "not a number"),
    ("HEHDT,400.0,T", "outside [0, 360]"),
    ("HEHDT,-5.0,T", "outside [0, 360]"),
    ("HCHDG,10.0,1.0,E,400.0,E", "outside [0, 180]"),
    ("HCHDG,10.0,1_0,E,4.0,E", "not a number"),
    ("IIRSA,2000.0,A,,", "outside [-90, 90]"),
    ("GPVTG,90.0,T,,M,1e300,N,,K,A", "not a number"),
    ("GPVTG,90.0,T,,M,700.0,N,,K,A", "outside [0, 60]"),
    ("GPRMC,120001.00,A,5400.0000,N,01000.0000,E,1e300,90.0,010626,,,A", "not a number"),
    ("GPRMC,120001.00,A,5400.0000,N,01000.0000,E,700.0,90.0,010626,,,A", "outside [0, 60]"),
    ("GPRMC,120001.00,A,9100.0000,N,01000.0000,E,10.0,90.0,010626,,,A", "outside +-90 deg"),
    ("GPRMC,120001.00,A,5460.0000,N,01000.0000,E,10.0,90.0,010626,,,A", "outside +-90 deg"),
    ("GPRMC,120001.00,A,54_0.0000,N,01000.0000,E,10.0,90.0,010626,,,A", "is not ddmm.mm"),
    ("GPRMC,120001.00,A,5400.0000,N,18100.0000,E,10.0,90.0,010626,,,A", "outside +-180 deg"),
    ("GPRMC,120001.00,A,5400.0000,N,01000.0000,E,10.0,90.0,010626,400.0,E,A", "outside [0, 180]"),
    ("TIROT,5000.0,A", "outside [-1200, 1200]"),
])
def test_malformed_and_out_of_range_fields_are_bad_fields(body, why):
    log = nmea.read_log([sentence("GPZDA,120000.00,01,06,2026,00,00"), sentence(body)])
    assert log.counts["bad_field"] == 1 and why in log.problems[-1], log.problems
    assert len(log.true_heading) == len(log.speed) == len(log.rudder) == len(log.position) == 0


def test_midnight_with_a_date_that_does_not_advance_is_the_next_day():
    lines = []
    for k in range(120):
        when = dt.datetime(2026, 6, 1, 23, 59, 0) + dt.timedelta(seconds=k)
        lines += [sentence(f"GPRMC,{when:%H%M%S}.00,A,5400.0000,N,01000.0000,E,10.0,90.0,010626,,,A"),
                  sentence(f"HEHDT,{0.1 * k:.2f},T")]
    log = nmea.read_log(lines)
    assert log.counts["time_backwards"] == 0 and log.counts["date_not_advanced"] == 60
    assert "60 time marks past midnight with the date not advanced" in log.report()
    np.testing.assert_allclose(log.marks, np.arange(120.0))
    assert len(log.true_heading) == 120 and log.dates[-1] == dt.date(2026, 6, 2)


def test_a_track_across_the_pole_writes_valid_latitudes():
    n = 400
    t = np.arange(float(n))
    buf = io.StringIO()
    nmea.write_log(buf, t, np.zeros(n), np.zeros(n), np.zeros(n), 0.0, np.zeros(n), np.zeros(n),
                   start=dt.datetime(2026, 6, 1), position=(89.99, 10.0), speed=10.0)
    rmc = [pynmea2.parse(line, check=True) for line in buf.getvalue().splitlines() if "RMC" in line]
    lat = np.array([m.latitude for m in rmc])
    assert np.all(np.abs(lat) <= 90.0) and lat[-1] < 89.99  # over the pole and down the other side
    assert np.all([0.0 <= float(m.lat[2:]) < 60.0 for m in rmc])
    assert rmc[-1].longitude == pytest.approx(-170.0, abs=1e-6)
    log = nmea.read_log(buf.getvalue().splitlines())
    assert log.counts["bad_field"] == 0 and len(log.position) == n
    with pytest.raises(ValueError, match=r"latitude_deg must lie in \[-90, 90\]"):
        nmea.write_log(io.StringIO(), t, np.zeros(n), np.zeros(n), np.zeros(n), 0.0, np.zeros(n), np.zeros(n),
                       start=dt.datetime(2026, 6, 1), position=(91.0, 10.0), speed=10.0)


def test_minutes_never_round_up_to_sixty():
    assert nmea._longitude(-0.99999999) == ("00100.0000", "W")
    assert nmea._latitude(50.999999999) == ("5100.0000", "N")
