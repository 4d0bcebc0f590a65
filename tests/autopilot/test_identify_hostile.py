"""``lubberline identify`` of trials that cannot give a model, and ships that cannot sail: one line,
exit 2, no ship file (autopilot/cli/identify.py, plant/ship.py, plant/shipfile.py)."""

from __future__ import annotations

import dataclasses
import datetime as dt
import functools
import io
import json

import noisy_zigzag
import numpy as np
import pytest
from noisy_zigzag import SHIP, sentence

import plant
from autopilot import cli
from autopilot.io import nmea

COLUMNS = ("time_s", "heading_deg", "rudder_deg", "rate_deg_s")


def run(argv):
    out = io.StringIO()
    return cli.main(argv, stdout=out), out.getvalue()


@functools.lru_cache(maxsize=1)
def _record():
    """A 10/10 zig-zag in the CSV's units: s, deg (wrapped), deg, deg/s."""
    t, psi, rudder, rate = noisy_zigzag.trial()
    return t, np.degrees(psi) % 360.0, np.degrees(rudder), np.degrees(rate)


def _csv(path, columns, names=COLUMNS):
    lines = [",".join(names)] + [",".join(repr(float(v)) for v in row) for row in zip(*columns, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _refused(tmp_path, capsys, trial_path, match):
    ship_file = tmp_path / "ship.toml"
    code, out = run(["identify", trial_path, "--ship-file", str(ship_file)])
    err = capsys.readouterr().err
    assert code == 2 and out == "", out
    assert match in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not ship_file.exists()
    return err


def test_the_clean_trial_fits_and_writes_its_ship_file(tmp_path):
    path = _csv(tmp_path / "trial.csv", _record())
    code, out = run(["identify", path, "--json", "--ship-file", str(tmp_path / "ship.toml"), "--like",
                     "frigate-6"])
    assert code == 0
    data = json.loads(out)
    assert data["K"] == pytest.approx(SHIP.steering.K, rel=2e-3)
    assert plant.Ship.from_toml(tmp_path / "ship.toml").steering.K == pytest.approx(data["K"])


@pytest.mark.parametrize("change,match", [
    (lambda t, h, d, r: (t, np.radians(np.unwrap(h, period=360.0)), d, r),
     "column heading_deg stays within +-3.142"),
    (lambda t, h, d, r: (t, h, np.radians(d), r), "column rudder_deg stays within +-1.571"),
    (lambda t, h, d, r: (1000.0 * t, h, d, r), "median step of 1000 s"),
    (lambda t, h, d, r: (t, h, d, np.radians(r)), "times the heading's derivative"),
    (lambda t, h, d, r: (t, h, d, 60.0 * r), "times the heading's derivative"),
    (lambda t, h, d, r: (t, np.full(t.size, 45.0), d, np.zeros(t.size)), "heading hardly changes"),
    (lambda t, h, d, r: (t, h, -d, r), "not believable: K and T must have the same sign"),
    (lambda t, h, d, r: (np.where(t == t[-1], 1e9, t), h, d, r),
     "run 1 is too short: 1 sample(s) (t = 1e+09 s"),
])
def test_trials_in_wrong_units_or_without_excitation_are_refused(tmp_path, capsys, change, match):
    _refused(tmp_path, capsys, _csv(tmp_path / "bad.csv", change(*_record())), match)


def test_run_labels_of_1e20_are_refused_not_merged(tmp_path, capsys):
    t, h, d, r = _record()
    labels = np.where(t < 100, 1e20, 1e20 + 1e5)
    path = _csv(tmp_path / "runs.csv", (t, h, d, r, labels), (*COLUMNS, "run"))
    _refused(tmp_path, capsys, path, "run labels must lie within +-2**53")


def test_a_far_sample_in_a_labelled_run_is_refused_at_once(tmp_path, capsys):
    t, h, d, r = _record()
    far = np.where(t == t[-1], 1e9, t)
    path = _csv(tmp_path / "far.csv", (far, h, d, r, np.zeros(t.size)), (*COLUMNS, "run"))
    _refused(tmp_path, capsys, path, "run 0 spans 1e+09 s")


def test_a_csv_without_runs_is_split_at_gaps_as_the_same_data_as_nmea(tmp_path):
    t, h, d, r = _record()
    t2 = np.concatenate([t, t + t[-1] + 120.0])
    cols = (t2, np.tile(h, 2), np.tile(d, 2), np.tile(r, 2))
    csv_data = json.loads(run(["identify", _csv(tmp_path / "gaps.csv", cols), "--json"])[1])
    log = tmp_path / "gaps.nmea"
    rad = [np.radians(c) for c in cols[1:]]
    nmea.write_log(log, t2, rad[0], rad[0], np.zeros(t2.size), 0.0, rad[2], rad[1],
                   start=dt.datetime(2026, 3, 1, 8), position=(50.0, -1.0), speed=SHIP.speed)
    nmea_data = json.loads(run(["identify", str(log), "--json"])[1])
    assert csv_data["conditions"]["runs"] == nmea_data["conditions"]["runs"] == 2
    assert csv_data["K"] == pytest.approx(nmea_data["K"], rel=1e-3)
    assert csv_data["T"] == pytest.approx(nmea_data["T"], rel=1e-3)


def test_a_csv_longer_than_a_fit_takes_is_refused_while_reading(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(plant.identification, "MAX_FIT_SIZE", 1000)  # 100 rows
    _refused(tmp_path, capsys, _csv(tmp_path / "long.csv", _record()), "has more than 100 data rows")


def test_heading_source_chooses_the_talker_and_is_refused_for_a_csv(tmp_path, capsys):
    log = tmp_path / "two.nmea"
    lines = []
    for line in noisy_zigzag.nmea_lines():
        lines.append(line)
        if "HEHDT" in line:  # a satellite compass 3 deg off
            lines.append(sentence(f"GPHDT,{(float(line.split(',')[1]) + 3.0) % 360:.2f},T"))
    log.write_text("\n".join(lines) + "\n")
    data = json.loads(run(["identify", str(log), "--json"])[1])
    assert data["read"]["heading_source"] == "HE" and set(data["read"]["heading_sources"]) == {"HE", "GP"}
    assert "not used: GP" in data["read"]["report"]
    gp = json.loads(run(["identify", str(log), "--json", "--heading-source", "GP"])[1])
    assert gp["read"]["heading_source"] == "GP" and gp["K"] == pytest.approx(data["K"], rel=1e-3)
    code, _ = run(["identify", str(log), "--heading-source", "GN"])
    assert code == 2 and "no HDT sentence from heading_source 'GN'" in capsys.readouterr().err
    code, _ = run(["identify", _csv(tmp_path / "t.csv", _record()), "--heading-source", "HE"])
    assert code == 2 and "a CSV has one heading" in capsys.readouterr().err


def test_a_log_glitch_is_printed_as_a_warning_line(tmp_path, capsys):
    lines = list(noisy_zigzag.nmea_lines())
    i = [k for k, line in enumerate(lines) if "HDT" in line][100]
    value = float(lines[i].split(",")[1])
    lines[i] = sentence(f"HEHDT,{(value + 180.0) % 360:.2f},T")
    path = tmp_path / "glitch.nmea"
    path.write_text("\n".join(lines) + "\n")
    code, out = run(["identify", str(path)])
    assert code == 0 and f"  warning: {path}: 1 heading(s) dropped as outliers" in out
    code, out = run(["deviation", str(path)])
    err = capsys.readouterr().err
    assert code == 0 and f"lubberline: warning: {path}: 1 heading(s) dropped as outliers" in err
    assert "Warning" not in err and "warnings.warn" not in err


# ============================================================================ ships that can sail
BASE = plant.presets.get("mariner")


@pytest.mark.parametrize("change,match", [
    (dict(speed=0.001), r"speed must have a magnitude in \[0.5, 30\] m/s, got 0.001"),
    (dict(speed=1e300), r"speed must have a magnitude in \[0.5, 30\] m/s"),
    (dict(length=1e-3), r"length must have a magnitude in \[5, 500\] m, got 0.001"),
    (dict(length=1e300), r"length must have a magnitude in \[5, 500\] m"),
    (dict(steering=plant.NomotoSecondOrder(K=1e6, T1=118.0, T2=7.8, T3=18.5)), r"K must have a magnitude in"),
    (dict(steering=plant.NomotoSecondOrder(K=0.185, T1=118.0, T2=-7.8, T3=18.5)), r"T2 must lie in"),
    (dict(steering=plant.NomotoSecondOrder(K=0.185, T1=1e6, T2=7.8, T3=18.5)), r"T1 must have a magnitude"),
    (dict(steering=plant.NomotoSecondOrder(K=0.185, T1=118.0, T2=7.8, T3=1e7)), r"T3 must have a magnitude"),
    (dict(steering=plant.NomotoSecondOrder(K=-0.185, T1=118.0, T2=7.8, T3=18.5)), r"K and T1 must have the "
                                                                                   "same sign"),
    (dict(steering=plant.NomotoFirstOrder(K=0.185, T=-107.0)), r"K and T must have the same sign"),
    (dict(steering=plant.NomotoFirstOrder(K=0.185, T=107.0, n3=1e9)), r"too stiff to integrate"),
    (dict(steering=plant.NomotoFirstOrder(K=0.185, T=107.0, n1=1e-3)), r"n1 must have a magnitude in"),
    (dict(steering=plant.NomotoFirstOrder(K=0.185, T=5.0, n3=4e3)), r"too stiff to integrate"),
    (dict(length=20.0), r"motions.beam must be below the length"),
    (dict(speed=30.0, length=500.0), r"heels .* deg at full rudder from the rudder's force"),
])
def test_ships_outside_the_models_ranges_are_refused_with_the_range(change, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(BASE, **change)


@pytest.mark.parametrize("key,value,match", [
    ("speed_m_s", 0.001, r"speed_m_s = 0.001 is not allowed: speed must have a magnitude in \[0.5, 30\]"),
    ("length_m", 1e300, r"length_m = 1e\+300 is not allowed"),
])
def test_ship_files_outside_the_ranges_are_refused_naming_the_key(tmp_path, capsys, key, value, match):
    path = tmp_path / "bad.toml"
    text = BASE.to_toml()
    path.write_text("\n".join(f"{key} = {value!r}" if line.startswith(f"{key} =") else line
                              for line in text.splitlines()) + "\n")
    with pytest.raises(ValueError, match=match):
        plant.Ship.from_toml(path)
    code, _ = run(["ship", "show", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and key in err and err.count("\n") == 1


def test_the_environment_refuses_such_a_ship_at_construction(tmp_path):
    import gymnasium as gym

    import envs

    path = tmp_path / "k.toml"
    path.write_text(BASE.to_toml().replace("K_per_s = 0.185", "K_per_s = 1000000.0"))
    with pytest.raises(ValueError, match=r"steering.K_per_s = 1000000.0 is not allowed: K must have a "
                                         r"magnitude"):
        gym.make(envs.ENV_ID, ship=str(path))


@pytest.mark.parametrize("length,speed", [(5.0, 0.5), (500.0, 0.5), (45.0, 15.0)])
def test_ship_show_of_extreme_ships_that_can_sail(tmp_path, length, speed):
    u_l = speed / length
    small = plant.ShipMotions(roll_period=plant.ShipMotions.roll_period_estimate(1.8, 0.4), roll_damping=0.07,
                              pitch_period=2.0, pitch_damping=0.4, beam=1.8, draught=0.4, displacement=1.6,
                              metacentric_height=0.4, centre_of_gravity=0.5, rudder_force_coefficient=0.003)
    motions = {5.0: small, 45.0: plant.presets.get("zeefakkel").motions,
               500.0: plant.presets.get("tanker").motions}
    for steering in (plant.NomotoFirstOrder(K=50.0 * u_l, T=0.05 / u_l, n3=0.0),
                     plant.NomotoSecondOrder(K=0.02 * u_l, T1=50.0 / u_l, T2=0.05 / u_l, T3=50.0 / u_l)):
        ship = dataclasses.replace(BASE, length=length, speed=speed, steering=steering,
                                   motions=motions[length])
        path = tmp_path / "edge.toml"
        ship.to_toml(path)
        code, out = run(["ship", "show", str(path), "--json"])
        assert code == 0 and json.loads(out)["length_m"] == length
