"""TrackKeeping: the Gymnasium API (checkers, registration, seeding, single = vector = sync bit for bit)
and the position, leg switching and cross-track cost against their definitions."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from vector_of_one import assert_vector_of_one_equals_single
from vector_of_one import equal as _equal
from vector_of_one import rollout as _rollout

import envs
from envs import TRACK_ENV_ID, Route, TrackKeepingEnv, TrackKeepingVectorEnv
from envs.track_sim import TRACK_INFO_KEYS
from plant.kinematics import position_increment

ROUTE = Route([0.0, 3000.0, 3000.0, 6000.0], [0.0, 0.0, 3000.0, 4000.0])


@pytest.mark.parametrize("keywords", [{}, {"route": ROUTE, "current_speed": 0.5}], ids=["drawn", "route"])
def test_checkers_pass_without_warnings(keywords):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(TRACK_ENV_ID, **keywords)
        check_env(env.unwrapped)
        env.close()
    assert [str(w.message) for w in caught] == []


def test_sb3_checker_passes_without_warnings():
    checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="stable-baselines3 is the "
                                  'optional extra [rl]: pip install "lubberline[rl]"')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        checker.check_env(TrackKeepingEnv(route=ROUTE))
    assert [str(w.message) for w in caught] == []


def test_registration_make_and_make_vec():
    env = gym.make(TRACK_ENV_ID)
    assert isinstance(env.unwrapped, TrackKeepingEnv)
    vec = gym.make_vec(TRACK_ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, TrackKeepingVectorEnv)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (4, 13) and vec.observation_space.contains(obs)
    assert set(TRACK_INFO_KEYS) <= set(info)


def test_same_seed_same_trajectory_different_seeds_differ():
    actions = [np.array([a], dtype=np.float32) for a in np.random.default_rng(0).uniform(-1, 1, 30)]
    a = _rollout(TrackKeepingEnv(), 7, actions)
    b = _rollout(TrackKeepingEnv(), 7, actions)
    c = _rollout(TrackKeepingEnv(), 8, actions)
    assert _equal(a, b)
    assert a[0][1]["cross_track"] != c[0][1]["cross_track"]


@pytest.mark.parametrize("keywords", [{"randomise": True}, {"route": ROUTE, "current_speed": (0.2, 1.0),
                                                            "cross_track_offset": (-100.0, 100.0)}],
                         ids=["drawn", "route"])
def test_vector_env_equals_sync_vector_env(keywords):
    n = 3
    vec = gym.make_vec(TRACK_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", episode_steps=20,
                       **keywords)
    sync = gym.make_vec(TRACK_ENV_ID, num_envs=n, vectorization_mode="sync", episode_steps=20, **keywords)
    actions = np.random.default_rng(1).uniform(-1.3, 1.3, (45, n, 1)).astype(np.float32)
    a = _rollout(vec, 11, actions)
    b = _rollout(sync, 11, actions)
    assert sum(bool(r[3].any()) for r in a[1:]) == 2
    for x, y in zip(a, b, strict=True):
        assert _equal(x, y)


def test_vector_env_with_one_ship_equals_the_single_env():
    vec = TrackKeepingVectorEnv(num_envs=1, episode_steps=15, route=ROUTE, current_speed=(0.0, 1.0))
    single = TrackKeepingEnv(episode_steps=15, route=ROUTE, current_speed=(0.0, 1.0))
    assert_vector_of_one_equals_single(vec, single, TRACK_INFO_KEYS)


def test_position_cost_and_reward_follow_their_definitions():
    """The position is the chord of each step plus the current's drift; the reward adds the cross-track
    cost of the step (y linear over the step); a route's ship starts on its first waypoint."""
    env = TrackKeepingEnv(route=ROUTE, current_speed=0.8, current_from=math.radians(90.0), dt=2.0,
                          track_weight=0.5, track_scale=100.0)
    _, info = env.reset(seed=3)
    assert (info["north"], info["east"], info["leg"]) == (0.0, 0.0, 0.0)
    assert info["ordered_course"] == pytest.approx(0.0)
    speed = env.config.ship.speed
    rng = np.random.default_rng(0)
    north = east = 0.0
    for _ in range(20):
        psi0, y0 = info["true_heading"], info["cross_track"]
        obs, reward, _, _, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        # true_heading is wrapped: unwrap the step's turn
        dn, de = position_increment(psi0, psi0 + math.remainder(info["true_heading"] - psi0, 2 * math.pi),
                                    2.0, speed)
        north, east = north + float(dn), east + float(de) - 0.8 * 2.0  # from the east: sets west
        assert info["north"] == pytest.approx(north, abs=1e-9)
        assert info["east"] == pytest.approx(east, abs=1e-9)
        y1 = info["cross_track"]
        assert y1 == pytest.approx(east, abs=1e-9)  # the first leg runs north from (0, 0)
        cost = 0.5 * 2.0 * (y0**2 + y0 * y1 + y1**2) / 3.0 / 100.0**2
        assert info["cost_track"] == pytest.approx(cost, rel=1e-12)
        assert reward == -(info["cost_error"] + info["cost_rudder"]) - info["cost_track"]
        assert obs[6] == np.float32(y1 / 100.0) and obs[7] == np.float32(info["along_track"] / 100.0)
        assert obs[8] == np.float32((ROUTE.wheel_over_along_track(1000.0, env.track.reach)[0]
                                     - info["along_track"]) / 100.0)
        # the first leg: no turn onto it; a turn of 90 deg to starboard at its end
        assert tuple(obs[9:]) == (0.0, 1.0, 1.0, np.float32(math.cos(math.pi / 2)))


