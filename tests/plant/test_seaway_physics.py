"""The seaway: exact wave integration at any dt, roll damping, the roll envelope in a moderate sea.

Truths: the Van Loan exponential of the ship augmented with each wave component's oscillator (the
exact solution), a tight ODE solution of the nonlinear model, the same continuous trajectory seen
at every dt, Froude's extinction curve, and linear scaling where the model is linear.
"""

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from characteristic_ode import add_characteristic

import plant
from plant import presets, seaway
from plant.dynamics import continuous_model

STABLE = [n for n in presets.names() if presets.get(n).steering.directionally_stable]


def _linear(ship: plant.Ship) -> plant.Ship:
    """The ship without its quadratic roll damping and with its steering linearised: a linear ship."""
    return dataclasses.replace(ship, steering=ship.steering.linear_part(),
                               motions=dataclasses.replace(ship.motions, roll_damping_quadratic=0.0))


@pytest.mark.parametrize("name", presets.names())
@pytest.mark.parametrize("omega", [0.7, -0.3, 1e-9, 0.0, 4.0, 2 * math.pi / 0.5 * 3])
def test_step_gains_equal_the_augmented_exponential(name, omega):
    """G z over a step equals the exact response of [ship, wave oscillator], above Nyquist too."""
    ship = presets.get(name)
    a, b, bf = continuous_model(ship)
    h = 1.3
    w = (0.01, 0.02, 0.015)
    x = seaway.state_phasors(omega, *w, seaway.yaw_block(a, b), (a[4, 3], a[4, 4], a[4, 1], bf[4, 1]),
                             (a[6, 5], a[6, 6], bf[6, 2]))
    rot, e1 = seaway.rotation_and_integral(np.float64(omega), h)
    gains = seaway.step_gains(x, rot, e1, scipy.linalg.expm(a * h))
    theta0 = 0.4
    got = np.array([(g * np.exp(1j * theta0)).real for g in gains])
    m = np.zeros((9, 9))
    m[:7, :7] = a
    m[:7, 7] = bf[:, 0] * w[0]
    m[:7, 8] = bf[:, 1] * w[1] + bf[:, 2] * w[2]
    m[7, 8], m[8, 7] = -omega, omega  # [cos, sin]' of the phase
    e = scipy.linalg.expm(m * h)
    want = e[:7, 7] * math.cos(theta0) + e[:7, 8] * math.sin(theta0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def _sea_batch(ship, n_dirs=8, seeds=1, dt=1.0, hs=2.5, m=24, seed=3):
    seas = [plant.SeaState(hs, 8.0, direction=d) for d in np.radians(np.arange(0, 360, 360 / n_dirs))
            for _ in range(seeds)]
    batch = plant.ShipBatch.from_ship(ship, len(seas), dt)
    return seas, plant.sample_waves(seas, batch, np.random.default_rng(seed), m, course=0.0)


def _run(ship, comps, dt, duration, controller=None, ships=None, gain_dtype=seaway.GAIN_DTYPE):
    """States every 2 s (the instants all the dt share) of the ships of ``comps``, stepped with dt.

    ``controller(state)`` gives the rudder command, updated every 2 s and held in between (a PD
    sampled at one rate for every dt: the plant's integration is what the runs then compare).
    ``ships``: a sequence of ships instead of copies of ``ship``. ``gain_dtype``: the wave gains'
    storage (plant.wave_response).
    """
    n = comps.amplitude.shape[0]
    batch = plant.ShipBatch.from_ship(ship, n, dt) if ships is None else plant.ShipBatch.from_ships(ships, dt)
    resp = plant.wave_response(batch, comps, gain_dtype=gain_dtype)
    state = plant.initial_state(batch)
    every = round(2.0 / dt)
    out = []
    command = 0.0
    for k in range(round(duration / dt)):
        if controller is not None and k % every == 0:
            command = controller(state)
        state = plant.step(batch, state, command, waves=resp, time=k * dt, check=False)
        if (k + 1) % every == 0:
            out.append(np.array([state.roll, state.pitch, state.yaw_rate]))
    return np.array(out)  # (samples, 3, ships)


DTS = (0.25, 0.5, 1.0, 2.0)
"""The steps compared, s; the first is the reference. Every preset takes one substep up to 0.5 s and
more from 1 s on (plant.seaway.substeps). The corrector's error is second order in the substep, so
the 0.25 s reference's is about a quarter of the 0.5 s step's (measured on the fixture's ships, in
relative RMS and maxima against a 0.1 s run: 9e-4 at 0.25 s, at most 3.4e-3 at 0.5, 1 and 2 s,
against the 2 % bound), and a finer reference would only run the same one-substep path again, at
many more steps."""


@pytest.fixture(scope="module")
def motions_at_every_dt():
    """Roll, pitch and yaw rate every 2 s over 300 s at each dt of DTS, both steerings in one batch.

    Eight ships of each preset with the rudder amidships (the tanker, directionally unstable, left
    out) and eight of each with a PD holding the course, waves from every 45 deg. The ships of a
    batch are stepped independently (tests/plant/test_dynamics.py checks a batch of different ships
    against separate runs bit for bit), so one batch gives both cases at the price of one.

    Returns
    -------
    steering : ndarray of str, shape (ships,)
        "amidships" or "pd" per ship.
    runs : dict
        dt -> states, shape (samples, 3, ships).
    """
    import autopilot

    dirs = np.radians(np.arange(0, 360, 45))
    ships, seas, steering, gain, td = [], [], [], [], []
    for case, names in (("amidships", STABLE), ("pd", presets.names())):
        for name in names:
            ship = presets.get(name)
            if case == "pd":
                # an ideal gear: the command every 2 s is the rudder, so the rudder path is the same at
                # every dt (a rate-limited ramp that ends inside a step is held to first order, an
                # O(dt^2) difference that plant.dynamics documents and that is not what this test is
                # about); each ship's analytic optimum for lambda = 10: a calm PD whose rudder stays
                # inside its limits, so that the runs differ only by the plant's integration
                tuned = autopilot.tune(ship, weight=10.0)
                ship = dataclasses.replace(ship, gear=plant.SteeringGear.ideal())
            ships += [ship] * len(dirs)
            seas += [plant.SeaState(2.5, 8.0, direction=d) for d in dirs]
            steering += [case] * len(dirs)
            gain += [tuned.gain if case == "pd" else 0.0] * len(dirs)
            td += [tuned.derivative_time if case == "pd" else 0.0] * len(dirs)
    batch = plant.ShipBatch.from_ships(ships, 1.0)
    comps = plant.sample_waves(seas, batch, np.random.default_rng(3), 16, course=0.0)
    gain, td = np.array(gain), np.array(td)

    def controller(s):
        return -gain * (s.heading + td * s.yaw_rate)  # zero for the ships steered amidships

    runs = {dt: _run(None, comps, dt, 300.0, controller, ships) for dt in DTS}
    return np.array(steering), runs


@pytest.mark.parametrize("steering", ["amidships", "pd"])
def test_motions_do_not_depend_on_dt(steering, motions_at_every_dt):
    """RMS and maximum of roll, pitch and yaw rate at dt = 0.25 ... 2 s agree within 2 %: every preset,
    waves from every 45 deg, the rudder amidships (the tanker, directionally unstable, only steered) or a
    PD holding the course.

    All runs are compared at the instants they share (every 2 s), so the maxima are those of the
    same instants: the continuous motion is the same whatever the step.
    """
    cases, all_runs = motions_at_every_dt
    runs = {dt: got[:, :, cases == steering] for dt, got in all_runs.items()}
    ref = runs[DTS[0]]
    ref_rms = np.sqrt((ref**2).mean(axis=0))
    ref_max = np.abs(ref).max(axis=0)
    big = ref_rms > 1e-3 * ref_rms.max(axis=1, keepdims=True)  # leave out motions the sea does not excite
    for dt, got in runs.items():
        rms = np.sqrt((got**2).mean(axis=0))
        np.testing.assert_array_less(np.abs(rms - ref_rms)[big], 0.02 * ref_rms[big], err_msg=f"dt {dt}")
        np.testing.assert_array_less(np.abs(np.abs(got).max(axis=0) - ref_max)[big], 0.02 * ref_max[big],
                                     err_msg=f"dt {dt}")


def test_linear_ship_is_exact_at_any_dt():
    """Without a nonlinear term the motion at shared instants agrees to rounding, whatever dt (the gains
    unrounded, float64: the formulas' exactness)."""
    ship = _linear(presets.get("mariner"))
    _, comps = _sea_batch(ship, n_dirs=4)
    fine, coarse = (_run(ship, comps, dt, 200.0, gain_dtype=np.float64) for dt in (0.25, 2.0))
    np.testing.assert_allclose(coarse, fine, rtol=0, atol=1e-11)


def test_float32_gains_move_the_motion_by_their_rounding_only():
    """The gains as stored (float32) against unrounded (float64): every ship's roll, pitch and yaw rate
    over 200 s within 5e-7 of the motion's largest value (measured: at most 9.2e-8), at dt 0.25 and
    2 s, the nonlinear presets' too (the rounding is a relative 6e-8 a gain)."""
    for name in ("mariner", "frigate-9"):
        ship = presets.get(name)
        _, comps = _sea_batch(ship, n_dirs=4)
        for dt in (0.25, 2.0):
            rounded, exact = (_run(ship, comps, dt, 200.0, gain_dtype=g) for g in (np.float32, np.float64))
            scale = np.abs(exact).max(axis=0, keepdims=True)
            assert np.all(np.abs(rounded - exact) <= 5e-7 * scale), (name, dt)
            assert not np.array_equal(rounded, exact)  # the rounding is there


def test_wave_response_refuses_a_gain_type_other_than_float32_or_float64():
    ship = presets.get("mariner")
    batch, comps = plant.ShipBatch.from_ship(ship, 2, 1.0), _sea_batch(ship, n_dirs=2)[1]
    with pytest.raises(TypeError, match=r"gain_dtype must be numpy\.float32 or numpy\.float64, got"):
        plant.wave_response(batch, comps, gain_dtype=np.int32)
    assert plant.wave_response(batch, comps).gain_re.dtype == np.float32


def test_step_in_waves_matches_a_tight_ode_solution():
    """plant.step (dt 2 s, substeps, corrector) against DOP853 on the nonlinear model with the sinusoids."""
    ship = presets.get("zeefakkel")
    ideal = dataclasses.replace(ship, gear=plant.SteeringGear.ideal())
    comps = plant.sample_waves(plant.SeaState(2.5, 8.0, direction=math.radians(100)),
                               plant.ShipBatch.from_ship(ideal, 1, 2.0), np.random.default_rng(5), 12)
    a, b, bf = continuous_model(ideal)
    quad = ideal.motions.roll_damping_quadratic
    resp = plant.wave_response(plant.ShipBatch.from_ship(ideal, 1, 2.0), comps)
    delta = 0.05

    def rhs(t, x):
        f = resp.forcing(t)
        d = a @ x + b * delta + bf @ np.array([f.yaw[0], f.roll[0], f.pitch[0]])
        add_characteristic(d, x, ideal)
        d[4] += seaway.roll_quadratic_acceleration(x[4], quad)
        return d

    sol = scipy.integrate.solve_ivp(rhs, (0, 200), np.zeros(7), t_eval=2.0 * np.arange(101), rtol=1e-11,
                                    atol=1e-13, method="DOP853")
    for dt in (0.5, 2.0):
        batch = plant.ShipBatch.from_ship(ideal, 1, dt)
        r = plant.wave_response(batch, comps, gain_dtype=np.float64)  # (unrounded: the formulas' check)
        state = plant.initial_state(batch)
        got = []
        for k in range(round(200 / dt)):
            state = plant.step(batch, state, delta, waves=r, time=k * dt)
            if (k + 1) % round(2.0 / dt) == 0:
                got.append([state.heading[0], state.yaw_rate[0], state.roll[0], state.roll_rate[0],
                            state.pitch[0]])
        want = sol.y[[0, 1, 3, 4, 5], 1:].T
        scale = np.abs(want).max(axis=0)
        # pitch is exact; heading, rate (the Norrbin term) and roll (the quadratic damping) carry the
        # corrector's second-order error (substeps of T_phi / 12): under a per cent of their amplitude
        # after 50 roll periods
        np.testing.assert_array_less(np.abs(np.array(got) - want).max(axis=0) / scale,
                                     [1e-2, 1e-2, 1e-2, 1e-2, 1e-9])


def _free_decay(motions, amplitude, duration, dt=0.1):
    ship = dataclasses.replace(presets.get("mariner"), motions=motions)
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    state = plant.initial_state(batch)._replace(roll=np.array([amplitude]))
    roll = [amplitude]
    for _ in range(round(duration / dt)):
        state = plant.step(batch, state, 0.0)
        roll.append(state.roll[0])
    return np.array(roll)


def _distinct_motions() -> list[str]:
    """The first preset of each distinct roll and pitch model (the frigate's speeds share one)."""
    first: list[str] = []
    for name in presets.names():
        if all(presets.get(name).motions != presets.get(other).motions for other in first):
            first.append(name)
    return first


@pytest.mark.parametrize("name", _distinct_motions())
def test_free_roll_decay_gives_the_period_and_the_extinction_curve(name):
    """Free decay from 10 deg: the natural period, and the decrement pi zeta phi + (4/3) b phi^2 per swing.

    Sampled every 0.05 s (at least 140 samples a period): the parabolic interpolation of the extrema
    errs far less than the 1 % and 5 % compared.
    """
    m = presets.get(name).motions
    dt = 0.05
    roll = _free_decay(m, math.radians(10.0), 6 * m.roll_period, dt)
    # extrema by parabolic interpolation
    mag = np.abs(roll)
    k = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] > mag[2:])) + 1
    y0, y1, y2 = np.abs(roll[k - 1]), np.abs(roll[k]), np.abs(roll[k + 1])
    off = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    t = (k + off) * dt
    peaks = y1 - 0.25 * (y0 - y2) * off
    peaks = np.concatenate([[math.radians(10.0)], peaks])
    t = np.concatenate([[0.0], t])
    damped = m.roll_period / math.sqrt(1.0 - m.roll_damping**2)
    assert np.diff(t).mean() * 2 == pytest.approx(damped, rel=0.01)
    mean = 0.5 * (peaks[1:] + peaks[:-1])
    decrement = -np.diff(peaks)
    want = np.array([m.roll_decrement(a) for a in mean])
    np.testing.assert_allclose(decrement, want, rtol=0.05)
    assert m.roll_damping_quadratic > 0.0  # every preset damps roll quadratically


