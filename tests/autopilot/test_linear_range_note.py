"""The analytic tuning says when its course change takes the rudder beyond the linear range (tuning.py)."""

import dataclasses
import math

import autopilot
import plant


def test_tuning_warns_beyond_the_linear_range():
    ship = plant.presets.get("mariner")
    result = autopilot.tune(ship, step=math.radians(10.0))
    # 10 deg of course change needs the rudder hard over; the Mariner's linear range is under 1 deg
    assert result.step_response.peak_rudder > plant.linear_range(ship.steering)[1]
    assert result.beyond_linear_range
    assert "tune by simulation" in result.summary()
    linear = dataclasses.replace(ship, steering=ship.steering.linear_part())
    plain = autopilot.tune(linear, step=math.radians(10.0))
    assert not plain.beyond_linear_range and "tune by simulation" not in plain.summary()
