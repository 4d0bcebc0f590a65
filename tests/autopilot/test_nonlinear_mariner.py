"""The PD on the nonlinear Mariner of MSS mariner.m (benchmarks/nonlinear_mariner_pd.py's closed loop).

Truths: the nonlinear Mariner (tests/plant/mariner_reference.py) steered by the same PD in a scipy ODE,
and the best PD there found by Nelder-Mead. The co-simulation's 60 deg course change of the mariner
preset overshoots within 3 % of the change of what the same PD gives on that ship; the analytically
tuned PD's J there is within 3 % of the best PD's (slow: a minimisation over the ODE per course change).
"""

import importlib.util
import io
import json
import math
import sys
from pathlib import Path

import pytest

import autopilot
from autopilot import cli

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "plant"))
_spec = importlib.util.spec_from_file_location("nonlinear_mariner_pd",
                                               ROOT / "benchmarks" / "nonlinear_mariner_pd.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_the_cosimulations_overshoot_is_the_nonlinear_ships():
    out = io.StringIO()
    argv = ["simulate", "mariner", "--course-change-deg", "60", "--sea", "calm", "--json"]
    assert cli.main(argv, stdout=out) == 0
    run = json.loads(out.getvalue())
    ref = bench.reference_run(run["gain"], run["derivative_time_s"], math.radians(60.0))
    assert abs(run["overshoot"] - ref["overshoot"]) < 0.03, (run["overshoot"], ref["overshoot"])


@pytest.mark.slow
@pytest.mark.parametrize("change_deg", [10.0, 60.0])
def test_the_analytic_pd_is_within_three_per_cent_of_the_best_on_the_nonlinear_ship(change_deg):
    tuned = autopilot.tune("mariner", weight=bench.WEIGHT)
    change = math.radians(change_deg)
    got = bench.reference_run(tuned.gain, tuned.derivative_time, change)["J"]
    _kp, _td, best = bench.best(bench.reference_run, tuned.gain, tuned.derivative_time, change)
    assert best <= got < 1.03 * best