def test_synchronous_rolling_is_bounded_by_the_quadratic_damping():
    """Stern-quartering seas at the roll period: roll grows less than the waves with quadratic damping."""
    ship = presets.get("mariner")  # T_phi 15.2 s; waves from 135 deg meet it at about 14 s
    maxima = {}
    for label, s in (("quadratic", ship), ("linear", _linear(ship))):
        for hs in (1.25, 2.5):
            seas = [plant.SeaState(hs, 8.0, direction=math.radians(135.0))] * 3
            batch = plant.ShipBatch.from_ship(s, 3, 0.5)
            comps = plant.sample_waves(seas, batch, np.random.default_rng(11), 32, course=0.0)
            maxima[label, hs] = np.abs(_run(s, comps, 0.5, 1200.0)[:, 0]).max()
    assert maxima["linear", 2.5] / maxima["linear", 1.25] == pytest.approx(2.0, rel=1e-6)  # linear: scales
    assert maxima["quadratic", 2.5] / maxima["quadratic", 1.25] < 1.9
    assert maxima["quadratic", 2.5] < maxima["linear", 2.5]


def test_roll_excitation_scales_with_the_roll_slope_factor():
    """Beam seas on a linear ship: roll is proportional to the effective wave slope coefficient."""
    base = _linear(presets.get("mariner"))
    rms = []
    for r in (0.4, 0.8):
        ship = dataclasses.replace(base, motions=dataclasses.replace(base.motions, roll_slope_factor=r))
        seas = [plant.SeaState(2.5, 8.0, direction=math.radians(90.0))]
        batch = plant.ShipBatch.from_ship(ship, 1, 1.0)
        comps = plant.sample_waves(seas, batch, np.random.default_rng(2), 16)
        rms.append(np.sqrt((_run(ship, comps, 1.0, 300.0)[:, 0] ** 2).mean()))
    assert rms[1] / rms[0] == pytest.approx(2.0, rel=1e-9)


