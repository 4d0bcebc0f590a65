"""The compiled step (envs/kernel.py) against the numpy functions it stands for.

One step of envs.cosim.CoSim from a random state must give: plant.step's state in the same waves
(plant.wave_response, exact over the step); compass.readings.compass_readings's three headings at the new
state with the step's normals (those of the ships' streams), bit for bit (both run compass's compiled
formulas); the angles, rate, cost, observation and info of the formulas in envs.cosim's docstring.
The parallel build must equal the serial one bit for bit.
"""

import contextlib
import copy
import dataclasses
import math
import zlib

import numpy as np
import pytest

import compass
import envs.cosim
import plant
from compass.frames import wrap_angle
from compass.readings import compass_readings
from envs import RateGyro, kernel, streams
from envs.config import CourseKeepingConfig, MagnetometerRangeWarning
from envs.cosim import INFO_KEYS, CoSim

SENSOR_ERRORS = {"noise": 2e-7, "bias": (1e-6, -2e-6, 5e-7), "resolution": 5e-8,
                 "matrix": [[1.02, 0.01, 0.0], [-0.01, 0.98, 0.02], [0.0, 0.03, 1.01]]}
def reading_normals(seed: int, episode: int, reading: int) -> np.ndarray:
    """The six normals of a reading by numpy alone: numpy's Philox at the reading's counter (numpy
    advances the counter before it draws: start one below), its doubles, Box-Muller in pairs."""
    words = []
    for part in (0, 1):
        counter = reading + (episode << 64) + (streams.READING << 128) + (part << 192)
        words.extend(np.random.Philox(counter=counter - 1, key=seed).random_raw(4).tolist())
    u = (np.array(words[:6], dtype=np.uint64) >> np.uint64(11)) * 2.0**-53
    radius = np.sqrt(-2.0 * np.log1p(-u[0::2]))
    angle = 2.0 * np.pi * u[1::2]
    return np.column_stack((radius * np.cos(angle), radius * np.sin(angle))).ravel()


CASES = {
    "default": {},
    "gimballed": {"heading_mode": "gimballed"},
    "strapdown-compass-rate": {"heading_mode": "strapdown", "rate_source": "compass"},
    "calibrated": {"heading_mode": "calibrated",
                   "calibration": compass.ShipMagnetism.from_parameters(a=0.02, b=0.01, e=-0.03, k=-0.05,
                                                                        P=2e-6, Q=-1e-6, R=3e-6)},
    "biased-inclinometer": {"inclinometer": compass.Inclinometer(roll_noise=0.003, pitch_noise=0.001,
                                                                 roll_bias=0.01, pitch_bias=-0.02)},
    "sensor-errors": {"magnetometer": compass.Magnetometer(**SENSOR_ERRORS),
                      "gyro": RateGyro(noise=1e-3, bias=2e-4)},
    # the default card's vertical field at the compass is about 62 uT: a 48 uT range clips it
    "saturated-sensor": {"magnetometer": compass.Magnetometer(**SENSOR_ERRORS, limit=4.8e-5)},
    "randomised-magnetism": {"randomise": True},
    "no-magnetism-no-noise": {"magnetism": compass.ShipMagnetism.none(),
                              "magnetometer": compass.Magnetometer.perfect(), "gyro": RateGyro.perfect(),
                              "inclinometer": compass.Inclinometer()},
    "accelerometer": {
        "ship": "mariner-first-order",
        "inclinometer": compass.Inclinometer(roll_noise=0.003, lever_arm=(20.0, 2.0, -15.0))},
    "gear-without-rate-limit": {"ship": dataclasses.replace(
        plant.presets.get("mariner"), gear=plant.SteeringGear(rudder_limit=0.6, rate_limit=math.inf))},
    "norrbin-lagged-gear": {"ship": "frigate-12"},
    "linear-roll-ideal-gear-dt-2": {"dt": 2.0, "ship": dataclasses.replace(
        plant.presets.get("mariner"), gear=plant.SteeringGear(rudder_limit=0.6, rate_limit=math.inf),
        motions=dataclasses.replace(plant.presets.get("mariner").motions, roll_damping_quadratic=0.0))},
    "substeps-dt-2": {"dt": 2.0, "ship": "zeefakkel"},
}


class _Magnetism:
    """Per-ship Poisson terms in the form compass_readings reads."""

    def __init__(self, poisson: np.ndarray) -> None:
        self.poisson_terms = (tuple(poisson[:, :9].T), tuple(poisson[:, 9:].T))
        self.is_none = False


