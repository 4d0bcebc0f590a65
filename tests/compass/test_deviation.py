"""Tests of compass.deviation: Fourier analysis of a deviation card and the exact forward relation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from compass import (
    EarthField,
    ElectronicCompass,
    Magnetometer,
    PoorlyDeterminedDeviationWarning,
    ShipMagnetism,
    analyse_deviation,
    coefficient_names,
    exact_deviation,
    wrap_angle,
)

FIELD = EarthField.dipole(45.0, 20e-6, declination=0.2)
EQUAL_8 = np.radians(np.arange(0, 360, 45.0))

small_soft = st.lists(st.floats(-0.15, 0.15), min_size=9, max_size=9).map(lambda v: np.reshape(v, (3, 3)))
small_hard = st.lists(st.floats(-6e-6, 6e-6), min_size=3, max_size=3).map(np.array)


def synthesise(coef, z):
    """A + B sin z + C cos z + D sin 2z + ... for coefficient vector coef."""
    out = np.full_like(z, coef[0])
    for k in range(1, (len(coef) - 1) // 2 + 1):
        out += coef[2 * k - 1] * np.sin(k * z) + coef[2 * k] * np.cos(k * z)
    return out


# Round trips on exact cards: 9 headings for 9 coefficients, random gaps of more than 90 deg, both
# warn that a real card would be poorly determined (test_poorly_determined_tables_warn); here the
# exactness is the point.
@pytest.mark.filterwarnings("ignore::compass.PoorlyDeterminedDeviationWarning")
@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.1, 0.1), min_size=9, max_size=9), st.floats(0.0, 2 * np.pi),
       st.sampled_from([9, 12, 24, 36]))
def test_round_trip_equally_spaced(coef, start, n):
    z = wrap_angle(start + np.arange(n) * 2 * np.pi / n)
    rng = np.random.default_rng(n)
    order = rng.permutation(n)  # order does not matter
    an = analyse_deviation(z[order], synthesise(coef, z)[order], harmonics=4)
    assert an.method == "fourier" and an.names == ("A", "B", "C", "D", "E", "F", "G", "H", "I")
    np.testing.assert_allclose(an.coefficients, coef, atol=1e-14)
    assert an.residual_std[-1] < 1e-14
    np.testing.assert_allclose(an(z), synthesise(coef, z), atol=1e-14)


@pytest.mark.filterwarnings("ignore::compass.PoorlyDeterminedDeviationWarning")
@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.1, 0.1), min_size=5, max_size=5), st.integers(0, 2**31))
def test_round_trip_unequally_spaced(coef, seed):
    z = np.random.default_rng(seed).uniform(-np.pi, np.pi, 11)
    an = analyse_deviation(z, synthesise(coef, z))
    assert an.method == "least-squares"
    np.testing.assert_allclose(an.coefficients, coef, atol=1e-12)


def test_classic_eight_point_card_and_residuals():
    coef = np.radians([0.5, 3.0, -2.0, 1.0, 0.25])
    dev = synthesise(coef, EQUAL_8)
    an = analyse_deviation(EQUAL_8, dev)  # harmonics=2: A..E
    np.testing.assert_allclose(an.coefficients, coef, atol=1e-15)
    assert an.degrees()["B"] == pytest.approx(3.0) and an["E"] == pytest.approx(np.radians(0.25))
    # The residual after keeping only A is the std of the rest, with N - 1 degrees of freedom.
    r = dev - coef[0]
    assert an.residual_std[0] == pytest.approx(np.sqrt(np.sum(r**2) / 7))
    assert np.all(np.diff(an.residual_std) <= 1e-15) and an.residual_std[-1] < 1e-15
    # Evaluate with fewer coefficients.
    np.testing.assert_allclose(an(EQUAL_8, 3), synthesise(coef[:3], EQUAL_8), atol=1e-15)
    # Fourier sums and least squares agree on equally spaced data with noise.
    noisy = dev + np.random.default_rng(0).normal(0, 1e-3, 8)
    a = analyse_deviation(EQUAL_8, noisy)
    extra = synthesise(a.coefficients, np.array([0.3]))  # a ninth point on the fitted curve
    b = analyse_deviation(np.concatenate([EQUAL_8, [0.3]]), np.concatenate([noisy, extra]))
    assert b.method == "least-squares"
    np.testing.assert_allclose(a.coefficients, b.coefficients, atol=1e-12)


def test_names_beyond_four_harmonics():
    assert coefficient_names(0) == ("A",)
    assert coefficient_names(6)[-4:] == ("sin5", "cos5", "sin6", "cos6")
    z = np.linspace(0, 2 * np.pi, 13, endpoint=False)
    with pytest.warns(PoorlyDeterminedDeviationWarning, match="13 distinct headings for 13 coefficients"):
        an = analyse_deviation(z, np.sin(6 * z), harmonics=6)
    assert an["sin6"] == pytest.approx(1.0) and an.as_dict()["A"] == pytest.approx(0.0, abs=1e-15)
    with pytest.raises(KeyError, match="no coefficient 'J'"):
        an["J"]


def test_poorly_determined_tables_warn():
    import warnings

    coef = np.radians([0.5, 3.0, -2.0, 1.0, 0.25])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a good card: eight equally spaced headings, no warning
        analyse_deviation(EQUAL_8, synthesise(coef, EQUAL_8), noise=np.radians(0.1))
    half = np.radians(np.arange(0.0, 180.0, 20.0))  # nine headings over half the compass
    with pytest.warns(PoorlyDeterminedDeviationWarning, match="no heading within a sector of 200 deg"):
        analyse_deviation(half, synthesise(coef, half))
    with pytest.warns(PoorlyDeterminedDeviationWarning, match="5 distinct headings for 5 coefficients"):
        analyse_deviation([*EQUAL_8[::2].tolist(), 1.0], np.zeros(5))
    misread = synthesise(coef, EQUAL_8) + np.where(np.arange(8) == 3, np.radians(3.0), 0.0)
    with pytest.warns(PoorlyDeterminedDeviationWarning, match=r"times the stated noise 0\.1 deg"):
        analyse_deviation(EQUAL_8, misread, noise=np.radians(0.1))
    with pytest.raises(ValueError, match="noise"):
        analyse_deviation(EQUAL_8, misread, noise=0.0)


@settings(max_examples=40, deadline=None)
@given(small_soft, small_hard)
def test_exact_deviation_against_the_vector_simulation(soft, hard):
    mag = ShipMagnetism(soft, hard)
    comp = ElectronicCompass(FIELD, mag, Magnetometer.perfect(), mode="tilt-compensated")
    psi = np.linspace(-np.pi, np.pi, 90, endpoint=False)
    dev = comp.deviation(psi, 0.0, 0.0)
    zc = comp.heading(psi, 0.0, 0.0)
    co = mag.coefficients(FIELD)
    np.testing.assert_allclose(wrap_angle(exact_deviation(co, zc) - dev), 0.0, atol=1e-12)
    magnetic = exact_deviation(co.exact, psi - FIELD.declination, "magnetic")
    np.testing.assert_allclose(wrap_angle(magnetic - dev), 0.0, atol=1e-12)


def test_second_order_cross_terms_of_section_5():
    """Analysing the exact deviation: B ~ B0 (1 - D0/2), C ~ C0 (1 + D0/2), D ~ D0, third and fourth
    harmonics of order B0 D0 and D0^2 (docs/theory/deviation.md)."""
    mag = ShipMagnetism.from_coefficients(FIELD, B=0.02, C=0.01, D=0.05)
    co = mag.coefficients(FIELD)
    z = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    an = analyse_deviation(z, exact_deviation(co, z), harmonics=4)
    assert an["B"] == pytest.approx(co.B * (1 - co.D / 2), rel=2e-3)
    assert an["C"] == pytest.approx(co.C * (1 + co.D / 2), rel=2e-3)
    assert an["D"] == pytest.approx(co.D, rel=1e-3)
    assert an["H"] == pytest.approx(co.D**2 / 2, rel=1e-2)  # the first term of arcsin-like series
    assert 0 < an["F"] < 2 * co.B * co.D


def test_too_few_headings_and_bad_input():
    z = np.radians([0.0, 90.0, 180.0, 270.0])
    with pytest.raises(ValueError, match="harmonics=2 needs at least 5 distinct headings, got 4"):
        analyse_deviation(z, np.zeros(4))
    with pytest.raises(ValueError, match=r"needs at least 5 distinct headings, got 4 \(6 given"):
        analyse_deviation(np.concatenate([z, [0.0, 2 * np.pi]]), np.zeros(6))
    assert analyse_deviation(z, np.ones(4), harmonics=1)["A"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="deviations must have the shape of headings"):
        analyse_deviation(z, np.zeros(5))
    with pytest.raises(ValueError, match="headings must be one-dimensional"):
        analyse_deviation(np.zeros((2, 5)), np.zeros((2, 5)))
    with pytest.raises(ValueError, match="deviations must be finite"):
        analyse_deviation(EQUAL_8, np.full(8, np.nan))
    with pytest.raises(ValueError, match="harmonics must be an integer >= 0"):
        analyse_deviation(EQUAL_8, np.zeros(8), harmonics=1.5)
    with pytest.raises(ValueError, match="needs at least 1 distinct headings, got 0"):
        analyse_deviation([], [], harmonics=0)
    with pytest.raises(ValueError, match="n_coefficients must be an integer in"):
        analyse_deviation(EQUAL_8, np.zeros(8))(0.0, 9)
    with pytest.raises(ValueError, match="reference must be 'compass' or 'magnetic'"):
        exact_deviation((0, 0.1, 0, 0, 0), 0.0, reference="true")
    with pytest.raises(ValueError, match=r"coefficients must have shape \(5,\)"):
        exact_deviation((0.1, 0.2), 0.0)
    with pytest.raises(ValueError, match="the compass cannot show"):
        exact_deviation((0.0, 1.5, 0.0, 0.0, 0.0), np.pi / 2)
    assert exact_deviation((0.0, 0.0, 0.0, 0.0, 0.0), 1.0) == 0.0