def test_roll_excitation_is_averaged_over_the_length():
    """In oblique seas the heeling moment is the beam-averaged slope times sin(X)/X, X = k L cos(mu) / 2."""
    ship = presets.get("mariner")
    batch = plant.ShipBatch.from_ship(ship, 1, 1.0)
    sea = plant.SeaState(2.5, 8.0, direction=math.radians(135.0))
    comps = plant.sample_waves(sea, batch, np.random.default_rng(0), 8, course=0.0)
    c = comps._coef
    mu = comps.direction - 0.0
    x = c["kl"] * np.cos(mu)
    want = c["roll"] * np.sin(mu) * plant.waves.box_factor(c["kb"] * np.sin(mu)) * np.sin(x) / x
    np.testing.assert_allclose(c["w_roll"], want, rtol=1e-12)


def test_every_preset_but_the_tanker_is_directionally_stable():
    """The envelope's 'directionally stable' presets: with the rudder fixed a yaw rate dies out.

    Linear part: the poles of r / delta in the left half plane (T > 0 with n1 = 1, or T1, T2 > 0). Norrbin
    models: n1 > 0 and n3 >= 0, so T r' = -(n1 r + n3 r^3) opposes every rate, however large.
    """
    assert STABLE == [n for n in presets.names() if n != "tanker"]
    for name in presets.names():
        st = presets.get(name).steering
        a, _ = st.linear_coefficients
        poles = np.linalg.eigvals(a)
        rate_poles = poles[np.abs(poles) > 1e-12]  # the heading's integrator aside
        assert (name in STABLE) == bool(np.all(rate_poles.real < 0)), name
        if isinstance(st, plant.NomotoFirstOrder) and name in STABLE:
            assert st.n1 > 0 and st.n3 >= 0 and st.T > 0, name


