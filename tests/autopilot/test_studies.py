"""Tests of the deviation-impact study, its table and the executor sweeps (autopilot/simulation/studies.py).

Truths: the autopilot holds the compass heading, so the steady true course error equals the
deviation at the heading steered (and that deviation is the exact one of docs/theory/deviation.md);
a compass identical to the perfect one costs exactly nothing more; a noise-free swing recovers
the magnetism exactly, so the calibrated compass has no deviation; the results do not depend
on the executor or on the batching.
"""

from __future__ import annotations

import csv
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import autopilot
import compass
import envs
import plant
from autopilot.simulation import studies
from autopilot.simulation.rollout import RolloutGroup
from autopilot.simulation.studies import StudyTable, deviation_impact, imo_dynamic_ok, simulated_swing, sweep

MARINER = plant.presets.get("mariner")

# A quick ship (closed loop settles in ~40 s) with the SOLAS gear and the Mariner's roll.
QUICK = plant.Ship(plant.NomotoFirstOrder(K=0.2, T=20.0), plant.SteeringGear(), MARINER.motions,
                   MARINER.length, MARINER.speed, "quick")
QUICK_PD = autopilot.tune(QUICK)

NOISE_FREE = dict(magnetometer=compass.Magnetometer(), inclinometer=compass.Inclinometer(),
                  gyro=envs.RateGyro.perfect())
COURSES = np.radians([0.0, 70.0, 150.0, 220.0, 300.0])
# The environments' default card without its heeling error: with J = 1 the quick ship's fast loop
# closes a second loop, rudder -> heel -> heeling error -> rudder, and never settles.
CARD = dict(envs.DEFAULT_DEVIATION_CARD, J=0.0)


@pytest.fixture(scope="module")
def calm_table() -> StudyTable:
    return deviation_impact(QUICK, QUICK_PD, courses=COURSES,
                            modes=("gimballed", "strapdown", "tilt-compensated", "calibrated"),
                            sea_state=plant.SeaState.calm(), deviation_card=CARD, episodes=1, duration=200.0,
                            settle_time=120.0, env_kwargs=NOISE_FREE)


def test_steady_course_error_equals_the_deviation(calm_table: StudyTable) -> None:
    t = calm_table
    assert len(t) == 4 * COURSES.size
    assert list(t["mode"][:COURSES.size]) == ["gimballed"] * COURSES.size
    for mode in ("gimballed", "tilt-compensated", "calibrated"):
        m = t.where(mode=mode)
        # The simulation's resolution: the loop settles to 1e-5 deg within the window.
        np.testing.assert_allclose(m["steady_error"], m["deviation"], rtol=0, atol=math.radians(1e-5))
        # The compass's own error is minus the deviation, and steady (calm sea, noise-free sensors).
        np.testing.assert_allclose(m["static_heading_error"], -m["deviation"], rtol=0,
                                   atol=math.radians(1e-5))
        assert np.all(m["heeling_amplitude"] < math.radians(1e-6))
    # Without tilt compensation the compass errs by the tilt of the vertical field (tan I = 2.2 deg
    # per deg of heel): the rudder's heel feeds back and the strapdown loop keeps oscillating, lightly
    # damped at the small roll of a calm sea (the linear roll damping, 0.05, alone acts there), so its
    # mean error strays from the deviation by a few tenths of a degree.
    strap = t.where(mode="strapdown")
    assert np.all(strap["heeling_amplitude"] > math.radians(0.01))
    np.testing.assert_allclose(strap["steady_error"], strap["deviation"], rtol=0, atol=math.radians(0.4))
    gimballed = t.where(mode="gimballed")
    assert np.all(np.abs(gimballed["deviation"]) > math.radians(0.5))  # the default card's deviation is real
    # Calm sea, no course change: a perfect compass steers for free (but for its heading's last bit,
    # atan2 of the field's components within 1 ulp), so all of J is the deviation's.
    assert np.all(t["cost_perfect"] < 1e-30)
    np.testing.assert_allclose(t["cost_increase"], t["cost"], rtol=0, atol=1e-30)
    # ... and J is then the steady error squared times the time it lasts, plus the turn onto it.
    assert np.all(t["cost"] >= t["steady_error"] ** 2 * (200.0 - 120.0))



