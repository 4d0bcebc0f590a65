"""Tests of compass.swing: four-heading method, least squares, single-heading B and C.

Every reading is simulated with the full vector chain of the compass package:
attitude -> earth's field in body axes (EarthField.body) -> Poisson
(ShipMagnetism.apply) -> magnetometer (Magnetometer.measure).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from compass import wrap_angle
from compass.field import EarthField
from compass.heading import ElectronicCompass
from compass.magnetism import ShipMagnetism
from compass.sensors import Magnetometer
from compass.swing import (
    MIN_SAMPLES,
    PARAMETER_NAMES,
    PoorlyConditionedSwingWarning,
    PoorlyFittedSwingWarning,
    SwingFit,
    UnidentifiableSwingError,
    four_heading,
    four_heading_covariance,
    least_squares,
    parameter_vector,
    single_heading_bc,
)

HAMBURG = EarthField(18e-6, 46e-6, math.radians(3.0))
LISBON = EarthField(27e-6, 33e-6, math.radians(-2.0))
CARDINALS = np.radians([0.0, 90.0, 180.0, 270.0, 0.0])


def ship(seed: int = 0, scale: float = 0.05, hard: float = 3e-6) -> ShipMagnetism:
    rng = np.random.default_rng(seed)
    return ShipMagnetism(rng.normal(0.0, scale, (3, 3)), rng.normal(0.0, hard, 3))


def simulate(field: EarthField, magnetism: ShipMagnetism, zeta, roll, pitch,
             magnetometer: Magnetometer | None = None, rng=None):
    """(earth field in body axes, measured field) for magnetic headings zeta and attitudes, T."""
    psi = np.asarray(zeta, dtype=float) + field.declination
    b = field.body(psi, roll, pitch)
    bp = magnetism.apply(b)
    return b, (bp if magnetometer is None else magnetometer.measure(bp, rng))


def four_heading_readings(field, magnetism, heel, magnetometer=None, rng=None):
    roll = np.array([0.0, 0.0, 0.0, 0.0, heel])
    return simulate(field, magnetism, CARDINALS, roll, 0.0, magnetometer, rng)[1]


def swing_with_heel(field, n_headings=36, heel_deg=5.0):
    """Magnetic headings every 360/n deg, heeled alternately to starboard and port."""
    zeta = np.radians(np.arange(n_headings) * 360.0 / n_headings)
    roll = np.radians(heel_deg) * np.where(np.arange(n_headings) % 2 == 0, 1.0, -1.0)
    return zeta, roll


soft_matrices = st.lists(st.floats(-0.1, 0.1), min_size=9, max_size=9).map(lambda v: np.reshape(v, (3, 3)))
hard_vectors = st.lists(st.floats(-10e-6, 10e-6), min_size=3, max_size=3).map(np.array)


# ------------------------------------------------------------------------------------------------
# four_heading
# ------------------------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(soft=soft_matrices, hard=hard_vectors, h=st.floats(8e-6, 40e-6),
       z=st.floats(5e-6, 60e-6), z_sign=st.sampled_from([-1.0, 1.0]),
       heel_deg=st.floats(2.0, 25.0), heel_sign=st.sampled_from([-1.0, 1.0]),
       declination=st.floats(-0.5, 0.5))
def test_four_heading_recovers_all_twelve_parameters(soft, hard, h, z, z_sign, heel_deg, heel_sign,
                                                     declination):
    field = EarthField(h, z_sign * z, declination)
    truth = ShipMagnetism(soft, hard)
    heel = heel_sign * math.radians(heel_deg)
    est = four_heading(four_heading_readings(field, truth, heel), h, z_sign * z, heel)
    assert isinstance(est, ShipMagnetism)
    np.testing.assert_allclose(est.soft, soft, rtol=0, atol=1e-9)
    np.testing.assert_allclose(est.hard, hard, rtol=0, atol=1e-9 * field.total)


def test_four_heading_source_misprints_fail_and_corrections_hold():
    # docs/theory/swing.md: the source prints e for 1 + e in f and drops the -1 in k. With the
    # misprinted formulas the noise-free readings give f off by Z sin(alpha) / (Z (cos alpha - 1))
    # (about -2/alpha) and k off by +1; the corrected ones recover both.
    truth = ship(3)
    heel = math.radians(5.0)
    r = four_heading_readings(HAMBURG, truth, heel)
    big_h, big_z = HAMBURG.horizontal, HAMBURG.vertical
    est = four_heading(r, big_h, big_z, heel)
    denom = big_z * (math.cos(heel) - 1.0)
    f_misprint = ((r[4, 1] - r[0, 1]) - est.soft[1, 1] * big_z * math.sin(heel)) / denom
    k_misprint = ((r[4, 2] - r[0, 2]) - est.soft[2, 1] * big_z * math.sin(heel)) / denom
    assert f_misprint - truth.soft[1, 2] == pytest.approx(math.sin(heel) / (math.cos(heel) - 1.0), rel=1e-9)
    assert abs(f_misprint - truth.soft[1, 2]) > 20.0
    assert k_misprint - truth.soft[2, 2] == pytest.approx(1.0, rel=1e-9)
    assert est.soft[1, 2] == pytest.approx(truth.soft[1, 2], abs=1e-12)
    assert est.soft[2, 2] == pytest.approx(truth.soft[2, 2], abs=1e-12)


def test_four_heading_heeled_step_conditioning_at_5_deg_is_order_one():
    """Pin the documented conditioning: 0.1 uT noise moves c, f, k by order one at 5 deg heel."""
    heel, sigma = math.radians(5.0), 0.1e-6
    big_h, big_z = HAMBURG.horizontal, HAMBURG.vertical
    cov = four_heading_covariance(big_h, big_z, heel, sigma)
    std = np.sqrt(np.diag(cov))
    leading = sigma * math.sqrt(2.0) / (big_z * (1.0 - math.cos(heel)))
    assert leading == pytest.approx(0.808, abs=1e-3)
    for name in "cfk":
        i = PARAMETER_NAMES.index(name)
        # The leading-order formula misses only the small share of b, e, h's noise (some 1 %).
        assert std[i] == pytest.approx(leading, rel=0.02)
        assert 0.5 < std[i] < 1.5
    for name in "abdegh":
        assert std[PARAMETER_NAMES.index(name)] == pytest.approx(sigma / (math.sqrt(2.0) * big_h), rel=1e-9)
    for name in "PQR":  # p inherits Z times the error of c, f, k: tens of uT
        assert std[PARAMETER_NAMES.index(name)] > 30e-6

    # Monte Carlo over seeds through the full simulation agrees with the exact propagation.
    truth = ship(1)
    magnetometer = Magnetometer(noise=sigma, limit=math.inf)
    n_seeds = 3000
    est = np.array([
        parameter_vector(four_heading(
            four_heading_readings(HAMBURG, truth, heel, magnetometer, np.random.default_rng(seed)),
            big_h, big_z, heel))
        for seed in range(n_seeds)
    ])
    mc_std = est.std(axis=0, ddof=1)
    # Sample variance / variance ~ chi2(n-1)/(n-1): a two-sided 1e-4 band for each parameter.
    lo, hi = (math.sqrt(stats.chi2.ppf(q, n_seeds - 1) / (n_seeds - 1)) for q in (0.5e-4, 1 - 0.5e-4))
    ratio = mc_std / std
    assert np.all((lo < ratio) & (ratio < hi)), ratio
    # Unbiased (the estimator is affine): the mean is within 4 standard errors of the truth.
    assert np.all(np.abs(est.mean(axis=0) - parameter_vector(truth)) < 4.0 * std / math.sqrt(n_seeds))


@pytest.mark.parametrize("heel_deg", [-10.0, 2.0, 5.0, 20.0])
def test_four_heading_covariance_of_c_f_k_in_closed_form(heel_deg):
    # c = ((X'r - X'0) - b Z sin(alpha)) / (Z (cos alpha - 1)) with b = (X'270 - X'90)/(2H), all
    # readings independent: var(c) = sigma^2 (2 + Z^2 sin^2(alpha) / (2 H^2)) / (Z (1 - cos alpha))^2,
    # and the same for f (through e) and k (through h).
    big_h, big_z, sigma, heel = 25e-6, -30e-6, 1e-7, math.radians(heel_deg)
    cov = four_heading_covariance(big_h, big_z, heel, sigma)
    expected = sigma * math.sqrt(2.0 + (big_z * math.sin(heel)) ** 2 / (2.0 * big_h**2)) \
        / (abs(big_z) * (1.0 - math.cos(heel)))
    for name in "cfk":
        i = PARAMETER_NAMES.index(name)
        assert math.sqrt(cov[i, i]) == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(cov, cov.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(cov) > -1e-12 * np.max(np.abs(cov)))


def test_heel_on_east_heading_conditions_far_better():
    # docs/theory/swing.md: heeled at 090 the body z-component changes to first order (H sin alpha)
    # rather than by Z (1 - cos alpha). Same five positions as the four-heading method, 8 noisy
    # samples each, fitted by least squares: the standard errors of c, f, k shrink several-fold.
    truth, heel, sigma = ship(6), math.radians(5.0), 0.1e-6
    sensor = Magnetometer(noise=sigma, limit=math.inf)
    roll = np.repeat([0.0, 0.0, 0.0, 0.0, heel], 8)
    se = {}
    for heeled_heading in (0.0, 90.0):
        zeta = np.repeat(np.radians([0.0, 90.0, 180.0, 270.0, heeled_heading]), 8)
        b, m = simulate(HAMBURG, truth, zeta, roll, 0.0, sensor, np.random.default_rng(21))
        se[heeled_heading] = least_squares(b, m).standard_errors
    for name in "cfk":
        i = PARAMETER_NAMES.index(name)
        assert se[90.0][i] < se[0.0][i] / 4.0


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"readings": np.zeros((4, 3))}, ValueError, r"readings must have shape \(5, 3\).*\(4, 3\)"),
        ({"readings": np.zeros((5, 2))}, ValueError, r"readings must have shape \(5, 3\)"),
        ({"readings": np.full((5, 3), np.nan)}, ValueError, "readings must be finite"),
        ({"readings": "north"}, TypeError, "readings must be an array"),
        ({"horizontal": 0.0}, ValueError, "horizontal must be > 0"),
        ({"horizontal": math.inf}, ValueError, "horizontal must be a finite"),
        ({"vertical": 0.0}, ValueError, "vertical must be non-zero"),
        ({"heel": 0.0}, ValueError, "heel must lie in"),
        ({"heel": 2.0}, ValueError, "heel must lie in"),
        ({"heel": "5 deg"}, TypeError, "heel must be a real number"),
    ],
)
def test_four_heading_bad_input(kwargs, exc, match):
    args = {"readings": np.ones((5, 3)) * 1e-5, "horizontal": 18e-6, "vertical": 46e-6, "heel": 0.1}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        four_heading(**args)


def test_four_heading_covariance_bad_noise():
    with pytest.raises(ValueError, match="noise must be >= 0"):
        four_heading_covariance(18e-6, 46e-6, 0.1, -1e-7)


# ------------------------------------------------------------------------------------------------
# least_squares
# ------------------------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(soft=soft_matrices, hard=hard_vectors, heel_deg=st.floats(2.0, 20.0))
def test_least_squares_recovers_s_and_p_noise_free(soft, hard, heel_deg):
    truth = ShipMagnetism(soft, hard)
    zeta, roll = swing_with_heel(HAMBURG, 12, heel_deg)
    b1, m1 = simulate(HAMBURG, truth, zeta, roll, np.radians(2.0) * np.cos(zeta))
    b2, m2 = simulate(LISBON, truth, zeta, 0.0, 0.0)
    fit = least_squares(np.concatenate([b1, b2]), np.concatenate([m1, m2]))
    assert isinstance(fit, SwingFit)
    np.testing.assert_allclose(fit.magnetism.soft, soft, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fit.magnetism.hard, hard, rtol=0, atol=1e-9 * HAMBURG.total)
    assert fit.dof == 24 - 4
    assert np.all(fit.standard_errors < 1e-9)
    assert fit.lumped == ()


def test_least_squares_absorbs_sensor_bias_and_misalignment():
    # The fit estimates what lies between the earth's field and the reading: M (I + S) - I and M p + bias.
    truth = ship(5)
    matrix = np.array([[1.01, 0.004, -0.002], [-0.003, 0.99, 0.001], [0.002, 0.005, 1.02]])
    bias = np.array([0.4e-6, -0.2e-6, 0.3e-6])
    sensor = Magnetometer(bias=bias, matrix=matrix, limit=math.inf)
    zeta, roll = swing_with_heel(HAMBURG, 18, 8.0)
    b, m = simulate(HAMBURG, truth, zeta, roll, 0.0, sensor)
    fit = least_squares(b, m)
    np.testing.assert_allclose(fit.magnetism.soft, matrix @ (np.eye(3) + truth.soft) - np.eye(3), atol=1e-12)
    np.testing.assert_allclose(fit.magnetism.hard, matrix @ truth.hard + bias, atol=1e-17)


def test_level_swing_at_one_place_is_refused_naming_the_lumped_parameters():
    truth = ship(2)
    zeta = np.radians(np.arange(0.0, 360.0, 10.0))
    b, m = simulate(HAMBURG, truth, zeta, 0.0, 0.0)
    with pytest.raises(UnidentifiableSwingError, match=r"c\*Z \+ P, f\*Z \+ Q, k\*Z \+ R"):
        least_squares(b, m)
    assert issubclass(UnidentifiableSwingError, ValueError)


def test_level_swing_lumped_fit_corrects_only_where_it_was_fitted():
    truth = ship(2)
    zeta = np.radians(np.arange(0.0, 360.0, 10.0))
    b, m = simulate(HAMBURG, truth, zeta, 0.0, 0.0)
    with pytest.warns(PoorlyConditionedSwingWarning, match=r"c\*Z \+ P"):
        fit = least_squares(b, m, lumped=True)
    assert fit.lumped == ("c*Z + P", "f*Z + Q", "k*Z + R")
    # The lumped model: no induced vertical magnetism, and p carries S[:, 2] Z + p.
    np.testing.assert_allclose(fit.magnetism.soft[:, 2], 0.0, atol=1e-14)
    np.testing.assert_allclose(fit.magnetism.soft[:, :2], truth.soft[:, :2], atol=1e-12)
    np.testing.assert_allclose(fit.magnetism.hard, truth.hard + truth.soft[:, 2] * HAMBURG.vertical,
                               atol=1e-17)
    # It removes the ship's field exactly on the level ship here ...
    np.testing.assert_allclose(fit.magnetism.remove(m), b, atol=1e-17)
    # ... but not when the ship heels, nor at another latitude.
    b_h, m_h = simulate(HAMBURG, truth, zeta, math.radians(10.0), 0.0)
    assert np.max(np.abs(fit.magnetism.remove(m_h) - b_h)) > 1e-7
    b_l, m_l = simulate(LISBON, truth, zeta, 0.0, 0.0)
    assert np.max(np.abs(fit.magnetism.remove(m_l) - b_l)) > 1e-7


def test_swing_at_constant_heel_is_just_as_degenerate():
    truth = ship(2)
    zeta = np.radians(np.arange(0.0, 360.0, 30.0))
    b, m = simulate(HAMBURG, truth, zeta, math.radians(10.0), 0.0)
    with pytest.raises(UnidentifiableSwingError, match=r"one plane.*\*d \+ P"):
        least_squares(b, m)


@settings(max_examples=25, deadline=None)
@given(heel=st.floats(-0.5, 0.5), pitch=st.floats(-0.2, 0.2), n=st.integers(5, 40))
def test_any_swing_at_one_constant_attitude_is_refused(heel, pitch, n):
    # All headings at one fixed heel and pitch: the b_i lie on a circle, so in one plane.
    zeta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    b, m = simulate(HAMBURG, ship(8), zeta, heel, pitch)
    with pytest.raises(UnidentifiableSwingError, match="only the lumped parameters"):
        least_squares(b, m)


def test_two_latitudes_separate_permanent_from_induced_vertical_magnetism():
    # Level swings only, at two places: the classical two-latitude method.
    truth = ship(4)
    zeta = np.radians(np.arange(0.0, 360.0, 30.0))
    b1, m1 = simulate(HAMBURG, truth, zeta, 0.0, 0.0)
    b2, m2 = simulate(LISBON, truth, zeta, 0.0, 0.0)
    fit = least_squares(np.concatenate([b1, b2]), np.concatenate([m1, m2]))
    np.testing.assert_allclose(fit.magnetism.soft, truth.soft, atol=1e-10)
    np.testing.assert_allclose(fit.magnetism.hard, truth.hard, atol=1e-16)


def test_nearly_level_swing_warns():
    truth = ship(2)
    zeta = np.radians(np.arange(0.0, 360.0, 30.0))
    roll = 1e-7 * np.where(np.arange(12) % 2 == 0, 1.0, -1.0)
    b, m = simulate(HAMBURG, truth, zeta, roll, 0.0)
    with pytest.warns(PoorlyConditionedSwingWarning, match=r"poorly conditioned.*c\*Z \+ P"):
        fit = least_squares(b, m)
    assert fit.condition_number > 1e6


def test_well_conditioned_swing_does_not_warn():
    truth = ship(2)
    zeta, roll = swing_with_heel(HAMBURG)
    b, m = simulate(HAMBURG, truth, zeta, roll, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = least_squares(b, m)
    assert 1.0 < fit.condition_number < 1e3


def test_a_swing_fitted_in_the_wrong_field_warns():
    truth = ship(2)
    zeta, roll = swing_with_heel(HAMBURG)
    _, m = simulate(HAMBURG, truth, zeta, roll, 0.0, Magnetometer(noise=5e-8), np.random.default_rng(1))
    right = HAMBURG.body(zeta + HAMBURG.declination, roll, 0.0)
    wrong = LISBON.body(zeta + LISBON.declination, roll, 0.0)  # the readings of Hamburg, fitted at Lisbon
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = least_squares(right, m, noise=5e-8)  # an honest fit: the residual is the noise
    assert float(np.max(np.sqrt(np.diag(fit.residual_covariance)))) < 2 * 5e-8
    with pytest.warns(PoorlyFittedSwingWarning, match=r"% of the earth's field"):
        least_squares(wrong, m)
    with pytest.warns(PoorlyFittedSwingWarning, match=r"times the stated noise 5e-08 T"):
        least_squares(wrong, m, noise=5e-8)
    with pytest.raises(ValueError, match="noise"):
        least_squares(right, m, noise=-1.0)


def test_least_squares_covariance_coverage_over_seeds():
    """Estimates fall inside their reported intervals at the nominal 95 % rate.

    With Gaussian noise and known b_i, (theta_hat - theta)/se follows Student's t with n - 4 degrees
    of freedom exactly, so the interval +- t_0.975 se covers with probability 0.95. Over N seeds the
    count inside is Binomial(N, 0.95); each parameter's count must lie in the binomial's two-sided
    99.99 % range (family-wise false alarm about 1e-3 over the 12 parameters for this fixed seed set).
    """
    truth = ship(7)
    sigma = 0.1e-6
    sensor = Magnetometer(noise=sigma, limit=math.inf)
    zeta, roll = swing_with_heel(HAMBURG, 36, 5.0)
    n_seeds = 600
    quantile = stats.t.ppf(0.975, 36 - 4)
    inside = np.zeros(12, dtype=int)
    inside_normal = np.zeros(12, dtype=int)
    resid_std = []
    for seed in range(n_seeds):
        b, m = simulate(HAMBURG, truth, zeta, roll, 0.0, sensor, np.random.default_rng(seed))
        fit = least_squares(b, m)
        z = np.abs(fit.parameters - parameter_vector(truth)) / fit.standard_errors
        inside += z < quantile
        inside_normal += z < 1.96
        resid_std.append(fit.residual_std)
    lo, hi = stats.binom.ppf([0.5e-4, 1 - 0.5e-4], n_seeds, 0.95)
    assert np.all((lo <= inside) & (inside <= hi)), inside
    # The pooled rate over all 12 x N intervals is close to 95 % too (the intervals of one seed are
    # correlated, so this is a looser check than the per-parameter one).
    assert inside.sum() / (12 * n_seeds) == pytest.approx(0.95, abs=0.01)
    # With the normal quantile 1.96 the coverage is a little short of 95 % (t with 32 dof), as it must be.
    assert inside_normal.sum() < inside.sum()
    # The residuals estimate the sensor noise.
    assert np.mean(resid_std) == pytest.approx(sigma, rel=0.02)


def test_calibrated_mode_with_estimated_magnetism_removes_deviation_and_heeling_error():
    truth = ShipMagnetism.from_parameters(a=0.03, b=-0.02, c=0.04, d=0.03, e=-0.05, f=-0.03, g=0.01,
                                          h=0.02, k=0.08, P=4e-6, Q=-3e-6, R=5e-6)
    zeta_sw, roll_sw = swing_with_heel(HAMBURG, 36, 5.0)
    # Noise-free: the deviation after calibration vanishes at every heading, heel and pitch.
    b, m = simulate(HAMBURG, truth, zeta_sw, roll_sw, 0.0)
    fit = least_squares(b, m)
    zeta = np.radians(np.arange(0.0, 360.0, 15.0))[:, None]
    roll = np.radians(np.array([-20.0, -5.0, 0.0, 5.0, 20.0]))[None, :]
    pitch = np.radians(4.0) * np.cos(roll * 3.0)
    psi = zeta + HAMBURG.declination
    perfect = Magnetometer.perfect()
    raw = ElectronicCompass(HAMBURG, truth, perfect, mode="tilt-compensated").deviation(psi, roll, pitch)
    assert np.max(np.abs(raw)) > math.radians(5.0)  # there is deviation and heeling error to remove
    calibrated = ElectronicCompass(HAMBURG, truth, perfect, mode="calibrated", calibration=fit.magnetism)
    assert np.max(np.abs(calibrated.deviation(psi, roll, pitch))) < 1e-9

    # With sensor noise: calibrated from a noisy 36-heading swing at heels of -10, 0 and +10 deg, the
    # heading error on a rolling sea (roll up to 20 deg, pitch up to 5 deg) is that of the noise alone:
    # within 1.1 times the error with the true magnetism removed (the floor). Least squares adds
    # about 4/n to the error variance inside the swing's coverage; outside it (a swing at +-5 deg
    # evaluated at 20 deg) the extrapolation costs more, which benchmarks/compass_accuracy.py shows.
    sigma = 0.1e-6
    sensor = Magnetometer(noise=sigma, limit=math.inf)
    zeta_sw = np.repeat(np.radians(np.arange(0.0, 360.0, 10.0)), 3)
    roll_sw = np.radians(np.tile([-10.0, 0.0, 10.0], 36))
    b, m = simulate(HAMBURG, truth, zeta_sw, roll_sw, 0.0, sensor, np.random.default_rng(11))
    fit = least_squares(b, m)
    sea = np.random.default_rng(5)
    zeta_t = np.repeat(np.radians(np.arange(0.0, 360.0, 5.0)), 40)
    roll_t = np.radians(20.0) * np.sin(sea.uniform(0.0, 2 * math.pi, zeta_t.size))
    pitch_t = np.radians(5.0) * np.sin(sea.uniform(0.0, 2 * math.pi, zeta_t.size))
    psi_t = zeta_t + HAMBURG.declination

    def rms(compass):
        return math.sqrt(np.mean(compass.deviation(psi_t, roll_t, pitch_t, np.random.default_rng(12)) ** 2))

    floor = rms(ElectronicCompass(HAMBURG, truth, sensor, mode="calibrated", calibration=truth))
    assert rms(ElectronicCompass(HAMBURG, truth, sensor, mode="calibrated", calibration=fit.magnetism)) \
        < 1.1 * floor
    assert floor == pytest.approx(sigma / HAMBURG.horizontal, rel=0.3)  # noise / H, order of magnitude
    assert rms(ElectronicCompass(HAMBURG, truth, sensor, mode="tilt-compensated")) > 10 * floor


@pytest.mark.parametrize(
    ("earth", "measured", "exc", "match"),
    [
        (np.zeros((10, 2)), np.zeros((10, 2)), ValueError, r"earth_body must have shape \(n, 3\)"),
        (np.ones((10, 3)), np.ones((10, 2)), ValueError, r"measured must have shape \(n, 3\)"),
        (np.ones((10, 3)), np.ones((9, 3)), ValueError, "must have the same shape"),
        (np.ones(3), np.ones(3), ValueError, r"earth_body must have shape \(n, 3\)"),
        (np.ones((4, 3)), np.ones((4, 3)), ValueError, f"at least {MIN_SAMPLES} samples"),
        (np.full((10, 3), np.nan), np.ones((10, 3)), ValueError, "earth_body must be finite"),
        (np.ones((10, 3)), np.full((10, 3), np.inf), ValueError, "measured must be finite"),
        (np.zeros((10, 3)), np.ones((10, 3)), ValueError, "earth_body must not be all zero"),
        ([["a", "b", "c"]] * 6, np.ones((6, 3)), TypeError, "earth_body must be an array"),
    ],
)
def test_least_squares_bad_input(earth, measured, exc, match):
    with pytest.raises(exc, match=match):
        least_squares(earth, measured)


def test_samples_on_a_line_are_refused():
    b = np.tile(HAMBURG.body(0.3, 0.1, 0.0), (8, 1)) * np.linspace(1.0, 1.5, 8)[:, None]
    with pytest.raises(UnidentifiableSwingError, match="on a line or at a point"):
        least_squares(b, b)


def test_fit_arrays_are_read_only():
    zeta, roll = swing_with_heel(HAMBURG, 12)
    b, m = simulate(HAMBURG, ship(1), zeta, roll, 0.0)
    fit = least_squares(b, m)
    with pytest.raises(ValueError, match="read-only"):
        fit.covariance[0, 0] = 1.0
    np.testing.assert_allclose(fit.covariance, fit.covariance.T, atol=0)


# ------------------------------------------------------------------------------------------------
# single_heading_bc
# ------------------------------------------------------------------------------------------------


def _observe(magnetism: ShipMagnetism, zeta: float):
    """Compass heading, deviation and H' on a level ship at magnetic heading zeta (full simulation)."""
    field = EarthField(18e-6, 46e-6)
    bp = magnetism.apply(field.body(zeta, 0.0, 0.0))
    z_c = float(-math.atan2(bp[1], bp[0]))
    return z_c, float(wrap_angle(zeta - z_c)), math.hypot(bp[0], bp[1]), field


