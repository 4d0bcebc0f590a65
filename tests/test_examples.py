"""The examples/ scripts run, on small settings (LUBBERLINE_EXAMPLE_SMALL=1).

Every examples/*.py is run once: the command-line engineer's scripts with checks of their output,
any other new script for a clean exit (the RL examples have their own tests/test_rl_examples.py).
Each runs in this process as ``python examples/NAME.py ARGS`` would run it (runpy: as ``__main__``,
with its arguments, its directory first on the path, in a directory of its own), which spares each
one the interpreter's start, the imports and the loading of the compiled step; one of them also runs
in a fresh interpreter, the way a user starts it.
"""

from __future__ import annotations

import os
import re
import runpy
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
if not EXAMPLES.is_dir():  # the examples lie beside tests/ in a checkout and in the sdist
    pytest.skip(f"no examples/ beside the tests ({EXAMPLES} is absent)", allow_module_level=True)
SCRIPTS = sorted(EXAMPLES.glob("*.py"))
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# Scripts with a test of their own below run there; the RL examples are run (in-process, on a tiny
# budget) by tests/test_rl_examples.py; every other example runs here as it is.
CHECKED = {"tune_ship.py", "swing_and_calibrate.py", "deviation_study.py", "from_trial_to_autopilot.py",
           "seaway_comparison.py"}
RL_TESTED = {"train_ppo.py", "fixed_magnetism_experiment.py", "track_ppo.py"}
# Examples of an optional extra, tested (or skipped with the reason) in a file of their own.
OWN_TEST = {"rllib_ppo.py": "test_rllib_example.py"}
OTHERS = [s for s in SCRIPTS if s.name not in CHECKED | RL_TESTED | set(OWN_TEST)]


