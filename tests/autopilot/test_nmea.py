"""NMEA 0183 logs: reading with pynmea2, counting every unused line, writing (autopilot/io/nmea.py)."""

import datetime as dt
import functools
import io
import math

import numpy as np
import pynmea2
import pytest

import compass
from autopilot.io import nmea


def _sentence(body: str) -> str:
    checksum = functools.reduce(lambda a, c: a ^ ord(c), body, 0)
    return f"${body}*{checksum:02X}"


def _voyage(n=60, step=1.0, position=(50.9, -1.4)):
    t = np.arange(n) * step
    psi = np.unwrap(np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + 0.3)
    deviation = np.radians(2.0) * np.sin(psi) + np.radians(1.0)
    variation = math.radians(-1.5)
    compass_heading = psi - variation - deviation
    rate = np.gradient(psi, t)
    rudder = np.radians(5.0) * np.sin(t / 7.0)
    buf = io.StringIO()
    count = nmea.write_log(buf, t, psi, compass_heading, deviation, variation, rate, rudder,
                           start=dt.datetime(2026, 6, 1, 23, 59, 30, 250000), position=position, speed=7.5)
    return buf.getvalue(), dict(t=t, psi=psi, deviation=deviation, variation=variation, rate=rate,
                                rudder=rudder,
                                compass=compass_heading), count


def test_the_written_log_parses_with_pynmea2_and_gives_the_values_back():
    text, v, count = _voyage()
    lines = text.splitlines()
    assert count == len(lines) == 5 * v["t"].size and text.endswith("\r\n")
    parsed = [pynmea2.parse(line, check=True) for line in lines]  # every checksum right
    kinds = [p.sentence_type for p in parsed]
    assert kinds[:5] == ["RMC", "HDT", "HDG", "ROT", "RSA"]
    hdt = np.radians([float(p.heading) for p in parsed if p.sentence_type == "HDT"])
    assert np.max(np.abs(compass.wrap_angle(hdt - v["psi"]))) < math.radians(0.006)
    hdg = [p for p in parsed if p.sentence_type == "HDG"]
    dev = np.radians([float(p.deviation) * (1 if p.dev_dir == "E" else -1) for p in hdg])
    assert np.max(np.abs(dev - v["deviation"])) < math.radians(0.006)
    assert {(float(p.variation), p.var_dir) for p in hdg} == {(1.5, "W")}
    rot = np.radians([float(p.rate_of_turn) for p in parsed if p.sentence_type == "ROT"]) / 60.0
    assert np.max(np.abs(rot - v["rate"])) < math.radians(0.001) / 60
    rsa = np.radians([float(p.rsa_starboard) for p in parsed if p.sentence_type == "RSA"])
    assert np.max(np.abs(rsa - v["rudder"])) < math.radians(0.006)
    rmc = [p for p in parsed if p.sentence_type == "RMC"]
    assert rmc[0].datetime == dt.datetime(2026, 6, 1, 23, 59, 30, 250000, tzinfo=rmc[0].datetime.tzinfo)
    assert rmc[40].datestamp == dt.date(2026, 6, 2)  # past midnight
    assert rmc[0].latitude == pytest.approx(50.9) and rmc[0].longitude == pytest.approx(-1.4)


def test_reading_back_gives_the_trial_and_the_deviation_card():
    text, v, _ = _voyage(step=0.5)
    log = nmea.read_log(text.splitlines())
    assert not log.has_problems and log.counts["used"] == 5 * v["t"].size
    trial = log.trial()
    assert np.allclose(trial.time, v["t"], atol=1e-9)  # the fractions of a second, across midnight
    assert np.max(np.abs(trial.heading - (v["psi"] - v["psi"][0] + trial.heading[0]))) < 1e-4
    assert np.max(np.abs(trial.rate - v["rate"])) < 1e-6 and np.max(np.abs(trial.rudder - v["rudder"])) < 1e-4
    assert trial.speed == pytest.approx(7.5, rel=1e-3)
    z, dev, sources = log.deviation_table()
    assert sources == {"HDG": v["t"].size, "RMC": 0, "WMM": 0, "unpaired": 0}
    assert np.max(np.abs(dev - v["deviation"])) < math.radians(0.02)
    card = compass.analyse_deviation(z, dev)
    assert math.degrees(card["A"]) == pytest.approx(1.0, abs=0.02)
    assert math.degrees(card["B"]) == pytest.approx(2.0, abs=0.05)  # dev = 2 sin(psi) ~ 2 sin(z)


def test_without_variation_fields_the_wmm_gives_it_at_the_logged_position_and_date():
    t = [0.0, 1.0]
    lines = []
    for k in range(2):
        lines += [_sentence(f"GPRMC,12000{k}.00,A,5054.0000,N,00124.0000,W,10.0,90.0,010626,,,A"),
                  _sentence("HEHDT,90.00,T"), _sentence("HCHDM,88.00,M")]
    log = nmea.read_log(lines)
    z, dev, sources = log.deviation_table()
    assert sources["WMM"] == 2 and len(t) == z.size
    d = compass.EarthField.from_wmm(50.9, -1.4, dt.date(2026, 6, 1)).declination
    assert dev[0] == pytest.approx(math.radians(90.0) - d - math.radians(88.0), abs=1e-9)


def test_bad_lines_are_counted_and_reported_never_fatal():
    good = [_sentence("GPZDA,120000.50,01,06,2026,00,00"), _sentence("HEHDT,10.00,T")]
    lines = [
        _sentence("HEHDT,5.00,T"),                      # before any time: untimed
        *good,
        "$HEHDT,12",                                    # cut short
        "$HEHDT,123.4,T*00",                            # bad checksum
        "random text",                                  # not NMEA
        _sentence("XXHDT,10.0,T"),                      # unknown talker
        _sentence("GPGGA,184353.07,1929.045,S,02410.506,E,1,04,2.6,100.00,M,-33.9,M,,0000"),  # not used
        _sentence("HEXYZ,1,2"),                         # unknown to pynmea2
        _sentence("TIROT,abc,A"),                       # bad field
        _sentence("TIROT,10.0,V"),                      # flagged invalid
        "",
        _sentence("GPZDA,115959.00,01,06,2026,00,00"),  # time going back
        _sentence("HEHDT,11.00,T"),                     # no time after it
    ]
    log = nmea.read_log(lines)
    c = log.counts
    assert (c["untimed"], c["no_checksum"], c["bad_checksum"], c["not_nmea"], c["bad_field"], c["invalid"],
            c["time_backwards"], c["blank"]) == (2, 1, 1, 1, 1, 1, 1, 1)
    assert c["unknown_talker"] == {"XX": 1} and c["unused_sentence"] == {"GGA": 1}
    assert c["unknown_sentence"] == {"XYZ": 1}
    assert c["used"] == 2 and len(log.true_heading) == 1
    report = log.report()
    for word in ("bad checksum", "without checksum", "not NMEA", "unknown talker (XX 1)", "bad fields",
                 "before the first RMC/ZDA", "time marks going back", "not used (GGA 1)"):
        assert word in report, word
    assert log.has_problems


def test_logs_without_what_a_use_needs_say_so():
    log = nmea.read_log([_sentence("GPZDA,120000.00,01,06,2026,00,00"), _sentence("HEHDT,10.00,T")])
    with pytest.raises(ValueError, match="no usable RSA"):
        log.trial()
    with pytest.raises(ValueError, match="no usable HDG or HDM"):
        log.deviation_table()
    with pytest.raises(ValueError, match="cannot read the NMEA log"):
        nmea.read_log("/nonexistent/log.nmea")
