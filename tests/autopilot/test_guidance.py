"""autopilot.control.guidance: ILOS's law and its tuning rule, the policy against the PD it wraps."""

import math

import numpy as np
import pytest

import envs
import plant
from autopilot.control.controller import PDAutopilot
from autopilot.control.guidance import ILOS, TrackPolicy, heading_loop_time_constant, lookahead, track_policy
from autopilot.control.tuning import tune


def test_ilos_law_and_its_integral():
    g = ILOS(lookahead=300.0, integral_gain=2.0)
    assert float(g.heading_offset(300.0, 0.0)) == pytest.approx(-math.pi / 4)
    assert float(g.heading_offset(100.0, 50.0)) == pytest.approx(-math.atan(200.0 / 300.0))
    assert float(g.integral_rate(30.0, 0.0)) == pytest.approx(300.0 * 30.0 / (300.0**2 + 30.0**2))
    with pytest.raises(ValueError, match="lookahead"):
        ILOS(lookahead=0.0, integral_gain=1.0)


def test_lookahead_from_the_heading_loop_of_the_tuned_mariner():
    """tau_h is the slowest closed-loop pole's time constant; Delta = 2 U tau_h, kappa = U / 4."""
    ship = plant.as_ship("mariner")
    result = tune(ship)
    tau = heading_loop_time_constant(ship, result.controller)
    assert tau == pytest.approx(1.0 / np.min(-result.cost.poles.real), rel=1e-9)
    g = ILOS.for_ship(ship, result.controller)
    assert g.lookahead == pytest.approx(lookahead(ship.speed, tau)) == pytest.approx(2.0 * ship.speed * tau)
    assert g.integral_gain == pytest.approx(ship.speed / 4.0)
    # the rule's premise: the linearised cross-track loop is critically damped at -U / (2 Delta)
    u, d, k = ship.speed, g.lookahead, g.integral_gain
    poles = np.roots([1.0, u / d, u * k / d**2])
    np.testing.assert_allclose(poles, [-u / (2 * d)] * 2, rtol=1e-6)


def _obs(n, error=0.0, rate=0.0, cross=0.0, along=0.0, to_go=50.0, change=0.0):
    obs = np.zeros((n, 13))
    obs[:, 0], obs[:, 1], obs[:, 6], obs[:, 7], obs[:, 8] = error, rate, cross, along, to_go
    obs[:, 9], obs[:, 10], obs[:, 12] = math.sin(change), math.cos(change), 1.0
    return obs


def test_on_the_track_both_modes_are_the_pd_and_off_it_track_mode_steers_back():
    pd = PDAutopilot(2.0, 10.0, rudder_limit=math.radians(35.0))
    heading = TrackPolicy(pd, None, 7.0, 1000.0, 100.0, 1.0)
    track = TrackPolicy(pd, ILOS(300.0, 1.75), 7.0, 1000.0, 100.0, 1.0)
    obs = _obs(3, error=np.array([0.01, -0.02, 0.0]), rate=np.array([0.001, 0.0, -0.002]))
    expected = pd.policy()(obs[:, :6])
    np.testing.assert_array_equal(heading(obs), expected)
    np.testing.assert_array_equal(track(obs), expected)
    # 100 m to starboard of the track (obs 6 = 1 L): track mode orders a heading to port
    off = _obs(1, cross=1.0)
    heading.reset()
    track.reset()
    assert track(off)[0, 0] < 0.0 and heading(off)[0, 0] == 0.0
    offset, rate = TrackPolicy(pd, ILOS(300.0, 0.0), 7.0, 1000.0, 100.0, 1.0).desired(off)
    assert float(offset[0]) == pytest.approx(-math.atan(100.0 / 300.0)) and float(rate[0]) == 0.0


def test_a_new_leg_turns_the_ordered_heading_at_u_over_r():
    """Heading mode: from the old bearing (the new one minus the change) at U / R, then the bearing.
    Track mode: the turn's circle, its rate U / R as the reference, its course at the tangent point 0."""
    pd = PDAutopilot(2.0, 10.0)
    u, radius = 7.0, 700.0
    heading = TrackPolicy(pd, None, u, radius, 100.0, 2.0)
    heading.desired(_obs(1, to_go=3.0))
    change = math.radians(60.0)
    offsets = []
    for k in range(100):  # the leg switched: to_go jumps up
        offset, rate = heading.desired(_obs(1, to_go=40.0 - 0.1 * k, change=change))
        offsets.append(float(offset[0]))
        assert float(rate[0]) == pytest.approx(u / radius if offsets[-1] != 0.0 else 0.0)
    steps = math.ceil(change / (u / radius * 2.0))
    np.testing.assert_allclose(offsets[:steps], -change + u / radius * 2.0 * np.arange(steps))
    assert offsets[steps:] == [0.0] * (100 - steps)
    track = TrackPolicy(pd, ILOS(300.0, 0.0), u, radius, 100.0, 2.0)
    tangent = radius * math.tan(change / 2) / 100.0
    # on the circle, short of its tangent point on the leg: the circle's course and rate
    a = math.radians(20.0)  # 20 deg of the turn still to go
    centre = (tangent * 100.0, radius)
    point = (centre[0] - radius * math.sin(a), centre[1] - radius * math.cos(a))
    offset, rate = track.desired(_obs(1, cross=point[1] / 100.0, along=point[0] / 100.0, change=change))
    assert float(offset[0]) == pytest.approx(-a, abs=1e-6) and float(rate[0]) == pytest.approx(u / radius)


def test_track_mode_holds_the_ship_on_a_drawn_track_against_a_current():
    """On TrackKeeping's drawn straight tracks (offsets, currents across), ILOS closes the cross-track
    error that heading mode leaves growing."""
    ship = plant.as_ship("mariner")
    pd = tune(ship).controller
    kw = {"current_speed": 0.5, "current_from": (0.0, 2 * math.pi), "cross_track_offset": (-150.0, 150.0),
          "scenario": envs.Scenario(course_change=(0.0, 0.0)), "episode_duration": 1500.0}
    final = {}
    for mode in ("track", "heading"):
        env = envs.TrackKeepingVectorEnv(num_envs=4, **kw)
        policy = track_policy(ship, pd, mode, 1000.0, ship.length, 1.0)
        obs, _ = env.reset(seed=3)
        for _ in range(env.max_episode_steps - 1):
            obs, _, _, _, info = env.step(policy(obs))
        final[mode] = np.abs(info["cross_track"])
    assert (final["track"] < 10.0).all()
    assert (final["heading"] > 10.0 * final["track"]).all()