def _random_state(sim: CoSim, rng: np.random.Generator) -> None:
    n = sim.n
    x = plant.ShipState(*sim._state)  # views of the simulation's state
    x.heading[:] = rng.uniform(-4.0, 4.0, n)  # some beyond +-pi: the wraps
    x.yaw_rate[:] = rng.uniform(-0.02, 0.02, n)
    if not isinstance(sim.config.ship.steering, plant.NomotoFirstOrder):
        x.yaw_aux[:] = rng.uniform(-0.01, 0.01, n)
    x.rudder[:] = rng.uniform(-0.5, 0.5, n)
    x.roll[:] = rng.uniform(-0.4, 0.4, n)
    x.roll_rate[:] = rng.uniform(-0.05, 0.05, n)
    x.pitch[:] = rng.uniform(-0.1, 0.1, n)
    x.pitch_rate[:] = rng.uniform(-0.02, 0.02, n)
    for field in sim._memory:
        field[:] = rng.uniform(-0.5, 0.5, n)
    sim.time[:] = rng.uniform(0.0, 500.0, n)
    sim._anchor_phases(np.arange(n))


def _hermite_cost(e0, r0, e1, r1, dt):
    """Integral of the squared cubic Hermite interpolant by 5-point Gauss-Legendre (exact for degree 6)."""
    nodes, weights = np.polynomial.legendre.leggauss(5)
    s = 0.5 * (nodes + 1.0)
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    e = (h00[:, None] * e0 + h10[:, None] * dt * r0 + h01[:, None] * e1 + h11[:, None] * dt * r1)
    return 0.5 * dt * (weights[:, None] * e**2).sum(axis=0)