def test_legs_switch_at_the_wheel_over_point_and_waypoints_are_counted():
    """Steered by hand onto each leg's bearing, the ship leaves each leg where along-track reaches
    the leg's length less R tan(|dchi| / 2) + reach, and the ordered course follows."""
    radius, reach = 700.0, 100.0
    env = TrackKeepingEnv(route=ROUTE, current_speed=0.0, turn_radius=radius, reach=reach, dt=1.0,
                          episode_duration=3000.0, sea_state=envs.config.DEFAULT_SEA_STATE)
    obs, info = env.reset(seed=0)
    switch = ROUTE.wheel_over_along_track(radius, reach)
    legs_seen = [0]
    last_along = info["along_track"]
    for _ in range(2000):
        action = np.clip(-2.0 * (obs[0] + 20.0 * obs[1]), -1, 1).astype(np.float32).reshape(1)
        obs, _, _, _, info = env.step(action)
        leg = int(info["leg"])
        if leg != legs_seen[-1]:
            assert leg == legs_seen[-1] + 1
            # the switch happened in this step: the old leg's along-track passed its point in it
            assert last_along < switch[leg - 1] <= ROUTE.along_track(leg - 1, info["north"], info["east"])
            assert info["ordered_course"] == pytest.approx(ROUTE.bearing(leg))
            error = math.remainder(info["compass_heading"] - ROUTE.bearing(leg), 2 * math.pi)
            assert obs[0] == pytest.approx(error, abs=1e-6)
            legs_seen.append(leg)
        last_along = info["along_track"]
        along = float(ROUTE.along_track(leg, info["north"], info["east"]))
        assert last_along == pytest.approx(along, abs=1e-9)
        assert last_along < switch[leg] and info["waypoints_reached"] >= leg
    assert legs_seen == [0, 1, 2]
    assert info["waypoints_reached"] == 3.0  # past the last waypoint's perpendicular


def test_bad_track_keywords_name_themselves():
    with pytest.raises(ValueError, match="current_speed"):
        TrackKeepingEnv(current_speed=9.0)
    with pytest.raises(ValueError, match="current_speed"):
        TrackKeepingEnv(current_speed=-1.0)
    with pytest.raises(TypeError, match="route"):
        TrackKeepingEnv(route=[[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="scenario"):
        TrackKeepingEnv(route=ROUTE, scenario=envs.Scenario())
    with pytest.raises(ValueError, match="turn_radius"):
        TrackKeepingEnv(route=ROUTE, turn_radius=20000.0)
    with pytest.raises(ValueError, match="turn_radius"):
        TrackKeepingEnv(turn_radius=0.0)
    with pytest.raises(ValueError, match="hard over"):  # the Mariner turns on 603 m at full rudder
        TrackKeepingEnv(turn_radius=500.0)


def test_drawn_tracks_offsets_and_currents_lie_in_their_ranges():
    vec = TrackKeepingVectorEnv(num_envs=64, cross_track_offset=(-100.0, 50.0), current_speed=(0.2, 0.6),
                                current_from=(0.0, math.pi))
    _, info = vec.reset(seed=0)
    cross = info["cross_track"]
    assert (cross >= -100.0).all() and (cross <= 50.0).all() and np.ptp(cross) > 100.0
    vn, ve = vec._sim.current
    speed, towards = np.hypot(vn, ve), np.arctan2(ve, vn)
    assert (speed >= 0.2 - 1e-12).all() and (speed <= 0.6 + 1e-12).all()
    came = np.mod(towards + math.pi, 2 * math.pi)  # from within [0, pi]
    assert (came <= math.pi + 1e-9).all()
    # the track's bearing is the drawn ordered course, and the ship starts on the drawn heading
    np.testing.assert_array_equal(info["north"], 0.0)


def test_a_copied_environment_steps_as_the_original():
    import copy
    import pickle

    env = TrackKeepingEnv(route=ROUTE, current_speed=0.4)
    env.reset(seed=1)
    for a in (0.2, -0.1, 0.3):
        env.step(np.array([a], dtype=np.float32))
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    a = np.array([0.5], dtype=np.float32)
    out = env.step(a)
    for twin in twins:
        assert _equal(twin.step(a), out)
