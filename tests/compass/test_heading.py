"""Tests of compass.heading: the electronic compass in every mode against the vector simulation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rotations import r_level, r_nb, to_body, to_level

import compass
from compass import (
    MODES,
    EarthField,
    ElectronicCompass,
    Inclinometer,
    Magnetometer,
    ShipMagnetism,
    body_to_level_xyz,
    compass_heading,
    heading_calibrated,
    heading_gimballed,
    heading_strapdown,
    heading_tilt_compensated,
    ned_to_body,
    wrap_angle,
)

FIELD = EarthField.dipole(50.0, 18e-6, declination=0.12)
PERFECT = Magnetometer.perfect()
HEADINGS = np.linspace(-np.pi, np.pi, 72, endpoint=False)
GRID = np.meshgrid(HEADINGS, np.radians([-25.0, -5.0, 0.0, 10.0, 30.0]), np.radians([-8.0, 0.0, 4.0]),
                   indexing="ij")


def make(mode, magnetism=None, **kw):
    magnetism = ShipMagnetism.none() if magnetism is None else magnetism
    if mode == "calibrated" and "calibration" not in kw:
        kw["calibration"] = magnetism
    return ElectronicCompass(FIELD, magnetism, PERFECT, mode=mode, **kw)


@pytest.mark.parametrize("mode", ["gimballed", "tilt-compensated", "calibrated"])
def test_no_magnetism_no_deviation_at_any_attitude(mode):
    dev = make(mode).deviation(*GRID)
    assert dev.shape == GRID[0].shape
    np.testing.assert_allclose(dev, 0.0, atol=2e-15)


def test_strapdown_shows_the_pure_tilt_error():
    psi, roll, pitch = GRID
    dev = make("strapdown").deviation(psi, roll, pitch)
    # Expected: the heading of the body-axis horizontal components of the earth's field alone.
    b = to_body(FIELD.ned, psi, roll, pitch)
    expected = wrap_angle(psi - FIELD.declination + np.arctan2(b[..., 1], b[..., 0]))
    np.testing.assert_allclose(wrap_angle(dev - expected), 0.0, atol=1e-14)
    level = (roll == 0) & (pitch == 0)
    np.testing.assert_allclose(dev[level], 0.0, atol=2e-15)
    assert np.max(np.abs(dev[~level])) > np.radians(10)  # a 30 deg heel at 66 deg dip errs by tens of degrees
    # Rolled starboard down on north, the down-pointing field gains a starboard body component
    # Z sin(roll), the reading turns to port, and the deviation is +tan(dip) * roll (east): the J
    # formula's -J j cos z with J = -tan(dip), as for a sensor blind to the vertical field (k = -1).
    small = make("strapdown").deviation(0.0 + FIELD.declination, np.radians(1.0), 0.0)
    assert small == pytest.approx(FIELD.tan_dip * np.radians(1.0), rel=0.02)
    # Pitched bow up on east (zeta = 90 deg), the down field gains a body component -Z sin(pitch) on x:
    # the reading turns towards south and the deviation is -tan(dip) * pitch, the I formula's
    # +I i sin z with I = -tan(dip).
    east = make("strapdown").deviation(np.pi / 2 + FIELD.declination, 0.0, np.radians(1.0))
    assert east == pytest.approx(-FIELD.tan_dip * np.radians(1.0), rel=0.02)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=9, max_size=9),
       st.lists(st.floats(-20e-6, 20e-6), min_size=3, max_size=3))
def test_gimballed_equals_tilt_compensated_with_perfect_inclinometer(s, p):
    mag = ShipMagnetism(np.reshape(s, (3, 3)), p)
    a = make("gimballed", mag).heading(*GRID)
    b = make("tilt-compensated", mag).heading(*GRID)
    c = make("tilt-compensated", mag, inclinometer=Inclinometer()).heading(*GRID)
    np.testing.assert_allclose(wrap_angle(a - b), 0.0, atol=1e-12)
    np.testing.assert_array_equal(b, c)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=9, max_size=9),
       st.lists(st.floats(-10e-6, 10e-6), min_size=3, max_size=3))
def test_pipeline_equals_vector_simulation(s, p):
    """The compiled chain against docs/theory/heading.md written with stacked vectors and matrices."""
    mag = ShipMagnetism(np.reshape(s, (3, 3)), p)
    psi, roll, pitch = GRID
    b_total = to_body(FIELD.ned, psi, roll, pitch) @ (np.eye(3) + mag.soft).T + mag.hard
    level = to_level(b_total, roll, pitch)
    expected_tc = np.arctan2(-level[..., 1], level[..., 0])
    expected_sd = np.arctan2(-b_total[..., 1], b_total[..., 0])
    for mode, expected in (("tilt-compensated", expected_tc), ("gimballed", expected_tc),
                           ("strapdown", expected_sd)):
        got = make(mode, mag).heading(psi, roll, pitch)
        np.testing.assert_allclose(wrap_angle(got - expected), 0.0, atol=1e-12)
    # Calibrated with the true magnetism removes it exactly.
    np.testing.assert_allclose(make("calibrated", mag).deviation(psi, roll, pitch), 0.0, atol=1e-12)


def test_headings_in_range_and_declination():
    comp = make("tilt-compensated", ShipMagnetism.from_parameters(P=2e-6))
    h = comp.heading(*GRID)
    assert np.all(h >= -np.pi) and np.all(h < np.pi)
    true = comp.true_heading(*GRID)
    np.testing.assert_allclose(wrap_angle(true - h - FIELD.declination), 0.0, atol=1e-15)
    psi = 0.4
    assert make("gimballed").heading(psi, 0.0, 0.0) == pytest.approx(psi - FIELD.declination, abs=1e-15)
    assert comp.declination == FIELD.declination
    assert isinstance(make("gimballed").heading(0.3, 0.0, 0.0), float)


class _Block:
    """Answers a sensor's single normal(loc, scale, size) call from pre-drawn standard normals."""

    def __init__(self, z):
        self.z = z

    def normal(self, loc, scale, size):
        assert tuple(size) == self.z.shape
        return loc + scale * self.z


