"""Trials that cannot give a model (issue: a fit is believed only when it is believable): wrong
units, no excitation, a time far off, huge run labels, gaps, a record too large, and fits that
are not results (plant/trial.py, plant/identification.py)."""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import numpy as np
import pytest

import plant
from plant import identification

_PRESET = plant.presets.get("frigate-6")
# the linear first-order model a linear fit can recover exactly (the preset turns on its characteristic)
SHIP = dataclasses.replace(_PRESET, steering=_PRESET.steering.linear_part())


@functools.lru_cache(maxsize=1)
def _record():
    tr = plant.sampled_zigzag(SHIP, math.radians(10.0), dt=1.0, reversals=4)
    rng = np.random.default_rng(1)
    psi = tr.psi + math.radians(0.05) * rng.standard_normal(tr.t.size)
    rate = tr.r + math.radians(0.01) * rng.standard_normal(tr.t.size)
    return tr.t, psi, tr.rudder, rate


def _identify(trial):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", plant.PoorlyExcitedTrialWarning)
        return plant.identify(trial)


def test_the_clean_record_fits():
    t, psi, rudder, rate = _record()
    res = _identify(plant.Trial(t, psi, rudder, rate))
    assert res.value("K") == pytest.approx(SHIP.steering.K, rel=2e-3)
    assert res.value("T") == pytest.approx(SHIP.steering.T, rel=2e-3)


@pytest.mark.parametrize("change,match", [
    (lambda t, p, d, r: (t, p, np.degrees(d), r),
     r"rudder reaches .* deg\): a rudder angle lies within \+-90"),
    (lambda t, p, d, r: (1000.0 * t, p, d, r / 1000.0), r"median step of 1000 s.*time in ms\?"),
    (lambda t, p, d, r: (t, p, d, np.degrees(r)), r"rate is 5[67]\.\d times the heading's derivative"),
    (lambda t, p, d, r: (t, p, d, 60.0 * r), r"rate is (59|60)\.\d times the heading's derivative"),
    (lambda t, p, d, r: (t, p, d, np.radians(r)), r"rate is 0\.017\d times the heading's derivative"),
    (lambda t, p, d, r: (t, p, d, -r), r"rate is -0\.99\d times the heading's derivative"),
    (lambda t, p, d, r: (t, np.full(t.size, 0.7), d, np.zeros(t.size)), "heading hardly changes"),
    (lambda t, p, d, r: (t, 0.7 + 1e-4 * np.random.default_rng(0).standard_normal(t.size), d, None),
     "heading hardly changes"),
])
def test_implausible_units_and_no_excitation_are_refused_before_fitting(change, match):
    trial = plant.Trial(*change(*_record()))
    with pytest.raises(ValueError, match=match):
        plant.identify(trial)


def test_a_reversed_rudder_sign_is_not_a_result():
    t, psi, rudder, _ = _record()
    with pytest.raises(ValueError, match=r"not believable: K and T must have the same sign"):
        plant.identify(plant.Trial(t, psi, -rudder))


def test_a_heading_unrelated_to_the_rudder_is_not_a_result():
    t, _, rudder, _ = _record()
    walk = 0.01 * np.cumsum(np.random.default_rng(2).standard_normal(t.size))
    with pytest.raises(ValueError, match="not believable"):
        _identify(plant.Trial(t, walk, rudder))


def test_a_fit_that_does_not_determine_a_parameter_is_refused(monkeypatch):
    """A Jacobian that lost a parameter gives a zero standard error: an error, not a result."""
    t, psi, rudder, rate = _record()
    real = identification._check_believable

    def zero_k(structure, names, theta, cov, s2, fit, steering):
        cov = cov.copy()
        cov[0, :] = cov[:, 0] = 0.0
        return real(structure, names, theta, cov, s2, fit, steering)

    monkeypatch.setattr(identification, "_check_believable", zero_k)
    with pytest.raises(ValueError, match=r"K = .* has a standard error of 0"):
        _identify(plant.Trial(t, psi, rudder, rate))


def test_a_negative_fit_percentage_is_refused():
    with pytest.raises(ValueError, match=r"fits the heading at -5 %"):
        identification._check_believable("first-order", ("K", "T"), np.array([0.08, 20.0]), np.eye(2), 1.0,
                                         {"heading": -5.0}, SHIP.steering)
    with pytest.raises(ValueError, match=r"fits the rate at nan %"):
        identification._check_believable("first-order", ("K", "T"), np.array([0.08, 20.0]), np.eye(2), 1.0,
                                         {"rate": math.nan}, SHIP.steering)


def test_a_sample_at_one_billion_seconds_is_refused_without_a_grid_of_a_billion_steps():
    t, psi, rudder, rate = _record()
    far = t.copy()
    far[-1] = 1e9
    with pytest.raises(ValueError, match=r"run 0 spans 1e\+09 s.*for only 237 samples"):
        plant.identify(plant.Trial(far, psi, rudder, rate))
    # split at the gap, the far sample is a run of its own, too short to fit
    with pytest.raises(ValueError, match=r"run 1 is too short: 1 sample\(s\) \(t = 1e\+09 s"):
        plant.Trial(far, psi, rudder, rate, run=plant.trial.split_at_gaps(far))


def test_run_labels_beyond_two_to_the_53_are_refused_not_merged():
    t, psi, rudder, rate = _record()
    labels = np.where(t < 100, 1e20, 1e20 + 1e5)  # two runs, distinct as floats, equal as int64 overflow
    with pytest.raises(ValueError, match=r"run labels must lie within \+-2\*\*53.*1e\+20 at sample 0"):
        plant.Trial(t, psi, rudder, rate, run=labels)


def test_gaps_split_runs():
    t = np.concatenate([np.arange(20.0), 100.0 + np.arange(20.0), 1000.0 + np.arange(0.0, 40.0, 2.0)])
    labels = plant.trial.split_at_gaps(t)
    np.testing.assert_array_equal(labels, np.repeat([0, 1, 2], 20))
    np.testing.assert_array_equal(plant.trial.split_at_gaps(t, gap=1000.0), np.zeros(60))
    assert plant.trial.split_at_gaps([5.0]).tolist() == [0]
    with pytest.raises(ValueError, match="gap must be > 0"):
        plant.trial.split_at_gaps(t, gap=0.0)


def test_a_record_too_large_for_bounded_memory_is_refused(monkeypatch):
    t, psi, rudder, rate = _record()
    monkeypatch.setattr(identification, "MAX_FIT_SIZE", 1000)
    with pytest.raises(ValueError, match=r"too large to fit in bounded memory: 237 samples.*474 residuals "
                                         r"x 5"):
        plant.identify(plant.Trial(t, psi, rudder, rate))
