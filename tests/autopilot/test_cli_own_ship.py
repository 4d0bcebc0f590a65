"""The command line for the user's own ship: identify, ship show/export, ship files as SHIP,
deviation from an NMEA log and simulate --nmea (autopilot/cli/)."""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pynmea2
import pytest

import plant
from autopilot import cli
from autopilot.io import nmea


def run(argv):
    out = io.StringIO()
    return cli.main(argv, stdout=out), out.getvalue()


def run_json(argv):
    code, text = run([*argv, "--json"])
    assert code == 0, text
    return json.loads(text)


@pytest.fixture(scope="module")
def trial_csv(tmp_path_factory):
    ship = plant.Ship(plant.NomotoFirstOrder(K=0.08, T=20.0), plant.SteeringGear(),
                      plant.presets.get("frigate-6").motions, 100.0, 6.0)
    rows = ["# a synthetic 10/10 and 20/20 zig-zag", "time_s,heading_deg,rudder_deg,rate_deg_s,speed_m_s,run"]
    rng = np.random.default_rng(4)
    for run_, (r, c) in enumerate(((10, 10), (20, 20))):
        tr = plant.sampled_zigzag(ship, math.radians(r), math.radians(c), dt=1.0, reversals=3)
        psi = np.degrees(tr.psi) + 0.1 * rng.standard_normal(tr.t.size)
        for t, h, d, q in zip(tr.t, psi % 360.0, np.degrees(tr.rudder), np.degrees(tr.r), strict=True):
            rows.append(f"{t:g},{h:.4f},{d:.4f},{q:.5f},6.0,{run_}")
    path = tmp_path_factory.mktemp("trial") / "trial.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def test_identify_prints_parameters_with_standard_errors_and_writes_a_ship_file(trial_csv, tmp_path):
    out = tmp_path / "mine.toml"
    data = run_json(["identify", str(trial_csv), "--ship-file", str(out), "--like", "frigate-6",
                     "--name", "mine"])
    for key in ("K", "T", "std_K", "std_T", "fit_percent", "rudder_offset_deg", "warnings", "nondimensional"):
        assert key in data, key
    assert abs(data["K"] - 0.08) < 4 * data["std_K"] and abs(data["T"] - 20.0) < 4 * data["std_T"]
    assert data["conditions"]["runs"] == 2 and data["fit_percent"]["heading"] > 99.0
    ship = plant.Ship.from_toml(out)
    assert ship.name == "mine" and ship.steering.K == pytest.approx(data["K"]) and ship.length == 100.0
    code, text = run(["tune", str(out)])
    assert code == 0 and "Kp" in text
    data2 = run_json(["identify", str(trial_csv), "--model", "second-order"])
    assert {"T1", "T2", "T3", "std_T1", "std_T2", "std_T3"} <= set(data2)


def test_identify_reads_an_nmea_log(tmp_path):
    ship = plant.presets.get("mariner-first-order")
    ship = plant.Ship(ship.steering.linear_part(), ship.gear, ship.motions, ship.length, ship.speed)
    tr = plant.sampled_zigzag(ship, math.radians(20.0), dt=1.0, reversals=3)
    log = tmp_path / "trial.nmea"
    import datetime as dt

    nmea.write_log(log, tr.t, tr.psi, tr.psi, np.zeros(tr.t.size), 0.0, tr.r, tr.rudder,
                   start=dt.datetime(2026, 3, 1, 8, 0, 0), position=(50.0, -1.0), speed=ship.speed)
    data = run_json(["identify", str(log)])
    assert data["read"]["format"] == "nmea"
    assert data["K"] == pytest.approx(0.185, rel=0.01) and data["T"] == pytest.approx(107.3, rel=0.01)


@pytest.mark.parametrize("content,match", [
    ("time_s,heading_deg\n0,1\n", "missing column(s) rudder_deg"),
    ("time_s,heading_deg,rudder_deg\n" + "".join(f"{t},{t},0\n" for t in range(30)), "rudder is constant"),
    ("time_s,heading_deg,rudder_deg\n" + "".join(f"{t},{t},{t % 3}\n" for t in range(5)), "too short"),
    ("time_s,heading_deg,rudder_deg\n0,x,1\n", "heading_deg 'x' is not a number"),
    ("time_s,heading_deg,rudder_deg\n" + "".join(f"{-t},{t},{t % 3}\n" for t in range(20)), "time must "
                                                                                            "increase"),
])
def test_bad_trials_end_with_one_line_and_exit_2(tmp_path, capsys, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    code, _ = run(["identify", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and match in err and err.count("\n") == 1 and "Traceback" not in err


def test_ship_show_and_export_round_trip(tmp_path, capsys):
    code, text = run(["ship", "export", "tanker"])
    assert code == 0
    path = tmp_path / "tanker.toml"
    path.write_text(text)
    ship = plant.Ship.from_toml(path)
    assert dataclasses_equal_but_notes(ship, plant.presets.get("tanker"))
    data = run_json(["ship", "show", str(path)])
    assert data["steering"]["model"] == "second-order" and data["directionally_stable"] is False
    path.write_text(text.replace("beam_m", "bem_m"))
    code, _ = run(["ship", "show", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and "unknown key 'bem_m' in [motions]" in err and str(path) in err


def dataclasses_equal_but_notes(a, b):
    import dataclasses

    return dataclasses.replace(a, notes="") == dataclasses.replace(b, notes="")


def test_simulate_writes_nmea_that_pynmea2_reads_and_deviation_analyses_it(tmp_path):
    log = tmp_path / "sim.nmea"
    data = run_json(["simulate", "mariner", "--duration-s", "120", "--sea", "calm", "--nmea", str(log),
                     "--date", "2026-06-01"])
    assert data["nmea"] == str(log)
    lines = log.read_text().splitlines()
    parsed = [pynmea2.parse(line, check=True) for line in lines]
    assert len(parsed) == 5 * 121
    read = nmea.read_log(log)
    assert not read.has_problems
    out = run_json(["deviation", str(log)])
    assert out["headings"] == 121 and "nmea" in out and out["warnings"]  # 60 deg of headings only


def test_every_ship_argument_takes_a_ship_file(tmp_path):
    path = tmp_path / "z.toml"
    plant.presets.get("mariner").to_toml(path)
    a = run_json(["tune", str(path)])
    b = run_json(["tune", "mariner"])
    assert a["gain"] == b["gain"] and a["derivative_time_s"] == b["derivative_time_s"]
    code, _ = run(["study", "nosuchship"])
    assert code == 2