@pytest.mark.parametrize("name", list(CASES))
def test_one_step_equals_the_numpy_composition(name):
    # the saturated sensor's configuration warns that its range clips the field
    clipping = name == "saturated-sensor"
    with pytest.warns(MagnetometerRangeWarning) if clipping else contextlib.nullcontext():
        cfg = CourseKeepingConfig.from_keywords(**CASES[name])
    n = 37
    sim = CoSim(cfg, n)
    sim.reset(np.arange(n), 100)
    _random_state(sim, np.random.default_rng(zlib.crc32(name.encode())))
    before = sim.ship
    time0 = sim.time.copy()
    last = np.array(sim._memory)
    readings = sim._readings.copy()
    action = np.random.default_rng(1).uniform(-1.3, 1.3, n)

    out = sim.step(action)

    # the ship: plant.step in the same waves, over the same step, bit for bit (the same compiled code;
    # tests/plant pins it to the continuous model)
    limit = cfg.ship.gear.rudder_limit
    expected = plant.step(sim.batch, before, np.clip(action, -1.0, 1.0) * limit, waves=sim.response,
                          time=time0)
    for field, a, b in zip(plant.ShipState._fields, sim.ship, expected, strict=True):
        if field.endswith("acceleration"):
            # sums that nearly cancel, evaluated from the phasors at t + dt (the simulation's are
            # computed afresh, plant.step's rotated): rounding relative to their terms
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max(), err_msg=field)
        else:
            np.testing.assert_array_equal(a, b, err_msg=field)
    # the phasors advanced to the new time
    theta = sim.response.frequency * sim.time[:, None] + sim.response.phase
    np.testing.assert_allclose(sim._z_re, np.cos(theta), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim._z_im, np.sin(theta), rtol=0, atol=1e-12)

    # the compass at the new state, with the numbers of the ships' streams (numpy's Philox)
    s = sim.ship
    z = np.array(sim._noise[:n])  # the step's normals (envs.elementary's log, cos, sin: numpy's to an ulp)
    want_z = np.array([reading_normals(100 + i, 0, int(readings[i])) for i in range(n)])
    np.testing.assert_allclose(z, want_z, rtol=1e-15, atol=1e-16)
    np.testing.assert_array_equal(sim._readings, readings + 1)
    magnetism = _Magnetism(sim._poisson) if cfg.randomise.randomises_deviation else cfg.magnetism
    motion = {}
    if cfg.inclinometer.is_accelerometer:
        motion = {"speed": cfg.ship.speed, "yaw_rate": s.yaw_rate, "yaw_acceleration": s.yaw_acceleration,
                  "roll_acceleration": s.roll_acceleration, "pitch_acceleration": s.pitch_acceleration}
    noise = np.ascontiguousarray(z.T[:5])
    rd = compass_readings(cfg.field, magnetism, cfg.magnetometer, cfg.inclinometer, cfg.heading_mode,
                          s.heading, s.roll, s.pitch, noise, cfg.calibration, **motion)
    d = cfg.field.declination
    zc = rd.heading + d
    ref = sim.ordered_course
    heading = wrap_angle(zc)
    err = wrap_angle(s.heading - ref)
    if cfg.rate_source == "compass":
        rate = wrap_angle(zc - last[4]) / cfg.dt
    else:
        rate = s.yaw_rate + cfg.gyro.bias + cfg.gyro.noise * z[:, 5]
    e0, psi0, r0, d0 = last[0], last[1], last[2], last[3]  # kernel.Memory's fields
    cost_e = _hermite_cost(e0, r0, e0 + (s.heading - psi0), s.yaw_rate, cfg.dt)
    jumps = cfg.ship.gear.rudder_jumps
    cost_d = cfg.weight * cfg.dt * (s.rudder**2 if jumps else (d0 * d0 + d0 * s.rudder + s.rudder**2) / 3.0)
    want = {
        "time": time0 + cfg.dt, "true_heading": wrap_angle(s.heading), "ordered_course": ref,
        "true_error": err, "compass_heading": heading, "compass_error": wrap_angle(zc - ref),
        "deviation": wrap_angle((s.heading - d) - rd.heading_upright),
        "heeling_error": wrap_angle(rd.heading_noise_free - rd.heading_upright), "roll": s.roll,
        "pitch": s.pitch, "rudder": s.rudder, "cost_error": cost_e, "cost_rudder": cost_d,
    }
    for key in INFO_KEYS:
        if key.startswith("cost"):  # the Hermite rule against Gauss-Legendre: rounding only
            np.testing.assert_allclose(out.info[key], want[key], rtol=0, atol=1e-12 * np.abs(want[key]).max(),
                                       err_msg=key)
        elif key in ("time", "true_heading", "ordered_course", "true_error", "roll", "pitch", "rudder"):
            np.testing.assert_allclose(out.info[key], want[key], rtol=0, atol=1e-12, err_msg=key)  # the plant
        else:  # the compass: the same compiled formulas (compass.readings.three_headings, the wrap)
            np.testing.assert_array_equal(out.info[key], want[key], err_msg=key)
    np.testing.assert_array_equal(out.reward, -(out.info["cost_error"] + out.info["cost_rudder"]))
    values = [wrap_angle(zc - ref), rate, s.rudder, np.sin(heading), np.cos(heading), rd.roll]
    obs = np.clip(np.array(values).T, sim.obs_low, sim.obs_high)
    assert out.observation.dtype == np.float32
    np.testing.assert_allclose(out.observation, obs.astype(np.float32), rtol=1e-6, atol=1e-7)
    assert np.abs(out.observation - obs).max() < 1e-6  # float32 rounding only


def test_the_compiled_draws_are_the_streams_numbers():
    """kernel.draw gives each ship the normals of its own (key, episode, reading), then counts the reading."""
    n = 9
    seeds = [0, 1, 7, 2**64 - 1, 2**64, 2**127 + 12345, 3, 4, 5]
    keys = np.concatenate([streams.consecutive_keys(s, np.zeros(1, dtype=np.int64)) for s in seeds], axis=1)
    episodes = np.arange(n, dtype=np.uint64) * np.uint64(3)
    readings = np.arange(n, dtype=np.uint64) + np.uint64(2**40)
    rows = np.array([0, 2, 3, 5, 8])
    noise = np.full((len(rows), 6), np.nan)
    before = readings.copy()
    kernel.draw(1, rows, keys, episodes, readings, noise)
    for j, i in enumerate(rows):
        # the same words and uniforms (tests/envs/test_streams.py); envs.elementary's and numpy's log, cos
        # and sin may differ in the last bit
        want = reading_normals(seeds[i], int(episodes[i]), int(before[i]))
        np.testing.assert_allclose(noise[j], want, rtol=1e-15, atol=1e-16)
    counted = before.copy()
    counted[rows] += np.uint64(1)
    np.testing.assert_array_equal(readings, counted)


