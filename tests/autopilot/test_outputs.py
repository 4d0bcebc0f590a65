"""Output files written whole or not at all (plant.atomic, autopilot.io.outputs) and checked before the work.

The library's writers are checked against an interrupted or failing write (an exception half-way,
KeyboardInterrupt, a full disk simulated by ENOSPC); the command line's data-loss cases of the
hostile test (an output that is an input, an existing ship file, an interrupt by SIGINT and SIGTERM
in a real subprocess) leave every old file whole and no temporary file behind.
"""

from __future__ import annotations

import datetime
import errno
import io
import os
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import plant
from autopilot import cli
from autopilot.io import outputs
from plant.atomic import TEMPORARY_SUFFIX, atomic_open

OLD = "the old file, whole\n"


def leftovers(folder: Path) -> list[str]:
    """The temporary files a write left in ``folder`` (there must be none)."""
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(TEMPORARY_SUFFIX))


def enospc(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def one_line_error(capsys: pytest.CaptureFixture[str], code: int, *fragments: str) -> str:
    """The command's error: exit 2, one line on stderr, nothing on stdout, no traceback, no numpy repr."""
    captured = capsys.readouterr()
    assert code == cli.EXIT_USER_ERROR, captured
    assert captured.out == ""
    assert captured.err.startswith("lubberline: error: ") and captured.err.count("\n") == 1, captured.err
    assert "Traceback" not in captured.err and "np.float64" not in captured.err
    for f in fragments:
        assert f in captured.err, (f, captured.err)
    return captured.err


# ----------------------------------------------------------------------------- plant.atomic
def test_a_complete_write_replaces_the_file_and_keeps_its_permissions(tmp_path: Path) -> None:
    target = tmp_path / "log.nmea"
    target.write_text(OLD)
    target.chmod(0o640)
    with atomic_open(target, "w", encoding="ascii") as fh:
        fh.write("new\n")
        assert target.read_text() == OLD  # the target is untouched until the write is complete
    assert target.read_text() == "new\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert leftovers(tmp_path) == []


def test_a_new_file_gets_the_permissions_open_would_give(tmp_path: Path) -> None:
    umask = os.umask(0o027)
    try:
        with atomic_open(tmp_path / "new.csv") as fh:
            fh.write("x\n")
    finally:
        os.umask(umask)
    assert stat.S_IMODE((tmp_path / "new.csv").stat().st_mode) == 0o640


@pytest.mark.parametrize("error", [RuntimeError("half-way"), KeyboardInterrupt(),
                                   OSError(errno.ENOSPC, "No space left on device")])
def test_an_error_half_way_leaves_the_old_file_whole_and_no_partial_file(tmp_path: Path,
                                                                         error: BaseException) -> None:
    target = tmp_path / "ship.toml"
    target.write_text(OLD)
    with pytest.raises(type(error)), atomic_open(target, "w") as fh:
        fh.write("half a new fi")
        raise error
    assert target.read_text() == OLD
    assert leftovers(tmp_path) == []


def test_a_full_disk_at_the_flush_leaves_the_old_file_whole(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "ship.toml"
    target.write_text(OLD)
    monkeypatch.setattr(os, "fsync", enospc)
    with pytest.raises(OSError, match="No space left"), atomic_open(target, "w") as fh:
        fh.write("new")
    assert target.read_text() == OLD and leftovers(tmp_path) == []


def test_a_missing_folder_creates_nothing(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError), atomic_open(tmp_path / "no" / "x.csv") as fh:
        fh.write("x")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="mode must be 'w' or 'wb'"), atomic_open(tmp_path / "x", "a"):
        pass


def test_the_library_writers_keep_the_old_file_on_a_full_disk(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib.figure import Figure

    from autopilot.io import nmea, plots

    ship_file, log, png = tmp_path / "my.toml", tmp_path / "run.nmea", tmp_path / "run.png"
    for p in (ship_file, log, png):
        p.write_text(OLD)
    monkeypatch.setattr(os, "fsync", enospc)
    with pytest.raises(ValueError, match=r"cannot write the ship file.*No space left"):
        plant.presets.get("mariner").to_toml(ship_file)
    t = np.arange(3.0)
    with pytest.raises(ValueError, match=r"cannot write the NMEA log.*No space left"):
        nmea.write_log(log, t, t, t, 0 * t, 0.0, 0 * t, 0 * t, start=datetime.datetime(2026, 6, 1))
    with pytest.raises(OSError, match="No space left"):
        plots.save(Figure(), png)
    for p in (ship_file, log, png):
        assert p.read_text() == OLD
    assert leftovers(tmp_path) == []


# ----------------------------------------------------------------------------- autopilot.io.outputs
def test_check_outputs_refuses_an_input_by_path_link_or_inode(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    src = tmp_path / "trial.nmea"
    src.write_text(OLD)
    os.link(src, tmp_path / "hard.nmea")
    (tmp_path / "soft.nmea").symlink_to(src)
    for same in ("trial.nmea", str(src), "./trial.nmea", "hard.nmea", "soft.nmea"):
        with pytest.raises(ValueError, match=r"--ship-file '.*' is the same file as TRIAL"):
            outputs.check_outputs({"--ship-file": same}, {"TRIAL": "trial.nmea"})
    with pytest.raises(ValueError, match=r"--csv 'a\.png' and --plot 'a\.png' are the same file"):
        outputs.check_outputs({"--plot": "a.png", "--csv": "a.png"})
    with pytest.raises(ValueError, match="is a folder"):
        outputs.check_outputs({"--nmea": str(tmp_path)})
    with pytest.raises(ValueError, match=r"the folder .* does not exist"):
        outputs.check_outputs({"--nmea": str(tmp_path / "no" / "x.nmea")})
    with pytest.raises(ValueError, match="is not a folder"):
        outputs.check_outputs({"--nmea": str(src / "x.nmea")})
    # a preset's name is not a file; '-' and None are not files either
    outputs.check_outputs({"--nmea": "mariner", "--csv": "-", "--plot": None}, {"SHIP": "mariner"})


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs POSIX permissions, not root")
def test_check_outputs_refuses_a_folder_that_is_not_writable(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="is not writable"):
            outputs.check_outputs({"--csv": str(folder / "x.csv")})
    finally:
        folder.chmod(0o700)


# ----------------------------------------------------------------------------- the command line's losses
def write_trial(path: Path) -> None:
    """A small zig-zag trial CSV of the first-order mariner (noise-free)."""
    ship = plant.presets.get("mariner-first-order")
    k, t_ = ship.steering.K, ship.steering.T
    dt, n = 1.0, 400
    rudder = np.radians(10.0) * np.sign(np.sin(2 * np.pi * np.arange(n) / 120.0) + 1e-9)
    r = psi = 0.0
    rows = ["time_s,heading_deg,rudder_deg"]
    for i in range(n):
        rows.append(f"{i * dt!r},{float(np.degrees(psi)) % 360.0!r},{float(np.degrees(rudder[i]))!r}")
        for _ in range(10):  # Euler substeps of the Nomoto model
            r += (k * rudder[i] - r) / t_ * dt / 10
            psi += r * dt / 10
    path.write_text("\n".join(rows) + "\n")


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    plant.presets.get("mariner").to_toml(tmp_path / "my.toml")
    (tmp_path / "tmpl.toml").write_bytes((tmp_path / "my.toml").read_bytes())
    write_trial(tmp_path / "trial.csv")
    return tmp_path


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.mark.parametrize(("argv", "fragments"), [
    (["identify", "trial.csv", "--ship-file", "trial.csv"],
     ("--ship-file 'trial.csv' is the same file as TRIAL",)),
    (["identify", "trial.csv", "--ship-file", "tmpl.toml", "--like", "tmpl.toml", "--force"],
     ("same file as --like",)),
    (["identify", "trial.csv", "--ship-file", "my.toml"], ("exists", "--force")),
    (["simulate", "my.toml", "--nmea", "my.toml"], ("--nmea 'my.toml' is the same file as SHIP",)),
    (["simulate", "my.toml", "--nmea", "./my.toml", "--plot", "x.png"], ("same file as SHIP",)),
    (["study", "my.toml", "--csv", "my.toml"], ("--csv 'my.toml' is the same file as SHIP",)),
    (["study", "--csv", "/nonexistent/x.csv", "--episodes", "8"], ("--csv", "does not exist")),
    (["simulate", "mariner", "--nmea", "out.nmea", "--plot", "out.nmea"], ("--plot", ".png")),
    (["study", "--csv", "x.png", "--plot", "x.png"], ("--plot 'x.png' and --csv 'x.png' are the same file",)),
    (["ship", "export", "my.toml", "--output", "my.toml"], ("--output 'my.toml' is the same file as SHIP",)),
    (["tune", "my.toml", "--plot", "missing/t.png"], ("--plot", "does not exist")),
    (["deviation", "trial.csv", "--plot", "."], ("--plot", "end in .png")),
])
def test_an_output_that_would_destroy_an_input_is_refused_before_any_work(
        files: Path, argv: list[str], fragments: tuple[str, ...], capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    import autopilot.control.tuning
    import autopilot.simulation.tuning

    before = snapshot(files)

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("the work started before the outputs were checked")

    monkeypatch.setattr(plant, "identify", no_work)
    monkeypatch.setattr(autopilot.control.tuning, "tune", no_work)
    monkeypatch.setattr(autopilot.simulation.tuning, "tune", no_work)
    code = cli.main(argv)
    one_line_error(capsys, code, *fragments)
    assert snapshot(files) == before


def test_identify_replaces_a_ship_file_only_with_force(files: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    old = (files / "my.toml").read_text()
    code = cli.main(["identify", "trial.csv", "--ship-file", "my.toml", "--name", "mine"])
    one_line_error(capsys, code, "--ship-file 'my.toml' exists", "--force")
    assert (files / "my.toml").read_text() == old
    assert cli.main(["identify", "trial.csv", "--ship-file", "my.toml", "--name", "mine", "--force"]) == 0
    assert plant.Ship.from_toml(files / "my.toml").name == "mine"
    assert leftovers(files) == []


def test_a_full_disk_leaves_the_ship_file_readable(files: Path, capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    old = (files / "my.toml").read_text()
    monkeypatch.setattr(os, "fsync", enospc)
    code = cli.main(["identify", "trial.csv", "--ship-file", "my.toml", "--force"])
    one_line_error(capsys, code, "cannot write --ship-file 'my.toml'", "No space left", "unchanged")
    assert (files / "my.toml").read_text() == old and leftovers(files) == []
    monkeypatch.undo()
    assert cli.main(["ship", "show", str(files / "my.toml")]) == 0  # still a ship file


def test_a_figure_half_written_on_a_full_disk_leaves_the_old_figure(files: Path,
                                                                    capsys: pytest.CaptureFixture[str],
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    from matplotlib.figure import Figure

    (files / "t.png").write_text(OLD)

    def half_then_full(self: Figure, fh: io.BufferedWriter, **kwargs: object) -> None:
        fh.write(b"\x89PNG\r\n\x1a\n half a figure")
        enospc()

    monkeypatch.setattr(Figure, "savefig", half_then_full)
    code = cli.main(["tune", "mariner", "--plot", "t.png"])
    one_line_error(capsys, code, "cannot write the figure 't.png'", "No space left")
    assert (files / "t.png").read_text() == OLD and leftovers(files) == []


def test_dash_is_standard_output_where_it_makes_sense(files: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = io.StringIO()
    assert cli.main(["ship", "export", "mariner", "--output", "-"], stdout=out) == 0
    text = out.getvalue()
    assert text.startswith("# lubberline ship file") and "lubberline preset 'mariner'" in text
    out = io.StringIO()
    assert cli.main(["identify", "trial.csv", "--ship-file", "-"], stdout=out) == 0
    text = out.getvalue()
    assert text.startswith("# lubberline ship file") and "Trial" not in text  # the TOML alone
    assert "ship file: standard output" in capsys.readouterr().err  # the summary went to stderr
    assert not (files / "-").exists()
    for argv, fragment in [(["identify", "trial.csv", "--ship-file", "-", "--json"], "--json both"),
                           (["tune", "mariner", "--plot", "-"], "not written to standard output"),
                           (["simulate", "mariner", "--nmea", "-", "--json"], "--json both")]:
        one_line_error(capsys, cli.main(argv), fragment)


def test_ship_export_writes_a_file_atomically_and_refuses_json(files: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["ship", "export", "tanker", "-o", "tanker.toml"]) == 0
    assert plant.Ship.from_toml(files / "tanker.toml").length == plant.presets.get("tanker").length
    one_line_error(capsys, cli.main(["ship", "export", "tanker", "--json"]), "not JSON")
    one_line_error(capsys, cli.main(["ship", "show", "tanker", "--output", "x.toml"]), "--output applies")


# ----------------------------------------------------------------------------- a real interrupt
_SLOW_WRITER = textwrap.dedent("""
    import os, sys, time
    from autopilot import cli

    def slow_fsync(fd):  # the new file is written, not yet moved into place: stop here
        sys.stdout.write("writing\\n")
        sys.stdout.flush()
        time.sleep(120)

    os.fsync = slow_fsync
    sys.exit(cli.main(sys.argv[1:]))
""")


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
@pytest.mark.parametrize(("signum", "status", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                         (signal.SIGTERM, 143, "terminated")])
def test_a_signal_mid_write_leaves_the_old_file_whole(tmp_path: Path, signum: int, status: int,
                                                      word: str) -> None:
    target = tmp_path / "mariner.toml"
    target.write_text(OLD)
    argv = [sys.executable, "-c", _SLOW_WRITER, "ship", "export", "mariner", "-o", str(target)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "writing\n"
        assert len(leftovers(tmp_path)) == 1  # the temporary file, complete, beside the target
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == status, err
    assert err.count("\n") == 1 and err.startswith(f"lubberline: {word}"), err
    assert target.read_text() == OLD
    assert leftovers(tmp_path) == []