@pytest.mark.parametrize("name", STABLE)
def test_roll_in_a_moderate_sea_stays_in_the_envelope(name):
    """Rudder amidships, Hs 2.5 m, Tp 8 s, waves from every 30 deg, 3 seeds, 1200 s.

    Maximum roll below 10 deg for the Mariner (6.0 deg) and 20 deg for the frigates (13.8 to 16.8 deg).
    The 45 m zeefakkel rolls to 22.8 deg (22.3 in beam seas), and her bound is 30 deg: every roll period
    that published data for ships of her size allow (5.6 to 7.9 s: the IMO rolling period test's
    coefficients for ships up to 70 m, IMO Res. A.749(18) annex 3; the 51.5 m naval vessel of Blanke &
    Christensen 1993) lies under the steep part of this sea's wave slope (omega^4 S above half its peak
    from 0.94 to 1.78 omega_p), and of the damping the simplified Ikeda method (Kawahara, Maekawa & Ikeda
    2011) gives her hull only the largest bilge keels bring her under 20 deg (18.9 deg; moderate keels
    21 to 27, none 33, the naval vessel's damping 31). The evidence and the table: docs/theory/seaway.md,
    "The zeefakkel's roll".
    """
    ship = presets.get(name)
    dirs = np.radians(np.arange(0, 360, 30))
    seas = [plant.SeaState(2.5, 8.0, direction=d) for d in dirs for _ in range(3)]
    batch = plant.ShipBatch.from_ship(ship, len(seas), 1.0)
    comps = plant.sample_waves(seas, batch, np.random.default_rng(7), 32, course=0.0)
    roll_max = math.degrees(np.abs(_run(ship, comps, 1.0, 1200.0)[:, 0]).max())
    bound = 10.0 if name.startswith("mariner") else (30.0 if name == "zeefakkel" else 20.0)
    assert roll_max < bound


