"""Tests of the ``lubberline`` command line: each command end to end, checked against the library.

Commands run in-process through ``autopilot.cli.main`` (stdout captured by passing a StringIO)
and, for the console script itself, in a real subprocess. Small settings throughout.
"""

from __future__ import annotations

import datetime
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import compass
import envs
import plant
from autopilot import FilteredPD, NotchFilter, cli, heading_observer, tune
from autopilot.control.controller import PDAutopilot
from autopilot.simulation.demo import DEMO_PORT
from autopilot.simulation.recording import WAVE_COMPONENTS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    code = cli.main(argv, stdout=out)
    return code, out.getvalue()


def run_json(argv: list[str]) -> dict:
    code, text = run([*argv, "--json"])
    assert code == 0, text
    return json.loads(text)


def assert_one_line_error(capsys: pytest.CaptureFixture[str], code: int, *fragments: str) -> str:
    captured = capsys.readouterr()
    err = captured.err
    assert captured.out == ""
    assert code == cli.EXIT_USER_ERROR
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("lubberline: error: ")
    assert "Traceback" not in err
    for f in fragments:
        assert f in err, (f, err)
    return err


# ----------------------------------------------------------------------------- fixtures
CARD_DEG = {"A": 0.5, "B": 3.0, "C": -2.0, "D": 1.5, "E": 0.5}


