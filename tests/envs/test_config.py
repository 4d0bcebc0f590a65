"""envs.config: every keyword is resolved and validated at construction, with clear errors."""

import datetime
import math

import numpy as np
import pytest

import compass
import envs
import plant
from envs import (
    CourseKeepingConfig,
    CourseKeepingEnv,
    CourseKeepingVectorEnv,
    Randomisation,
    RateGyro,
    Scenario,
)

FIELD = compass.EarthField(18e-6, 45e-6, math.radians(-1.0))


def test_defaults_are_the_documented_ones():
    c = CourseKeepingConfig.from_keywords()
    assert c.ship.name == "mariner"
    assert c.dt == 1.0 and c.episode_steps == 600 and c.episode_duration == 600.0
    assert c.weight == envs.config.DEFAULT_WEIGHT
    assert c.heading_mode == "tilt-compensated" and c.rate_source == "gyro"
    # WMM2025 at the default position: a steep dip, a westerly-to-easterly declination of a few degrees.
    assert 60.0 < math.degrees(c.field.inclination) < 70.0
    assert abs(math.degrees(c.field.declination)) < 5.0
    # The default card: the exact coefficients of the magnetism built from it are the card's (rad).
    co = c.magnetism.coefficients(c.field)
    card = envs.DEFAULT_DEVIATION_CARD
    assert np.allclose(co.exact, [math.radians(card[k]) for k in "ABCDE"], rtol=0, atol=1e-12)
    assert co.J == pytest.approx(card["J"], abs=1e-12)
    assert c.sea_state.significant_height == 2.5


def test_keywords_are_resolved():
    c = CourseKeepingConfig.from_keywords(ship="mariner-first-order", position=(-33.9, 18.4),
                                          date=datetime.date(2027, 6, 1), deviation_card=(1, 2, 3, 0.5, -0.5),
                                          dt=0.5, episode_duration=100.0)
    assert isinstance(c.ship.steering, plant.NomotoFirstOrder)
    assert c.field.vertical < 0.0  # southern magnetic hemisphere (Cape Town)
    assert c.episode_steps == 200
    assert np.allclose(c.magnetism.coefficients(c.field).exact, np.radians([1, 2, 3, 0.5, -0.5]), atol=1e-12)
    m = compass.ShipMagnetism.from_parameters(a=0.01, P=1e-6)
    c = CourseKeepingConfig.from_keywords(field=FIELD, magnetism=m, episode_steps=7)
    assert c.magnetism == m and c.deviation_card is None and c.episode_steps == 7
    assert CourseKeepingConfig.from_keywords(randomise=True).randomise == Randomisation.default()


def test_randomised_card_keeps_lambda_and_j_of_a_given_magnetism():
    m = compass.ShipMagnetism.from_parameters(a=-0.05, e=-0.03, b=0.01, d=0.02, P=0.5e-6, R=0.3e-6)
    c = CourseKeepingConfig.from_keywords(field=FIELD, magnetism=m, randomise=Randomisation(deviation=0.01))
    moved = c.magnetism_for([0.01, -0.01, 0.0, 0.005, 0.0]).coefficients(FIELD)
    base = m.coefficients(FIELD)
    assert moved.lambda_ == pytest.approx(base.lambda_, rel=1e-12)
    assert moved.J == pytest.approx(base.J, abs=1e-12)
    assert np.allclose(np.subtract(moved.exact, base.exact), [0.01, -0.01, 0.0, 0.005, 0.0], atol=1e-12)


