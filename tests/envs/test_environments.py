"""The Gymnasium API of the environments: checkers, registration, seeding, vector-vs-sync equivalence.

The vector environment must equal gymnasium's SyncVectorEnv of single environments bit for bit
(observations, rewards, terminations, truncations and every info number, through autoresets and
partial resets), and at num_envs = 1 the single environment.
"""

import copy
import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from vector_of_one import assert_vector_of_one_equals_single
from vector_of_one import equal as _equal
from vector_of_one import rollout as _rollout

import compass
import envs
from envs import ENV_ID, INFO_KEYS, CourseKeepingEnv, CourseKeepingVectorEnv, Randomisation

MODES = [{"heading_mode": m} for m in envs.HEADING_MODES]
MODES[-1]["calibration"] = compass.ShipMagnetism.from_parameters(a=0.01, P=0.5e-6)


@pytest.mark.parametrize("keywords", [{}, *MODES], ids=["default", *envs.HEADING_MODES])
def test_checkers_pass_without_warnings(keywords):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(ENV_ID, **keywords)
        check_env(env.unwrapped)  # with the render check of both render modes (spec.make)
        env.close()
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("keywords", [{}, *MODES, {"sea_state": envs.ROUGH_SEA_STATE}],
                         ids=["default", *envs.HEADING_MODES, "rough"])
def test_sb3_checker_passes_without_warnings(keywords):
    # Stable-Baselines3's own checker (the rl extra; without it only gymnasium's checks run).
    checker = pytest.importorskip("stable_baselines3.common.env_checker", reason="stable-baselines3 is the "
                                  'optional extra [rl]: pip install "lubberline[rl]"')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        checker.check_env(CourseKeepingEnv(**keywords))
    assert [str(w.message) for w in caught] == []


def test_registration_make_and_make_vec():
    import importlib

    importlib.reload(envs)  # registering again must not fail or warn
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, CourseKeepingEnv)
    assert env.spec.max_episode_steps == envs.MAX_EPISODE_STEPS
    vec = gym.make_vec(ENV_ID, num_envs=16, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, CourseKeepingVectorEnv)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (16, 6) and obs.dtype == np.float32
    assert vec.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    assert not terminated.any() and not truncated.any()
    assert reward.shape == (16,) and reward.dtype == np.float64
    assert set(INFO_KEYS) <= set(info) and all(info[f"_{k}"].all() for k in INFO_KEYS)
    assert vec.unwrapped.max_episode_steps == 600


def test_rough_sea_id_is_the_default_env_in_a_rough_sea():
    from plant.sea_states import SEA_STATES  # the command line's named seas: "rough" is the same sea

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(envs.ROUGH_ENV_ID)
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []
    assert isinstance(env.unwrapped, CourseKeepingEnv)
    assert env.spec.max_episode_steps == envs.MAX_EPISODE_STEPS
    rough, default = env.unwrapped.config, gym.make(ENV_ID).unwrapped.config
    sea = rough.sea_state
    assert (sea.significant_height, sea.peak_period) == SEA_STATES["rough"] == (4.0, 10.0)
    assert sea == dataclasses.replace(envs.DEFAULT_SEA_STATE, significant_height=4.0, peak_period=10.0)
    assert default.sea_state == envs.DEFAULT_SEA_STATE != sea
    others = [f.name for f in dataclasses.fields(rough) if f.name != "sea_state"]
    assert [n for n in others if getattr(rough, n) != getattr(default, n)] == []
    # A keyword given to make overrides the registered one, as for any id.
    assert gym.make(envs.ROUGH_ENV_ID, sea_state=envs.DEFAULT_SEA_STATE).unwrapped.config.sea_state == \
        envs.DEFAULT_SEA_STATE
    # The same seed draws the same episode as the default env's, in higher waves: initial heading,
    # ordered course and the wave components' phases equal (the co-simulation's wave response).
    a, b = gym.make(ENV_ID).unwrapped, env.unwrapped
    _, info_a = a.reset(seed=4)
    _, info_b = b.reset(seed=4)
    for key in ("true_heading", "ordered_course"):
        assert info_a[key] == info_b[key]
    phase_a, phase_b = a._sim.response.phase, b._sim.response.phase
    assert phase_a.shape == (1, a.config.wave_components) and np.ptp(phase_a) > 1.0
    np.testing.assert_array_equal(phase_a, phase_b)


def test_rough_sea_id_vector_entry_point_equals_sync():
    n = 4
    vec = gym.make_vec(envs.ROUGH_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                       episode_steps=20)
    sync = gym.make_vec(envs.ROUGH_ENV_ID, num_envs=n, vectorization_mode="sync", episode_steps=20)
    assert isinstance(vec.unwrapped, CourseKeepingVectorEnv)
    assert vec.unwrapped.config.sea_state == envs.ROUGH_SEA_STATE
    actions = np.random.default_rng(4).uniform(-1, 1, (45, n, 1)).astype(np.float32)
    a = _rollout(vec, 3, actions)
    assert _equal(a, _rollout(sync, 3, actions))
    assert sum(bool(r[3].any()) for r in a[1:]) == 2  # through two autoresets
    # The rough sea rolls the ships more than the default's on the same seeds and actions.
    default = _rollout(gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                                    episode_steps=20), 3, actions)
    roll = [np.sqrt(np.mean([r[-1]["roll"] ** 2 for r in run[1:]])) for run in (a, default)]
    assert roll[0] > roll[1]