@pytest.mark.parametrize(("name", "low", "high"), [("mariner", 0.2, 6.0), ("frigate-9", 0.5, 4.0)])
def test_beam_sea_rms_roll_is_that_of_ships_of_this_size(name, low, high):
    """Beam seas Hs 2.5 m: RMS roll inside what ships operate in (NORDFORSK 1987: 6 deg merchant, 4 deg
    naval)."""
    ship = presets.get(name)
    seas = [plant.SeaState(2.5, 8.0, direction=math.radians(90.0))] * 4
    batch = plant.ShipBatch.from_ship(ship, 4, 1.0)
    comps = plant.sample_waves(seas, batch, np.random.default_rng(1), 32, course=0.0)
    rms = math.degrees(np.sqrt((_run(ship, comps, 1.0, 1200.0)[:, 0] ** 2).mean()))
    assert low < rms < high


@pytest.mark.parametrize(("field", "value", "match"), [
    ("roll_damping", -0.01, "roll_damping must be >= 0"),
    ("roll_damping", 1.0, r"roll_damping must be in \[0, 1\)"),
    ("roll_damping_quadratic", math.nan, "roll_damping_quadratic must be a finite number"),
    ("roll_damping_quadratic", -1.0, "roll_damping_quadratic must be >= 0"),
    ("roll_damping_quadratic", 50.0, r"roll_damping_quadratic must be in \[0, 5\]"),
    ("roll_period", 0.5, r"roll_period must be in \[1, 60\]"),
    ("roll_period", 40.0, "roll_period must imply a roll radius of gyration"),
    ("metacentric_height", 30.0, r"metacentric_height must be in \(0, beam"),
    ("pitch_damping", 3.0, r"pitch_damping must be in \[0, 2\]"),
])
def test_bad_roll_parameters_are_refused(field, value, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(presets.get("mariner").motions, **{field: value})


def test_equivalent_damping_round_trip():
    m = presets.get("mariner").motions
    a = math.radians(10.0)
    assert m.equivalent_roll_damping(a) == pytest.approx(0.10, rel=1e-12)
    b = plant.quadratic_roll_damping(m.equivalent_roll_damping(a), m.roll_damping, a)
    assert b == pytest.approx(m.roll_damping_quadratic, rel=1e-12)
    with pytest.raises(ValueError, match="equivalent must be >= linear"):
        plant.quadratic_roll_damping(0.01, 0.05, a)
