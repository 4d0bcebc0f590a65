"""The ``lubberline`` command line: one module per subcommand over a small common part (common.py).

Commands (``lubberline COMMAND --help`` shows each with examples): ``demo`` (the built-in
demonstration), ``tune`` (optimal PD gains, analytic, simulated or for a sea), ``simulate`` (one
course change on the co-simulation), ``deviation`` (the coefficients of a deviation table or an
NMEA log), ``swing`` (Poisson's parameters from a swing), ``study`` (the deviation-impact study),
``identify`` (a Nomoto model from a trial) and ``ship`` (show or export a ship file). Each
subcommand's module is imported only when it runs; the commands call the library and hold no
physics of their own.

Degrees at this edge only: every angle a user types or reads here is in degrees (options ending
in ``-deg``), converted once to radians before the library is called; field strengths in
microtesla (``-uT``). A user's mistake ends the command with one line on stderr and exit status 2
(:func:`main`); ``LUBBERLINE_DEBUG=1`` shows the traceback instead. A warning of the library is
one line ``lubberline: warning: ...`` on stderr. ``--json`` on every command prints one JSON
object on stdout (infinities and NaN as null). Long runs show a progress bar on stderr when
stderr is a terminal (or with ``--progress``).

Output files are checked before the work (autopilot.io.outputs) and written whole or not at all;
SIGTERM, like Ctrl-C, ends the command with the old file whole and no partial file left.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import os
import signal
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

from .common import EXIT_OK, EXIT_USER_ERROR, FORMATTER, Parser, Terminated, UserError, one_line, warn

__all__ = ["COMMANDS", "EXIT_OK", "EXIT_USER_ERROR", "UserError", "build_parser", "main"]

COMMANDS = {
    "demo": "the built-in demonstration (no arguments needed)",
    "tune": "optimal PD gains of a ship",
    "simulate": "one course change on the co-simulation",
    "deviation": "analyse a deviation table (CSV) or an NMEA log",
    "swing": "estimate Poisson's parameters from a swing (CSV)",
    "study": "the deviation-impact study",
    "identify": "identify a ship's Nomoto model from a trial (CSV or NMEA)",
    "ship": "show a ship, or export a preset as a ship file",
}
"""The subcommands and their one-line help; each is the module of its name in this package, imported
only when that subcommand runs (or its --help is asked for)."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``lubberline`` command; with ``command``, that subcommand's options.

    Parameters
    ----------
    command : str, optional
        A name of :data:`COMMANDS` whose options (and examples) the parser gets; the others are
        listed by name and help only.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = Parser(
        prog="lubberline",
        description=(
            "Simulate a ship steered by a PD autopilot that reads a deviating, heeling "
            "three-axis electronic compass. Start with 'lubberline demo'."
        ),
        epilog=("Run 'lubberline COMMAND --help' for a command's options and examples. Angles in degrees. "
                "Documentation (theory, guides, API): docs/ in the source tree, as docs/theory/NAME.md; "
                "built with 'sphinx-build -b html docs docs/_build/html', at "
                "docs/_build/html/theory/NAME.html."),
    )
    parser.add_argument("--version", action="version", version="%(prog)s 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name, help_ in COMMANDS.items():
        if name != command:
            sub.add_parser(name, help=help_)
            continue
        module = importlib.import_module(f".{name}", __name__)
        p = sub.add_parser(name, help=help_, description=module.DESCRIPTION, epilog=module.EPILOG,
                           formatter_class=FORMATTER)
        module.add_arguments(p)
        p.set_defaults(func=module.run)
    return parser


def _command(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv``: its first word that is not an option (None if not a command)."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def _pole_warning() -> type[Warning]:
    from compass import MagneticPoleWarning

    return MagneticPoleWarning


EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (SIGINT): 128 + 2, as a shell reports it."""

EXIT_TERMINATED = 143
"""Exit status after SIGTERM: 128 + 15."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated(f"signal {signum}")


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` while the command runs (so files being written are removed).

    Only in the main thread (the only one Python delivers signals to); the old handler is put back.
    """
    try:
        old = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                  file: Any = None, line: str | None = None) -> None:
    """A warning as one line of its own on stderr, without the source line Python would show."""
    warn(str(message))


def main(argv: Sequence[str] | None = None, stdout: io.TextIOBase | None = None) -> int:
    """Run the command line; return the process exit status (0 done, 2 a user's mistake).

    The one error policy: a mistake of the user's (a UserError of this package, a ValueError from
    the library, which names the argument and what is allowed, or a TuningError: no gains for what
    was asked) is one line on stderr and exit status 2; ``LUBBERLINE_DEBUG=1`` shows its traceback
    instead. Anything else, a TypeError from the library included, is a bug and shows as one.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default ``sys.argv[1:]``).
    stdout : text stream, optional
        Where results go (default sys.stdout); errors always go to sys.stderr.

    Returns
    -------
    int
        The exit status.
    """
    out = sys.stdout if stdout is None else stdout
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = os.environ.get("LUBBERLINE_DEBUG", "") not in ("", "0")
    try:
        parser = build_parser(_command(argv))
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # --help and --version
            return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USER_ERROR
        if args.command is None:  # a command is required: the help, as for any usage error
            parser.print_help(sys.stderr)
            return EXIT_USER_ERROR
        with warnings.catch_warnings(), _sigterm_raises():
            warnings.simplefilter("default")  # each warning once per place, as one line (_show_warning)
            warnings.showwarning = _show_warning
            # The commands print their own one-line warning where the compass is near a magnetic pole.
            warnings.filterwarnings("ignore", category=_pole_warning())
            return args.func(args, out)
    except (UserError, ValueError, _tuning_error()) as exc:
        if debug:
            raise
        sys.stderr.write(f"lubberline: error: {one_line(str(exc))}\n")
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        sys.stderr.write("lubberline: interrupted (the output being written, if any, was not replaced)\n")
        return EXIT_INTERRUPTED
    except Terminated:
        sys.stderr.write("lubberline: terminated (the output being written, if any, was not replaced)\n")
        return EXIT_TERMINATED


def _tuning_error() -> type[Exception]:
    """autopilot.TuningError, once a command has run (it is raised only by a tuning, which imports it)."""
    module = sys.modules.get("autopilot.control.tuning")
    return module.TuningError if module is not None else UserError


if __name__ == "__main__":
    sys.exit(main())
