"""Ship presets (plant/presets.py)."""

import math

import pytest

import plant
from plant import presets


def test_names_and_get():
    names = presets.names()
    for required in ("mariner", "mariner-first-order", "frigate-6", "frigate-9", "frigate-12", "tanker",
                     "zeefakkel"):
        assert required in names
    for n in names:
        assert isinstance(presets.get(n), plant.Ship)


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match="known presets: mariner, mariner-first-order"):
        presets.get("titanic")


def test_mariner_numbers():
    m = presets.get("mariner")
    assert (m.steering.K, m.steering.T1, m.steering.T2, m.steering.T3) == (0.185, 118.0, 7.8, 18.5)
    assert (m.length, m.speed) == (160.93, 7.7175)
    f = presets.get("mariner-first-order")
    assert (f.steering.K, f.steering.T) == (0.185, 107.3)
    assert m.steering.equivalent_time_constant == pytest.approx(f.steering.T, rel=1e-12)


def test_frigate_published_points():
    for speed, (k, t, n3) in {6: (0.08, 20, 0.4), 9: (0.18, 27, 0.6), 12: (0.23, 21, 0.3)}.items():
        s = presets.get(f"frigate-{speed}").steering
        assert (s.K, s.T, s.n1, s.n3) == (k, t, 1.0, n3 * (180.0 / math.pi) ** 2)  # s^2/deg^2 in SI
    with pytest.raises(ValueError, match="speed"):
        presets.frigate(7.0)


def test_presets_have_plausible_roll():
    for n in presets.names():
        mo = presets.get(n).motions
        assert 4.0 < mo.roll_period < 30.0
        assert 0.0 < mo.roll_damping < 0.2
        assert 0.0 < mo.roll_slope_factor <= 1.0


def test_tanker_is_directionally_unstable():
    t = presets.get("tanker")
    assert t.steering.T1 < 0 and not t.steering.directionally_stable
    assert math.isclose(t.steering.K, -0.019)


@pytest.mark.parametrize("spelling", ["MARINER", "Mariner", "mariner"])
def test_preset_names_are_case_insensitive(spelling):
    assert plant.presets.get(spelling) == plant.presets.get("mariner")
