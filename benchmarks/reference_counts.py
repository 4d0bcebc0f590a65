"""How many of numba's atomic reference counts a compiled step makes, by compiled function.

numba counts references to every array it takes out of a NamedTuple or a structref, slices into a
view or passes into an inlined function: NRT_incref and NRT_decref, a ``lock``-prefixed instruction
each (6 to 7 ns on the machine of docs/results/benchmarks.md). For a vector env of many ships they
are nothing a ship; for a single environment's ship they were most of its compiled step. This script
counts them with gdb (``apt-get install gdb``): it runs itself under gdb, the child builds the
environment, compiles and warms a loop of compiled steps and stops itself (SIGTRAP); gdb then sets
breakpoints on NRT_incref and NRT_decref, counts each hit by the compiled function that made it, and
prints the counts per step (``--steps`` steps, no reset among them).

Usage: ``python benchmarks/reference_counts.py [--ships 1] [--steps 100]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys

try:  # run by gdb (``gdb -x this-file``): the counting side
    import gdb  # type: ignore[import-not-found]
except ImportError:
    gdb = None


def _count_in_gdb() -> None:
    """gdb's side: run the child to its SIGTRAP, then count the reference counts until it exits."""
    import collections
    import re

    counts: collections.Counter = collections.Counter()
    name_of = re.compile(r"(?:kernel|streams)(?:::|\d+)(_?[a-z_]+)")  # numba's mangled or demangled names

    class Counter(gdb.Breakpoint):
        def stop(self) -> bool:
            caller = gdb.newest_frame().older()
            name = (caller.name() if caller is not None else None) or "?"
            found = name_of.search(name)
            counts[found.group(1) if found else name[:60]] += 1
            return False

    gdb.execute("run")  # to the child's SIGTRAP, after its compilation and warm-up
    steps = int(os.environ["LUBBERLINE_COUNT_STEPS"])
    Counter("NRT_incref")
    Counter("NRT_decref")
    gdb.execute("continue")
    print(f"reference counts (NRT_incref + NRT_decref) a step, by the compiled function that made them "
          f"({steps} steps):")
    for name, count in counts.most_common():
        if count >= steps:  # (the loop's own, once, left out)
            print(f"  {name:24s} {count / steps:6.1f}")
    print(f"  {'in all':24s} {sum(c for c in counts.values() if c >= steps) / steps:6.1f}")


def _child(ships: int, count: int) -> None:
    """The stepped side: compile and warm a loop of steps, stop for gdb, then run ``count`` steps."""
    # (benchmarks/ is this script's directory, so on the path: compiled_step's environment and loop,
    # on one thread)
    from compiled_step import stepping, steps

    work, action, obs, info = stepping(ships)
    steps(2, work, action, obs, info)
    os.kill(os.getpid(), signal.SIGTRAP)  # gdb sets its breakpoints here
    steps(count, work, action, obs, info)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ships", type=int, default=1)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.ships < 1:
        parser.error(f"--ships must be >= 1, got {args.ships}")
    if args.steps < 1:
        parser.error(f"--steps must be >= 1, got {args.steps}")
    if args.child:
        _child(args.ships, args.steps)
        return
    debugger = shutil.which("gdb")
    if debugger is None:
        sys.exit("reference_counts.py needs gdb on the PATH (apt-get install gdb)")
    me = os.path.abspath(__file__)
    environment = dict(os.environ, LUBBERLINE_COUNT_STEPS=str(args.steps))
    done = subprocess.run([debugger, "-batch", "-x", me, "--args", sys.executable, me, "--child",
                           "--ships", str(args.ships), "--steps", str(args.steps)],
                          env=environment, capture_output=True, text=True, check=False)
    report = [line for line in done.stdout.splitlines() if line.startswith(("reference counts", "  "))]
    if not report:
        sys.exit(f"gdb gave no counts (exit {done.returncode}):\n{done.stdout[-2000:]}\n"
                 f"{done.stderr[-2000:]}")
    print("\n".join(report))


if gdb is not None:
    _count_in_gdb()
elif __name__ == "__main__":
    main()