def test_mode_summary_is_the_table_of_the_mode(calm_table: StudyTable) -> None:
    for mode in ("gimballed", "strapdown"):
        m, got = calm_table.where(mode=mode), calm_table.mode_summary(mode)
        assert got["courses"] == COURSES.size and got["imo_pass"] == int(np.sum(m["imo"]))
        assert got["max_abs_steady_error"] == np.max(np.abs(m["steady_error"]))
        gap = np.abs(m["steady_error"] - m["deviation"])
        assert got["max_abs_steady_error_minus_deviation"] == np.max(gap)
        assert got["mean_cost_increase"] == pytest.approx(np.mean(m["cost_increase"]), rel=1e-15)
        assert got["rudder_from_compass"] == pytest.approx(np.sqrt(np.mean(m["rudder_from_compass"] ** 2)))
        heel = np.sqrt(np.mean(m["heeling_amplitude"] ** 2 / 2.0))  # RMS of the heeling error's sinusoid
        noise = np.sqrt(np.mean(m["heading_noise"] ** 2))
        ratio = got["heeling_to_rudder"]
        assert (ratio is None) if heel <= noise else ratio == pytest.approx(got["rudder_from_compass"] / heel)
    with pytest.raises(ValueError, match="mode must be one of the table's modes"):
        calm_table.mode_summary("bogus")

def test_deviation_column_is_the_exact_deviation_of_theory(calm_table: StudyTable) -> None:
    cfg = envs.CourseKeepingConfig.from_keywords(deviation_card=CARD)
    co = cfg.magnetism.coefficients(cfg.field)
    np.testing.assert_allclose(co.exact, np.radians([CARD[k] for k in "ABCDE"]), atol=1e-15)
    # Steady state: the compass shows the ordered course (less the declination the env adds).
    z = COURSES - cfg.field.declination
    expected = compass.exact_deviation(co, z, reference="compass")
    for mode in ("gimballed", "tilt-compensated", "strapdown"):  # upright, all three read alike
        np.testing.assert_allclose(calm_table.where(mode=mode)["deviation"], expected, rtol=0, atol=1e-12)


def test_a_noise_free_swing_calibrates_the_deviation_away(calm_table: StudyTable) -> None:
    cal = calm_table.where(mode="calibrated")
    np.testing.assert_allclose(cal["deviation"], 0.0, atol=1e-12)
    np.testing.assert_allclose(cal["steady_error"], 0.0, atol=1e-12)
    assert all(cal["imo"])
    assert not any(calm_table.where(mode="gimballed")["imo_static"])  # 1.2 to 4.6 deg of deviation
    assert calm_table.metadata["swing"] is not None


def test_simulated_swing_recovers_the_magnetism() -> None:
    cfg = envs.CourseKeepingConfig.from_keywords()
    fit = simulated_swing(cfg.field, cfg.magnetism, compass.Magnetometer(), None, np.random.default_rng(0))
    np.testing.assert_allclose(fit.magnetism.soft, cfg.magnetism.soft, atol=1e-10)
    np.testing.assert_allclose(fit.magnetism.hard, cfg.magnetism.hard, atol=1e-16)
    noisy = simulated_swing(cfg.field, cfg.magnetism, cfg.magnetometer, cfg.inclinometer,
                            np.random.default_rng(0))
    err = noisy.parameters - fit.parameters
    assert np.all(np.abs(err) < 5 * noisy.standard_errors + 1e-18)  # within the fit's own uncertainty


def test_a_compass_like_the_perfect_one_costs_nothing_more_in_waves() -> None:
    t = deviation_impact(QUICK, QUICK_PD.controller, courses=[0.3, 2.0], modes=["tilt-compensated"],
                         magnetism=compass.ShipMagnetism.none(), episodes=2, seed=5, duration=60.0,
                         env_kwargs=dict(magnetometer=compass.Magnetometer.perfect(),
                                         inclinometer=compass.Inclinometer()))
    np.testing.assert_array_equal(t["cost_increase"], 0.0)  # same seeds, same waves, same compass
    assert np.all(t["cost_perfect"] > 0.0)  # the waves cost something
    np.testing.assert_allclose(t["heeling_amplitude"], 0.0, atol=1e-15)


