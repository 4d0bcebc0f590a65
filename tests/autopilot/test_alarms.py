"""Tests of the heading control system's alarms (autopilot/simulation/alarms.py) and their place in the study.

Truths: a ramp crossing the limit at rate r crosses it at L / r exactly, whatever the sampling (the
signals are linear between samples), so the alarm time is a closed form at every dt; the delay
takes its length off every exceedance and drops those shorter than it; a heading difference is
taken along the shorter arc across +-pi; the online timer of the rollouts equals the offline
function on the recorded series of the same episodes (two implementations); the heading monitor
stays quiet on a perfect compass and sounds on the courses where a deviation card's deviation
exceeds its limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import autopilot
import compass
import envs
import plant
from autopilot.simulation import alarms
from autopilot.simulation.alarms import (
    AlarmSettings,
    AlarmTimer,
    alarm_intervals,
    heading_monitor_time,
    off_heading_time,
    rudder_limit_time,
    true_heading_source,
)
from autopilot.simulation.recording import record_course_change
from autopilot.simulation.rollout import RolloutGroup, run_groups
from autopilot.simulation.studies import DEFAULT_COURSES, deviation_impact

DEG = math.radians(1.0)
STEPS = (1.0, 0.3, 0.07, 2.5)


def grid(end: float, dt: float) -> np.ndarray:
    """Samples from 0 to ``end`` s every ``dt`` (the last one at ``end`` exactly)."""
    n = math.ceil(end / dt - 1e-9)
    return np.append(np.arange(n) * dt, end)


@pytest.mark.parametrize("dt", STEPS)
def test_a_ramp_crosses_the_limit_at_its_closed_form_time(dt: float) -> None:
    rate, limit, delay, end = 0.2 * DEG, 5.0 * DEG, 10.0, 100.0
    t = grid(end, dt)
    # heading ramps away from a set heading of 30 deg: |error| > L from L / r = 25 s on
    heading = 30.0 * DEG + rate * t
    assert off_heading_time(t, heading, 30.0 * DEG, limit, delay) == pytest.approx(end - limit / rate - delay,
                                                                                   abs=1e-9)
    np.testing.assert_allclose(alarm_intervals(t, rate * t, limit, delay), [[limit / rate + delay, end]],
                               atol=1e-9)
    # to port alike
    assert off_heading_time(t, -rate * t, 0.0, limit, delay) == pytest.approx(end - 35.0, abs=1e-9)


@pytest.mark.parametrize("dt", STEPS)
def test_the_delay_shortens_each_exceedance_and_drops_the_short_ones(dt: float) -> None:
    # a triangle: up at r to a peak P at t = 50 s and down again; above L from (L / r) to (100 - L / r)
    rate, limit, end = 0.2 * DEG, 5.0 * DEG, 100.0
    t = grid(end, dt)
    x = rate * (50.0 - np.abs(t - 50.0))
    over = end - 2.0 * limit / rate  # 50 s
    for delay in (0.0, 10.0, 49.0):
        assert off_heading_time(t, x, 0.0, limit, delay) == pytest.approx(over - delay, abs=1e-9)
    assert off_heading_time(t, x, 0.0, limit, over) == 0.0
    assert off_heading_time(t, x, 0.0, limit, 60.0) == 0.0
    # two triangles: two raisings, each shortened by the delay
    x2 = np.concatenate([x, x[1:]])
    t2 = np.concatenate([t, t[1:] + end])
    raised = alarm_intervals(t2, x2, limit, 10.0)
    np.testing.assert_allclose(raised, [[35.0, 75.0], [135.0, 175.0]], atol=1e-9)
    assert heading_monitor_time(t2, x2, np.zeros_like(x2), limit, 10.0) == pytest.approx(80.0, abs=1e-9)


@pytest.mark.parametrize("dt", STEPS)
def test_a_heading_difference_is_taken_across_plus_minus_pi(dt: float) -> None:
    rate, limit, end = 0.2 * DEG, 5.0 * DEG, 100.0
    t = grid(end, dt)
    # the heading swings from 170 to 190 deg (written wrapped, -170 deg at the end) on a set heading of
    # -180 deg: the error goes -10 .. +10 deg and exceeds 5 deg in its first and last quarters
    heading = compass.wrap_angle(170.0 * DEG + rate * t)
    assert off_heading_time(t, heading, -math.pi, limit, 0.0) == pytest.approx(50.0, abs=1e-9)
    assert off_heading_time(t, heading, math.pi, limit, 0.0) == pytest.approx(50.0, abs=1e-9)
    # 179 deg against -179 deg is 2 deg apart, not 358
    assert heading_monitor_time(t, np.full(t.size, 179.0 * DEG), np.full(t.size, -179.0 * DEG), limit,
                                0.0) == 0.0
    # a difference that runs round the circle: above 5 deg except near 0 (each pass of 10 deg)
    lap = 2.0 * math.pi / end
    assert off_heading_time(t, lap * t, 0.0, limit, 0.0) == pytest.approx(end - 2 * limit / lap, abs=1e-9)


def test_rudder_limit_indication_is_the_time_at_the_limit() -> None:
    limit, tol = 35.0 * DEG, 0.1 * DEG
    for dt in STEPS:
        t = grid(100.0, dt)
        # a rudder ramping at 1 deg/s from -50 deg, clipped at the limit: at -35 deg up to t = 15 s,
        # and at +35 deg from t = 85 s; within the tolerance 0.1 s more at each end
        rudder = np.clip((-50.0 + t) * DEG, -limit, limit)
        assert rudder_limit_time(t, rudder, limit, tol) == pytest.approx(30.2, abs=1e-9)
        # without a tolerance the samples' straight line leaves the limit at the last sample on it, up
        # to one step before the clip's corner (exact where a sample falls on the corner)
        at = rudder_limit_time(t, rudder, limit, 0.0)
        assert 30.0 - 2.0 * dt - 1e-9 <= at <= 30.0 + 1e-9
        if dt in (1.0, 2.5):
            assert at == pytest.approx(30.0, abs=1e-9)


@pytest.mark.parametrize("dt", STEPS)
def test_the_online_timer_equals_the_offline_alarm(dt: float) -> None:
    rng = np.random.default_rng(7)
    t = grid(300.0, dt)
    x = np.cumsum(rng.normal(0.0, 1.5 * DEG * math.sqrt(dt), (4, t.size)), axis=1)
    x[3] = compass.wrap_angle(np.pi + x[3] * 10.0)  # one across +-pi, often
    timer = AlarmTimer(4, 5.0 * DEG, 12.0)
    for k, tk in enumerate(t):
        timer.update(tk, compass.wrap_angle(x[:, k]))
    offline = [off_heading_time(t, x[i], 0.0, 5.0 * DEG, 12.0) for i in range(4)]
    assert all(v > 0.0 for v in offline)
    np.testing.assert_allclose(timer.seconds(), offline, rtol=1e-12, atol=1e-9)


def test_true_heading_source_adds_its_own_noise() -> None:
    psi = np.linspace(-3.0, 3.0, 200_000)
    gyro = true_heading_source(psi, np.random.default_rng(1))
    assert np.std(gyro - psi) == pytest.approx(alarms.GYRO_NOISE, rel=0.01)
    assert abs(np.mean(gyro - psi)) < 4 * alarms.GYRO_NOISE / math.sqrt(psi.size)
    again = true_heading_source(psi, np.random.default_rng(1))
    np.testing.assert_array_equal(gyro, again)
    np.testing.assert_array_equal(true_heading_source(psi, np.random.default_rng(1), 0.0), psi)


@pytest.mark.parametrize("call, match", [
    (lambda: off_heading_time([0, 1], [0, 0], 0.0, 0.0, 1.0), "limit_rad must be a real number in"),
    (lambda: off_heading_time([0, 1], [0, 0], 0.0, 4.0, 1.0), "limit_rad must be a real number in"),
    (lambda: off_heading_time([0, 1], [0, 0], 0.0, 0.1, -1.0), "delay_s must be a finite real number >= 0"),
    (lambda: off_heading_time([0, 0], [0, 0], 0.0, 0.1, 1.0), "time_s must increase strictly"),
    (lambda: off_heading_time([0, 1], [0, 0, 0], 0.0, 0.1, 1.0), r"heading_rad must have the length"),
    (lambda: off_heading_time([0, 1], [0, math.nan], 0.0, 0.1, 1.0), "heading_rad must be finite"),
    (lambda: heading_monitor_time([0, 1], [0, 0], [[0, 0]], 0.1, 1.0), "heading_b_rad must be one-dim"),
    (lambda: rudder_limit_time([0, 1], [0, 0], 0.1, 0.2), "tolerance_rad must be a real number in"),
    (lambda: true_heading_source([0.0], 3), "rng must be a numpy.random.Generator"),
    (lambda: true_heading_source([0.0], np.random.default_rng(0), -1.0), "noise_std_rad must be"),
    (lambda: AlarmSettings(monitor_limit=-0.1), "monitor_limit must be"),
    (lambda: AlarmSettings(gyro_noise=math.inf), "gyro_noise must be"),
    (lambda: RolloutGroup({}, [1.0], [1.0], alarms=5.0), "alarms must be None or an AlarmSettings"),
])
def test_bad_input_is_a_clear_error(call, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        call()


# ----------------------------------------------------------------------------- on the co-simulation
MARINER = plant.presets.get("mariner")
QUICK = plant.Ship(plant.NomotoFirstOrder(K=0.2, T=20.0), plant.SteeringGear(), MARINER.motions,
                   MARINER.length, MARINER.speed, "quick")
QUICK_PD = autopilot.tune(QUICK)
PERFECT = dict(magnetometer=compass.Magnetometer.perfect(), inclinometer=compass.Inclinometer(),
               gyro=envs.RateGyro.perfect())


def test_the_rollout_alarms_equal_the_alarms_of_a_recording() -> None:
    # a 40 deg course change in a rough sea on the default card: both alarms sound for a while
    settle, settings = 30.0, AlarmSettings(off_heading_limit=3.0 * DEG, off_heading_delay=5.0,
                                           monitor_limit=2.0 * DEG, monitor_delay=5.0)
    kw = dict(ship=QUICK, sea_state=envs.ROUGH_SEA_STATE, episode_duration=160.0,
              scenario=envs.Scenario.fixed(0.3, 40.0 * DEG))
    ctrl = QUICK_PD.controller
    [stats] = run_groups([RolloutGroup(kw, [ctrl.gain], [ctrl.derivative_time], alarms=settings)], [5, 6],
                         settle_time=settle)
    run = record_course_change(ctrl, 2, 5, kw)
    for i, seed in enumerate((5, 6)):
        info = {k: v[i, 1:] for k, v in run.info.items()}  # the steps, as the accumulator sees them
        gyro = true_heading_source(info["true_heading"], alarms.monitor_rng(seed), settings.gyro_noise)
        window = info["time"] > settle
        t = info["time"][window]
        off = off_heading_time(t, info["compass_heading"][window], info["ordered_course"][window],
                               settings.off_heading_limit, settings.off_heading_delay)
        mon = heading_monitor_time(t, info["compass_heading"][window], gyro[window], settings.monitor_limit,
                                   settings.monitor_delay)
        assert off > 0.0 and mon > 0.0
        assert stats.off_heading_alarm[0, i] == pytest.approx(off, rel=1e-12, abs=1e-9)
        assert stats.heading_monitor_alarm[0, i] == pytest.approx(mon, rel=1e-12, abs=1e-9)
        # and the summary of a recorded run (off-heading from the info's compass error) says the same
        summary = alarms.alarm_summary(info, QUICK.gear.rudder_limit, alarms.monitor_rng(seed),
                                       start_s=settle + 0.5, off_heading_limit_rad=settings.off_heading_limit,
                                       off_heading_delay_s=settings.off_heading_delay,
                                       monitor_limit_rad=settings.monitor_limit,
                                       monitor_delay_s=settings.monitor_delay)
        assert summary["off_heading_alarm_s"] == pytest.approx(off, rel=1e-9)
        assert summary["heading_monitor_alarm_s"] == pytest.approx(mon, rel=1e-12)
        limit = QUICK.gear.rudder_limit
        assert summary["rudder_limit_s"] == rudder_limit_time(t, info["rudder"][window], limit)
    # a group without alarm settings watches none
    [plain] = run_groups([RolloutGroup(kw, [ctrl.gain], [ctrl.derivative_time])], [5], settle_time=settle)
    assert np.isnan(plain.off_heading_alarm).all() and np.isnan(plain.heading_monitor_alarm).all()


def test_the_monitor_is_quiet_on_a_perfect_compass_and_sounds_where_card_b_exceeds_its_limit() -> None:
    kw = dict(courses=DEFAULT_COURSES, modes=["gimballed"], sea_state=plant.SeaState.calm(), episodes=2,
              duration=200.0, settle_time=120.0, alarms=AlarmSettings(monitor_limit=5.0 * DEG))
    window, delay = 80.0, alarms.MONITOR_DELAY
    quiet = deviation_impact(QUICK, QUICK_PD, deviation_card={"B": 0.0}, env_kwargs=PERFECT, **kw)
    np.testing.assert_array_equal(quiet["heading_monitor_alarm"], 0.0)
    np.testing.assert_array_equal(quiet["off_heading_alarm"], 0.0)
    card_b = deviation_impact(QUICK, QUICK_PD, deviation_card={"B": 6.0}, **kw)
    dev = np.abs(card_b["deviation"])
    monitor = card_b["heading_monitor_alarm"]
    loud = dev > 5.5 * DEG
    assert loud.sum() == 2  # 090 and 270 deg, where B sin(psi) is 6 deg
    assert np.all(monitor[loud] > 0.95 * (window - delay))
    assert np.all(monitor[dev < 4.5 * DEG] == 0.0)
    # the compass steers the ordered course: the off-heading alarm does not see the deviation
    np.testing.assert_array_equal(card_b["off_heading_alarm"], 0.0)


# ----------------------------------------------------------------------------- command line
def _cli(argv: list[str]) -> tuple[int, str]:
    import io

    from autopilot import cli

    out = io.StringIO()
    return cli.main(argv, stdout=out), out.getvalue()


def test_simulate_reports_the_alarms_of_its_limits() -> None:
    import json

    base = ["simulate", "mariner", "--duration-s", "300", "--course-change-deg", "30", "--json"]
    code, text = _cli([*base, "--heading-monitor-deg", "1"])
    assert code == 0, text
    tight = json.loads(text)
    code, text = _cli([*base, "--heading-monitor-deg", "30", "--off-heading-deg", "30"])
    loose = json.loads(text)
    # the default card's deviation on 030 is above 1 deg: the monitor sounds; at 30 deg nothing does
    assert tight["heading_monitor_alarm_s"] > 0.0 and tight["heading_monitor_deg"] == 1.0
    assert loose["heading_monitor_alarm_s"] == 0.0 and loose["off_heading_alarm_s"] == 0.0
    code, text = _cli([*base[:-1], "--heading-monitor-deg", "1"])
    assert "heading monitor (1 deg against a gyro)" in text


@pytest.mark.parametrize("argv", [
    ["simulate", "mariner", "--off-heading-deg", "0"],
    ["simulate", "mariner", "--heading-monitor-deg", "nan"],
    ["study", "--heading-monitor-deg", "180"],
    ["study", "--off-heading-deg", "-5"],
])
def test_bad_alarm_limits_are_one_line_and_exit_2(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    code, _ = _cli(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and argv[-2] in err


def test_study_command_line_has_the_alarm_columns() -> None:
    import json

    code, text = _cli(["study", "mariner", "--courses-deg", "90", "--modes", "gimballed",
                       "--episodes", "1", "--duration-s", "120", "--sea", "calm", "--deviation-card",
                       "0,6,0,0,0,0", "--heading-monitor-deg", "5", "--json"])
    assert code == 0, text
    [row] = json.loads(text)["rows"]
    assert row["heading_monitor_alarm_s"] > 0.0 and "off_heading_alarm_s" in row