def test_a_ship_reads_the_same_bits_alone_in_small_batches_and_in_a_large_one():
    """Each attitude's heading is the compiled formula of its own numbers: the batch does not matter."""
    mag = ShipMagnetism.from_parameters(a=0.02, b=-0.01, c=0.03, d=0.015, e=-0.02, f=0.01, g=0.02, h=-0.01,
                                        k=0.05, P=1e-6, Q=-2e-6, R=3e-6)
    psi, roll, pitch = (g.ravel()[::7] for g in GRID)  # 155 attitudes: the numpy path
    n = psi.size
    sensor = Magnetometer(noise=0.1e-6, bias=(1e-7, -2e-7, 3e-7), matrix=np.eye(3) + 0.01, limit=60e-6,
                          resolution=1e-9)
    z = np.random.default_rng(5).standard_normal((3, n))
    for mode in MODES:
        batch = compass_heading(FIELD, mag, sensor, mode, psi, roll, pitch, _Block(z), roll + 0.01, pitch,
                                calibration=mag)
        for k in (1, 3, 8):  # batches of k
            parts = [compass_heading(FIELD, mag, sensor, mode, psi[i:i + k], roll[i:i + k], pitch[i:i + k],
                                     _Block(z[:, i:i + k]), roll[i:i + k] + 0.01, pitch[i:i + k],
                                     calibration=mag) for i in range(0, n - k + 1, k)]
            np.testing.assert_array_equal(np.concatenate(parts), batch[:len(parts) * k])
        scalar = compass_heading(FIELD, mag, sensor, mode, float(psi[3]), float(roll[3]), float(pitch[3]),
                                 _Block(z[:, 3]), float(roll[3]) + 0.01, float(pitch[3]), calibration=mag)
        assert np.shape(scalar) == () and scalar == batch[3]
    # The inclinometer too, with an accelerometer.
    incl = Inclinometer(roll_noise=0.01, pitch_noise=0.02, roll_bias=0.003, lever_arm=(20.0, 1.0, -12.0))
    w = np.random.default_rng(6).standard_normal((2, n))
    motion = dict(speed=np.full(n, 7.0), yaw_rate=np.linspace(-0.02, 0.02, n),
                  roll_acceleration=np.linspace(0.05, -0.05, n))
    big = compass.inclinometer_reading(incl, roll, pitch, _Block(w), **motion)
    for i in range(0, n - 2, 3):
        small = compass.inclinometer_reading(incl, roll[i:i + 3], pitch[i:i + 3], _Block(w[:, i:i + 3]),
                                             **{key: v[i:i + 3] for key, v in motion.items()})
        np.testing.assert_array_equal(small[0], big[0][i:i + 3])
        np.testing.assert_array_equal(small[1], big[1][i:i + 3])