def test_heeling_error_in_a_rolling_sea() -> None:
    sea = plant.SeaState(3.0, 9.0, math.radians(90.0))
    t = deviation_impact(QUICK, QUICK_PD, courses=[0.0], modes=["gimballed", "calibrated"], sea_state=sea,
                         episodes=1, duration=120.0, env_kwargs=NOISE_FREE)
    gim, cal = t[0], t[1]
    assert gim["heeling_amplitude"] > math.radians(0.5)  # the card's J = 1 on a north heading
    assert 5.0 < gim["heeling_period"] < 30.0  # at the roll period (15 s), not the 30 s IMO allows
    assert not gim["imo_dynamic"]
    assert gim["dynamic_heading_error"] == gim["heeling_amplitude"]  # the roll-induced part, judged by IMO
    assert gim["heading_noise"] < 1e-12  # noise-free sensors
    assert cal["heeling_amplitude"] < 1e-3 * gim["heeling_amplitude"]  # the swing removed R too
    assert gim["cost_increase"] > 0.0


def test_sweep_is_the_same_on_a_process_pool_and_in_process() -> None:
    groups = [RolloutGroup({"ship": QUICK, "episode_duration": 30.0, "heading_mode": m,
                            "scenario": envs.Scenario.fixed(c, 0.2)}, [1.0, 3.0], [5.0, 8.0])
              for m, c in (("gimballed", 0.0), ("strapdown", 1.0), ("tilt-compensated", 2.0))]
    seeds = (0, 7)
    here = sweep(groups, seeds, batch_size=4)
    with ProcessPoolExecutor(max_workers=2) as pool:
        there = sweep(groups, seeds, batch_size=4, executor=pool)
    for a, b in zip(here, there, strict=True):
        assert a.cost.shape == (2, 2)
        for name in a.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # Another batching (chunks of one candidate; all in one batch) gives the same numbers.
    for size in (2, 10_000):
        other = sweep(groups, seeds, batch_size=size)
        for a, b in zip(here, other, strict=True):
            np.testing.assert_allclose(b.cost, a.cost, rtol=1e-12)
            np.testing.assert_allclose(b.rudder_rate_rms, a.rudder_rate_rms, rtol=1e-12)


def test_study_on_a_process_pool_equals_in_process() -> None:
    kw = dict(courses=[0.5, 4.0], modes=["gimballed", "calibrated"], episodes=1, duration=30.0, batch_size=2)
    here = deviation_impact(QUICK, QUICK_PD, **kw)
    with ProcessPoolExecutor(max_workers=2) as pool:
        there = deviation_impact(QUICK, QUICK_PD, executor=pool, **kw)
    assert here.rows == there.rows


def test_progress_of_a_study() -> None:
    calls = []
    deviation_impact(QUICK, QUICK_PD, courses=[0.0, 1.0], modes=["gimballed"], episodes=1, duration=20.0,
                     progress=lambda done, total: calls.append((done, total)))
    total = 4 * studies.TICKS_PER_BATCH  # 2 courses x (mode + perfect compass), one per batch
    assert calls == [(i, total) for i in range(1, total + 1)]


def test_table_csv_rows_and_text(calm_table: StudyTable, tmp_path) -> None:
    path = tmp_path / "study.csv"
    calm_table.to_csv(path)
    with open(path, newline="") as fh:
        read = list(csv.DictReader(fh))
    assert len(read) == len(calm_table)
    # every column carries its unit: the suffix of UNIT_SUFFIXES, none only where the unit is 1 or none
    header = list(read[0])
    assert header[:4] == ["mode", "course_deg", "deviation_deg", "steady_error_deg"]
    for name in ("rudder_rate_rms_deg_s", "cost_rad2_s", "cost_low_rad2_s", "heeling_period_s"):
        assert name in header
    bare = {c for c in calm_table.columns if calm_table.units[c] in ("", "1")}
    assert {h for h in header if not h.endswith(("_deg", "_deg_s", "_s"))} == bare
    for row, back, edge in zip(calm_table, read, calm_table.to_edge_rows(), strict=True):
        assert back["mode"] == row["mode"] == edge["mode"]
        assert float(back["course_deg"]) == math.degrees(row["course"]) == edge["course_deg"]
        assert float(back["steady_error_deg"]) == math.degrees(row["steady_error"])
        assert float(back["rudder_rate_rms_deg_s"]) == math.degrees(row["rudder_rate_rms"])
        assert float(back["cost_rad2_s"]) == row["cost"] == edge["cost_rad2_s"]
        assert float(back["heeling_period_s"]) == row["heeling_period"] or math.isnan(row["heeling_period"])
        assert back["imo"] == str(row["imo"])
    text = str(calm_table)
    assert text.splitlines()[0].startswith("Deviation impact: quick")
    assert "deviation_deg" in text and "calibrated" in text
    rows = calm_table.to_rows()
    assert rows[0] == calm_table[0] and set(rows[0]) == set(calm_table.columns)
    assert calm_table.units["steady_error"] == "rad" and calm_table.units["cost"] == "rad^2 s"
    with pytest.raises(KeyError, match="no column 'colour'"):
        calm_table["colour"]
    with pytest.raises(KeyError, match="no column 'colour'"):
        calm_table.where(colour="red")