@pytest.mark.parametrize("keywords", [
    {}, {"ship": "mariner-first-order", "randomise": True,
         "inclinometer": compass.Inclinometer(lever_arm=(20.0, 2.0, -15.0))}])
def test_the_sensing_in_tiles_gives_each_ship_its_bits_alone(keywords, monkeypatch):
    """kernel._sense_span runs its ships tile after tile (_SENSE_TILE): a batch across tiles, sensed as one
    span, gives every ship the observation, info and memory it gets sensed alone (spans of one ship)."""
    from envs.layout import row_width

    monkeypatch.setenv("LUBBERLINE_THREADS", "serial")
    n = 2 * kernel._SENSE_TILE + 5
    sim = CoSim(CourseKeepingConfig.from_keywords(episode_steps=20, **keywords), n)
    sim.reset(np.arange(n), 11)
    for action in np.random.default_rng(2).uniform(-1.0, 1.0, (3, n)):
        sim.step(action)
    alone = copy.deepcopy(sim)
    results = []
    for copy_, chunks in ((sim, 1), (alone, n)):
        obs = np.empty((n, 6), dtype=np.float32)
        info = np.full((len(kernel.INFO_FIELDS), row_width(n)), np.nan)
        kernel.sense(chunks, copy_._work, copy_._all, True, obs, info)
        results.append((obs, info[:, :n], copy_._memory.copy()))
    for tiled, single in zip(*results, strict=True):
        assert np.isfinite(tiled).all()
        np.testing.assert_array_equal(tiled, single)


def test_the_benchmarks_restated_sensing_is_the_kernels(monkeypatch):
    """benchmarks/kernel_stages.py times the sensing's parts by restating kernel._sense_tile's stages
    (_sensing_upto); all of them run, it must give the kernel's sensing bit for bit, tiles included."""
    import importlib.util
    from pathlib import Path

    from envs.layout import row_width

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "kernel_stages.py"
    spec = importlib.util.spec_from_file_location("kernel_stages", script)
    stages = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(stages)
    monkeypatch.setenv("LUBBERLINE_THREADS", "serial")
    n = 2 * kernel._SENSE_TILE + 5
    sim = CoSim(CourseKeepingConfig.from_keywords(episode_steps=20), n)
    sim.reset(np.arange(n), 11)
    for action in np.random.default_rng(2).uniform(-1.0, 1.0, (3, n)):
        sim.step(action)
    restated = copy.deepcopy(sim)
    results = []
    for copy_, sense in ((sim, lambda w, r, o, i: kernel.sense(1, w, r, True, o, i)),
                         (restated, lambda w, r, o, i: stages._sensing_upto(3, w, r, o, i))):
        obs = np.empty((n, 6), dtype=np.float32)
        info = np.full((len(kernel.INFO_FIELDS), row_width(n)), np.nan)
        sense(copy_._work, copy_._all, obs, info)
        results.append((obs, info[:, :n], copy_._memory.copy()))
    for kernels, benchmarks in zip(*results, strict=True):
        assert np.isfinite(kernels).all()
        np.testing.assert_array_equal(benchmarks, kernels)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_components_take_the_headings_libm_fallback(bad):
    """Ships whose readings' components are not finite (a magnetometer of unlimited range, Poisson terms
    of a broken model: the configuration refuses them, so they are written into the co-simulation's own
    array) get compass.readings' headings, heading_of's libm fallback, which the compiled step runs only
    when its look finds such a component; every other ship's numbers are those of a run without them."""
    cfg = CourseKeepingConfig.from_keywords(magnetometer=compass.Magnetometer.perfect(), episode_steps=50)
    n, broken = 9, [2, 6]
    sim = CoSim(cfg, n)
    sim.reset(np.arange(n), 5)
    _random_state(sim, np.random.default_rng(4))
    clean = copy.deepcopy(sim)
    sim._poisson[2, 9] = bad  # P (T): the ship's field along its x axis
    sim._poisson[6, 0] = bad  # (I + S)_xx
    action = np.random.default_rng(5).uniform(-1.0, 1.0, n)
    out, want = sim.step(action), clean.step(action)

    s = sim.ship
    noise = np.ascontiguousarray(np.array(sim._noise[:n]).T[:5])
    rd = compass_readings(cfg.field, _Magnetism(sim._poisson), cfg.magnetometer, cfg.inclinometer,
                          cfg.heading_mode, s.heading, s.roll, s.pitch, noise, cfg.calibration)
    d = cfg.field.declination
    np.testing.assert_array_equal(out.info["compass_heading"], wrap_angle(rd.heading + d))
    np.testing.assert_array_equal(out.info["deviation"], wrap_angle((s.heading - d) - rd.heading_upright))
    np.testing.assert_array_equal(out.info["heeling_error"],
                                  wrap_angle(rd.heading_noise_free - rd.heading_upright))
    if math.isnan(bad):
        assert np.isnan(out.info["compass_heading"][broken]).all()
    else:  # libm's atan2 of infinite components (heading_of_finite alone gives other numbers there)
        assert np.isfinite(out.info["compass_heading"][broken]).any()
    fine = np.setdiff1d(np.arange(n), broken)
    np.testing.assert_array_equal(out.matrix[:, fine], want.matrix[:, fine])
    np.testing.assert_array_equal(out.observation[fine], want.observation[fine])


