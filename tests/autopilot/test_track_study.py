"""The route study's "what must hold" (issue 24): the example GPX route, the Mariner at service speed,
a 1 kn beam current, a moderate sea; and the command line of a route."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import envs
import plant
from autopilot import cli
from autopilot.cli.route import route_record
from autopilot.io.geodesy import LocalTangentPlane
from autopilot.io.gpx import read_route, write_route
from autopilot.simulation.track_study import route_keywords, sail, track_study

EXAMPLE = Path(__file__).parents[2] / "examples" / "four_waypoints.gpx"


def _route():
    g = read_route(EXAMPLE)
    plane = LocalTangentPlane(g.latitude_deg[0], g.longitude_deg[0])
    return envs.Route(*plane.to_north_east(g.latitude_deg, g.longitude_deg), g.names), plane


def test_the_example_route_has_four_waypoints_legs_of_a_few_miles_and_turns_of_60_to_90_deg():
    route, _ = _route()
    assert route.waypoints == 4
    assert all(1.5 * 1852 < length < 5 * 1852 for length in route.lengths)
    assert all(60 <= abs(math.degrees(route.course_change(k))) <= 90 for k in (1, 2))


def test_what_must_hold_track_mode_against_heading_mode():
    """The current from 000 is across the two eastbound legs (from the ship's beam)."""
    route, _ = _route()
    rows = {(r.mode, r.card, r.current_knots): r
            for r in track_study(route, current_knots=1.0, current_from=0.0, seas=("moderate",))}
    track = rows["track", "card B 6 deg", 1.0]
    heading = rows["heading", "card B 6 deg", 1.0]
    assert track.cross_track_rms_m <= 30.0
    assert heading.cross_track_rms_m >= 5.0 * track.cross_track_rms_m
    for mode in ("track", "heading"):  # without current and deviation both small
        assert rows[mode, "none", 0.0].cross_track_rms_m <= 30.0
    assert all(r.waypoints_reached == 3 for r in rows.values())


def test_route_record_follows_the_run():
    route, plane = _route()
    ship = plant.as_ship("mariner")
    from autopilot.control.guidance import track_policy
    from autopilot.control.tuning import tune

    pd = tune(ship).controller
    kw = route_keywords(route, ship, pd, current_speed=0.3, current_from=math.radians(90.0),
                        sea_state=plant.SeaState(significant_height=0.0, peak_period=8.0),
                        episode_duration=900.0)
    run = sail(track_policy(ship, pd, "track", 1000.0, ship.length, 1.0), kw, 0)
    rec = route_record(run, plane)
    n = run.info["time"].size
    assert all(len(v) == n for v in rec.values())
    leg = run.info["leg"].astype(int)
    assert list(rec["destination_id"]) == [route.names[k + 1] for k in leg]
    lat, lon = plane.to_latitude_longitude(route.north_m[1], route.east_m[1])
    first = leg == 0
    np.testing.assert_allclose(rec["destination_latitude_deg"][first], lat)
    np.testing.assert_allclose(rec["destination_longitude_deg"][first], lon)
    d = np.hypot(route.north_m[leg + 1] - run.info["north"], route.east_m[leg + 1] - run.info["east"])
    np.testing.assert_allclose(rec["distance_to_destination_m"], d)
    assert rec["arrived"].dtype == bool and not rec["arrived"][0]
    # the first leg runs east into the current from the east: over the ground the speed less the current's
    np.testing.assert_allclose(np.median(rec["speed_m_s"][first]), ship.speed - 0.3, rtol=1e-3)
    # RMB's closing velocity: the rate at which the distance to the destination falls
    closing = -np.diff(d) / np.diff(run.info["time"])
    same_leg = first[1:] & first[:-1]
    np.testing.assert_allclose(rec["speed_m_s"][1:][same_leg], closing[same_leg], rtol=2e-3, atol=2e-3)
    bearing = route.bearings[0] % (2 * math.pi)
    np.testing.assert_allclose(rec["bearing_origin_to_destination_rad"][first], bearing)


def _cli(argv, capsys):
    code = cli.main(argv)
    return code, capsys.readouterr()


def test_command_line_route_json(capsys):
    argv = ["simulate", "mariner", "--route", str(EXAMPLE), "--current-knots", "1", "--json"]
    code, out = _cli(argv, capsys)
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["waypoints_reached"] == 3
    assert 0.0 < data["cross_track_error_rms_m"] <= data["cross_track_error_max_m"] < 200.0
    assert data["mode"] == "track" and len(data["legs"]) == 3


@pytest.mark.parametrize(("body", "fragment"), [
    ("<gpx></gpx>", "no route"),
    ('<gpx><rte><rtept lat="50" lon="1"/></rte></gpx>', "one point"),
    ('<gpx><rte><rtept lat="99" lon="1"/><rtept lat="50" lon="1"/></rte></gpx>', "bad coordinates"),
    ("garbage", "not a GPX file"),
])
def test_command_line_refuses_a_malformed_gpx_in_one_line(tmp_path, capsys, body, fragment):
    path = tmp_path / "bad.gpx"
    path.write_text(body)
    code, out = _cli(["simulate", "mariner", "--route", str(path)], capsys)
    assert code == 2 and out.out == ""
    assert out.err.count("\n") == 1 and "--route" in out.err and fragment in out.err


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--current-knots", "16"], "--current-knots"),  # the Mariner sails 15 kn
    (["--current-knots", "-1"], "--current-knots"),
])
def test_command_line_refuses_bad_currents_in_one_line(tmp_path, capsys, argv, fragment):
    path = tmp_path / "r.gpx"
    write_route(path, [51.0, 51.03], [1.5, 1.5])
    code, out = _cli(["simulate", "mariner", "--route", str(path), *argv], capsys)
    assert code == 2 and out.err.count("\n") == 1 and fragment in out.err