def test_to_pandas_gives_one_row_per_result_with_si_units_in_the_names(calm_table: StudyTable) -> None:
    pd = pytest.importorskip("pandas")
    frame = calm_table.to_pandas()
    assert isinstance(frame, pd.DataFrame) and len(frame) == len(calm_table)
    names = [studies.column_name(c, calm_table.units[c]) for c in calm_table.columns]
    assert list(frame.columns) == names
    for name in ("course_rad", "rudder_rate_rms_rad_s", "cost_rad2_s", "heeling_period_s", "mode", "imo"):
        assert name in names
    # the same suffix as the evaluations' frames for the same quantity
    assert "cost_rad2_s" in envs.evaluation.PANDAS_COLUMNS
    for i, row in enumerate(calm_table):
        for column, name in zip(calm_table.columns, names, strict=True):
            got, want = frame[name].iloc[i], row[column]
            assert got == want or (isinstance(want, float) and math.isnan(want) and math.isnan(got))
    assert frame.attrs["ship"] == calm_table.metadata["ship"]
    assert frame.attrs["units"]["cost_rad2_s"] == "rad^2 s"
    gimballed = frame[frame["mode"] == "gimballed"]
    np.testing.assert_array_equal(gimballed["steady_error_rad"],
                                  calm_table.where(mode="gimballed")["steady_error"])


def test_to_pandas_without_pandas_names_the_extra(calm_table: StudyTable, monkeypatch) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError, match=r'to_pandas needs pandas.*pip install "lubberline\[pandas\]"'):
        calm_table.to_pandas()


def test_column_names_carry_the_unit() -> None:
    assert studies.column_name("cost", "rad^2 s") == "cost_rad2_s"
    assert studies.column_name("course", "rad") == "course_rad"
    assert studies.column_name("course", "rad", degrees=True) == "course_deg"
    assert studies.column_name("rudder_rate_rms", "rad/s", degrees=True) == "rudder_rate_rms_deg_s"
    assert studies.column_name("heeling_to_rudder", "1") == "heeling_to_rudder"
    with pytest.raises(ValueError, match=r"unit must be one of .* got 'furlong'"):
        studies.column_name("x", "furlong")
    with pytest.raises(ValueError, match="unit must be one of"):
        StudyTable(("a",), ((1.0,),), {"a": "furlong"})


def test_table_validates_its_shape() -> None:
    with pytest.raises(ValueError, match="every row must have 2 values"):
        StudyTable(("a", "b"), ((1.0,),), {"a": "rad", "b": "rad"})
    with pytest.raises(ValueError, match="units missing"):
        StudyTable(("a",), ((1.0,),), {})


def test_imo_limits() -> None:
    one, half, period = math.radians(1.5), math.radians(0.5), 30.0
    assert imo_dynamic_ok(half, 10.0)  # small: any period
    assert not imo_dynamic_ok(half * 1.01, 10.0)  # above 0.5 deg at the roll period
    assert imo_dynamic_ok(one, period)  # slow enough
    assert not imo_dynamic_ok(one * 1.01, period)
    assert not imo_dynamic_ok(one, math.nan)
    assert studies.IMO_STATIC_LIMIT == math.radians(1.0)


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"modes": ["sideways"]}, ValueError, "modes must hold heading modes"),
    ({"modes": []}, ValueError, "at least one of"),
    ({"modes": ["gimballed", "gimballed"]}, ValueError, "must not repeat"),
    ({"courses": []}, ValueError, "at least one ordered course"),
    ({"courses": [0.0, math.nan]}, ValueError, "courses must be finite"),
    ({"courses": ["north"]}, TypeError, "courses must be a sequence"),
    ({"episodes": 0}, ValueError, "episodes must be >= 1"),
    ({"seeds": [3, 3]}, ValueError, "distinct"),
    ({"magnetism": compass.ShipMagnetism.none(), "deviation_card": {"B": 2.0}}, ValueError, "not both"),
    ({"env_kwargs": {"heading_mode": "gimballed"}}, ValueError, "must not hold 'heading_mode'"),
    ({"deviation_card": {"Z": 1.0}}, ValueError, "unknown keys"),
    ({"settle_time": 1e4}, ValueError, "settle_time must lie in"),
    ({"executor": "pool"}, TypeError, "concurrent.futures.Executor"),
    ({"batch_size": 0}, ValueError, "batch_size must be None or an int >= 1"),
    ({"progress": 7}, TypeError, "progress must be None"),
])
def test_bad_input_is_a_clear_error(kwargs: dict, error: type, match: str) -> None:
    args = dict(courses=[0.0], modes=["gimballed"], episodes=1, duration=10.0)
    args.update(kwargs)
    with pytest.raises(error, match=match):
        deviation_impact(QUICK, QUICK_PD, **args)