@pytest.mark.parametrize("keywords", [{}, {"ship": "mariner-first-order", "randomise": True}])
def test_parallel_build_equals_the_serial_one(keywords, monkeypatch):
    n = envs.cosim.PARALLEL_MIN + 3
    cfg = CourseKeepingConfig.from_keywords(episode_steps=7, **keywords)
    monkeypatch.setenv("LUBBERLINE_THREADS", "parallel")
    parallel = CoSim(cfg, n)
    monkeypatch.setenv("LUBBERLINE_THREADS", "serial")
    serial = CoSim(cfg, n)
    if not parallel._choice.possible:
        pytest.skip("numba has one thread (or this process one core) here")
    assert not serial._choice.possible
    rows = np.arange(n)
    runs = []
    for sim in (parallel, serial):
        outs = [sim.reset(rows, 7)]
        actions = np.random.default_rng(3).uniform(-1.0, 1.0, (10, n))
        outs.extend(sim.step(a) for a in actions)
        part = np.array([3, 4, 200, n - 1])
        outs.append(sim.reset(part))
        outs.append(sim.step(actions[0]))
        runs.append(outs)
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a.observation, b.observation)
        np.testing.assert_array_equal(a.matrix, b.matrix)


def test_the_single_env_draws_from_its_seeds_stream_not_from_np_random():
    """The simulation's numbers are the seed's stream (envs.streams): replacing or drawing from gymnasium's
    np_random between steps changes nothing, the seed does."""
    from envs import CourseKeepingEnv

    runs = []
    for meddle in (False, True):
        env = CourseKeepingEnv()
        env.reset(seed=0)
        env.step(np.zeros(1, dtype=np.float32))
        if meddle:
            env.np_random.random(100)
            env.np_random = np.random.default_rng(99)
        runs.append(env.step(np.zeros(1, dtype=np.float32))[0])
    other = CourseKeepingEnv()
    other.reset(seed=1)
    other.step(np.zeros(1, dtype=np.float32))
    np.testing.assert_array_equal(runs[1], runs[0])
    assert not np.array_equal(other.step(np.zeros(1, dtype=np.float32))[0], runs[0])


@pytest.mark.parametrize("n", [1, envs.cosim.PARALLEL_MIN])
def test_environments_copy_and_pickle_with_their_streams(n):
    import pickle

    from envs import CourseKeepingEnv, CourseKeepingVectorEnv

    env = CourseKeepingEnv() if n == 1 else CourseKeepingVectorEnv(num_envs=n)
    action = np.zeros(1 if n == 1 else (n, 1), dtype=np.float32)
    env.reset(seed=4)
    env.step(action)
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    expected = [env.step(action)[0] for _ in range(3)]
    for other in copies:
        np.testing.assert_array_equal([other.step(action)[0] for _ in range(3)], expected)


def _steps_of_a_large_batch(seed):
    from envs import CourseKeepingVectorEnv

    n = envs.cosim.PARALLEL_MIN
    env = CourseKeepingVectorEnv(num_envs=n, episode_steps=10)
    env.reset(seed=seed)
    return [env.step(np.full((n, 1), 0.3, dtype=np.float32))[0] for _ in range(3)]


def test_forked_processes_step_serially_with_the_same_numbers():
    """GNU OpenMP kills a forked child that starts threads after its parent did: the child steps serially."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    here = _steps_of_a_large_batch(5)  # this process has used the threads (when it has two)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        there = pool.submit(_steps_of_a_large_batch, 5).result(timeout=120)
    np.testing.assert_array_equal(np.array(there), np.array(here))