@pytest.fixture
def run_example(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    """``run(script, *args, cwd=...)`` runs an example as its command line would; its printed output back.

    A script that ends with an exit status other than 0 fails the test with what it printed.
    """
    monkeypatch.setenv("LUBBERLINE_EXAMPLE_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")

    def run(script: Path, *args: str, cwd: Path) -> SimpleNamespace:
        with monkeypatch.context() as m:
            m.chdir(cwd)
            m.setattr(sys, "argv", [str(script), *args])
            m.syspath_prepend(str(script.parent))
            try:
                runpy.run_path(str(script), run_name="__main__")
            except SystemExit as stop:
                printed = capsys.readouterr()
                assert stop.code in (None, 0), f"{script.name} failed:\n{printed.out}\n{printed.err}"
        printed = capsys.readouterr()
        return SimpleNamespace(stdout=printed.out, stderr=printed.err)

    return run


def test_an_example_starts_in_a_fresh_interpreter(tmp_path: Path) -> None:
    """``python examples/tune_ship.py --help`` from another directory: the script's own imports suffice."""
    env = {**os.environ, "LUBBERLINE_EXAMPLE_SMALL": "1", "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(EXAMPLES / "tune_ship.py"), "--help"], capture_output=True,
                          text=True, cwd=tmp_path, env=env, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: tune_ship.py") and "--plot" in done.stdout


def test_every_example_runs_somewhere(tmp_path: Path, run_example) -> None:
    names = {s.name for s in SCRIPTS}
    assert names >= CHECKED
    # The RL examples are left to their own tests: make sure those tests exist and name them.
    rl_tests = (Path(__file__).resolve().parent / "test_rl_examples.py").read_text()
    for name in RL_TESTED & names:
        assert f'_load("{name.removesuffix(".py")}")' in rl_tests, name
    for name, test in OWN_TEST.items():
        assert name.removesuffix(".py") in (Path(__file__).resolve().parent / test).read_text(), name
    for script in OTHERS:  # any other example: it must at least run cleanly
        run_example(script, cwd=tmp_path)


# (tests/envs/test_compilation.py: in the wheel's leg, the serial build compiled once for both)
@pytest.mark.xdist_group("serial_build")
def test_tune_ship_prints_the_analytic_optimum_and_plots(tmp_path: Path, run_example) -> None:
    import plant
    from autopilot import tune

    figure = tmp_path / "tune.png"
    out = run_example(EXAMPLES / "tune_ship.py", "mariner", "--plot", str(figure), cwd=tmp_path).stdout
    ref = tune(plant.presets.get("mariner"), step=0.3490658503988659)
    assert ref.summary() in out
    assert figure.read_bytes()[:8] == PNG_MAGIC


def test_swing_and_calibrate_removes_the_steady_error(tmp_path: Path, run_example) -> None:
    csv = tmp_path / "swing.csv"
    out = run_example(EXAMPLES / "swing_and_calibrate.py", "--csv", str(csv), cwd=tmp_path).stdout
    raw = float(re.search(r"tilt-compensated\s+([+-]\d+\.\d+) deg\n", out).group(1))
    cal = float(re.search(r"calibrated\s+([+-]\d+\.\d+) deg\n", out).group(1))
    assert abs(raw) > 2.0 and abs(cal) < 0.3
    assert csv.read_text().startswith("heading_deg,roll_deg,pitch_deg,bx_uT,by_uT,bz_uT\n")


def test_deviation_study_prints_each_mode_and_writes_its_table(tmp_path: Path, run_example) -> None:
    csv, png = tmp_path / "study.csv", tmp_path / "study.png"
    out = run_example(EXAMPLES / "deviation_study.py", "--workers", "2", "--csv", str(csv),
                      "--plot", str(png), cwd=tmp_path).stdout
    rows = [line.split() for line in out.splitlines() if line.split()[:1] and line.split()[0] in
            ("gimballed", "strapdown", "tilt-compensated", "calibrated")]
    assert len(rows) == 16  # four modes x four courses (small settings)
    for mode, _, deviation, steady, *_ in rows:
        # The steady true course error is the deviation at the heading steered, within the waves' scatter
        # of a short run.
        assert abs(float(steady) - float(deviation)) < 1.0, (mode, deviation, steady)
    assert csv.read_text().splitlines()[0].startswith("mode,course_deg,deviation_deg")
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_from_trial_to_autopilot_identifies_tunes_and_writes_its_files(tmp_path: Path, run_example) -> None:
    import plant

    out = run_example(EXAMPLES / "from_trial_to_autopilot.py", "--out", str(tmp_path), cwd=tmp_path).stdout
    # the second-order fit recovers the hidden ship's parameters within a few per cent
    for name, true in (("K", 0.15), ("T1", 95.0), ("T2", 9.0), ("T3", 16.0)):
        value = float(re.search(rf"     {name}: ([0-9.]+) \(true", out).group(1))
        assert abs(value / true - 1) < 0.05, (name, value)
    ship = plant.Ship.from_toml(tmp_path / "trial_ship.toml")
    assert ship.steering.K == pytest.approx(0.15, rel=0.01)
    assert (tmp_path / "trial.nmea").read_text().startswith("$GPRMC,")
    td = float(re.search(r"\(Td ([+-][0-9.]+) %\)", out).group(1))
    assert abs(td) < 2.0  # gains tuned on the identified ship within 2 % of the true ship's
    for png in ("trial_fit.png", "step_response.png"):
        assert (tmp_path / png).read_bytes()[:8] == PNG_MAGIC


def test_seaway_comparison_quick_table(tmp_path: Path, run_example) -> None:
    import json

    out_json = tmp_path / "table.json"
    out = run_example(EXAMPLES / "seaway_comparison.py", "--quick", "--json", str(out_json),
                      cwd=tmp_path).stdout
    data = json.loads(out_json.read_text())
    assert data["seeds"] == [1000, 1001, 1002, 1003] and data["duration_s"] == 200.0
    policies = ("plain PD", "PD + derivative filter", "PD + notch", "PD + Kalman")
    assert set(data["table"]) == {"moderate", "rough", "very-rough"}
    for sea, rows in data["table"].items():
        assert tuple(rows) == policies, sea
        for name, r in rows.items():
            assert r["J_low"] <= r["J"] <= r["J_high"], (sea, name)
            assert f"| {name} |" in out
        # behind the observer the rudder moves less than the plain PD's
        assert rows["PD + Kalman"]["rudder_rate_rms_deg_s"] < rows["plain PD"]["rudder_rate_rms_deg_s"]
