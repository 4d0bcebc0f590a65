"""``lubberline identify``: a ship's Nomoto model from a trial (CSV or NMEA).
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import itertools
import math
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .common import (
    EXIT_OK,
    STDOUT,
    UserError,
    _add_common,
    _deg,
    _emit,
    _finite,
    _outputs,
    _read_csv,
    _ship,
    _ship_spec,
    _write_output,
    nmea_text,
)

TRIAL_COLUMNS = ("time_s", "heading_deg", "rudder_deg")
"""Required columns of the trial CSV (see ``lubberline identify --help``)."""


TRIAL_OPTIONAL_COLUMNS = ("rate_deg_s", "speed_m_s", "run")
"""Optional columns of the trial CSV."""


def _file_lines(path: str) -> Iterator[str]:
    """The lines of a file ('-' for stdin) as they are read (a long trial is never held whole)."""
    try:
        if path == "-":
            yield from sys.stdin
            return
        with open(path, encoding="utf-8-sig") as fh:
            yield from fh
    except OSError as exc:
        raise UserError(f"cannot read {path!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise UserError(f"{path!r} is not a UTF-8 text (CSV or NMEA) file") from None


def _units_plausible(path: str, table: dict[str, Any]) -> None:
    """Refuse degree columns whose values look like radians (the library sees only radians)."""
    for column, bound in (("heading_deg", math.pi), ("rudder_deg", math.pi / 2.0)):
        big = float(np.max(np.abs(table[column])))
        if big <= bound and np.ptp(table[column]) > 0.0:  # a constant column: the library says why
            raise UserError(f"{path!r}: column {column} stays within +-{bound:.4g} (at most {big:.4g}): "
                            "radians in a degree column? A trial's "
                            + ("heading turns by more than that" if column == "heading_deg" else
                               "rudder goes beyond that"))


def _read_trial(path: str, heading_source: str | None = None) -> tuple[Any, dict[str, Any]]:
    """The plant.Trial of a trial CSV or NMEA log, and how the file was read."""
    import plant

    from ..io import nmea

    lines = _file_lines(path)
    head = []
    for line in lines:
        head.append(line)
        if line.strip():
            break
    lines = itertools.chain(head, lines)
    if nmea_text("".join(head)):
        if heading_source is not None and heading_source not in nmea.KNOWN_TALKERS:
            raise UserError(f"--heading-source must be an NMEA talker such as HE or GP, got "
                            f"{heading_source!r}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", nmea.LogWarning)
            log = nmea.read_log(lines, heading_source=heading_source)
        log = dataclasses.replace(log, source=path)
        if log.counts["used"] == 0:
            raise UserError(f"{path!r}: no usable NMEA sentence ({log.report()})")
        return log.trial(name=path), {"format": "nmea", "report": log.report(), "counts": log.counts,
                                      "heading_source": log.heading_source,
                                      "heading_sources": log.heading_sources,
                                      "warnings": [str(w.message).replace("<lines>", path) for w in caught]}
    if heading_source is not None:
        raise UserError("--heading-source chooses among an NMEA log's HDT talkers: a CSV has one heading")
    table = _read_csv(path, TRIAL_COLUMNS, TRIAL_OPTIONAL_COLUMNS, text=lines,
                      max_rows=plant.identification.MAX_FIT_SIZE // 10)
    _units_plausible(path, table)
    heading = np.radians(np.unwrap(table["heading_deg"], period=360.0))
    run = table.get("run")
    if run is not None and np.any(run != np.round(run)):
        raise UserError(f"{path!r}: column run must hold whole numbers (one label per manoeuvre)")
    rate = np.radians(table["rate_deg_s"]) if "rate_deg_s" in table else None
    try:
        if run is None:  # runs split at gaps, as in an NMEA log
            run = plant.trial.split_at_gaps(table["time_s"])
        trial = plant.Trial(table["time_s"], heading, np.radians(table["rudder_deg"]), rate,
                            table.get("speed_m_s"), run, name=path)
    except ValueError as exc:
        raise UserError(f"{path!r}: {exc}") from None
    return trial, {"format": "csv", "columns": list(table)}


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline identify``."""
    import plant

    _check_options(args)
    piped = _outputs(args, {"--ship-file": args.ship_file}, {"TRIAL": args.trial, "--like": args.like},
                     to_stdout=("--ship-file",))
    if args.ship_file not in (None, STDOUT) and Path(args.ship_file).exists() and not args.force:
        raise UserError(f"--ship-file {args.ship_file!r} exists: a ship file describes your ship, so it is "
                        "not replaced unless you pass --force (then atomically: the old file stays whole if "
                        "anything fails)")
    trial, how = _read_trial(args.trial, args.heading_source)
    like = _ship(args.like or "mariner")
    n1 = NORRBIN_N1 if args.n1 is None else args.n1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", plant.PoorlyExcitedTrialWarning)
        result = plant.identify(trial, args.model, rudder_offset=not args.no_offset, n1=n1, like=like)
    del caught  # the same cautions are in result.warnings
    names = [n for n in result.model_names if n != "rudder_offset"]
    data: dict[str, Any] = {"file": args.trial, "model": args.model, "read": how}
    for n in names:
        data[n] = result.value(n)
        data[f"std_{n}"] = result.std(n)
    data["units"] = {n: {"K": "1/s", "n3": "s^2"}.get(n, "s") for n in names}
    if args.model == "norrbin":
        data["n1"] = result.n1
    data["rudder_offset_deg"] = _deg(result.rudder_offset)
    data["std_rudder_offset_deg"] = _deg(result.std("rudder_offset")) if not args.no_offset else 0.0
    data["fit_percent"] = result.fit_percent
    data["residual_rms"] = {"heading_deg": _deg(result.noise_std["heading"]),
                            **({"rate_deg_s": _deg(result.noise_std["rate"])} if "rate" in result.noise_std
                               else {})}
    cond = result.conditions
    data["conditions"] = {"runs": cond["runs"], "samples": cond["samples"], "duration_s": cond["duration"],
                          "sample_step_s": cond["sample_step"], "max_rudder_deg": _deg(cond["max_rudder"]),
                          "heading_range_deg": _deg(cond["heading_range"]),
                          "mean_speed_m_s": cond["mean_speed"],
                          "rate_measured": bool(cond["rate_measured"])}
    data["warnings"] = [*how.get("warnings", ()), *result.warnings]
    lines = [f"Trial {args.trial}" + (f" ({how['report']})" if how["format"] == "nmea" else "") + ":",
             *(f"  warning: {w}" for w in how.get("warnings", ())), result.summary()]
    speed = cond["mean_speed"] if cond["mean_speed"] is not None else (like.speed if args.like else None)
    length = like.length if args.like else None
    if speed is not None and length is not None:
        nd = plant.nondimensional(result.model, length, speed)
        data["nondimensional"] = nd
        lines.append(f"  non-dimensional at L = {length:g} m, U = {speed:.3g} m/s: "
                     + ", ".join(f"{k} = {v:.4g}" for k, v in nd.items()))
    if args.ship_file is not None:
        ship = result.ship(like, name=args.name)
        _write_output("--ship-file", args.ship_file, ship.to_toml(), out, encoding="utf-8")
        data["ship_file"] = args.ship_file
        template = args.like or "mariner"
        speed_from = "the trial" if cond["mean_speed"] is not None else template
        where = "standard output" if piped else args.ship_file
        lines.append(f"ship file: {where} (steering identified; length, gear, roll model and hull "
                     f"from {template}{'' if args.like else ', the default template'}; speed from "
                     f"{speed_from})")
    # with the ship file on stdout the summary goes to stderr, so that a pipe gets the TOML alone
    _emit(args, "\n".join(lines), data, sys.stderr if piped else out)
    return EXIT_OK


