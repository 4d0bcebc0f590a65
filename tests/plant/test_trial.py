"""The sea-trial record plant.Trial and the sampled zig-zag (plant/trial.py)."""

import math

import numpy as np
import pytest

import plant


def _arrays(n=50):
    t = np.arange(n, dtype=float)
    return t, 0.01 * t, np.full(n, 0.1)


def test_a_valid_trial_keeps_its_arrays_and_reports_its_conditions():
    t, psi, d = _arrays()
    trial = plant.Trial(t, psi, d, rate=np.full(50, 0.01), speed=7.0, name="x")
    c = trial.conditions()
    assert c["runs"] == 1 and c["samples"] == 50 and c["duration"] == 49.0 and c["sample_step"] == 1.0
    assert c["mean_speed"] == 7.0 and c["rate_measured"] == 1
    assert not trial.time.flags.writeable


@pytest.mark.parametrize("field,value,match", [
    ("heading", "nan", r"heading must be finite: sample 7"),
    ("time", "unsorted", r"time must increase within run 0: sample 11"),
    ("heading", "jump", r"heading jumps by \+350\.6 deg between samples 19 and 20.*unwrap"),
    ("rudder", "short", r"rudder must have one value per sample"),
])
def test_bad_records_are_refused_naming_the_array_and_the_sample(field, value, match):
    t, psi, d = _arrays()
    arrays = {"time": t.copy(), "heading": psi.copy(), "rudder": d.copy()}
    if value == "nan":
        arrays[field][7] = np.nan
    elif value == "unsorted":
        arrays["time"][11] = arrays["time"][10]
    elif value == "jump":
        arrays["heading"][20:] += math.radians(350.0)
    elif value == "short":
        arrays["rudder"] = arrays["rudder"][:-1]
    with pytest.raises(ValueError, match=match):
        plant.Trial(arrays["time"], arrays["heading"], arrays["rudder"])


def test_too_short_runs_and_non_contiguous_runs_are_refused():
    t, psi, d = _arrays(12)
    with pytest.raises(ValueError, match="run 0 is too short: 5 sample"):
        plant.Trial(t[:5], psi[:5], d[:5])
    run = np.array([0] * 4 + [1] * 4 + [0] * 4)
    with pytest.raises(ValueError, match="run 0 is not contiguous"):
        plant.Trial(t, psi, d, run=run)
    with pytest.raises(ValueError, match="speed must be > 0"):
        plant.Trial(t, psi, d, speed=np.zeros(12))


def test_concatenate_relabels_runs_and_keeps_every_sample():
    a = plant.Trial(*_arrays(20), run=np.full(20, 7))
    b = plant.Trial(*_arrays(30))
    joined = plant.Trial.concatenate([a, b])
    assert joined.runs == (0, 1) and joined.n == 50
    with pytest.raises(ValueError, match="all have a measured rate"):
        plant.Trial.concatenate([a, plant.Trial(*_arrays(20), rate=np.zeros(20))])


def test_sampled_zigzag_reverses_at_the_first_sample_past_the_change():
    ship = plant.presets.get("mariner-first-order")
    tr = plant.sampled_zigzag(ship, math.radians(10.0), dt=1.0, reversals=3)
    assert np.allclose(np.diff(tr.t), 1.0)
    flips = np.flatnonzero(np.diff(tr.command) != 0) + 1  # the order changes at sample k
    assert flips.size == 3
    for k, sign in zip(flips, (1.0, -1.0, 1.0), strict=True):
        assert sign * tr.psi[k] >= math.radians(10.0) > sign * tr.psi[k - 1]
    # the record ends one sample after the ship turned back from its last overshoot
    assert tr.r[-1] * tr.command[-1] > 0 >= tr.r[-2] * tr.command[-1]
