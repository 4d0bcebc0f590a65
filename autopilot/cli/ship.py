"""``lubberline ship``: show a ship, or export it as a ship file.
"""

from __future__ import annotations

import argparse
import dataclasses
import io

from .common import (
    EXIT_OK,
    OUTPUT_NOTE,
    STDOUT,
    UserError,
    _add_common,
    _emit,
    _outputs,
    _ship,
    _ship_spec,
    _write_output,
)


def run(args: argparse.Namespace, out: io.TextIOBase) -> int:
    """``lubberline ship show|export``."""
    import plant
    from plant import shipfile

    if args.action == "export":
        if args.json:
            raise UserError("ship export prints the ship file (TOML), not JSON; --json applies to ship show")
        _outputs(args, {"--output": args.output}, {"SHIP": args.ship}, to_stdout=("--output",))
    elif args.output is not None:
        raise UserError("--output applies to ship export (ship show prints a summary on standard output)")
    ship = _ship(args.ship)
    if args.action == "export":
        if args.ship in plant.presets.names() and not ship.notes:
            ship = dataclasses.replace(ship, notes=f"The lubberline preset {args.ship!r}: its sources, "
                                                   "and which "
                                                   "numbers are estimates, are in the module plant.presets.")
        _write_output("--output", STDOUT if args.output is None else args.output, ship.to_toml(), out,
                      encoding="utf-8")
        return EXIT_OK
    doc = shipfile.ship_document(ship)
    st = ship.steering
    lines = [f"{ship.name or args.ship}: L = {ship.length:g} m, U = {ship.speed:g} m/s (L/U = "
             f"{ship.length_over_speed:.1f} s)",
             f"  steering ({doc['steering']['model']}): "
             + ", ".join(f"{k} = {v:g}" for k, v in doc["steering"].items() if k != "model"),
             "  gear: " + ", ".join(f"{k} = {v:g}" for k, v in doc["gear"].items()),
             "  motions: " + ", ".join(f"{k} = {v:.4g}" for k, v in doc["motions"].items()),
             "  non-dimensional: " + ", ".join(f"{k} = {v:.4g}" for k, v in
                                               plant.nondimensional(st, ship.length, ship.speed).items()),
             f"  directionally stable: {st.directionally_stable}"]
    if ship.notes:
        lines.append(f"  notes: {ship.notes}")
    data = {"source": args.ship, **doc, "directionally_stable": st.directionally_stable,
            "nondimensional": plant.nondimensional(st, ship.length, ship.speed)}
    _emit(args, "\n".join(lines), data, out)
    return EXIT_OK


DESCRIPTION = ("Show a ship (a preset or a ship file), or export it as a ship file (TOML) on standard output "
               "or to --output FILE.")
"""The subcommand's description in its --help."""

EPILOG = """examples:
  lubberline ship show mariner
  lubberline ship export mariner > my_ship.toml     # or --output my_ship.toml; edit it, then:
  lubberline ship show my_ship.toml
  lubberline tune my_ship.toml

A ship file holds one plant.Ship: name, length_m, speed_m_s, notes, and the tables
[steering] (model and its parameters), [gear] and [motions]; units in the key names, angles
in degrees. Unknown keys are refused. --json applies to show (export prints TOML).
""" + OUTPUT_NOTE
"""The subcommand's examples in its --help."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``lubberline ship``."""
    p.add_argument("action", choices=("show", "export"), help="show: a summary; export: the TOML on stdout")
    p.add_argument("ship", type=_ship_spec, metavar="SHIP", help="preset name (any case) or ship file")
    p.add_argument("--output", "-o", metavar="FILE",
                   help="export: write the ship file here (default '-': standard output; an existing file is "
                        "replaced atomically)")
    _add_common(p)
