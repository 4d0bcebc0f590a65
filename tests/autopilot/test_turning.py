"""The PD that follows a turn (autopilot.TurningPD): its feed-forward, what IMO asks of a turn, the CLI."""

from __future__ import annotations

import dataclasses
import io
import json
import math

import numpy as np
import pytest

import compass
import envs
import plant
from autopilot import FilteredPD, TurningPD, cli, heading_observer, tune
from autopilot.control.turning import feed_forward
from autopilot.simulation.recording import record_course_change
from envs import DEG_PER_MIN, TurnReference, achievable_rate

MARINER = plant.presets.get("mariner")
CALM = dict(sea_state=plant.SeaState.calm(), magnetism=compass.ShipMagnetism.none(),
            magnetometer=compass.Magnetometer.perfect(), gyro=envs.RateGyro.perfect(),
            inclinometer=compass.Inclinometer())


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order", "frigate-9", "tanker"])
def test_the_feed_forward_of_a_steady_turn_is_its_rudder(name):
    ship = plant.presets.get(name)
    for rudder in np.radians([2.0, 10.0, 25.0]):
        r = plant.steady_rate_of_turn(ship, rudder)  # the stable root of H(r) = K delta
        assert feed_forward(ship.steering, r, 0.0) == pytest.approx(rudder, rel=1e-9)


def test_a_linear_ship_follows_the_reference_on_the_feed_forward_alone():
    # First-order linear Nomoto, a gear without lag: T r' + r = K delta_ff holds along the reference, so with
    # a PD of negligible gain the error stays at what the hold of the rudder over a step of dt leaves: the
    # rudder about dt late, the heading about R dt behind.
    gear = plant.SteeringGear(rudder_limit=1.0, rate_limit=math.inf, time_constant=0.0)
    ship = dataclasses.replace(MARINER, steering=plant.NomotoFirstOrder(K=0.185, T=107.3), gear=gear)
    pd = tune(ship.steering, step=1.0).controller
    weak = dataclasses.replace(pd, gain=1e-6)
    kw = dict(ship=ship, turn=TurnReference(rate_of_turn=30 * DEG_PER_MIN), dt=0.1, episode_duration=400.0,
              scenario=envs.Scenario.fixed(0.0, math.radians(90.0)), **CALM)
    run = record_course_change(TurningPD(weak, ship.steering), 1, 0, kw)
    e = run.info["true_error"][0]
    assert np.max(np.abs(e)) < 1.5 * (30 * DEG_PER_MIN) * 0.1
    steady = record_course_change(TurningPD(weak, ship.steering), 1, 0, {**kw, "turn": None})
    assert np.max(np.abs(steady.info["true_error"][0])) > math.radians(80.0)  # no turn: nothing steers


def _turn_figures(rate_deg_min, change_deg=90.0, ship=MARINER, **extra):
    turn = TurnReference(rate_of_turn=rate_deg_min * DEG_PER_MIN)
    change = math.radians(change_deg)
    pd = tune(ship.steering.linear_part(), step=change).controller
    kw = dict(ship=ship, turn=turn, episode_duration=900.0, scenario=envs.Scenario.fixed(0.0, change), **CALM,
              **extra)
    run = record_course_change(TurningPD(pd, ship.steering), 1, 0, kw)
    heading = np.unwrap(run.info["true_heading"][0])
    overshoot = math.degrees(max(0.0, float(np.max(math.copysign(1.0, change) * (heading - change)))))
    rate = float(np.max(np.abs(np.diff(heading)))) / DEG_PER_MIN
    return overshoot, rate, run


@pytest.mark.parametrize("preset", [30.0, min(120.0, achievable_rate(MARINER) / DEG_PER_MIN)],
                         ids=["30-deg-min", "the-rudder's-rate"])
def test_mariner_turns_90_deg_at_its_preset_rate_without_overshoot(preset):
    overshoot, rate, run = _turn_figures(preset)
    assert overshoot <= 1.0
    assert abs(rate - preset) <= 0.1 * preset
    assert abs(run.info["true_error"][0][-1]) < math.radians(0.5)  # and it got there


def test_the_step_turns_faster_on_the_rudder_limit_and_the_turn_does_not():
    _, rate, turned = _turn_figures(30.0)
    change = math.radians(90.0)
    pd = tune(MARINER.steering.linear_part(), step=change).controller
    kw = dict(ship=MARINER, episode_duration=900.0, scenario=envs.Scenario.fixed(0.0, change), **CALM)
    run = record_course_change(pd, 1, 0, kw)
    heading = np.unwrap(run.info["true_heading"][0])
    assert np.max(np.abs(np.diff(heading))) / DEG_PER_MIN > 1.5 * rate
    limit = MARINER.gear.rudder_limit
    assert np.max(np.abs(run.info["rudder"][0])) == limit
    assert np.max(np.abs(turned.info["rudder"][0])) < 0.5 * limit


def test_without_a_reference_the_policy_is_the_plain_pd_and_behind_a_filter_it_filters():
    pd = tune(MARINER.steering.linear_part()).controller
    obs = np.random.default_rng(0).normal(size=(20, 5, 6)) * 0.05
    plain, turning = pd.policy(dt=1.0), TurningPD(pd, MARINER.steering).policy(dt=1.0)
    for o in obs:
        assert np.array_equal(plain(o), turning(o, {"ordered_course": np.zeros(5)}))
    cfg = envs.CourseKeepingConfig.from_keywords(ship=MARINER)
    fpd = FilteredPD(pd, heading_observer(cfg, 0.5))
    a, b = fpd.policy(dt=1.0), TurningPD(fpd, MARINER.steering).policy(dt=1.0)
    for o in obs:
        assert np.array_equal(a(o), b(o))


