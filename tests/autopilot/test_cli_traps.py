"""The command line's traps of the hostile test, each closed: one clear line, exit 2, before any work.

Numbers out of range name their flag and the range; options that do not apply are refused with
the reason; a statistic over one episode says it is undefined; warnings are one line of their own,
messages carry no numpy repr and no traceback; every --help says what the command does; the
course change, SHIP, the defaults and the preset names are the same in every command; numpy
integers are seeds everywhere.
"""

from __future__ import annotations

import io
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import compass
import plant
from autopilot import cli, tune
from autopilot.cli import common

TRAPS = [
    # ranges: one line naming the flag and the allowed range (no math domain error, no overflow)
    (["tune", "mariner", "--sea", "rough", "--peak-period-s", "1e9"], ("--peak-period-s", "[1, 30] s")),
    (["tune", "mariner", "--weight", "1e308"], ("--weight", "[0, 1e+06]")),
    (["swing", "x.csv", "--horizontal-uT", "20", "--vertical-uT", "1e9"],
     ("--vertical-uT", "[-100, 100] uT")),
    (["simulate", "mariner", "--horizontal-uT", "1e9", "--vertical-uT", "40"],
     ("--horizontal-uT", "(0, 100]")),
    (["demo", "--date", "10000-01-01"], ("--date", "1900 to 2100")),
    (["demo", "--date", "9999.99"], ("--date", "[1900, 2101)")),
    (["simulate", "mariner", "--date", "2200-01-01"], ("--date", "1900 to 2100")),
    (["simulate", "mariner", "--wave-height-m", "1e6"], ("--wave-height-m", "[0, 20] m")),
    (["simulate", "mariner", "--dt-s", "1e6"], ("--dt-s", "60] s")),
    (["simulate", "mariner", "--latitude", "91", "--longitude", "0"], ("--latitude", "[-90, 90] deg")),
    # a duration beyond what the plant simulates: refused before it starts
    (["simulate", "mariner", "--duration-s", "1e9"], ("--duration-s", "at most 10,000,000 steps")),
    (["demo", "--duration-s", "1e7", "--no-plot"], ("--duration-s", "x 8 episodes")),
    (["study", "--duration-s", "1e12"], ("--duration-s", "at most")),
    (["tune", "mariner", "--sea", "rough", "--duration-s", "1e8"], ("--duration-s", "at most")),
    # options that do not apply
    (["ship", "export", "mariner", "--json"], ("ship export", "not JSON")),
    (["identify", "t.csv", "--name", "x"], ("--name", "needs --ship-file")),
    (["identify", "t.csv", "--force"], ("--force", "needs --ship-file")),
    (["identify", "t.csv", "--like", "tanker"], ("--like", "needs --ship-file")),
    (["identify", "t.csv", "--n1", "-1"], ("--n1", "--model norrbin")),
    (["tune", "mariner", "--duration-s", "100"], ("--duration-s", "analytic tuning", "simulates nothing")),
    (["tune", "mariner", "--episodes", "3", "--seed", "4"], ("--episodes, --seed", "analytic")),
    (["tune", "mariner", "--course-deg", "40"], ("--course-deg applies to a tuning for a sea", "--sea")),
    (["tune", "mariner", "--wave-filter", "notch"], ("--wave-filter", "--sea")),
    (["tune", "mariner", "--dt-s", "0.5"], ("--dt-s", "--sea")),
    (["tune", "mariner", "--method", "simulation", "--sea", "rough"], ("--sea", "give one of them")),
    (["demo", "--plot", "a.png", "--no-plot"], ("--plot and --no-plot",)),
    (["demo", "mariner", "--ship", "tanker"], ("give SHIP once",)),
    (["ship", "show", "mariner", "--output", "x.toml"], ("--output applies to ship export",)),
    # one episode: an interval that needs two
    (["tune", "mariner-first-order", "--method", "simulation", "--episodes", "1"], ("--episodes >= 2",)),
    # '-' where standard output makes no sense
    (["simulate", "mariner", "--plot", "-"], ("--plot", "standard output")),
    (["study", "--csv", "-", "--json"], ("--csv - and --json",)),
]