def test_single_env_step_types_and_truncation():
    env = CourseKeepingEnv(episode_steps=5)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and set(info) == set(INFO_KEYS)
    for k in range(5):
        obs, reward, terminated, truncated, info = env.step(np.array([2.0], dtype=np.float32))  # clipped
        assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
        assert all(type(v) is float for v in info.values())
        assert reward == -(info["cost_error"] + info["cost_rudder"])
        assert not terminated and truncated == (k == 4)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="action must hold one number"):
        env.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(RuntimeError, match="call reset"):
        CourseKeepingEnv().step(np.zeros(1, dtype=np.float32))


def test_same_seed_same_trajectory_different_seeds_differ():
    actions = [np.array([a], dtype=np.float32) for a in np.random.default_rng(0).uniform(-1, 1, 30)]
    a = _rollout(CourseKeepingEnv(randomise=True), 7, actions)
    b = _rollout(CourseKeepingEnv(randomise=True), 7, actions)
    c = _rollout(CourseKeepingEnv(randomise=True), 8, actions)
    assert _equal(a, b)
    assert not np.array_equal(a[-1][0], c[-1][0])
    assert a[0][1]["ordered_course"] != c[0][1]["ordered_course"]


VARIANTS = [
    {},
    {"rate_source": "compass", "heading_mode": "strapdown"},
    {"randomise": Randomisation.default(), "heading_mode": "gimballed"},
    {"inclinometer": compass.Inclinometer(roll_noise=0.003, pitch_bias=0.01, lever_arm=(20.0, 2.0, -15.0)),
     "ship": "mariner-first-order"},
    {"turn": envs.TurnReference(rate_of_turn=0.0087), "course_schedule": ((12.0, 1.0), (15.0, -2.0))},
]


@pytest.mark.parametrize(("keywords", "episode", "steps"),
                         [(v, 20, 45) for v in VARIANTS] + [({}, 70, 145)],
                         ids=["default", "compass-rate", "randomised", "accelerometer", "turn",
                              "long-episodes"])
def test_vector_env_equals_sync_vector_env(keywords, episode, steps):
    n = 5 if episode < 64 else 3
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", episode_steps=episode,
                       **keywords)
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", episode_steps=episode, **keywords)
    actions = np.random.default_rng(1).uniform(-1.3, 1.3, (steps, n, 1)).astype(np.float32)
    a = _rollout(vec, 11, actions)
    b = _rollout(sync, 11, actions)
    assert sum(bool(r[3].any()) for r in a[1:]) == 2  # two truncations, hence two autoresets, in the run
    for x, y in zip(a, b, strict=True):
        assert _equal(x, y)


def test_vector_env_with_one_ship_equals_the_single_env():
    vec = CourseKeepingVectorEnv(num_envs=1, episode_steps=15, randomise=True)
    single = CourseKeepingEnv(episode_steps=15, randomise=True)
    assert_vector_of_one_equals_single(vec, single, INFO_KEYS)


def test_partial_reset_equals_sync_and_clears_pending_autoreset():
    n = 4
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", episode_steps=6)
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", episode_steps=6)
    actions = np.random.default_rng(3).uniform(-1, 1, (12, n, 1)).astype(np.float32)
    assert _equal(vec.reset(seed=0), sync.reset(seed=0))
    mask = np.array([True, False, True, False])
    for k, a in enumerate(actions):
        assert _equal(vec.step(a), sync.step(a))
        if k in (2, 5):  # at k = 5 every ship has just truncated: the mask clears two autoresets
            r_v = vec.reset(options={"reset_mask": mask.copy()})
            r_s = sync.reset(options={"reset_mask": mask.copy()})
            assert _equal(r_v, r_s)
            assert not r_v[1]["_time"][1] and r_v[1]["_time"][0]
    # A partial reset with a seed seeds the masked ships as sync does (seed + i).
    assert _equal(vec.reset(seed=9, options={"reset_mask": mask.copy()}),
                  sync.reset(seed=9, options={"reset_mask": mask.copy()}))
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.ones(3, dtype=bool)})


def test_vector_env_errors():
    vec = CourseKeepingVectorEnv(num_envs=3)
    with pytest.raises(RuntimeError, match="call reset"):
        vec.step(np.zeros((3, 1), dtype=np.float32))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions must hold 3 numbers"):
        vec.step(np.zeros((2, 1), dtype=np.float32))
    for bad in (np.inf, -np.inf, np.nan):  # (found from the actions' minimum and maximum)
        with pytest.raises(ValueError, match="actions must be finite"):
            vec.step(np.array([[0.0], [bad], [0.0]], dtype=np.float32))
        with pytest.raises(ValueError, match="actions must be finite"):
            vec.step(np.array([[bad], [0.5], [-0.5]], dtype=np.float32))
    with pytest.raises(ValueError, match="seed must be None, an int or a list of 3"):
        vec.reset(seed=[1, 2])
    fresh = CourseKeepingVectorEnv(num_envs=2)
    with pytest.raises(ValueError, match="the first reset must reset every sub-environment"):
        fresh.reset(options={"reset_mask": np.array([True, False])})