def test_noise_reproducible_and_inclinometer_errors_enter():
    sensor = Magnetometer(noise=0.1e-6)
    comp = ElectronicCompass(FIELD, ShipMagnetism.none(), sensor,
                             Inclinometer(roll_noise=0.01, roll_bias=0.02))
    psi = np.linspace(0, 6, 50)
    a = comp.read(psi, 0.1, 0.0, np.random.default_rng(3))
    b = comp.read(psi, 0.1, 0.0, np.random.default_rng(3))
    np.testing.assert_array_equal(a.heading, b.heading)
    np.testing.assert_array_equal(a.roll, b.roll)
    assert a.roll.shape == a.pitch.shape == psi.shape
    assert np.mean(a.roll) == pytest.approx(0.12, abs=0.005)
    # A biased inclinometer gives the heeling-like error of levelling with the wrong roll.
    biased = ElectronicCompass(FIELD, ShipMagnetism.none(), PERFECT, Inclinometer(roll_bias=0.02))
    dev = biased.deviation(FIELD.declination, 0.0, 0.0)  # heading north, level
    assert dev == pytest.approx(-0.02 * FIELD.tan_dip, rel=0.02)
    # Gimballed mode ignores the inclinometer for the heading.
    gimb = ElectronicCompass(FIELD, ShipMagnetism.none(), PERFECT, Inclinometer(roll_bias=0.02), "gimballed")
    assert gimb.deviation(0.5, 0.1, 0.05) == pytest.approx(0.0, abs=1e-15)
    assert gimb.read(0.5, 0.1, 0.05).roll == pytest.approx(0.12)
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
        comp.heading(psi, 0.0, 0.0)