@pytest.mark.parametrize(("argv", "fragments"), TRAPS, ids=[" ".join(a) for a, _ in TRAPS])
def test_each_trap_is_one_line_and_exit_2_before_any_work(argv: list[str], fragments: tuple[str, ...],
                                                         tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    import autopilot.control.tuning
    import autopilot.simulation.tuning
    from autopilot.simulation import sensing, simulated, studies  # noqa: F401  (bind tune before the patch)

    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("time_s,heading_deg,rudder_deg\n0,0,0\n1,0,0\n")

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("the work started before the command line was checked")

    for module in (autopilot.control.tuning, autopilot.simulation.tuning):
        monkeypatch.setattr(module, "tune", no_work)
    monkeypatch.setattr(plant, "identify", no_work)
    code = cli.main(argv)
    captured = capsys.readouterr()
    assert code == cli.EXIT_USER_ERROR, captured
    assert captured.out == ""
    err = captured.err
    assert err.startswith("lubberline: error: ") and err.count("\n") == 1, err
    for bad in ("Traceback", "np.float64", "math domain error", "out of range", "Warning"):
        assert bad not in err, err
    for f in fragments:
        assert f in err, (f, err)


# ----------------------------------------------------------------------------- messages
def test_one_line_drops_numpy_reprs_but_not_the_users_text() -> None:
    assert common.one_line("ended at Kp=np.float64(0.001),\n  Td=np.float64(1e4) s; n = np.int64(3)") == (
        "ended at Kp=0.001, Td=1e4 s; n = 3")
    assert common.one_line("cell 'np.float64(1)' is not a number") == "cell 'np.float64(1)' is not a number"


def _command_that(action: object, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make ``lubberline ship show X`` run ``action`` (a library call that warns or fails)."""
    from autopilot.cli import ship

    def run(args: object, out: io.TextIOBase) -> int:
        action()  # type: ignore[operator]
        return 0

    monkeypatch.setattr(ship, "run", run)


def test_a_library_warning_is_one_line_of_its_own(monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    def overflow() -> None:
        with np.errstate(over="warn"):
            np.float64(1e308) * np.float64(10.0)
        warnings.warn("a caution\nover two lines", UserWarning, stacklevel=1)

    _command_that(overflow, monkeypatch)
    assert cli.main(["ship", "show", "mariner"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == ["lubberline: warning: overflow encountered in scalar multiply",
                   "lubberline: warning: a caution over two lines"]


def test_a_library_error_with_numpy_values_is_one_plain_line(monkeypatch: pytest.MonkeyPatch,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    def fail() -> None:
        raise ValueError(f"t = {np.float64(246.87)!r} s lies beyond\nthe log")

    _command_that(fail, monkeypatch)
    assert cli.main(["ship", "show", "mariner"]) == cli.EXIT_USER_ERROR
    assert capsys.readouterr().err == "lubberline: error: t = 246.87 s lies beyond the log\n"


@pytest.mark.parametrize("command", sorted(cli.COMMANDS))
def test_every_help_says_what_the_command_does(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([command, "--help"]) == 0
    text = capsys.readouterr().out
    description = text.split("\n\n")[1]  # usage, then the description
    assert len(description.split()) >= 8 and not description.startswith(("positional", "options")), text
    assert "examples:" in text
    if command in ("demo", "simulate", "study", "tune", "deviation", "ship", "identify"):
        assert "whole or not at all" in " ".join(text.split()), text  # outputs are atomic, and say so


def test_demo_help_promises_no_extrapolation_it_refuses(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "extrapolated)" not in text and "refused unless --allow-outside-wmm" in text
    assert cli.main(["demo", "--date", "2040-01-01", "--no-plot"]) == cli.EXIT_USER_ERROR
    assert "--allow-outside-wmm" in capsys.readouterr().err


# ----------------------------------------------------------------------------- one name, one way, one default
def test_the_course_change_has_one_name_and_step_deg_is_its_alias(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("tune", "simulate"):
        args = cli.build_parser(command).parse_args([command, "mariner", "--course-change-deg", "20"])
        assert args.course_change_deg == 20.0
    args = cli.build_parser("tune").parse_args(["tune", "mariner", "--step-deg", "25"])
    assert args.course_change_deg == 25.0
    assert cli.build_parser("tune").parse_args(["tune", "mariner"]).course_change_deg == 10.0
    assert cli.main(["tune", "--help"]) == 0
    text = capsys.readouterr().out
    assert "--course-change-deg" in text and "--step-deg" in text  # the alias named in the epilog only
    assert "--step-deg DEG" not in text


def test_ship_is_positional_everywhere_and_demo_keeps_ship_as_alias() -> None:
    for command, argv in [("tune", ["tanker"]), ("simulate", ["tanker"]), ("study", ["tanker"]),
                          ("demo", ["tanker"]), ("ship", ["show", "tanker"])]:
        assert cli.build_parser(command).parse_args([command, *argv]).ship == "tanker"
    assert cli.build_parser("demo").parse_args(["demo", "--ship", "tanker"]).ship_option == "tanker"


def test_preset_names_are_case_insensitive() -> None:
    for command, argv in [("tune", ["MARINER"]), ("simulate", ["Mariner"]), ("ship", ["show", "TaNkEr"])]:
        ship = cli.build_parser(command).parse_args([command, *argv]).ship
        assert ship in plant.presets.names()
    out = io.StringIO()
    assert cli.main(["tune", "MARINER", "--json"], stdout=out) == 0
    assert json.loads(out.getvalue())["gain"] == tune(plant.presets.get("mariner")).gain


def test_the_same_defaults_wherever_the_same_thing_is_meant() -> None:
    for command in ("demo", "simulate", "study"):
        args = cli.build_parser(command).parse_args([command])if command != "simulate" else (
            cli.build_parser(command).parse_args([command, "mariner"]))
        assert args.seed == common.DEFAULT_SEED
        assert args.duration_s == common.DEFAULT_DURATION_S
    assert cli.build_parser("demo").parse_args(["demo"]).episodes == common.DEFAULT_EPISODES
    assert cli.build_parser("study").parse_args(["study"]).episodes == common.STUDY_EPISODES  # documented
    assert "8 courses x 4 modes" in " ".join(cli.study.EPILOG.split())
    from autopilot.cli import tune as tune_command

    args = cli.build_parser("tune").parse_args(["tune", "mariner", "--method", "simulation"])
    tune_command._check_options(args, seaway=False)  # fills the defaults
    assert (args.seed, args.episodes, args.duration_s) == (
        common.DEFAULT_SEED, common.DEFAULT_EPISODES, common.DEFAULT_DURATION_S)


# ----------------------------------------------------------------------------- one episode; progress
def test_one_episode_says_the_interval_is_undefined(capsys: pytest.CaptureFixture[str]) -> None:
    out = io.StringIO()
    assert cli.main(["demo", "--no-plot", "--episodes", "1", "--duration-s", "30"], stdout=out) == 0
    text = out.getvalue()
    assert text.count("undefined (one episode: an interval needs --episodes >= 2)") == 2, text
    assert "+- nan" not in text and "+- 0.00" not in text


def test_progress_on_stderr_only_when_asked_or_on_a_terminal(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", "mariner", "--duration-s", "20", "--json"]
    assert cli.main(argv, stdout=io.StringIO()) == 0
    assert capsys.readouterr().err == ""  # not a terminal: a clean stderr
    assert cli.main([*argv, "--progress"], stdout=io.StringIO()) == 0
    err = capsys.readouterr().err
    assert "simulating [" in err and err.endswith("\n")


# ----------------------------------------------------------------------------- swing and deviation warnings
def test_a_one_row_table_is_an_error_and_an_exactly_determined_one_warns(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = tmp_path / "one.csv"
    one.write_text("heading_deg,deviation_deg\n90,2.5\n")
    assert cli.main(["deviation", str(one)]) == cli.EXIT_USER_ERROR
    assert "needs at least 5 distinct headings" in capsys.readouterr().err
    out = io.StringIO()
    assert cli.main(["deviation", str(one), "--harmonics", "0", "--json"], stdout=out) == 0
    data = json.loads(out.getvalue())
    assert data["coefficients_deg"] == {"A": 2.5}
    assert any("no residual is left" in w for w in data["warnings"])
    assert any("no heading within a sector of 360 deg" in w for w in data["warnings"])


def test_a_deviation_table_far_off_its_stated_noise_warns(tmp_path: Path) -> None:
    z = np.arange(0.0, 360.0, 30.0)
    dev = 3.0 * np.sin(np.radians(z)) + np.where(z == 90.0, 4.0, 0.0)  # one misread entry
    path = tmp_path / "card.csv"
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(z, dev, strict=True))
    path.write_text("heading_deg,deviation_deg\n" + rows)
    quiet, noisy = io.StringIO(), io.StringIO()
    assert cli.main(["deviation", str(path), "--json"], stdout=quiet) == 0
    assert json.loads(quiet.getvalue())["warnings"] == []  # no noise stated: no such check
    assert cli.main(["deviation", str(path), "--noise-deg", "0.1"], stdout=noisy) == 0
    assert "warning: deviations: the residual standard deviation" in noisy.getvalue()


def _swing_csv(path: Path, field: compass.EarthField, noise: float = 5e-8) -> None:
    magnetism = compass.ShipMagnetism.from_parameters(a=-0.05, c=0.03, k=0.1, P=2e-6, R=3e-6)
    i = np.arange(36)
    psi, roll, pitch = np.radians(10.0 * i), np.radians(10 * np.sin(0.7 * i)), np.radians(3 * np.cos(1.3 * i))
    meas = magnetism.apply(field.body(psi, roll, pitch)) + np.random.default_rng(5).normal(0, noise, (36, 3))
    rows = ["heading_deg,roll_deg,pitch_deg,bx_uT,by_uT,bz_uT"]
    rows += [",".join(repr(float(v)) for v in (np.degrees(psi[k]), np.degrees(roll[k]), np.degrees(pitch[k]),
                                                *(meas[k] * 1e6))) for k in range(36)]
    path.write_text("\n".join(rows) + "\n")


def test_a_swing_fitted_in_the_wrong_field_warns(tmp_path: Path) -> None:
    path = tmp_path / "swing.csv"
    _swing_csv(path, compass.EarthField(19.9e-6, 44.7e-6))
    right, wrong, stated = io.StringIO(), io.StringIO(), io.StringIO()
    field = ["--horizontal-uT", "19.9", "--vertical-uT", "44.7"]
    assert cli.main(["swing", str(path), *field, "--json"], stdout=right) == 0
    assert json.loads(right.getvalue())["warnings"] == []
    assert cli.main(["swing", str(path), "--horizontal-uT", "10", "--vertical-uT", "55"], stdout=wrong) == 0
    text = wrong.getvalue()
    assert "warning: the swing's residuals" in text and "% of the earth's field" in text
    assert " uT" in wrong.getvalue().split("warning:")[1]  # in microtesla at this edge
    # the residual (0.05 uT) is 50 times a stated noise of 0.001 uT
    assert cli.main(["swing", str(path), *field, "--noise-uT", "0.001"], stdout=stated) == 0
    assert "times --noise-uT" in stated.getvalue()


def test_swing_headings_in_radians_are_refused_by_the_library() -> None:
    with pytest.raises(ValueError, match="give the headings in degrees, not radians"):
        compass.swing.check_heading_degrees(np.linspace(0.0, 2 * math.pi, 36))
    compass.swing.check_heading_degrees(np.arange(0.0, 360.0, 10.0))


# ----------------------------------------------------------------------------- seeds and the library's errors
def test_numpy_integers_are_seeds_everywhere() -> None:
    import gymnasium as gym

    import envs  # noqa: F401  (registers the environments)
    from autopilot.simulation import studies

    env = gym.make("lubberline/CourseKeeping-v0")
    a, _ = env.reset(seed=np.int32(7))
    b, _ = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    ship = plant.presets.get("mariner-first-order")
    kw = {"method": "simulation", "episodes": 2, "env_kwargs": {"episode_duration": 30.0}}
    assert tune(ship, seed=np.int32(3), **kw).gain == tune(ship, seed=3, **kw).gain
    pd = tune(ship).controller
    one = {"courses": [0.0], "modes": ["gimballed"], "episodes": 1, "duration": 30.0}
    t1 = studies.deviation_impact(ship, pd, seed=np.int64(2), **one)
    t2 = studies.deviation_impact(ship, pd, seed=2, **one)
    assert t1.to_rows()[0]["cost"] == t2.to_rows()[0]["cost"]


def test_tune_names_a_wrong_wave_filter() -> None:
    ship = plant.presets.get("mariner")
    with pytest.raises(ValueError, match=r"wave_filter must be None, a HeadingObserver .* got 'bogus'"):
        tune(ship, sea_state=plant.SeaState(2.5, 8.0), wave_filter="bogus")
