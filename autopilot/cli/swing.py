"""``lubberline swing``: Poisson's parameters and their uncertainty from a swing.
"""

from __future__ import annotations

import argparse
import io
import re
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .common import (
    _MICRO,
    EXIT_OK,
    UserError,
    _add_common,
    _add_field,
    _deg,
    _emit,
    _field,
    _positive,
    _read_csv,
)

SWING_COLUMNS = ("heading_deg", "roll_deg", "pitch_deg", "bx_uT", "by_uT", "bz_uT")
"""Columns of the swing CSV (see ``lubberline swing --help``)."""


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline swing``."""
    from compass import swing

    table = _read_csv(args.csv, SWING_COLUMNS)
    field = _field(args)
    psi, roll, pitch = (np.radians(table[c]) for c in ("heading_deg", "roll_deg", "pitch_deg"))
    earth = field.body(psi, roll, pitch)
    measured = np.column_stack([table[c] for c in ("bx_uT", "by_uT", "bz_uT")]) * _MICRO
    _check_swing_units(measured, field)
    swing.check_heading_degrees(table["heading_deg"])
    notes: list[str] = []
    cautions = (swing.PoorlyConditionedSwingWarning, swing.PoorlyFittedSwingWarning)
    noise = None if args.noise_uT is None else args.noise_uT * _MICRO
    with warnings.catch_warnings(record=True) as caught:
        for category in cautions:
            warnings.simplefilter("always", category)
        try:
            fit = swing.least_squares(earth, measured, lumped=args.lumped, noise=noise)
        except swing.UnidentifiableSwingError as exc:
            raise UserError(str(exc).replace("pass lumped=True", "pass --lumped")) from None
        except ValueError as exc:
            if "singular" not in str(exc):
                raise
            raise UserError(f"the swing's fit is singular (I + S, the soft iron, has no inverse: {exc}); "
                            "the readings bx_uT, by_uT, bz_uT do not follow the earth's field as the ship "
                            "turns") from None
    smallest = float(np.linalg.svd(np.eye(3) + fit.magnetism.soft, compute_uv=False).min())
    if smallest < swing.MIN_SOFT_IRON_SINGULAR_VALUE:
        raise UserError(f"the swing's fit is singular: I + S (the soft iron) has a singular value of "
                        f"{smallest:.3g} (a ship's is of order 1; below "
                        f"{swing.MIN_SOFT_IRON_SINGULAR_VALUE:g} the "
                        "compass would not see the earth's field); the readings bx_uT, by_uT, bz_uT do not "
                        "follow the earth's field as the ship turns")
    for w in caught:
        if issubclass(w.category, cautions):
            notes.append(_in_microtesla(str(w.message)).replace("lumped=True", "--lumped")
                         .replace("the stated noise", "--noise-uT"))
    names = swing.PARAMETER_NAMES
    values, errors = fit.parameters, fit.standard_errors
    units = [1.0] * 9 + [_MICRO] * 3
    lines = [f"Swing {args.csv}: {earth.shape[0]} readings; earth's field "
             f"H = {field.horizontal / _MICRO:.3f} uT, "
             f"Z = {field.vertical / _MICRO:.3f} uT, dip {_deg(field.inclination):.2f} deg, "
             f"declination {_deg(field.declination):+.2f} deg",
             "  Poisson's parameters (a..k dimensionless; P, Q, R in uT), estimate +- standard error:"]
    for i, name in enumerate(names):
        unit = " uT" if units[i] != 1.0 else ""
        lines.append(f"    {name} = {values[i] / units[i]:+.6f} +- {errors[i] / units[i]:.6f}{unit}")
    if fit.lumped:
        lines.append(f"  lumped (a level swing): {'; '.join(fit.lumped)}")
    resid = fit.residual_std / _MICRO
    lines.append(f"  residual std (x, y, z): {resid[0]:.4f}, {resid[1]:.4f}, {resid[2]:.4f} uT   "
                 f"condition number {fit.condition_number:.3g}   degrees of freedom {fit.dof}")
    coef, coef_se = swing.coefficients_with_errors(fit, field)
    lines.append("  deviation coefficients at this field (A..E in deg, J and lambda ratios), "
                 "+- standard error:")
    lines.append("    " + "   ".join(f"{k} = {coef[k]:+.3f} +- {coef_se[k]:.3f}" for k in "ABCDE"))
    lines.append(f"    lambda = {coef['lambda']:.4f} +- {coef_se['lambda']:.4f}   "
                 f"J = {coef['J']:+.4f} +- {coef_se['J']:.4f}")
    for note in notes:
        lines.append(f"  warning: {note}")
    data = {
        "file": args.csv,
        "readings": earth.shape[0],
        "field": {"horizontal_uT": field.horizontal / _MICRO, "vertical_uT": field.vertical / _MICRO,
                  "declination_deg": _deg(field.declination), "dip_deg": _deg(field.inclination)},
        "parameters": {n: values[i] / units[i] for i, n in enumerate(names)},
        "standard_errors": {n: errors[i] / units[i] for i, n in enumerate(names)},
        "units": {n: ("uT" if units[i] != 1.0 else "1") for i, n in enumerate(names)},
        "residual_std_uT": resid,
        "condition_number": fit.condition_number,
        "dof": fit.dof,
        "lumped": list(fit.lumped),
        "coefficients": coef,
        "coefficient_standard_errors": coef_se,
        "warnings": notes,
    }
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


def _in_microtesla(message: str) -> str:
    """A library message with its field strengths in tesla (``1.23e-06 T``) written in microtesla."""
    return re.sub(r"(-?\d+(?:\.\d*)?(?:e[-+]?\d+)?) T\b", lambda m: f"{float(m.group(1)) / _MICRO:.3g} uT",
                  message)


def _check_swing_units(measured: NDArray[np.float64], field: Any) -> None:
    """Refuse a swing log whose magnitudes do not fit the field at its place and date."""
    from compass.swing import MAGNITUDE_RATIO_LIMIT

    total = field.total
    ratio = np.linalg.norm(measured, axis=1) / total
    bad = np.flatnonzero(~((ratio >= 1.0 / MAGNITUDE_RATIO_LIMIT) & (ratio <= MAGNITUDE_RATIO_LIMIT)))
    if bad.size:
        i = int(bad[0])
        raise UserError(
            f"reading {i + 1} (bx_uT, by_uT, bz_uT) has magnitude {ratio[i] * total / _MICRO:.4g} uT against "
            f"the earth's field of {total / _MICRO:.4g} uT at this place and date ({bad.size} readings off "
            f"by more than {MAGNITUDE_RATIO_LIMIT:g} times): the columns must be in microtesla")


DESCRIPTION = ("Poisson's parameters of the ship's magnetism and their standard errors from "
               "magnetometer readings with known heading and attitude.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline swing swing.csv --latitude 50.9 --longitude -1.4 --date 2026-06-01
  lubberline swing swing.csv --horizontal-uT 19.5 --vertical-uT 44.8 --json

CSV columns (header line required, '#' lines are comments, other columns ignored):
  heading_deg     true heading of the reference (gyro or satellite compass), deg
                  (with --horizontal-uT and no --declination-deg: the magnetic heading)
  roll_deg        roll, deg, starboard side down positive
  pitch_deg       pitch, deg, bow up positive
  bx_uT, by_uT, bz_uT
                  measured field in ship axes (x forward, y starboard, z down), uT
Poisson's model b' = (I + S) b + p is fitted by least squares (compass.least_squares); the
readings must not all be level at one place (then only c Z + P, f Z + Q, k Z + R are
determined: pass --lumped to fit that lumped model). A fit whose residuals are far above the
noise (5 x --noise-uT, or 1 % of the earth's field) warns: the readings do not follow Poisson's
model in that field (a wrong place or date, heading reference or axes)."""
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline swing``."""
    p.add_argument("csv", metavar="CSV", help="the readings, '-' for stdin")
    p.add_argument("--lumped", action="store_true",
                   help="accept a level swing at one place and fit the lumped model")
    p.add_argument("--noise-uT", dest="noise_uT", type=_positive, metavar="UT",
                   help="the magnetometer's noise (standard deviation per axis), uT: residuals above 5 times "
                        "it warn (default: not stated; residuals above 1 %% of the earth's field warn)")
    _add_field(p, default_note="Required.")
    _add_common(p)