BAD = [
    ({"ship": "titanic"}, ValueError, "ship must be a plant.Ship, a preset name"),
    ({"ship": 3}, TypeError, "ship must be a plant.Ship"),
    ({"field": "north"}, TypeError, "field must be a compass.EarthField"),
    ({"field": FIELD, "position": (50.0, 0.0)}, ValueError, "either field or position"),
    ({"position": (50.0,)}, TypeError, "position must be"),
    ({"position": (95.0, 0.0)}, ValueError, "latitude_deg"),
    ({"position": (50.0, 0.0), "date": datetime.date(2040, 1, 1)}, ValueError, "outside the life of WMM2025"),
    ({"date": 2026.5}, ValueError, "needs a position"),
    ({"magnetism": compass.ShipMagnetism.none(), "deviation_card": (1, 2, 3, 4, 5)}, ValueError,
     "either magnetism or deviation_card"),
    ({"magnetism": np.eye(3)}, TypeError, "magnetism must be a compass.ShipMagnetism"),
    ({"deviation_card": {"A": 1.0, "Z": 2.0}}, ValueError, "unknown keys"),
    ({"deviation_card": (1.0, 2.0)}, TypeError, "deviation_card must be a mapping"),
    ({"deviation_card": {"B": 45.0}}, ValueError, r"deviation_card\['B'\] must lie within"),
    ({"deviation_card": {"C": float("nan")}}, ValueError, r"deviation_card\['C'\] must be a finite number"),
    ({"magnetometer": "good"}, TypeError, "magnetometer must be a compass.Magnetometer"),
    ({"inclinometer": 1.0}, TypeError, "inclinometer must be a compass.Inclinometer"),
    ({"heading_mode": "magic"}, ValueError, "heading_mode must be one of"),
    ({"heading_mode": "calibrated"}, ValueError, "needs calibration"),
    ({"calibration": compass.ShipMagnetism.none()}, ValueError, "calibration is used only with"),
    ({"heading_mode": "calibrated", "calibration": "est"}, TypeError,
     "calibration must be a compass.ShipMagnetism"),
    ({"sea_state": 3.0}, TypeError, "sea_state must be a plant.SeaState"),
    ({"dt": 0.0}, ValueError, "dt must be > 0"),
    ({"dt": -1.0}, ValueError, "dt must be > 0"),
    ({"dt": 60.0}, ValueError, "dt must be at most 10 s"),
    ({"dt": "1"}, TypeError, "dt must be a real number"),
    ({"episode_duration": 0.0}, ValueError, "episode_duration must be > 0"),
    ({"episode_duration": math.inf}, ValueError, "episode_duration must be a finite number"),
    ({"episode_duration": 10.0, "episode_steps": 10}, ValueError, "either episode_duration"),
    ({"episode_steps": 0}, ValueError, "episode_steps must be >= 1"),
    ({"episode_steps": 2.5}, TypeError, "episode_steps must be an int"),
    ({"scenario": (0, 1)}, TypeError, "scenario must be an envs.Scenario"),
    ({"weight": -0.1}, ValueError, "weight must be >= 0"),
    ({"rate_source": "gps"}, ValueError, "rate_source must be one of"),
    ({"gyro": 0.1}, TypeError, "gyro must be an envs.RateGyro"),
    ({"randomise": "yes"}, TypeError, "randomise must be an envs.Randomisation"),
    ({"wave_components": 0}, ValueError, "wave_components must be an int"),
    ({"wave_components": True}, ValueError, "wave_components must be an int"),
    ({"ship": plant.Ship(plant.NomotoFirstOrder(0.1, 50.0), plant.SteeringGear.ideal(),
                         plant.presets.get("mariner").motions, 100.0, 5.0)}, ValueError,
     "rudder_limit must be finite"),
    ({"colour": "red"}, TypeError, "unexpected keyword argument 'colour'"),
]


@pytest.mark.parametrize(("keywords", "error", "match"), BAD, ids=[str(list(k)) for k, _, _ in BAD])
def test_bad_keyword_is_refused_at_construction(keywords, error, match):
    with pytest.raises(error, match=match):
        CourseKeepingEnv(**keywords)
    with pytest.raises(error, match=match):
        CourseKeepingVectorEnv(num_envs=2, **keywords)


@pytest.mark.parametrize(("make", "error", "match"), [
    (lambda: Scenario(initial_heading=(1.0, 0.0)), ValueError, "low <= high"),
    (lambda: Scenario(course_change=(0.0, 4.0)), ValueError, r"within \[-pi, pi\]"),
    (lambda: Scenario(course_change=0.3), TypeError, "course_change must be a"),
    (lambda: Scenario(either_side=1), TypeError, "either_side must be a bool"),
    (lambda: Scenario.fixed(0.0, float("nan")), ValueError, "course_change must be a finite"),
    (lambda: RateGyro(noise=-1.0), ValueError, "gyro.noise must be >= 0"),
    (lambda: Randomisation(deviation=-0.01), ValueError, "randomise.deviation must be >= 0"),
    (lambda: Randomisation(deviation=0.6), ValueError, "randomise.deviation must be < 0.5 rad"),
    (lambda: Randomisation(significant_wave_height=(2.0, 1.0)), ValueError, "low <= high"),
    (lambda: Randomisation(peak_period=(0.0, 8.0)), ValueError, "peak_period must be > 0"),
    (lambda: Randomisation(significant_wave_height=(-1.0, 1.0)), ValueError, r"significant_wave_height\[0\]"),
])
def test_bad_parts_are_refused(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_bad_environment_arguments():
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        CourseKeepingEnv(render_mode="ascii")
    with pytest.raises(ValueError, match="num_envs must be an int >= 1"):
        CourseKeepingVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="max_episode_steps must be None or an int >= 1"):
        CourseKeepingVectorEnv(num_envs=2, max_episode_steps=0)


def test_scenario_from_degrees():
    s = Scenario.from_degrees((10.0, 20.0), (-5.0, 5.0), either_side=False)
    assert s.initial_heading == (math.radians(10.0), math.radians(20.0))
    assert s.course_change == (math.radians(-5.0), math.radians(5.0)) and not s.either_side
