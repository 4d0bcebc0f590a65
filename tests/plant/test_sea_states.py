"""plant.sea_states: the named sea states and the SeaState each names."""

import math

import pytest

from plant import SeaState
from plant.sea_states import SEA_STATES, named_sea_state


def test_each_name_gives_its_height_and_period_from_the_direction():
    for name, (hs, tp) in SEA_STATES.items():
        sea = named_sea_state(name, math.radians(150.0))
        assert sea == SeaState(significant_height=hs, peak_period=tp, direction=math.radians(150.0))
    heights = [hs for hs, _ in SEA_STATES.values()]
    assert heights == sorted(heights) and heights[0] == 0.0  # calm to very rough


def test_an_unknown_name_is_refused_with_the_names_allowed():
    with pytest.raises(ValueError, match=r"name must be one of \['calm', .*'very-rough'\], got 'stormy'"):
        named_sea_state("stormy")