def test_magnetometer_errors_cause_deviation():
    sensor = Magnetometer(bias=(0.0, 1e-6, 0.0))
    comp = ElectronicCompass(FIELD, ShipMagnetism.none(), sensor, mode="gimballed")
    # A +y (starboard) offset on a level ship heading north turns the reading to port: deviation
    # zeta - zeta_c = +atan(1e-6 / H).
    assert comp.deviation(FIELD.declination, 0.0, 0.0) == pytest.approx(np.arctan(1e-6 / 18e-6), rel=1e-12)


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    (dict(mode="compensated"), ValueError, "mode must be one of"),
    (dict(mode="calibrated"), TypeError, "calibration must be a ShipMagnetism"),
    (dict(calibration=ShipMagnetism.none()), ValueError, "calibration is used only"),
    (dict(inclinometer="level"), TypeError, "inclinometer must be an Inclinometer"),
])
def test_bad_compass(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ElectronicCompass(FIELD, ShipMagnetism.none(), PERFECT, **kwargs)


def test_bad_compass_arguments():
    with pytest.raises(TypeError, match="field must be a EarthField"):
        ElectronicCompass(1.0, ShipMagnetism.none(), PERFECT)
    with pytest.raises(TypeError, match="magnetometer must be a Magnetometer"):
        ElectronicCompass(FIELD, ShipMagnetism.none(), None)
    comp = make("tilt-compensated")
    with pytest.raises(ValueError, match="psi must be finite"):
        comp.heading(np.array([0.0, np.nan]), 0.0, 0.0)
    with pytest.raises(ValueError, match="roll must be finite"):
        comp.heading(0.0, float("inf"), 0.0)
    with pytest.raises(ValueError, match="psi, roll, pitch must broadcast together"):
        comp.heading(np.zeros(3), np.zeros(4), 0.0)
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
        comp.heading(0.0, 0.0, 0.0, rng=42)


def test_one_ship_noise_path_against_vector_simulation():
    """One ship draws (3,) normals and adds them where a batch does."""
    mag = ShipMagnetism.from_parameters(a=0.02, b=-0.01, c=0.03, k=0.05, P=1e-6, Q=-2e-6, R=3e-6)
    sensor = Magnetometer(noise=0.3e-6, bias=(1e-7, -2e-7, 3e-7), matrix=np.eye(3) + 0.01)
    psi, roll, pitch = 0.7, 0.1, -0.03
    b = r_nb(psi, roll, pitch).T @ FIELD.ned @ (np.eye(3) + mag.soft).T + mag.hard
    m = sensor.matrix @ b + sensor.bias + np.random.default_rng(9).normal(0.0, 0.3e-6, 3)
    level = r_level(roll, pitch) @ m
    expected = np.arctan2(-level[1], level[0])
    for args in ((psi, roll, pitch), (np.array([psi]), np.array([roll]), np.array([pitch]))):
        got = compass_heading(FIELD, mag, sensor, "tilt-compensated", *args, np.random.default_rng(9))
        assert np.shape(got) == np.shape(args[0])
        assert np.ravel(got)[0] == pytest.approx(expected, abs=1e-14)
    # And an inclinometer's one-ship draws: (2,) standard normals scaled, roll first.
    incl = Inclinometer(roll_noise=0.01, pitch_noise=0.02)
    w = np.random.default_rng(4).normal(0.0, 1.0, 2)
    got = incl.measure(np.array([roll]), np.array([pitch]), np.random.default_rng(4))
    np.testing.assert_allclose([got[0][0], got[1][0]], [roll + 0.01 * w[0], pitch + 0.02 * w[1]], atol=1e-16)


def test_per_mode_functions_compose_to_the_pipeline():
    """Each mode's pure heading function, fed the stacked-vector simulation, gives compass_heading."""
    mag = ShipMagnetism.from_parameters(a=0.05, b=0.02, c=-0.03, d=-0.01, e=0.01, f=0.04, g=0.01, h=0.02,
                                        k=-0.05, P=2e-6, Q=1e-6, R=-3e-6)
    psi, roll, pitch = GRID
    b = to_body(FIELD.ned, psi, roll, pitch) @ (np.eye(3) + mag.soft).T + mag.hard
    level = to_level(b, roll, pitch)
    np.testing.assert_allclose(np.stack(body_to_level_xyz(*np.moveaxis(b, -1, 0), np.cos(roll), np.sin(roll),
                                                          np.cos(pitch), np.sin(pitch)), -1), level,
                               rtol=0, atol=3e-20)  # a few ulp of 50 uT: two ways of rounding
    m_roll, m_pitch = roll + 0.01, pitch - 0.02
    cases = {
        "gimballed": heading_gimballed(*np.moveaxis(level, -1, 0)),
        "strapdown": heading_strapdown(*np.moveaxis(b, -1, 0)),
        "tilt-compensated": heading_tilt_compensated(*np.moveaxis(b, -1, 0), m_roll, m_pitch),
        "calibrated": heading_calibrated(*np.moveaxis(b, -1, 0), m_roll, m_pitch, mag),
    }
    for mode, expected in cases.items():
        got = compass_heading(FIELD, mag, PERFECT, mode, psi, roll, pitch, None, m_roll, m_pitch, mag)
        np.testing.assert_allclose(wrap_angle(got - expected), 0.0, atol=1e-13)
        assert np.all(got >= -np.pi) and np.all(got < np.pi)
    # Calibrated with the true magnetism and the wrong roll: only the levelling error remains.
    earth = np.moveaxis(ned_to_body(FIELD.ned, psi, roll, pitch), -1, 0)
    only_levelling = heading_tilt_compensated(*earth, m_roll, m_pitch)
    np.testing.assert_allclose(cases["calibrated"], only_levelling, atol=1e-12)


class _PerShipMagnetism:
    """Per-ship Poisson terms, duck-typed as compass_heading documents (entries are arrays)."""

    def __init__(self, magnetisms):
        self.poisson_terms = tuple(tuple(np.array(v) for v in zip(*terms, strict=True))
                                   for terms in zip(*(m.poisson_terms for m in magnetisms), strict=True))
        self.is_none = False


def test_per_ship_magnetism_terms():
    mags = [ShipMagnetism.from_parameters(P=1e-6 * i, e=0.01 * i, k=0.02 * i) for i in range(3)]
    psi, roll, pitch = np.array([0.1, 1.0, -2.0]), np.array([0.05, -0.1, 0.2]), np.array([0.0, 0.02, -0.01])
    got = compass_heading(FIELD, _PerShipMagnetism(mags), PERFECT, "tilt-compensated", psi, roll, pitch)
    expected = [make("tilt-compensated", m).heading(psi[i], roll[i], pitch[i]) for i, m in enumerate(mags)]
    np.testing.assert_allclose(got, expected, atol=1e-15)
    # One ship with its terms as arrays of shape (1,): the result keeps shape (1,).
    one = compass_heading(FIELD, _PerShipMagnetism(mags[2:]), PERFECT, "tilt-compensated", psi[2:], roll[2:],
                          pitch[2:])
    assert one.shape == (1,) and one[0] == pytest.approx(expected[2], abs=1e-15)
    scalar = compass_heading(FIELD, _PerShipMagnetism(mags[2:]), PERFECT, "strapdown", 0.3, 0.0, 0.0)
    assert np.shape(scalar) == (1,)


def test_accelerometer_inclinometer_through_the_compass():
    """In a steady starboard turn an accelerometer inclinometer reads a port heel; levelling with it
    tilts the compass, and the error has the sign of a roll bias of -atan(U r / g)."""
    u, r = 8.0, 0.01
    accel = ElectronicCompass(FIELD, ShipMagnetism.none(), PERFECT, Inclinometer(lever_arm=(0.0, 0.0, 0.0)))
    biased = ElectronicCompass(FIELD, ShipMagnetism.none(), PERFECT,
                               Inclinometer(roll_bias=-np.arctan(u * r / 9.80665)))
    psi = np.linspace(-3, 3, 13)
    got = accel.read(psi, 0.0, 0.0, speed=u, yaw_rate=r)
    np.testing.assert_allclose(got.roll, -np.arctan(u * r / 9.80665), rtol=1e-12)
    np.testing.assert_allclose(accel.deviation(psi, 0.0, 0.0, speed=u, yaw_rate=r),
                               biased.deviation(psi, 0.0, 0.0), atol=1e-15)
    # Not turning: no error.
    np.testing.assert_allclose(accel.deviation(psi, 0.1, 0.02), 0.0, atol=1e-15)
    with pytest.raises(ValueError, match=r"speed must be finite \(m/s\)"):
        accel.heading(0.0, 0.0, 0.0, speed=float("nan"))