def test_the_guide_writes_the_example_route():
    """docs/guide/route.md writes the waypoints of examples/four_waypoints.gpx (its build runs elsewhere)."""
    text = (Path(__file__).parents[2] / "docs" / "guide" / "route.md").read_text()
    g = read_route(EXAMPLE)
    flat = " ".join(text.split())
    assert str(g.latitude_deg.tolist()) in flat and str(g.longitude_deg.tolist()) in flat


def test_command_line_route_nmea_parses_and_its_route_sentences_match_the_record(tmp_path, capsys):
    """--nmea with --route: every line parses (pynmea2, checksums), one RMC and one XTE, APB, RMB per
    sample; APB names the route's waypoints in turn, and RMB says when the ship is inside the last one's
    arrival circle (it passes it closer than that)."""
    import pynmea2

    log = tmp_path / "route.nmea"
    argv = ["simulate", "mariner", "--route", str(EXAMPLE), "--sea", "calm", "--nmea", str(log), "--json"]
    code, out = _cli(argv, capsys)
    assert code == 0, out.err
    data = json.loads(out.out)
    counts = {}
    destinations = []
    arrived = set()
    for line in log.read_text().splitlines():
        msg = pynmea2.parse(line, check=True)
        counts[msg.sentence_type] = counts.get(msg.sentence_type, 0) + 1
        if msg.sentence_type == "APB" and (not destinations or destinations[-1] != msg.dest_waypoint_id):
            destinations.append(msg.dest_waypoint_id)
        if msg.sentence_type == "RMB" and msg.arrival_alarm == "A":
            arrived.add(msg.dest_waypoint_id)
    steps = round(data["duration_s"]) + 1
    assert counts == dict.fromkeys(("RMC", "HDT", "HDG", "ROT", "RSA", "XTE", "APB", "RMB"), steps)
    assert destinations == data["waypoints"][1:]
    assert data["legs"][-1]["closest_approach_m"] < 185.2 and "END" in arrived


def test_command_line_route_heading_monitor_sounds_on_card_b_only(capsys):
    """Card B 6 deg: the compass is 6 deg off on the eastbound legs, beyond a 5 deg monitor; no card (and a
    perfect magnetometer's noise only): the monitor is silent."""
    base = ["simulate", "mariner", "--route", str(EXAMPLE), "--sea", "calm", "--mode", "heading",
            "--heading-monitor-deg", "5", "--json"]
    code, out = _cli([*base, "--deviation-card", "0,6,0,0,0,0"], capsys)
    assert code == 0, out.err
    card_b = json.loads(out.out)
    code, out = _cli([*base, "--deviation-card", "0,0,0,0,0,0"], capsys)
    assert code == 0, out.err
    clean = json.loads(out.out)
    assert clean["heading_monitor_alarm_s"] == 0.0
    assert card_b["heading_monitor_alarm_s"] > 600.0  # most of the two 3 nm eastbound legs (~740 s each)
    assert {"off_heading_alarm_s", "rudder_limit_s"} <= card_b.keys()