def test_rgb_array_frames_headless_and_human_mode_without_display():
    env = CourseKeepingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.5], dtype=np.float32))
    frame = env.render()
    assert frame.shape == (320, 640, 3) and frame.dtype == np.uint8
    assert frame.min() < 100 and frame.max() > 200  # something was drawn on the white figure
    env.step(np.array([-1.0], dtype=np.float32))
    assert not np.array_equal(frame, env.render())  # the ship moved
    env.close()
    env.close()
    vec = CourseKeepingVectorEnv(num_envs=3, render_mode="rgb_array")
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 3 and all(f.shape == (320, 640, 3) for f in frames)
    assert not np.array_equal(frames[0], frames[1])  # three ships on their own headings
    one = CourseKeepingEnv(render_mode="rgb_array")
    one.reset(seed=1)  # sub-environment 1 was seeded 0 + 1
    assert np.array_equal(one.render(), frames[1])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        human = CourseKeepingEnv(render_mode="human")  # the test machine has no display: Agg
        human.reset(seed=0)
        human.step(np.zeros(1, dtype=np.float32))
        assert human.render() is None
        human.close()
    assert [str(w.message) for w in caught] == []


def test_changing_returned_arrays_does_not_change_the_simulation():
    # The vector env hands out some of the simulation's arrays without copying them (those it makes
    # anew each step); scribbling over everything it returns must leave the trajectory as it was.
    actions = np.random.default_rng(4).uniform(-1, 1, (14, 3, 1)).astype(np.float32)
    ref = _rollout(CourseKeepingVectorEnv(num_envs=3, episode_steps=5), 2, actions)
    env = CourseKeepingVectorEnv(num_envs=3, episode_steps=5)
    got = []

    def keep_and_scribble(out):
        got.append(copy.deepcopy(out))
        arrays = [x for x in (*out[:-1], *out[-1].values()) if isinstance(x, np.ndarray)]
        for x in arrays:
            if x.dtype == np.bool_:
                np.logical_not(x, out=x)
            else:
                x[...] = np.nan

    keep_and_scribble(env.reset(seed=2))
    for a in actions:
        keep_and_scribble(env.step(a))
    assert _equal(ref, got)


@pytest.mark.parametrize("numbers", [
    {},  # a real state (below), and the widest texts the numbers can make:
    {"time": 35999.0, "true_heading": -0.001, "compass_heading": 6.28, "ordered_course": -3.1,
     "rudder": -0.6109, "deviation": -0.5, "heeling_error": -0.5, "roll": -1.5},
])
def test_rgb_array_frame_keeps_its_text_inside_and_off_the_panels(numbers):
    from envs.render import Renderer

    env = CourseKeepingEnv(render_mode="rgb_array")
    _, info = env.reset(seed=3)
    renderer = Renderer()
    frame = renderer.draw({**info, **numbers})
    assert frame.shape == (320, 640, 3)
    figure = renderer.figure
    drawn = figure.canvas.get_renderer()
    status = renderer.status.get_window_extent(drawn)
    assert renderer.status.get_text().count("\n") == 1
    for text in (renderer.status, renderer.plan.title, renderer.card.title):
        box = text.get_window_extent(drawn)
        assert 2 <= box.x0 and box.x1 <= 638 and 2 <= box.y0 and box.y1 <= 318, (text.get_text(), box)
    for ax in (renderer.plan, renderer.card):
        panel = ax.get_window_extent(drawn)
        assert status.y1 < panel.y0  # the status lines are under the panels
        assert ax.title.get_window_extent(drawn).y0 >= panel.y1
    # The frame's outermost rows and columns are the figure's white background: nothing reaches the edges.
    for edge in (frame[0], frame[-1], frame[:, 0], frame[:, -1]):
        assert (edge == 255).all()


def test_record_video_writes_the_episode(tmp_path):
    # gymnasium's RecordVideo writes with moviepy (not in the rl extra: pip install "moviepy>=2.1").
    pytest.importorskip("moviepy")
    from moviepy import VideoFileClip

    env = gym.wrappers.RecordVideo(gym.make(ENV_ID, render_mode="rgb_array", episode_steps=6),
                                   video_folder=str(tmp_path / "videos"),
                                   episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    truncated = False
    while not truncated:
        _, _, _, truncated, _ = env.step(np.full(1, 0.3, dtype=np.float32))
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    with VideoFileClip(str(video)) as clip:
        assert tuple(clip.size) == (640, 320) and clip.fps == env.metadata["render_fps"] == 1
        assert round(clip.duration * clip.fps) == 7  # the reset's frame and the six steps'