def test_tuning_by_simulation_with_a_turn_follows_it():
    turn = TurnReference(rate_of_turn=30 * DEG_PER_MIN)
    result = tune("mariner", method="simulation", step=math.radians(45.0), episodes=2, max_batches=1,
                  env_kwargs={"turn": turn, "episode_duration": 300.0, **CALM})
    # J of the error to the reference: far below the step's (the analytic J of the linear loop)
    assert result.simulated.cost < 0.1 * result.analytic.cost.total


# ----------------------------------------------------------------------------- the command line
def _run(argv):
    out = io.StringIO()
    return cli.main(argv, stdout=out), out.getvalue()


def test_simulate_reports_the_turn():
    code, text = _run(["simulate", "mariner", "--course-change-deg", "90", "--turn-rate-deg-min", "30",
                       "--sea", "calm", "--deviation-card", "0,0,0,0,0,0", "--duration-s", "600", "--json"])
    assert code == 0  # (on a deviating card the compass turns at 30 deg/min, the ship faster or slower)
    data = json.loads(text)
    assert data["turn_rate_deg_min"] == pytest.approx(30.0) and data["overshoot_deg"] <= 1.0
    assert abs(data["max_rate_of_turn_deg_min"] - 30.0) <= 3.0
    code, text = _run(["simulate", "mariner", "--course-change-deg", "90", "--turn-radius-m", "2000",
                       "--sea", "calm", "--duration-s", "60"])
    assert code == 0 and "turn at radius 2000 m" in text and "largest rate of turn" in text
    data = json.loads(_run(["simulate", "mariner", "--sea", "calm", "--duration-s", "300", "--json"])[1])
    assert data["turn_rate_deg_min"] is None and data["max_rate_of_turn_deg_min"] > 40.0  # a step


@pytest.mark.parametrize(("argv", "fragments"), [
    (["--turn-rate-deg-min", "-5"], ("--turn-rate-deg-min", "expected a number > 0")),
    (["--turn-rate-deg-min", "120"], ("--turn-rate-deg-min 120 is above what the rudder allows", "43.97")),
    (["--turn-radius-m", "300"], ("--turn-radius-m 300 is below the ship's smallest turning radius",)),
    (["--turn-rate-deg-min", "20", "--turn-radius-m", "3000"], ("not allowed with argument",)),
])
def test_bad_turns_are_one_line_and_exit_2(argv, fragments, capsys):
    code = cli.main(["simulate", "mariner", "--duration-s", "10", *argv], stdout=io.StringIO())
    err = capsys.readouterr().err
    assert code == cli.EXIT_USER_ERROR and err.count("\n") == 1 and err.startswith("lubberline: error: ")
    for f in fragments:
        assert f in err, (f, err)


def _apb_log(path, changes):
    """An NMEA log of RMC and APB each 10 s whose heading to steer changes at the (time s, deg) given."""
    import pynmea2

    lines = []
    for k in range(0, 31):
        t = 10.0 * k
        course = [c for when, c in changes if when <= t][-1]
        hh, mm, ss = 12, (10 * k) // 60, (10 * k) % 60
        body = f"GPRMC,{hh:02d}{mm:02d}{ss:02d}.00,A,5000.0000,N,00100.0000,W,15.00,0.00,010626,,,A"
        lines.append(f"${body}*{pynmea2.NMEASentence.checksum(body):02X}")
        c = f"{course:.2f}"
        fields = ("A", "A", "0.000", "L", "N", "V", "V", c, "T", "WP2", c, "T", c, "T", "A")
        lines.append(pynmea2.APB("GP", "APB", fields).render())
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_an_apb_log_drives_the_set_course(tmp_path):
    """--set-course-log: the ship starts on the log's first set course and follows its change at the
    preset rate; the recorded set course is the log's (calm sea, no deviation: the ship ends on it)."""
    log = _apb_log(tmp_path / "apb.nmea", [(0.0, 30.0), (60.0, 75.0)])
    code, text = _run(["simulate", "mariner", "--set-course-log", log, "--turn-rate-deg-min", "30",
                       "--sea", "calm", "--deviation-card", "0,0,0,0,0,0", "--duration-s", "400", "--json"])
    assert code == 0
    data = json.loads(text)
    assert data["initial_heading_deg"] == pytest.approx(30.0) and data["course_change_deg"] == 0.0
    assert abs(data["mean_true_error_deg"]) < 0.2  # settled on 075 after the logged change
    assert data["overshoot_deg"] <= 1.0 and abs(data["max_rate_of_turn_deg_min"] - 30.0) <= 3.0


def test_a_malformed_apb_log_is_one_line_naming_the_option(tmp_path, capsys):
    bad = tmp_path / "bad.nmea"
    bad.write_text("$GPAPB,A,A,0.0,L,N,V,V,45.0,T,WP2,45.0,T,45.0,T,A*00\n")
    code = cli.main(["simulate", "mariner", "--set-course-log", str(bad), "--duration-s", "10"],
                    stdout=io.StringIO())
    err = capsys.readouterr().err
    assert code == cli.EXIT_USER_ERROR and err.count("\n") == 1 and "--set-course-log" in err, err
    assert "line 1" in err, err
