"""``lubberline deviation``: the Fourier coefficients of a deviation table or an NMEA log.
"""

from __future__ import annotations

import argparse
import io
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .common import (
    EXIT_OK,
    OUTPUT_NOTE,
    UserError,
    _add_common,
    _count,
    _emit,
    _nmea_log,
    _nonnegative,
    _outputs,
    _png,
    _positive,
    _read_csv,
    _read_text,
    _save_figure,
    nmea_text,
)

MAX_AGE_S = 1.0
"""Default --max-age-s (NMEA logs only): the largest age of the HDT paired with a compass sentence, s."""

DEVIATION_COLUMNS = ("heading_deg", "deviation_deg")
"""Columns of the deviation CSV (see ``lubberline deviation --help``)."""


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline deviation``."""
    import compass

    _outputs(args, {"--plot": args.plot}, {"CSV|NMEA": args.csv})
    text = _read_text(args.csv)
    source: dict[str, Any] = {}
    if nmea_text(text):
        log = _nmea_log(args.csv, text)
        max_age = MAX_AGE_S if args.max_age_s is None else args.max_age_s
        z, dev, sources = log.deviation_table(max_age=max_age)
        source = {"nmea": {"report": log.report(), "counts": log.counts, "variation_sources": sources}}
        what = f"NMEA log {args.csv} ({log.report()}); variation from " + ", ".join(
            f"{k} {v}" for k, v in sources.items() if v and k != "unpaired") + (
            f"; {sources['unpaired']} compass sentences without an HDT" if sources["unpaired"] else "")
        measured_deg = np.degrees(dev)
    else:
        if args.max_age_s is not None:
            raise UserError("--max-age-s pairs the sentences of an NMEA log; this is a CSV table")
        table = _read_csv(args.csv, DEVIATION_COLUMNS, text=text)
        z = np.radians(table["heading_deg"])
        dev = np.radians(table["deviation_deg"])
        what = f"Deviation table {args.csv}"
        measured_deg = table["deviation_deg"]
    noise = None if args.noise_deg is None else math.radians(args.noise_deg)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", compass.PoorlyDeterminedDeviationWarning)
        analysis = compass.analyse_deviation(z, dev, harmonics=args.harmonics, noise=noise)
    notes = [" ".join(str(w.message).split()) for w in caught
             if issubclass(w.category, compass.PoorlyDeterminedDeviationWarning)]
    coef = analysis.degrees()
    lines = [f"{what}: {z.size} headings, {analysis.method} fit, "
             f"{analysis.harmonics} harmonic pair(s)",
             *(f"  warning: {note}" for note in notes),
             "  coefficient    deg"]
    source["warnings"] = notes
    meaning = {"A": "constant", "B": "sin z", "C": "cos z", "D": "sin 2z", "E": "cos 2z", "F": "sin 3z",
               "G": "cos 3z", "H": "sin 4z", "I": "cos 4z"}
    for name, v in coef.items():
        lines.append(f"  {name:<4} {meaning.get(name, name):<8} {v:+8.3f}")
    lines.append("  residual standard deviation after keeping the first n coefficients:")
    resid = np.degrees(analysis.residual_std)
    for n, (name, r) in enumerate(zip(analysis.names, resid, strict=True), start=1):
        kept = "A" if n == 1 else f"A..{name}"
        lines.append(f"    n = {n} ({kept}): {r:.3f} deg"
                     + ("  (no degrees of freedom left)" if n == z.size else ""))
    fitted = np.degrees(analysis(z))
    data = {
        "file": args.csv,
        "headings": z.size,
        "method": analysis.method,
        "harmonics": analysis.harmonics,
        "coefficients_deg": coef,
        "residual_std": [{"kept": n, "last": name, "residual_std_deg": float(r)}
                         for n, (name, r) in enumerate(zip(analysis.names, resid, strict=True), start=1)],
        "max_abs_residual_deg": float(np.max(np.abs(fitted - measured_deg))),
        **source,
    }
    if args.plot is not None:
        from ..io import plots

        fig = plots.deviation_figure(analysis, title=f"Deviation curve of {Path(args.csv).name}")
        data["plot"] = _save_figure(fig, args.plot)
        lines.append(f"figure: {data['plot']}")
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


DESCRIPTION = "Fourier coefficients A, B, C, ... of a deviation table and the residual after each."
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline deviation card.csv
  lubberline deviation card.csv --harmonics 4 --plot card.png --json

CSV columns (header line required, '#' lines are comments, other columns ignored):
  heading_deg     compass heading, deg
  deviation_deg   deviation at that heading, deg, east positive (magnetic = compass + deviation)
e.g.
  heading_deg,deviation_deg
  0,1.5
  45,3.2
  ...
An NMEA 0183 log (first line starting with $) instead: each HDG (magnetic sensor heading) or
HDM sentence is paired with the HDT (true heading) of its time mark, else with the HDT
interpolated between the ones before and after it; deviation = (true heading -
variation) - compass heading, the variation from the HDG sentence, else from the latest RMC,
else WMM2025 at the latest RMC position and date. Lines not used are counted and reported.
A table that does not determine its coefficients (a sector of more than 90 deg without a
heading, as many headings as coefficients, residuals above 3 x --noise-deg) warns.
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline deviation``."""
    p.add_argument("csv", metavar="CSV|NMEA", help="the table or an NMEA 0183 log (HDG/HDM and HDT), "
                                                   "'-' for stdin")
    p.add_argument("--max-age-s", type=_nonnegative, metavar="S",
                   help=f"NMEA logs only: largest time between a compass sentence and each HDT its true "
                        f"heading is interpolated between, when its own time mark has none "
                        f"(default {MAX_AGE_S:g} s)")
    p.add_argument("--noise-deg", type=_positive, metavar="DEG",
                   help="the table's stated accuracy (standard deviation), deg: a residual far above it "
                        "warns (default: not stated, no such check)")
    p.add_argument("--harmonics", type=_count(0, 16), default=2,
                   help="harmonic pairs to fit (default 2: A..E; 4: A..I)")
    p.add_argument("--plot", type=_png, metavar="FILE",
                   help="write the deviation curve and its harmonics (PNG; an existing file is replaced)")
    _add_common(p)
