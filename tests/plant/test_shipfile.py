"""Ship files: plant.Ship.from_toml / to_toml and plant.as_ship (plant/shipfile.py)."""

import dataclasses
import math
import tomllib

import pytest

import plant
from plant import shipfile


@pytest.mark.parametrize("name", plant.presets.names())
def test_every_preset_round_trips_exactly(name, tmp_path):
    ship = plant.presets.get(name)
    path = tmp_path / f"{name}.toml"
    text = ship.to_toml(path)
    assert path.read_text() == text
    assert plant.Ship.from_toml(path) == ship
    tomllib.loads(text)  # plain TOML


def _classes():
    ship = plant.presets.get("mariner")
    return [ship, ship.gear, ship.motions, plant.presets.get("frigate-9").steering, ship.steering]


def test_every_dataclass_field_has_a_key_and_round_trips_when_changed(tmp_path):
    # A new field of Ship, a steering model, SteeringGear or ShipMotions without a key in
    # shipfile.KEYS fails here (to_toml raises KeyError naming it) instead of being dropped.
    base = plant.presets.get("frigate-9")  # a Norrbin model: every first-order field in the file
    for part in ("steering", "gear", "motions", None):
        obj = base if part is None else getattr(base, part)
        for f in dataclasses.fields(obj):
            if f.name in shipfile.TABLES and part is None:
                continue
            assert f.name in shipfile.KEYS, f"{type(obj).__name__}.{f.name} has no ship-file key"
            value = getattr(obj, f.name)
            new = (value + " changed" if isinstance(value, str) else
                   0.97 * value if f.name not in ("n1",) else -1.0)
            if f.name == "roll_slope_factor":
                new = 0.5
            changed_part = dataclasses.replace(obj, **{f.name: new})
            ship = changed_part if part is None else dataclasses.replace(base, **{part: changed_part})
            path = tmp_path / "s.toml"
            ship.to_toml(path)
            back = plant.Ship.from_toml(path)
            assert back == ship, f"{part}.{f.name}"
    second = plant.presets.get("tanker")
    for f in dataclasses.fields(second.steering):
        assert f.name in shipfile.KEYS


def test_degrees_are_written_with_few_digits_and_read_back_exactly():
    text = plant.presets.get("frigate-9").to_toml()
    assert "rudder_limit_deg = 30.0\n" in text and "rate_limit_deg_s = 10.0\n" in text
    assert shipfile._degrees(math.radians(35.0)) == 35.0


@pytest.mark.parametrize("edit,match", [
    (("beam_m = 23.17", "beem_m = 23.17"), r"unknown key 'beem_m' in \[motions\]; allowed keys: "
                                            "roll_period_s"),
    (("length_m = 160.93\n", ""), r"is missing the key 'length_m'"),
    (("beam_m = 23.17", "beam_m = -1.0"), r"motions\.beam_m = -1\.0 is not allowed: beam must be > 0"),
    (("rudder_limit_deg = 35.0", 'rudder_limit_deg = "35"'), r"gear\.rudder_limit_deg must be a number"),
    (("rudder_limit_deg = 35.0", "rudder_limit_deg = -5.0"),
     r"gear\.rudder_limit_deg = -5\.0 is not allowed: rudder_limit must be > 0.*rad"),
    (('model = "second-order"', 'model = "third-order"'), r"steering\.model must be one of"),
    (("[gear]", "[gears]"), r"unknown key 'gears' in the top level|the table \[gear\] is missing"),
    (("T3_s = 18.5", "T3_s = true"), r"steering\.T3_s must be a number, got True"),
    (("name = ", "name = 3 #"), r"name must be a string"),
    (("K_per_s = 0.185", "K_per_s = 0.185\nT_s = 100.0"), r"unknown key 'T_s' in \[steering\]"),
])
def test_every_bad_key_is_refused_naming_the_file_and_the_key(tmp_path, edit, match):
    text = plant.presets.get("mariner").to_toml()
    assert edit[0] in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ValueError, match=match) as info:
        plant.Ship.from_toml(path)
    assert str(path) in str(info.value)


def test_unreadable_and_non_toml_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match="cannot read the ship file"):
        plant.Ship.from_toml(tmp_path / "none.toml")
    bad = tmp_path / "x.toml"
    bad.write_text("length_m = [1,")
    with pytest.raises(ValueError, match="not a valid TOML file"):
        plant.Ship.from_toml(bad)


def test_as_ship_takes_a_ship_a_preset_or_a_file(tmp_path):
    ship = plant.presets.get("zeefakkel")
    assert plant.as_ship(ship) is ship
    assert plant.as_ship("zeefakkel") == ship
    path = tmp_path / "z.toml"
    ship.to_toml(path)
    assert plant.as_ship(path) == ship and plant.as_ship(str(path)) == ship
    with pytest.raises(ValueError, match=r"ship must be a plant.Ship, a preset name"):
        plant.as_ship("zeefakel")
    with pytest.raises(TypeError, match=r"ship must be a plant.Ship"):
        plant.as_ship(3)


def test_tune_and_the_environments_take_a_ship_file(tmp_path):
    import autopilot
    import envs

    path = tmp_path / "m.toml"
    plant.presets.get("mariner").to_toml(path)
    assert autopilot.tune(str(path)).gain == pytest.approx(autopilot.tune("mariner").gain, rel=1e-12)
    env = envs.CourseKeepingEnv(ship=path)
    assert env.config.ship == plant.presets.get("mariner")
    with pytest.raises(ValueError, match=r"model must be a plant.Ship, a preset name"):
        autopilot.tune("marinr")
