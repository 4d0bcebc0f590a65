"""envs.Route: bearings, cross- and along-track errors against their geometry, the wheel-over point."""

import math

import numpy as np
import pytest

from envs import Route


def test_cross_and_along_track_of_a_rotated_leg():
    rng = np.random.default_rng(0)
    for _ in range(20):
        chi = rng.uniform(-math.pi, math.pi)
        start = rng.uniform(-1e4, 1e4, 2)
        length = rng.uniform(100.0, 1e4)
        end = start + length * np.array([math.cos(chi), math.sin(chi)])
        r = Route([start[0], end[0]], [start[1], end[1]])
        assert r.bearing(0) == pytest.approx(chi, abs=1e-12) and r.length(0) == pytest.approx(length)
        s, e = rng.uniform(-500, 500, 2)
        # a point s along the track and e to its right (starboard: the bearing + 90 deg)
        right = chi + math.pi / 2
        p = (start + s * np.array([math.cos(chi), math.sin(chi)])
             + e * np.array([math.cos(right), math.sin(right)]))
        assert float(r.along_track(0, p[0], p[1])) == pytest.approx(s, abs=1e-7)
        assert float(r.cross_track(0, p[0], p[1])) == pytest.approx(e, abs=1e-7)


def test_wheel_over_of_a_right_angle_turn():
    r = Route([0.0, 2000.0, 2000.0], [0.0, 0.0, 3000.0])
    assert r.course_change(1) == pytest.approx(math.pi / 2)
    # a circle of radius R tangent to both legs touches them R from the corner
    assert r.wheel_over_distance(1, 500.0, 120.0) == pytest.approx(620.0)
    np.testing.assert_allclose(r.wheel_over_along_track(500.0, 120.0), [1380.0, math.inf])
    assert Route([0.0, 1.0, 0.0], [0.0, 1.0, 2.0]).course_change(1) == pytest.approx(math.pi / 2)
    assert Route([0.0, 1.0, 2.0], [0.0, 1.0, 0.0]).course_change(1) == pytest.approx(-math.pi / 2)


def test_bad_routes_are_refused():
    with pytest.raises(ValueError, match="two waypoints"):
        Route([0.0], [0.0])
    with pytest.raises(ValueError, match="equal"):
        Route([0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        Route([0.0, math.nan], [0.0, 1.0])
    with pytest.raises(ValueError, match="one number per waypoint"):
        Route([0.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="leg"):
        Route([0.0, 1.0], [0.0, 1.0]).bearing(1)
    with pytest.raises(ValueError, match="names"):
        Route([0.0, 1.0], [0.0, 1.0], names=("a",))