NORRBIN_N1 = 1.0
"""Default --n1 of --model norrbin: a directionally stable ship."""


def _check_options(args: argparse.Namespace) -> None:
    """Refuse the options that do not apply to what was asked (none is ignored silently)."""
    if args.ship_file is None:
        for flag, value in (("--like", args.like), ("--name", args.name), ("--force", args.force or None)):
            if value is not None:
                raise UserError(f"{flag} applies to the ship file written: it needs --ship-file")
    if args.n1 is not None and args.model != "norrbin":
        raise UserError(f"--n1 is the Norrbin model's n1: it needs --model norrbin (got --model "
                        f"{args.model})")


DESCRIPTION = ("Fit a Nomoto steering model to a sea trial (CSV or NMEA 0183) by output-error least squares "
               "(plant.identify), with the parameters' standard errors; optionally write a ship file.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline identify trial.csv
  lubberline identify trial.nmea --model second-order --json
  lubberline identify trial.csv --ship-file my_ship.toml --like mariner --name "My ship"

CSV columns (header line required, '#' lines are comments, other columns ignored):
  time_s        time, s (a uniform step in each run; missing samples allowed)
  heading_deg   true heading, deg (wrapped 0-360 or continuous; jumps are unwrapped)
  rudder_deg    rudder angle, deg, positive to starboard
  rate_deg_s    (optional) measured rate of turn, deg/s
  speed_m_s     (optional) speed, m/s
  run           (optional) manoeuvre label, a whole number: several manoeuvres in one file
A CSV without a run column is split into runs at gaps (steps over five times the median), as
an NMEA log is. Degree columns whose values stay within +-pi (heading) or +-pi/2 (rudder) are
refused as radians; a rate that is not the heading's derivative (57x: rad/s; 60x: per minute),
a median step over 60 s (ms?), or a heading that does not change are refused too, and so is a
fit that is not believable (standard errors zero or not finite, a fit below 0 %, a K or T no
ship has): one line, exit 2, no ship file. A CSV of more than 1,000,000 rows is refused while
it is read (a fit's memory is bounded: plant.identification.MAX_FIT_SIZE).
An NMEA 0183 log instead (first line starting with $): HDT for the heading, RSA for the rudder,
ROT for the rate, VTG/RMC for the speed, each sample at the time of the latest RMC or ZDA
(the seconds after a lost one are left out). With HDT from several talkers (a gyro HE and a
satellite compass GP, say) the one with the most sentences is used, or --heading-source's;
heading outliers (jumps beyond 20 deg/s) are dropped with a warning.
The model is simulated with the measured rudder and fitted to heading (and rate); a rudder
offset (weather helm) and each run's initial heading and rate are fitted too. See the theory
page 'Identifying a ship from sea trials; ship files; NMEA' (docs/theory/identification.md).
--ship-file never replaces an existing file without --force, and never the trial or the --like
file; it is written whole or not at all (a temporary file beside it, moved over it when
complete). --ship-file - prints the TOML on standard output (the summary then goes to stderr)."""
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline identify``."""
    import plant

    p.add_argument("trial", metavar="TRIAL", help="trial CSV or NMEA 0183 log, '-' for stdin")
    p.add_argument("--model", choices=plant.identification.MODELS, default="first-order",
                   help="model structure (default first-order)")
    p.add_argument("--no-offset", action="store_true", help="do not fit a rudder offset")
    p.add_argument("--n1", type=_finite, help=f"with --model norrbin: n1, held fixed (1 stable, -1 unstable; "
                                             f"default {NORRBIN_N1:g})")
    p.add_argument("--ship-file", metavar="FILE",
                   help="write a ship file (TOML) with the identified steering ('-' for standard output); "
                        "an existing file is refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="with --ship-file: replace an existing ship file (atomically)")
    p.add_argument("--like", type=_ship_spec, metavar="SHIP",
                   help="with --ship-file: the preset or ship file the rest of the ship comes from "
                        "(default mariner)")
    p.add_argument("--name", metavar="NAME", help="with --ship-file: the ship's name")
    p.add_argument("--heading-source", metavar="TALKER",
                   help="NMEA log: the talker whose HDT is the true heading (e.g. HE gyro, GP or GN "
                        "satellite compass; default the one with the most HDT sentences)")
    _add_common(p)