@settings(max_examples=40, deadline=None)
@given(big_b=st.floats(-0.2, 0.2), big_c=st.floats(-0.2, 0.2), big_d=st.floats(-0.1, 0.1),
       lam=st.floats(0.85, 1.1), zeta=st.floats(-math.pi, math.pi))
def test_single_heading_bc(big_b, big_c, big_d, lam, zeta):
    field = EarthField(18e-6, 46e-6)
    truth = ShipMagnetism.from_coefficients(field, B=big_b, C=big_c, D=big_d, lambda_=lam,
                                            induced_fraction=0.3)
    z_c, dev, h_prime, _ = _observe(truth, zeta)

    # With U1 = H'/(lambda H) measured, the solution is unique and exact.
    known = single_heading_bc(z_c, dev, quadrantal=big_d, horizontal_ratio=h_prime / (lam * field.horizontal))
    assert known.method == "measured U1"
    assert known.B == pytest.approx(big_b, abs=1e-12)
    assert known.C == pytest.approx(big_c, abs=1e-12)

    # Without it: the minimum-norm solution, which explains the observation exactly ...
    chosen = single_heading_bc(z_c, dev, quadrantal=big_d)
    assert chosen.method == "minimum norm" and "minimum-norm" in chosen.reason
    exact_rhs = chosen.B * math.sin(z_c) + chosen.C * math.cos(z_c) + big_d * math.sin(2 * z_c + dev)
    assert math.sin(dev) == pytest.approx(exact_rhs, abs=1e-12)
    # ... is the smallest on the family of exact solutions, to which the truth belongs ...
    family = chosen.family(np.linspace(0.5, 1.5, 21))
    assert np.all(np.hypot(family[:, 0], family[:, 1]) >= math.hypot(chosen.B, chosen.C) - 1e-15)
    np.testing.assert_allclose(chosen.family(known.u1), [big_b, big_c], atol=1e-12)
    # ... and misses the truth only along the direction the observation cannot see.
    miss = np.array([big_b - chosen.B, big_c - chosen.C])
    null = np.array(chosen.null_direction)
    assert abs(miss[0] * null[1] - miss[1] * null[0]) < 1e-12
    assert chosen.u1 == pytest.approx(math.cos(dev) + big_d * math.cos(2 * z_c + dev), abs=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"deviation": 2.0}, ValueError, r"deviation must lie in \(-pi/2, pi/2\)"),
        ({"deviation": math.nan}, ValueError, "deviation must be a finite"),
        ({"compass_heading": None}, TypeError, "compass_heading must be a real number"),
        ({"quadrantal": 1.0}, ValueError, r"quadrantal must lie in \(-1, 1\)"),
        ({"horizontal_ratio": 0.0}, ValueError, "horizontal_ratio must be > 0"),
    ],
)
def test_single_heading_bc_bad_input(kwargs, exc, match):
    args = {"compass_heading": 0.5, "deviation": 0.05}
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        single_heading_bc(**args)


def test_lumped_must_be_bool():
    zeta, roll = swing_with_heel(HAMBURG, 12)
    b, m = simulate(HAMBURG, ship(1), zeta, roll, 0.0)
    with pytest.raises(TypeError, match="lumped must be a bool"):
        least_squares(b, m, lumped="yes")


def test_docstring_example_holds():
    import doctest

    import compass.swing

    result = doctest.testmod(compass.swing, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