def test_bad_autopilot_is_a_clear_error() -> None:
    with pytest.raises(TypeError, match="autopilot must be a PDAutopilot or a TuningResult"):
        deviation_impact(QUICK, (1.0, 2.0), courses=[0.0])
    with pytest.raises(ValueError, match="one controller"):
        deviation_impact(QUICK, autopilot.PDAutopilot([1.0, 2.0], 5.0), courses=[0.0])


def test_sweep_refuses_bad_groups() -> None:
    with pytest.raises(ValueError, match="at least one RolloutGroup"):
        sweep([], (0,))
    with pytest.raises(TypeError, match="RolloutGroup objects"):
        sweep([{"ship": QUICK}], (0,))
    with pytest.raises(ValueError, match="env_kwargs: heading_mode"):
        sweep([RolloutGroup({"ship": QUICK, "heading_mode": "up"}, [1.0], [1.0])], (0,))


def test_heading_noise_is_the_magnetometer_noise_over_the_horizontal_field() -> None:
    # Level gimballed sensor: noise sigma across the horizontal field H turns the heading by sigma / H.
    sigma = 0.05e-6
    t = deviation_impact(QUICK, QUICK_PD, courses=[0.5], modes=["gimballed"], sea_state=plant.SeaState.calm(),
                         deviation_card=CARD, episodes=2, duration=400.0, settle_time=100.0,
                         env_kwargs=dict(NOISE_FREE, magnetometer=compass.Magnetometer(noise=sigma)))
    horizontal = envs.CourseKeepingConfig.from_keywords().field.horizontal
    assert t[0]["heading_noise"] == pytest.approx(sigma / horizontal, rel=0.15)
    assert t[0]["dynamic_heading_error"] < 1e-6  # noise is not roll-induced error (the jitter heels 1e-7 rad)


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(1, 9), min_size=1, max_size=6), episodes=st.integers(1, 7),
       batch_size=st.one_of(st.none(), st.integers(1, 30)), min_tasks=st.integers(1, 40))
def test_plan_covers_every_candidate_and_episode_once(sizes: list[int], episodes: int,
                                                      batch_size: int | None, min_tasks: int) -> None:
    groups = [RolloutGroup({"ship": QUICK}, np.arange(1.0, n + 1.0) + 10 * g, np.ones(n))
              for g, n in enumerate(sizes)]
    batches, where = studies.plan_sweep(groups, episodes, batch_size, min_tasks)
    total = sum(sizes) * episodes
    piece_cap = max(1, min(batch_size or studies.DEFAULT_BATCH_SIZE, -(-total // min_tasks)))
    seen = []
    pieces = 0
    for batch, locs in zip(batches, where, strict=True):
        subenvs = sum(c.candidates * (b - a) for c, a, b in batch)
        # A batch never exceeds batch_size (a piece never does: one candidate's episodes are cut too).
        assert subenvs <= (batch_size or studies.DEFAULT_BATCH_SIZE)
        for (chunk, e0, e1), (gi, c0, first) in zip(batch, locs, strict=True):
            pieces += 1
            assert first == e0 and 0 <= e0 < e1 <= episodes
            assert chunk.candidates * (e1 - e0) <= piece_cap
            np.testing.assert_array_equal(chunk.gains, groups[gi].gains[c0:c0 + chunk.candidates])
            seen.extend((gi, c0 + k, e) for k in range(chunk.candidates) for e in range(e0, e1))
    assert sorted(seen) == [(g, k, e) for g, n in enumerate(sizes) for k in range(n) for e in range(episodes)]
    assert len(seen) == total  # each once
    assert pieces >= -(-total // piece_cap)  # so about min_tasks pieces or more, where there is the work
