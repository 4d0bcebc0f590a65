"""Inputs that used to slip through: each is now a ValueError or TypeError naming the argument (or, where
documented, a warning), on the command line one line on stderr naming the flag.

Beside each refusal, the nearest valid input is accepted (the limits are where they are said to be),
and a refused call changes no state.
"""

from __future__ import annotations

import datetime
import io
import math
import warnings

import numpy as np
import pytest

import compass
import envs
import plant
from autopilot import cli

DOVER = envs.config.DEFAULT_POSITION
FIELD = compass.EarthField.from_wmm(*DOVER, datetime.date(2026, 1, 1))
POLE = (85.5, 134.0)  # near the north magnetic pole: H of some 0.05 uT in 2026


def one_line_error(capsys: pytest.CaptureFixture[str], code: int, *fragments: str) -> str:
    captured = capsys.readouterr()
    assert code == cli.EXIT_USER_ERROR and captured.out == ""
    err = captured.err
    assert err.startswith("lubberline: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in err, (f, err)
    return err


# ----------------------------------------------------------------------------- compass
def test_four_heading_refuses_readings_and_field_in_different_units() -> None:
    h, z, heel = FIELD.horizontal, FIELD.vertical, math.radians(10.0)
    psi = np.radians([0.0, 90.0, 180.0, 270.0, 0.0])
    roll = np.array([0.0, 0.0, 0.0, 0.0, heel])
    ship = compass.ShipMagnetism.from_parameters(a=0.02, e=-0.03, c=0.01, P=1e-6, R=-2e-6)
    readings = ship.apply(compass.EarthField(h, z).body(psi, roll, 0.0))
    exact = compass.four_heading(readings, h, z, heel)  # tesla with tesla: exact
    np.testing.assert_allclose(exact.soft, ship.soft, atol=1e-9)
    with pytest.raises(ValueError, match=r"readings \(median magnitude .*\) and the field .* differ by a "
                                         r"factor of 9\.\d+e\+05: both must be in tesla"):
        compass.four_heading(readings * 1e6, h, z, heel)  # readings in uT, field in T
    with pytest.raises(ValueError, match=r"factor of 9\.58e-07"):
        compass.four_heading(readings, h * 1e6, z * 1e6, heel)  # field in uT, readings in T


def test_from_coefficients_refuses_a_card_that_is_no_compass() -> None:
    with pytest.raises(ValueError, match=r"B=10\.0.* give no usable compass.*math\.radians\(10\)"):
        compass.ShipMagnetism.from_coefficients(FIELD, B=10.0)  # radians meant, "10" given
    with pytest.raises(ValueError, match="no usable compass"):
        compass.ShipMagnetism.from_coefficients(FIELD, B=1.0)  # permanent field = earth's horizontal
    with pytest.raises(ValueError, match="no usable compass"):
        compass.ShipMagnetism.from_coefficients(FIELD, D=0.8, E=0.8)  # a quadrantal field beyond H
    compass.ShipMagnetism.from_coefficients(FIELD, B=0.9)  # large, but a compass


@pytest.mark.parametrize("seed", range(6))
def test_usable_card_agrees_with_the_simulated_compass(seed: int) -> None:
    # Independent truth: the level compass heading of the Poisson model, as the ship turns once.
    rng = np.random.default_rng(seed)
    coefficients = rng.uniform(-0.6, 0.6, 5)
    psi = np.linspace(0.0, 2.0 * math.pi, 4001)
    usable = compass.magnetism.usable_card(*coefficients)
    try:
        ship = compass.ShipMagnetism.from_coefficients(FIELD, *coefficients)
    except ValueError:
        assert not usable
        # Build the same model by its parameters (what from_coefficients would) to look at it.
        a, b, c, d, e = coefficients
        ship = compass.ShipMagnetism.from_parameters(a=d, b=e - a, d=e + a, e=-d, P=b * FIELD.horizontal,
                                                     Q=c * FIELD.horizontal)
    else:
        assert usable
    level = np.zeros_like(psi)
    field = compass.EarthField(FIELD.horizontal, FIELD.vertical)  # no declination: psi is magnetic
    b = ship.apply(field.body(psi, level, level))
    heading = np.unwrap(-np.arctan2(b[:, 1], b[:, 0]))
    turns_once_forwards = bool(np.all(np.diff(heading) > 0.0)
                               and abs(heading[-1] - heading[0] - 2.0 * math.pi) < 1e-9)
    assert turns_once_forwards == usable


def test_from_wmm_refuses_altitudes_outside_the_model() -> None:
    for alt in (-1e7, -1000.1, 850_001.0, math.inf):
        with pytest.raises(ValueError, match="altitude_m"):
            compass.EarthField.from_wmm(*DOVER, 2026.0, altitude_m=alt)
    low = compass.EarthField.from_wmm(*DOVER, 2026.0, altitude_m=-1000.0)
    high = compass.EarthField.from_wmm(*DOVER, 2026.0, altitude_m=850_000.0)
    assert 1e-6 < high.total < low.total < 1e-4  # the field weakens with height, stays of earth's size


# ----------------------------------------------------------------------------- plant
def test_steering_gear_refuses_a_rudder_limit_beyond_90_degrees() -> None:
    with pytest.raises(ValueError, match=r"rudder_limit must be at most pi/2 rad .* got 1\.745.*100 deg"):
        plant.SteeringGear(rudder_limit=math.radians(100.0))
    with pytest.raises(ValueError, match="rudder_limit"):
        plant.SteeringGear(rudder_limit=35.0)  # degrees by mistake
    assert plant.SteeringGear(rudder_limit=0.5 * math.pi).rudder_limit == 0.5 * math.pi
    assert plant.SteeringGear.ideal().rudder_limit == math.inf  # no limit at all stays allowed


# ----------------------------------------------------------------------------- the environments
@pytest.mark.parametrize(("keywords", "error", "match"), [
    ({"dt": 1e-300, "rate_source": "compass"}, ValueError, r"dt must be at least 0\.001 s"),
    ({"dt": 1e-4}, ValueError, r"dt must be at least 0\.001 s"),
    ({"weight": 1e308}, ValueError, r"weight must be at most 1e\+06"),
    ({"magnetometer": compass.Magnetometer(limit=1e-9)}, ValueError,
     r"magnetometer\.limit \(its range, \+-1e-09 T\) lies below the field at the compass"),
    ({"magnetometer": compass.Magnetometer(limit=5e-6)}, ValueError,
     r"magnetometer\.limit .* x or y axis saturates on every heading"),
    ({"magnetism": compass.ShipMagnetism(-2.0 * np.eye(3), np.zeros(3))}, ValueError,
     r"magnetism gives no usable compass at this field: the mean directive force lambda"),
    ({"magnetism": compass.ShipMagnetism(np.zeros((3, 3)), [30e-6, 0.0, 0.0])}, ValueError,
     r"magnetism gives no usable compass at this field: its exact coefficients"),
    ({"position": POLE, "date": 2026.0}, ValueError,
     r"below 2 uT \(the WMM's blackout zone.*allow_blackout=True"),
    ({"allow_blackout": "yes"}, TypeError, "allow_blackout must be a bool"),
    ({"randomise": envs.Randomisation(deviation=0.45), "deviation_card": [0.0, 25.0, 20.0, 0.0, 0.0]},
     ValueError, r"randomise\.deviation=0\.45 rad moves the coefficients A\.\.E to cards that are no "),
])
def test_environments_refuse_nonsense_at_construction(keywords, error, match) -> None:
    with pytest.raises(error, match=match):
        envs.CourseKeepingConfig.from_keywords(**keywords)
    with pytest.raises(error, match=match):
        envs.CourseKeepingVectorEnv(num_envs=2, **keywords)


def test_a_magnetometer_that_saturates_on_some_axes_is_a_warning() -> None:
    warning = envs.config.MagnetometerRangeWarning
    with pytest.warns(warning, match=r"saturate on 100 % .* vertical axis alone"):
        envs.CourseKeepingConfig.from_keywords(magnetometer=compass.Magnetometer(limit=50e-6))  # vertical
    with pytest.warns(warning, match="vertical axis too"):
        envs.CourseKeepingConfig.from_keywords(magnetometer=compass.Magnetometer(limit=15e-6))


def test_the_nearest_valid_inputs_are_accepted() -> None:
    envs.CourseKeepingConfig.from_keywords(dt=1e-3, rate_source="compass", episode_steps=5)
    envs.CourseKeepingConfig.from_keywords(weight=1e6)
    envs.CourseKeepingConfig.from_keywords(magnetometer=compass.Magnetometer(limit=70e-6))  # above 63 uT


def test_near_the_magnetic_poles_a_warning_or_an_explicit_keyword() -> None:
    with pytest.warns(compass.MagneticPoleWarning, match=r"H = 0\.0\d+ uT is below 6 uT"):
        config = envs.CourseKeepingConfig.from_keywords(position=POLE, date=2026.0, allow_blackout=True)
    assert config.field.in_blackout_zone
    caution = compass.EarthField(4e-6, 55e-6)
    with pytest.warns(compass.MagneticPoleWarning, match=r"H = 4 uT"):
        envs.CourseKeepingConfig.from_keywords(field=caution)
    with warnings.catch_warnings():
        warnings.simplefilter("error", compass.MagneticPoleWarning)
        envs.CourseKeepingConfig.from_keywords(field=compass.EarthField(6e-6, 55e-6))  # 6 uT: no warning


def test_vector_reset_refuses_bad_options_and_an_empty_mask_resets_nothing() -> None:
    vec = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    none = np.zeros(3, dtype=bool)
    with pytest.raises(ValueError, match="the first reset must reset every sub-environment"):
        vec.reset(options={"reset_mask": none})
    obs, _ = vec.reset(seed=0)
    with pytest.raises(TypeError, match=r"options must be None or a dict .* got \[1, 2\]"):
        vec.reset(seed=0, options=[1, 2])
    with pytest.raises(ValueError, match=r"options\['reset_mask'\] must be a bool numpy array"):
        vec.reset(options={"reset_mask": [True, False, True]})
    same, infos = vec.reset(options={"reset_mask": none})  # as gymnasium's SyncVectorEnv: nothing reset
    np.testing.assert_array_equal(same, obs)
    assert infos == {}
    # Nothing was changed by the refusals or the empty reset: the run equals a fresh one.
    fresh = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    fresh.reset(seed=0)
    action = np.full((3, 1), 0.3, dtype=np.float32)
    np.testing.assert_array_equal(vec.step(action)[0], fresh.step(action)[0])


@pytest.mark.parametrize(("seed", "error", "match"), [
    (-1, ValueError, r"seed must be an integer from 0 to 2\*\*128 - num_envs \(3"),
    (2**128 - 2, ValueError, r"seed must be an integer from 0 to 2\*\*128 - num_envs"),
    ([0, -5, 1], ValueError, r"seed\[1\] must be an integer from 0 to 2\*\*128 - 1, got -5"),
    ([0, 1.5, 1], TypeError, r"seed\[1\] must be None or an integer, got float 1.5"),
    ([0, 1], ValueError, r"seed must be None, an int or a list of 3 ints or None"),
])
def test_vector_reset_refuses_bad_seeds_before_changing_anything(seed, error, match) -> None:
    """Seeds key Philox streams (envs.streams): integers 0 <= s < 2**128, sub-environment i gets s + i."""
    vec = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    vec.reset(seed=4)
    with pytest.raises(error, match=match):
        vec.reset(seed=seed)
    fresh = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    fresh.reset(seed=4)
    action = np.full((3, 1), 0.3, dtype=np.float32)
    np.testing.assert_array_equal(vec.step(action)[0], fresh.step(action)[0])


@pytest.mark.parametrize(("seed", "error"), [(-3, ValueError), (2**128, ValueError), (2.0, TypeError)])
def test_single_reset_refuses_bad_seeds(seed, error) -> None:
    with pytest.raises(error, match="seed must be"):
        envs.CourseKeepingEnv().reset(seed=seed)


@pytest.mark.parametrize("bad", [
    np.array([[0.1], [None], [0.2]], dtype=object), np.array([["0.1"], ["0.2"], ["0.3"]]),
    np.array([[True], [False], [True]]), [[0.1], ["x"], [0.2]],
])
def test_actions_must_be_numbers(bad) -> None:
    vec = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    vec.reset(seed=1)
    with pytest.raises(TypeError, match=r"actions must hold numbers \(rudder commands"):
        vec.step(bad)
    single = envs.CourseKeepingEnv(episode_steps=8)
    single.reset(seed=1)
    with pytest.raises(TypeError, match=r"action must hold numbers"):
        single.step(np.asarray(bad, dtype=object)[1:2].reshape(1))  # (the element that is no number)
    # An object array that holds numbers is numbers, and the refused steps changed nothing.
    fresh = envs.CourseKeepingVectorEnv(num_envs=3, episode_steps=8)
    fresh.reset(seed=1)
    numbers = np.array([[0.1], [0.2], [0.3]], dtype=object)
    np.testing.assert_array_equal(vec.step(numbers)[0], fresh.step(numbers.astype(np.float32))[0])


# ----------------------------------------------------------------------------- the command line
def run(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    return cli.main(argv, stdout=out), out.getvalue()


def test_cli_near_the_pole_refuses_unless_allowed(capsys) -> None:
    where = ["--latitude", str(POLE[0]), "--longitude", str(POLE[1]), "--date", "2026-01-01"]
    code, _ = run(["simulate", "mariner", *where, "--duration-s", "20"])
    one_line_error(capsys, code, "below 2 uT", "--allow-blackout")
    code, text = run(["simulate", "mariner", *where, "--duration-s", "20", "--allow-blackout"])
    err = capsys.readouterr().err
    assert code == 0 and "J = " in text
    assert err.count("\n") == 1
    assert err.startswith("lubberline: warning: the horizontal field here is H = 0.0")


def test_cli_dates_outside_the_model_name_the_flag(capsys) -> None:
    where = ["--latitude", "51", "--longitude", "1.5"]
    code, _ = run(["simulate", "mariner", *where, "--date", "2031-03-01", "--duration-s", "20"])
    err = one_line_error(capsys, code, "--date 2031-03-01 lies outside", "2025-01-01 to 2030-01-01",
                         "--allow-outside-wmm")
    assert "datetime" not in err and "allow_outside_model" not in err
    code, _ = run(["simulate", "mariner", *where, "--date", "2031.5", "--duration-s", "20"])
    one_line_error(capsys, code, "--date 2031-07-02 (2031.5) lies outside")
    code, text = run(["simulate", "mariner", *where, "--date", "2031-03-01", "--duration-s", "20",
                      "--allow-outside-wmm"])
    err = capsys.readouterr().err
    assert code == 0 and "J = " in text and err.count("\n") == 1 and "extrapolated" in err


def _swing_csv(path, *, scale: float = 1.0, radians: bool = False, bz_row: float | None = None,
               constant: bool = False) -> list[str]:
    field = compass.EarthField(19.9e-6, 44.7e-6)
    psi = np.radians(np.arange(0.0, 360.0, 15.0))
    roll = np.radians(8.0 * np.sin(0.7 * np.arange(psi.size)))
    pitch = np.radians(2.0 * np.cos(1.3 * np.arange(psi.size)))
    ship = compass.ShipMagnetism.from_parameters(a=0.03, e=-0.02, c=0.01, k=0.05, P=1e-6, Q=-2e-6, R=3e-6)
    meas = ship.apply(field.body(psi, roll, pitch))
    if constant:  # the same reading on every heading: no earth's field in it
        meas = np.tile(meas[:1], (psi.size, 1))
    rows = ["heading_deg,roll_deg,pitch_deg,bx_uT,by_uT,bz_uT"]
    for k in range(psi.size):
        h = psi[k] if radians else math.degrees(psi[k])
        b = meas[k] * 1e6 * scale
        if bz_row is not None and k == 3:
            b[2] = bz_row
        rows.append(",".join(repr(float(v)) for v in (h, math.degrees(roll[k]), math.degrees(pitch[k]), *b)))
    path.write_text("\n".join(rows) + "\n")
    return ["swing", str(path), "--horizontal-uT", "19.9", "--vertical-uT", "44.7"]


def test_cli_swing_checks_magnitudes_headings_and_a_singular_fit(tmp_path, capsys) -> None:
    code, _ = run(_swing_csv(tmp_path / "ok.csv"))
    assert code == 0
    code, _ = run(_swing_csv(tmp_path / "bz.csv", bz_row=1e9))
    one_line_error(capsys, code, "reading 4 (bx_uT, by_uT, bz_uT) has magnitude 1e+09 uT", "microtesla")
    code, _ = run(_swing_csv(tmp_path / "tesla.csv", scale=1e-6))  # values in tesla in the uT columns
    one_line_error(capsys, code, "reading 1 ", "24 readings off", "must be in microtesla")
    code, _ = run(_swing_csv(tmp_path / "rad.csv", radians=True))
    one_line_error(capsys, code, "heading_deg spans only 0 to 6.02", "not radians")
    code, _ = run(_swing_csv(tmp_path / "flat.csv", constant=True))
    one_line_error(capsys, code, "the swing's fit is singular", "bx_uT, by_uT, bz_uT")



def test_a_randomised_sea_that_would_break_is_refused_at_construction():
    steep = envs.Randomisation(significant_wave_height=(1.0, 10.0), peak_period=(3.0, 8.0))
    with pytest.raises(ValueError, match="randomise draws seas of Hs up to 10 m with Tp down to 3 s"):
        envs.CourseKeepingEnv(randomise=steep)
    envs.CourseKeepingEnv(randomise=envs.Randomisation(significant_wave_height=(1.0, 2.0),
                                                       peak_period=(3.0, 8.0)))


def test_a_breaking_sea_and_a_simulation_of_too_many_steps_are_refused():
    with pytest.raises(ValueError, match="significant_height must be at most 1/7 of the peak wavelength"):
        plant.SeaState(1000.0)
    ship = plant.presets.get("mariner")
    with pytest.raises(ValueError, match="duration / dt must be at most 10,000,000 steps"):
        plant.simulate(ship, 0.1, dt=1e-12, duration=600.0)
    with pytest.raises(ValueError, match="max_time / dt must be at most 10,000,000 steps"):
        plant.zigzag(ship, 0.17, dt=1e-7)


def test_a_nan_set_into_a_stepped_state_is_refused():
    batch = plant.ShipBatch.from_ship(plant.presets.get("mariner"), 2, 1.0)
    state = plant.step(batch, plant.initial_state(batch), 0.1)
    state.heading[0] = np.nan
    with pytest.raises(ValueError, match=r"state\.heading must be finite"):
        plant.step(batch, state, 0.1, check=True)