def write_card(path: Path, headings_deg: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
    z = np.radians(headings_deg)
    dev = (CARD_DEG["A"] + CARD_DEG["B"] * np.sin(z) + CARD_DEG["C"] * np.cos(z)
           + CARD_DEG["D"] * np.sin(2 * z) + CARD_DEG["E"] * np.cos(2 * z))
    if noise is not None:
        dev = dev + noise
    lines = ["# a deviation card", "heading_deg,deviation_deg,comment"]
    lines += [f"{float(h)!r},{float(d)!r},x" for h, d in zip(headings_deg, dev, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return dev


@pytest.fixture
def card(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    headings = np.arange(0.0, 360.0, 30.0)
    dev = write_card(tmp_path / "card.csv", headings, np.random.default_rng(3).normal(0.0, 0.1, 12))
    return tmp_path / "card.csv", headings, dev


FIELD_UT = (19.9, 44.7)  # H, Z in uT (the demo's Southampton, roughly)
MAGNETISM = compass.ShipMagnetism.from_parameters(
    a=-0.05, b=0.01, c=0.02, d=-0.01, e=-0.08, f=0.03, g=0.005, h=-0.01, k=0.04, P=1e-6, Q=-0.5e-6, R=2e-6)


def write_swing(path: Path, *, level: bool = False, noise: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    field = compass.EarthField(FIELD_UT[0] * 1e-6, FIELD_UT[1] * 1e-6)
    n = 36
    i = np.arange(n)
    psi = np.radians(i * 10.0)
    roll = np.zeros(n) if level else np.radians(10.0 * np.sin(0.7 * i))
    pitch = np.zeros(n) if level else np.radians(3.0 * np.cos(1.3 * i))
    earth = field.body(psi, roll, pitch)
    meas = MAGNETISM.apply(earth) + np.random.default_rng(5).normal(0.0, noise, (n, 3))
    rows = ["heading_deg,roll_deg,pitch_deg,bx_uT,by_uT,bz_uT"]
    for k in range(n):
        vals = (np.degrees(psi[k]), np.degrees(roll[k]), np.degrees(pitch[k]), *(meas[k] * 1e6))
        rows.append(",".join(repr(float(v)) for v in vals))
    path.write_text("\n".join(rows) + "\n")
    return earth, meas


# ----------------------------------------------------------------------------- help and parser
@pytest.mark.parametrize("command", ["demo", "tune", "simulate", "deviation", "swing", "study"])
def test_help_of_each_command_has_examples(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main([command, "--help"])
    out = capsys.readouterr().out
    assert code == 0
    assert "examples:" in out
    assert f"lubberline {command}" in out
    assert "--json" in out


def test_no_command_prints_help_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, text = run([])
    assert code == cli.EXIT_USER_ERROR and text == ""
    err = capsys.readouterr().err
    assert err.startswith("usage: lubberline") and "demo" in err and "swing" in err


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["tune", "queen-mary"], ("unknown ship preset 'queen-mary'", "mariner")),
        (["tune", "mariner", "--weight", "abc"], ("--weight", "expected a number, got 'abc'")),
        (["tune", "mariner", "--weight", "-1"], ("--weight", "[0, 1e+06]")),
        (["tune", "mariner", "--step-deg", "nan"], ("--step-deg", "finite")),
        (["tune", "mariner", "--step-deg", "0"], ("--course-change-deg", "non-zero")),
        (["tune", "mariner", "--plot", "figure.pdf"], ("--plot", ".png")),
        (["tune"], ("SHIP",)),
        (["frobnicate"], ("invalid choice",)),
        (["demo", "--episodes", "0"], ("--episodes", "from 1 to")),
        (["demo", "--date", "yesterday"], ("--date", "YYYY-MM-DD")),
        (["demo", "--date", "2040-01-01", "--no-plot"], ("2040", "WMM2025")),
        (["simulate", "mariner", "--kp", "2"], ("--kp and --td",)),
        (["simulate", "mariner", "--deviation-card", "1,2,3"], ("--deviation-card", "A,B,C,D,E")),
        (["simulate", "mariner", "--deviation-card", "1,2,3,4,40"], ("deviation_card",)),
        (["swing", "nothing.csv", "--horizontal-uT", "20"], ("cannot read", "nothing.csv")),
    ],
)
def test_user_errors_give_one_line_and_exit_2(argv: list[str], fragments: tuple[str, ...],
                                              capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(argv)
    assert_one_line_error(capsys, code, *fragments)


def test_today_beyond_the_field_model_extrapolates_with_one_warning(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # The README's first command must keep working after WMM2025's life: the default date extrapolates.
    monkeypatch.setattr(cli.common, "today", lambda: datetime.date(2031, 1, 1))
    code = cli.main(["demo", "--no-plot", "--episodes", "1", "--duration-s", "30", "--json"])
    captured = capsys.readouterr()
    assert code == cli.EXIT_OK
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("lubberline: warning: today (2031-01-01)")
    assert "extrapolated" in captured.err and "2030-01-01" in captured.err
    assert json.loads(captured.out)["field"]["horizontal_uT"] == pytest.approx(
        compass.EarthField.from_wmm(DEMO_PORT[1], DEMO_PORT[2], datetime.date(2031, 1, 1),
                                    allow_outside_model=True).horizontal * 1e6, rel=1e-12)


def test_a_type_error_from_the_library_is_a_bug_and_shows_as_one(monkeypatch: pytest.MonkeyPatch) -> None:
    # a TypeError is never a user's mistake at this edge (the CLI converts what the user typed): it
    # propagates with its traceback instead of becoming "exit 2"
    def broken(*args: object, **kwargs: object) -> None:
        raise TypeError("a bug in the library")

    monkeypatch.setattr(plant, "nondimensional", broken)
    with pytest.raises(TypeError, match="a bug in the library"):
        cli.main(["ship", "show", "mariner"])


def test_a_value_error_from_the_library_is_one_line_and_exit_2(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def refuses(*args: object, **kwargs: object) -> None:
        raise ValueError("length must be > 0, got -1.0")

    monkeypatch.setattr(plant, "nondimensional", refuses)
    code = cli.main(["ship", "show", "mariner"])
    assert_one_line_error(capsys, code, "length must be > 0, got -1.0")


def test_help_imports_no_subcommand_module() -> None:
    def loaded(command: str | None) -> str:
        code = (f"import sys; from autopilot import cli; cli.build_parser({command!r}); "
                "print(sorted(m for m in sys.modules if m.startswith('autopilot.cli.')))")
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout.strip()

    assert loaded(None) == "['autopilot.cli.common']"
    assert loaded("ship") == "['autopilot.cli.common', 'autopilot.cli.ship']"


def test_debug_environment_variable_shows_the_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LUBBERLINE_DEBUG", "1")
    with pytest.raises(cli.UserError, match="unknown ship preset"):
        cli.main(["tune", "queen-mary"])


# ----------------------------------------------------------------------------- tune
def test_tune_json_equals_the_library(tmp_path: Path) -> None:
    data = run_json(["tune", "mariner", "--weight", "0.3", "--step-deg", "20"])
    ref = tune(plant.presets.get("mariner"), weight=0.3, step=math.radians(20.0))
    assert data["gain"] == ref.gain
    assert data["derivative_time_s"] == ref.derivative_time
    assert data["J"] == ref.cost.total
    assert data["phase_margin_deg"] == ref.analysis.phase_margin_deg
    assert data["gain_margin"] is None  # infinite: JSON null
    assert data["step_deg"] == pytest.approx(20.0, rel=1e-15)
    assert data["linearised"] is True  # the preset's characteristic, linearised at straight running
    assert data["saturates"] == ref.step_response.saturates


def test_tune_text_is_the_library_summary() -> None:
    code, text = run(["tune", "tanker"])
    assert code == 0
    assert text.startswith(tune(plant.presets.get("tanker")).summary())


def test_tune_norrbin_preset_is_linearised() -> None:
    data = run_json(["tune", "frigate-9"])
    steering = plant.presets.get("frigate-9").steering
    ship = plant.presets.get("frigate-9")
    linear = plant.Ship(plant.NomotoFirstOrder(K=steering.K, T=steering.T, n1=steering.n1), ship.gear,
                        ship.motions, ship.length, ship.speed, ship.name)
    ref = tune(linear)
    assert data["linearised"] is True
    assert data["gain"] == ref.gain and data["J"] == ref.cost.total
    _, text = run(["tune", "frigate-9"])
    assert "linearised about straight running" in text


def test_tune_plot_writes_a_png(tmp_path: Path) -> None:
    path = tmp_path / "tune.png"
    data = run_json(["tune", "mariner-first-order", "--plot", str(path)])
    assert data["plot"] == str(path)
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_tune_plot_into_missing_directory_is_one_line(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["tune", "mariner", "--plot", str(tmp_path / "no" / "such" / "dir.png")])
    assert_one_line_error(capsys, code, "--plot", "does not exist")  # refused before the tuning


# ----------------------------------------------------------------------------- deviation
def test_deviation_json_equals_analyse_deviation(card: tuple[Path, np.ndarray, np.ndarray]) -> None:
    path, headings, dev = card
    data = run_json(["deviation", str(path)])
    ref = compass.analyse_deviation(np.radians(headings), np.radians(dev), harmonics=2)
    assert data["method"] == "fourier" and data["headings"] == 12
    for name, value in ref.degrees().items():
        assert data["coefficients_deg"][name] == pytest.approx(value, rel=1e-12, abs=1e-12)
    # Noise 0.1 deg: the fitted coefficients are the card's within a few noise widths / sqrt(6).
    for name, value in CARD_DEG.items():
        assert data["coefficients_deg"][name] == pytest.approx(value, abs=0.15)
    resid = [row["residual_std_deg"] for row in data["residual_std"]]
    assert resid == pytest.approx(np.degrees(ref.residual_std), rel=1e-12)
    assert [row["kept"] for row in data["residual_std"]] == [1, 2, 3, 4, 5]
    assert resid[-1] < 0.2 < resid[-2]  # the fifth coefficient is needed, then only noise is left


def test_deviation_exact_card_recovered_and_plotted(tmp_path: Path) -> None:
    path = tmp_path / "exact.csv"
    write_card(path, np.array([0.0, 40.0, 95.0, 130.0, 180.0, 200.0, 250.0, 300.0, 330.0]))
    plot = tmp_path / "dev.png"
    data = run_json(["deviation", str(path), "--plot", str(plot)])
    assert data["method"] == "least-squares"
    for name, value in CARD_DEG.items():
        assert data["coefficients_deg"][name] == pytest.approx(value, abs=1e-10)
    assert plot.read_bytes()[:8] == PNG_MAGIC


def test_deviation_reads_stdin(card: tuple[Path, np.ndarray, np.ndarray],
                               monkeypatch: pytest.MonkeyPatch) -> None:
    path, _, _ = card
    monkeypatch.setattr(sys, "stdin", io.StringIO(path.read_text()))
    assert run_json(["deviation", "-"]) == {**run_json(["deviation", str(path)]), "file": "-"}


@pytest.mark.parametrize(
    ("content", "fragments"),
    [
        ("", ("is empty",)),
        ("heading,deviation\n0,1\n", ("missing column(s) heading_deg, deviation_deg",)),
        ("heading_deg,deviation_deg\n", ("no data rows",)),
        ("heading_deg,deviation_deg\n0,1\n90,abc\n", ("line 3", "deviation_deg 'abc' is not a number")),
        ("heading_deg,deviation_deg\n0,1\n90,inf\n", ("line 3", "not a finite number")),
        ("heading_deg,deviation_deg\n0,1\n90\n", ("line 3", "expected 2 fields")),
        ("heading_deg,deviation_deg\n0,1\n90,2\n180,1\n",
         ("harmonics=2 needs at least 5 distinct headings",)),
    ],
)
def test_deviation_bad_csv_is_one_line(tmp_path: Path, content: str, fragments: tuple[str, ...],
                                       capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    code = cli.main(["deviation", str(path)])
    assert_one_line_error(capsys, code, *fragments)


# ----------------------------------------------------------------------------- swing
def test_swing_recovers_poisson_parameters_exactly(tmp_path: Path) -> None:
    path = tmp_path / "swing.csv"
    write_swing(path)
    data = run_json(["swing", str(path), "--horizontal-uT", str(FIELD_UT[0]), "--vertical-uT",
                     str(FIELD_UT[1])])
    truth = dict(zip("abcdefghk", MAGNETISM.soft.ravel(), strict=True))
    truth.update(zip("PQR", MAGNETISM.hard * 1e6, strict=True))
    for name, value in truth.items():
        assert data["parameters"][name] == pytest.approx(value, abs=1e-9), name
    assert data["units"]["P"] == "uT" and data["units"]["a"] == "1"
    field = compass.EarthField(FIELD_UT[0] * 1e-6, FIELD_UT[1] * 1e-6)
    co = MAGNETISM.coefficients(field)
    for name, value in co.degrees().items():
        if name in "ABCDE":
            assert data["coefficients"][name] == pytest.approx(value, abs=1e-7)
    assert data["coefficients"]["J"] == pytest.approx(co.J, abs=1e-9)
    assert data["coefficients"]["lambda"] == pytest.approx(co.lambda_, abs=1e-12)
    assert data["lumped"] == []


def test_swing_standard_errors_are_the_librarys_and_cover_the_truth(tmp_path: Path) -> None:
    path = tmp_path / "swing.csv"
    earth, meas = write_swing(path, noise=0.05e-6)
    data = run_json(["swing", str(path), "--horizontal-uT", str(FIELD_UT[0]), "--vertical-uT",
                     str(FIELD_UT[1])])
    fit = compass.least_squares(earth, meas)
    scale = np.array([1.0] * 9 + [1e-6] * 3)
    names = compass.swing.PARAMETER_NAMES
    est = np.array([data["parameters"][n] for n in names]) * scale
    se = np.array([data["standard_errors"][n] for n in names]) * scale
    # The CSV carries the readings to full precision (repr), so the fit is the library's to rounding.
    np.testing.assert_allclose(est, fit.parameters, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(se, fit.standard_errors, rtol=1e-6)
    truth = compass.swing.parameter_vector(MAGNETISM)
    assert np.all(np.abs(est - truth) < 5.0 * se)
    # Coefficient errors: linear propagation; B's error is of order noise / H / sqrt(n).
    assert 0.0 < data["coefficient_standard_errors"]["B"] < 0.1
    assert data["residual_std_uT"] == pytest.approx(fit.residual_std * 1e6, rel=1e-9)


def test_swing_with_wmm_field(tmp_path: Path) -> None:
    path = tmp_path / "swing.csv"
    write_swing(path)
    data = run_json(["swing", str(path), "--latitude", "50.9", "--longitude", "-1.4", "--date", "2026-06-01"])
    field = compass.EarthField.from_wmm(50.9, -1.4, datetime.date(2026, 6, 1))
    assert data["field"]["horizontal_uT"] == pytest.approx(field.horizontal * 1e6, rel=1e-12)
    assert data["field"]["declination_deg"] == pytest.approx(math.degrees(field.declination), rel=1e-12)


def test_level_swing_needs_lumped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "level.csv"
    write_swing(path, level=True)
    field_args = ["--horizontal-uT", str(FIELD_UT[0]), "--vertical-uT", str(FIELD_UT[1])]
    code = cli.main(["swing", str(path), *field_args])
    err = assert_one_line_error(capsys, code, "one plane", "pass --lumped")
    assert "lumped=True" not in err
    data = run_json(["swing", str(path), *field_args, "--lumped"])
    assert len(data["lumped"]) == 3 and data["warnings"]
    assert data["parameters"]["c"] == 0.0
    # P stands for c Z + P of the true magnetism.
    assert data["parameters"]["P"] == pytest.approx(0.02 * FIELD_UT[1] + 1.0, abs=1e-9)


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        ([], "give the earth's field"),
        (["--horizontal-uT", "20"], "must be given together"),
        (["--latitude", "50"], "must be given together"),
        (["--latitude", "50", "--longitude", "1", "--horizontal-uT", "20", "--vertical-uT", "40"],
         "not both"),
        (["--horizontal-uT", "0", "--vertical-uT", "40"],
         "--horizontal-uT: expected a number in (0, 100] uT"),
        (["--latitude", "95", "--longitude", "1"], "--latitude: expected a number in [-90, 90] deg"),
    ],
)
def test_swing_field_errors(tmp_path: Path, extra: list[str], fragment: str,
                            capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "swing.csv"
    write_swing(path)
    code = cli.main(["swing", str(path), *extra])
    assert_one_line_error(capsys, code, fragment)


# ----------------------------------------------------------------------------- simulate and demo
@pytest.mark.parametrize("wave_filter", ["none", "kalman", "notch"])
def test_simulate_json_equals_a_direct_rollout(wave_filter: str) -> None:
    data = run_json(["simulate", "mariner", "--course-change-deg", "30", "--duration-s", "120", "--seed", "4",
                     "--sea", "slight", "--kp", "2.5", "--td", "12", "--wave-filter", wave_filter,
                     "--wave-components", "16", "--derivative-filter", "3", "--integral-time", "500"])
    ship = plant.presets.get("mariner")
    kw = dict(ship=ship, position=DEMO_PORT[1:], date=datetime.date.today(),
              deviation_card=envs.DEFAULT_DEVIATION_CARD, episode_duration=120.0,
              sea_state=plant.SeaState(1.0, 5.5, math.radians(150.0)),
              scenario=envs.Scenario.fixed(0.0, math.radians(30.0)))
    env = envs.CourseKeepingVectorEnv(num_envs=1, **kw)
    pd = PDAutopilot(2.5, 12.0, rudder_limit=ship.gear.rudder_limit, derivative_filter=3.0,
                     integral_time=500.0)
    course = math.radians(30.0)
    if wave_filter == "kalman":
        observer = heading_observer(envs.CourseKeepingConfig.from_keywords(**kw), course)
        policy = FilteredPD(pd, observer).policy()
        heel = math.degrees(observer.heeling_error)
        assert data["heeling_error_model_deg"] == pytest.approx(heel, rel=1e-12)
    elif wave_filter == "notch":
        policy = FilteredPD(pd, NotchFilter(ship, kw["sea_state"], 1.0, course)).policy()
    else:
        policy = pd.policy(dt=1.0)
    assert data["wave_filter"] == wave_filter
    obs, _ = env.reset(seed=4)
    total, rudder = 0.0, []
    for _ in range(120):
        obs, reward, _, _, info = env.step(policy(obs))
        total -= float(reward[0])
        rudder.append(info["rudder"][0])
    assert data["J"] == pytest.approx(total, rel=1e-12)
    assert data["rudder_max_deg"] == pytest.approx(math.degrees(np.max(np.abs(rudder))), rel=1e-12)
    assert data["gain"] == 2.5 and data["J_analytic"] is None


def test_simulate_plot(tmp_path: Path) -> None:
    path = tmp_path / "run.png"
    code, text = run(["simulate", "zeefakkel", "--duration-s", "60", "--sea", "calm", "--plot", str(path)])
    assert code == 0 and f"figure: {path}" in text
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_demo_small(tmp_path: Path) -> None:
    path = tmp_path / "demo.png"
    data = run_json(["demo", "--episodes", "3", "--duration-s", "400", "--plot", str(path), "--no-turn"])
    ref = tune(plant.presets.get("mariner"), step=math.radians(60.0))
    assert data["gain"] == ref.gain and data["derivative_time_s"] == ref.derivative_time
    assert data["J_analytic"] == ref.cost.total
    assert data["place"] == "Southampton"
    # The rudder limits alone make the course change cost more than the linear loop predicts.
    assert data["J_simulated_calm_perfect_compass"] > data["J_analytic"]
    assert len(data["J_simulated_per_seed"]) == 3
    assert data["J_simulated"] == pytest.approx(np.mean(data["J_simulated_per_seed"]), rel=1e-12)
    # Steady true course error = the deviation at the ordered course (docs/theory/deviation.md), within the
    # waves' scatter of a 200 s mean.
    field = compass.EarthField.from_wmm(DEMO_PORT[1], DEMO_PORT[2], datetime.date.today())
    card = envs.DEFAULT_DEVIATION_CARD
    m = compass.ShipMagnetism.from_coefficients(field, *(math.radians(card[k]) for k in "ABCDE"), J=card["J"])
    dev = compass.exact_deviation(m.coefficients(field), math.radians(60.0) - field.declination)
    assert data["steady_error_predicted_deg"] == pytest.approx(math.degrees(dev), rel=1e-12)
    assert data["steady_error_simulated_deg"] == pytest.approx(data["steady_error_predicted_deg"], abs=0.3)
    assert data["heeling_error_rms_deg"] > 0.0
    assert data["heeling_error_predicted_rms_deg"] == pytest.approx(data["heeling_error_rms_deg"], rel=0.3)
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert data["turn_rate_deg_min"] is None
    # By default the demo turns at 30 deg/min: its simulated J, of the error to the reference, is far below
    # the step's, and it overshoots the heading it settles on (set course plus deviation) by little.
    turning = run_json(["demo", "--episodes", "1", "--duration-s", "400", "--no-plot"])
    assert turning["turn_rate_deg_min"] == pytest.approx(30.0)
    assert turning["J_simulated_calm_perfect_compass"] < 0.1 * data["J_simulated_calm_perfect_compass"]
    assert turning["overshoot_deg"] < 1.0 and turning["max_rate_of_turn_deg_min"] < 40.0


# ----------------------------------------------------------------------------- the console script
def _console_script() -> str:
    script = Path(sys.executable).with_name("lubberline")
    if not script.exists():
        pytest.skip("the lubberline console script is not installed beside this Python")
    return str(script)


def test_console_script_runs_in_a_subprocess(card: tuple[Path, np.ndarray, np.ndarray]) -> None:
    path, headings, dev = card
    env = {**os.environ, "LUBBERLINE_DEBUG": ""}
    done = subprocess.run([_console_script(), "deviation", str(path), "--json"], capture_output=True,
                          text=True, env=env, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    ref = compass.analyse_deviation(np.radians(headings), np.radians(dev))
    data = json.loads(done.stdout)
    assert data["coefficients_deg"]["B"] == pytest.approx(ref.degrees()["B"], rel=1e-12)
    bad = subprocess.run([_console_script(), "tune", "queen-mary"], capture_output=True, text=True, env=env,
                         timeout=120, check=False)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and "unknown ship preset" in bad.stderr
    assert "Traceback" not in bad.stderr


# ----------------------------------------------------------------------------- simulated tuning and the study
def test_tune_simulation_json_equals_the_library(tmp_path: Path) -> None:
    path = tmp_path / "sim.png"
    data = run_json(["tune", "mariner-first-order", "--method", "simulation", "--episodes", "2",
                     "--duration-s", "60", "--seed", "3", "--plot", str(path)])
    ref = tune(plant.presets.get("mariner-first-order"), method="simulation", episodes=2, seed=3,
               env_kwargs={"episode_duration": 60.0})
    assert data["method"] == "simulation"
    assert data["gain"] == ref.gain and data["derivative_time_s"] == ref.derivative_time
    assert data["simulation"]["J"] == ref.simulated_cost
    assert data["simulation"]["seeds"] == [3, 4]
    assert data["analytic"]["gain"] == ref.analytic.gain
    assert data["simulation"]["explanation"] == ref.explanation
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_tune_simulation_runs_on_the_nonlinear_preset() -> None:
    data = run_json(["tune", "zeefakkel", "--method", "simulation", "--episodes", "2", "--duration-s", "120"])
    assert data["linearised"] is True and "simulation" in data and data["gain"] > 0.0


def test_study_json_csv_and_plot_equal_the_library(tmp_path: Path) -> None:
    from autopilot.simulation import studies

    csv_path, plot = tmp_path / "study.csv", tmp_path / "study.png"
    argv = ["study", "mariner", "--courses-deg", "90,270", "--modes", "gimballed,calibrated",
            "--episodes", "1", "--duration-s", "120", "--seed", "2", "--sea", "slight",
            "--csv", str(csv_path), "--plot", str(plot)]
    data = run_json(argv)
    ship = plant.presets.get("mariner")
    table = studies.deviation_impact(
        ship, tune(ship).controller, courses=[math.radians(90.0), math.radians(270.0)],
        modes=["gimballed", "calibrated"], deviation_card=envs.DEFAULT_DEVIATION_CARD,
        field=compass.EarthField.from_wmm(*DEMO_PORT[1:], datetime.date.today()),
        sea_state=plant.SeaState(1.0, 5.5, math.radians(150.0)), episodes=1, seed=2, duration=120.0,
        wave_filter="kalman", env_kwargs={"wave_components": WAVE_COMPONENTS})
    assert data["wave_filter"] == "kalman"
    assert len(data["rows"]) == len(table) == 4
    for got, want in zip(data["rows"], table.to_rows(), strict=True):
        assert got["mode"] == want["mode"]
        assert got["steady_error_deg"] == pytest.approx(math.degrees(want["steady_error"]), rel=1e-12)
        assert got["cost_rad2_s"] == pytest.approx(want["cost"], rel=1e-12)
        assert got["imo"] == want["imo"]
    assert data["summary"]["calibrated"]["courses"] == 2
    for mode in ("gimballed", "calibrated"):  # the summary is the library's, in degrees
        want, got = table.mode_summary(mode), data["summary"][mode]
        assert got["max_abs_steady_error_deg"] == pytest.approx(math.degrees(want["max_abs_steady_error"]))
        assert got["rudder_from_compass_deg"] == pytest.approx(math.degrees(want["rudder_from_compass"]))
        assert got["imo_pass"] == want["imo_pass"] and got["heeling_to_rudder"] == want["heeling_to_rudder"]
    header = csv_path.read_text().splitlines()[0].split(",")
    assert "steady_error_deg" in header and "mode" in header
    assert plot.read_bytes()[:8] == PNG_MAGIC
    # the text table (its header and mode; the numbers are checked through the JSON above), one course
    code, text = run(["study", "mariner", "--courses-deg", "90", "--modes", "calibrated", "--episodes", "1",
                      "--duration-s", "120", "--seed", "2", "--sea", "slight"])
    assert code == 0 and "steady err (deg)" in text and "calibrated" in text


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["study", "--modes", "gimballed,compass"], "heading modes from"),
        (["study", "--modes", "gimballed,gimballed"], "must not repeat"),
        (["study", "--courses", "4", "--courses-deg", "0,90"], "not both"),
        (["study", "--courses-deg", "0,ninety"], "--courses-deg"),
        (["study", "--courses", "0"], "--courses"),
        (["study", "--sea", "calm", "--wave-filter", "kalman"], "--wave-filter kalman needs a sea"),
        (["simulate", "mariner", "--sea", "calm", "--wave-filter", "notch"], "--wave-filter notch needs"),
        (["tune", "mariner", "--sea", "calm", "--wave-filter", "kalman"], "--wave-filter kalman needs a sea"),
        (["simulate", "mariner", "--wave-filter", "ekf"], "--wave-filter"),
        (["simulate", "mariner", "--integral-time", "-3"], "--integral-time"),
        (["simulate", "mariner", "--derivative-filter", "nan"], "--derivative-filter"),
        (["tune", "mariner", "--sea", "rough", "--method", "simulation"], "--method simulation"),
        (["tune", "mariner", "--sea", "rough", "--dt-s", "20"], "dt"),
    ],
)
def test_study_user_errors(argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(argv)
    assert_one_line_error(capsys, code, fragment)


def test_progress_bar_draws_on_stderr_only_when_enabled(capsys: pytest.CaptureFixture[str]) -> None:
    bar = cli.common.Progress(4, "work", enabled=True)
    bar.update(2)
    bar.total = 8  # the library's searches may raise the total (tqdm protocol), then refresh
    bar.refresh()
    bar.update(100)
    bar.close()
    captured = capsys.readouterr()
    assert captured.out == ""
    frames = captured.err.split("\r")[1:]
    assert frames[0].startswith("work [......") and " 0/4 " in frames[0]
    assert "2/4" in frames[1] and "2/8" in frames[2]
    assert frames[-1].startswith("work [" + "#" * 30 + "] 8/8") and frames[-1].endswith("\n")
    quiet = cli.common.Progress(3, "quiet", enabled=False)
    quiet.update()
    quiet.close()
    assert capsys.readouterr().err == ""


def test_jsonable_maps_numpy_and_non_finite_values() -> None:
    value = {"a": np.float64(1.5), "b": np.array([1, 2]), "c": math.inf, "d": (np.bool_(True), np.nan),
             "e": 1 + 2j, 3: np.int64(7)}
    expected = {"a": 1.5, "b": [1, 2], "c": None, "d": [True, None], "e": [1.0, 2.0], "3": 7}
    assert cli.common.jsonable(value) == expected
    json.dumps(cli.common.jsonable(value), allow_nan=False)


def test_tune_for_a_rough_sea_reports_the_seaway_cost_predicted_and_simulated() -> None:
    data = run_json(["tune", "mariner", "--sea", "rough", "--episodes", "4", "--duration-s", "600"])
    ship = plant.presets.get("mariner")
    sea = plant.SeaState(4.0, 10.0, math.radians(150.0))
    assert data["wave_filter"] == "kalman" and data["objective"] == "both"
    config = envs.CourseKeepingConfig.from_keywords(
        ship=ship, sea_state=sea, magnetism=compass.ShipMagnetism.none(), wave_components=64)
    from autopilot.simulation.sensing import sensor_noise

    course = math.radians(30.0)
    ref = tune(ship, sea_state=sea, course=course, noise=sensor_noise(config, course),
               wave_filter=heading_observer(config, course, heeling_error=0.0))
    assert data["gain"] == pytest.approx(ref.gain, rel=1e-9)
    assert data["derivative_time_s"] == pytest.approx(ref.derivative_time, rel=1e-9)
    assert data["seaway_cost_predicted"] == pytest.approx(ref.seaway.total, rel=1e-9)
    low, high = data["seaway_cost_simulated_ci95"]
    assert low <= data["seaway_cost_simulated"] <= high
    assert np.mean(data["seaway_cost_simulated_per_episode"]) == pytest.approx(data["seaway_cost_simulated"])
    # the prediction within the simulation's spread (4 short episodes: a wide interval)
    assert low - 0.25 * data["seaway_cost_predicted"] <= data["seaway_cost_predicted"] <= high + 0.25 * \
        data["seaway_cost_predicted"]
    assert data["simulated_time_at_rudder_limit_fraction"] == 0.0


def test_simulate_rough_course_change_settles_behind_the_observer() -> None:
    """The issue's target: settles, at most half the plain PD's rudder rate, no saturation after 60 s."""
    argv = ["simulate", "mariner", "--course-change-deg", "30", "--sea", "rough"]
    kalman = run_json(argv)
    plain = run_json([*argv, "--wave-filter", "none"])
    assert kalman["wave_filter"] == "kalman" and plain["wave_filter"] == "none"
    assert kalman["rms_true_error_deg"] <= 3.0
    assert kalman["rudder_rate_rms_deg_s"] <= 0.5 * plain["rudder_rate_rms_deg_s"]
    assert kalman["time_at_rudder_limit_after_60s_s"] == 0.0
