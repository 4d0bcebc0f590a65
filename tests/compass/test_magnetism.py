"""Tests of compass.magnetism: Poisson's equations, the exact coefficients and the heeling error."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from compass import (
    DeviationCoefficients,
    EarthField,
    ElectronicCompass,
    Magnetometer,
    ShipMagnetism,
    wrap_angle,
)

FIELD = EarthField.dipole(52.0, 17e-6, declination=-0.05)
HEADINGS = np.linspace(-np.pi, np.pi, 360, endpoint=False)

small_soft = st.lists(st.floats(-0.15, 0.15), min_size=9, max_size=9).map(lambda v: np.reshape(v, (3, 3)))
small_hard = st.lists(st.floats(-6e-6, 6e-6), min_size=3, max_size=3).map(np.array)
fields = st.builds(EarthField.dipole, st.floats(-70.0, 70.0), st.floats(5e-6, 40e-6), st.floats(-0.5, 0.5))


def level_deviation(magnetism, field, psi=HEADINGS):
    comp = ElectronicCompass(field, magnetism, Magnetometer.perfect(), mode="gimballed")
    return comp.heading(psi, 0.0, 0.0), comp.deviation(psi, 0.0, 0.0)


def test_apply_is_poisson_batched():
    rng = np.random.default_rng(0)
    s, p = rng.normal(0, 0.1, (3, 3)), rng.normal(0, 1e-6, 3)
    mag = ShipMagnetism(s, p)
    b = rng.normal(0, 20e-6, (4, 5, 3))
    np.testing.assert_allclose(mag.apply(b), b @ (np.eye(3) + s).T + p, rtol=1e-14, atol=1e-22)
    np.testing.assert_allclose(mag.remove(mag.apply(b)), b, rtol=1e-12, atol=1e-20)
    np.testing.assert_array_equal(ShipMagnetism.none().apply(b), b)
    assert ShipMagnetism.none().is_none and not mag.is_none
    assert mag == ShipMagnetism(s.copy(), p.copy()) and mag != ShipMagnetism.none()
    assert not mag.soft.flags.writeable and not mag.hard.flags.writeable
    named = ShipMagnetism.from_parameters(a=1, b=2, c=3, d=4, e=5, f=6, g=7, h=8, k=9, P=10, Q=11, R=12)
    np.testing.assert_array_equal(named.soft, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    np.testing.assert_array_equal(named.hard, [10, 11, 12])


@settings(max_examples=40, deadline=None)
@given(small_soft, small_hard, fields)
def test_exact_relation_of_section_5_holds_against_the_simulation(soft, hard, field):
    mag = ShipMagnetism(soft, hard)
    co = mag.coefficients(field)
    zc, dev = level_deviation(mag, field)
    a0, b0, c0, d0, e0 = co.exact
    # With compass heading z: sin(dev) = A cos(dev) + B sin z + C cos z + D sin(2z + dev) + E cos(2z + dev).
    lhs = np.sin(dev)
    rhs = (a0 * np.cos(dev) + b0 * np.sin(zc) + c0 * np.cos(zc) + d0 * np.sin(2 * zc + dev)
           + e0 * np.cos(2 * zc + dev))
    np.testing.assert_allclose(lhs - rhs, 0.0, atol=1e-12)
    # With magnetic heading zeta: tan(dev) = N / Dn.
    z = HEADINGS - field.declination
    num = a0 + b0 * np.sin(z) + c0 * np.cos(z) + d0 * np.sin(2 * z) + e0 * np.cos(2 * z)
    den = 1 + b0 * np.cos(z) - c0 * np.sin(z) + d0 * np.cos(2 * z) - e0 * np.sin(2 * z)
    # (N, Dn) is the horizontal field at the compass over the earth's: where the hard iron cancels it
    # (hard = H at a heading, as hypothesis's bounds allow) the heading is undefined, and near it the
    # angle is ill-conditioned; compared where that field is above a thousandth of the earth's
    defined = np.hypot(num, den) > 1e-3
    np.testing.assert_allclose(wrap_angle(np.arctan2(num, den) - dev)[defined], 0.0, atol=1e-12)


def test_coefficient_formulas_and_signs():
    mag = ShipMagnetism.from_parameters(a=0.02, b=-0.01, c=0.03, d=0.015, e=-0.04, f=-0.02, k=0.1,
                                        P=1e-6, Q=-2e-6, R=3e-6)
    co = mag.coefficients(FIELD)
    t, h, z = FIELD.tan_dip, FIELD.horizontal, FIELD.vertical
    lam = 1 + (0.02 - 0.04) / 2
    assert co.lambda_ == pytest.approx(lam, rel=1e-15)
    assert co.A == pytest.approx((0.015 + 0.01) / 2 / lam)
    assert co.B == pytest.approx((0.03 * t + 1e-6 / h) / lam)
    assert co.C == pytest.approx((-0.02 * t - 2e-6 / h) / lam)
    assert co.D == pytest.approx((0.02 + 0.04) / 2 / lam)
    assert co.E == pytest.approx((0.015 - 0.01) / 2 / lam)
    assert co.mu == pytest.approx(1 + 0.1 + 3e-6 / z)
    assert co.J == pytest.approx((3e-6 / h + (0.1 + 0.04) * t) / lam)
    assert co.I == pytest.approx((3e-6 / h + (0.1 - 0.02) * t) / lam)
    # The equivalent forms through mu (docs/theory/heeling-error.md).
    assert co.J == pytest.approx((co.mu / co.lambda_ - 1 + co.D) * t, rel=1e-12)
    assert co.I == pytest.approx((co.mu / co.lambda_ - 1 - co.D) * t, rel=1e-12)
    deg = co.degrees()
    assert deg["B"] == pytest.approx(math.degrees(co.B)) and deg["J"] == co.J
    # A permanent +P (a red pole forward... a field towards the bow) deflects the compass to the east on
    # east headings: on magnetic east the deviation is +B (east).
    only_p = ShipMagnetism.from_parameters(P=1e-6)
    _, dev = level_deviation(only_p, FIELD, np.array([np.pi / 2 + FIELD.declination]))
    assert dev[0] > 0 and only_p.coefficients(FIELD).B > 0
    # On the magnetic equator mu is undefined.
    assert ShipMagnetism.none().coefficients(EarthField(30e-6, 0.0)).mu is None


@pytest.mark.parametrize("heel_deg", [1.0, 2.0])
@pytest.mark.parametrize("params", [
    dict(a=0.03, e=0.03, k=-0.1, R=3e-6),
    dict(a=-0.05, e=-0.05, k=0.12, R=-2e-6, b=0.004, d=0.006, P=0.5e-6, Q=0.3e-6),
    dict(a=0.0, e=0.0, k=0.0, R=-4e-6, P=-1e-6),
    dict(a=0.08, e=0.08, k=-0.2, R=0.0, Q=1e-6),
])
def test_heeling_error_formulas_against_the_simulation(params, heel_deg):
    """Section 6 with c = f = g = h = 0 and a = e: the first harmonic of the heeling change is -J j cos z
    (roll) and +I i sin z (pitch), within a few per cent and with the right signs."""
    mag = ShipMagnetism.from_parameters(**params)
    co = mag.coefficients(FIELD)
    comp = ElectronicCompass(FIELD, mag, Magnetometer.perfect(), mode="tilt-compensated")
    j = math.radians(heel_deg)
    zc = comp.heading(HEADINGS, 0.0, 0.0)
    upright = comp.deviation(HEADINGS, 0.0, 0.0)
    rolled = comp.deviation(HEADINGS, j, 0.0) - upright
    pitched = comp.deviation(HEADINGS, 0.0, j) - upright
    # First-harmonic amplitudes of the change, by projection on cos z and sin z of the compass heading.
    j_sim = -np.sum(rolled * np.cos(zc)) / np.sum(np.cos(zc) ** 2) / j
    i_sim = np.sum(pitched * np.sin(zc)) / np.sum(np.sin(zc) ** 2) / j
    assert np.sign(j_sim) == np.sign(co.J) and np.sign(i_sim) == np.sign(co.I)
    assert j_sim == pytest.approx(co.J, rel=0.03)
    assert i_sim == pytest.approx(co.I, rel=0.03)
    # And pointwise: the formula describes the whole change to within 8 per cent of its amplitude (the
    # residue, second order, grows with the deviation itself: B of 3.4 deg in the third case).
    assert np.max(np.abs(rolled + co.J * j * np.cos(zc))) < 0.08 * abs(co.J) * j
    # Upright: no heeling error.
    np.testing.assert_allclose(comp.deviation(HEADINGS, 0.0, 0.0) - upright, 0.0, atol=0)


# Away from the magnetic equator, where induced vertical soft iron has a field to act on.
off_equator = st.builds(EarthField.dipole, st.floats(5.0, 70.0) | st.floats(-70.0, -5.0),
                        st.floats(5e-6, 40e-6), st.floats(-0.5, 0.5))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-0.2, 0.2), min_size=6, max_size=6), st.floats(0.7, 1.3), st.floats(0.0, 1.0),
       st.floats(0.0, 1.0), off_equator)
def test_from_coefficients_then_coefficients_returns_what_was_asked(coef, lam, fi, fh, field):
    a0, b0, c0, d0, e0, j = coef
    mag = ShipMagnetism.from_coefficients(field, a0, b0, c0, d0, e0, J=j, lambda_=lam, induced_fraction=fi,
                                          heeling_induced_fraction=fh)
    co = mag.coefficients(field)
    np.testing.assert_allclose([co.A, co.B, co.C, co.D, co.E, co.J, co.lambda_],
                               [a0, b0, c0, d0, e0, j, lam], rtol=1e-11, atol=1e-13)
    assert co.I == pytest.approx(j - 2 * d0 * field.tan_dip, rel=1e-9, abs=1e-12)
    # The split between induced and permanent is as asked.
    c = mag.soft[0, 2]
    assert c * field.tan_dip == pytest.approx(fi * lam * b0, abs=1e-13)
    assert mag.hard[1] / field.horizontal == pytest.approx((1 - fi) * lam * c0, abs=1e-13)


def test_from_coefficients_deviation_card_and_latitude_change():
    """A card of B = 3 deg, half induced: moving to the other hemisphere flips the induced half only."""
    b = math.radians(3.0)
    north = EarthField.dipole(50.0, 18e-6)
    south = EarthField.dipole(-50.0, 18e-6)
    mag = ShipMagnetism.from_coefficients(north, B=b, induced_fraction=0.5)
    assert mag.coefficients(north).B == pytest.approx(b)
    assert mag.coefficients(south).B == pytest.approx(0.0, abs=1e-15)  # c tan I changes sign, P/H does not


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    (dict(soft=-np.eye(3), hard=np.zeros(3)), ValueError, "I \\+ S is singular"),
    (dict(soft=np.diag([0.0, 0.0, -1.0]), hard=np.zeros(3)), ValueError, "singular"),
    (dict(soft=np.zeros((2, 3)), hard=np.zeros(3)), ValueError, r"soft must have shape \(3, 3\)"),
    (dict(soft=np.zeros((3, 3)), hard=np.zeros(4)), ValueError, r"hard must have shape \(3,\)"),
    (dict(soft=np.full((3, 3), np.nan), hard=np.zeros(3)), ValueError, "soft must be finite"),
    (dict(soft=np.zeros((3, 3)), hard=[0, np.inf, 0]), ValueError, "hard must be finite"),
    (dict(soft="zero", hard=np.zeros(3)), TypeError, "soft must be an array"),
])
def test_bad_magnetism(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ShipMagnetism(**kwargs)


def test_bad_coefficient_requests():
    with pytest.raises(TypeError, match="field must be an EarthField"):
        ShipMagnetism.none().coefficients(17e-6)
    with pytest.raises(ValueError, match="lambda_ must be > 0"):
        ShipMagnetism.from_coefficients(FIELD, B=0.01, lambda_=0.0)
    with pytest.raises(ValueError, match=r"induced_fraction must lie in \[0, 1\]"):
        ShipMagnetism.from_coefficients(FIELD, B=0.01, induced_fraction=1.5)
    with pytest.raises(ValueError, match="no vertical component"):
        ShipMagnetism.from_coefficients(EarthField(30e-6, 0.0), B=0.01, induced_fraction=0.5)
    # On the equator an all-permanent card is fine, and a zero coefficient needs no field.
    equator = EarthField(30e-6, 0.0)
    assert ShipMagnetism.from_coefficients(equator, B=0.01, J=0.02).coefficients(equator).J == 0.02
    assert ShipMagnetism.from_coefficients(equator, D=0.01, induced_fraction=0.5).coefficients(equator).B == 0
    with pytest.raises(ValueError, match="J must be a finite"):
        ShipMagnetism.from_coefficients(FIELD, J=float("nan"))
    with pytest.raises(ValueError, match="mean directive force"):
        ShipMagnetism.from_parameters(a=-1.5, e=-1.5 + 1e-3, k=0.0).coefficients(FIELD)
    with pytest.raises(TypeError, match="field must be an EarthField"):
        ShipMagnetism.from_coefficients("here", B=0.01)
    with pytest.raises(ValueError, match=r"b_body must have shape \(\.\.\., 3\)"):
        ShipMagnetism.none().apply(np.zeros((4, 2)))


def test_coefficients_object_is_plain():
    co = DeviationCoefficients(1.0, 0.1, 0.2, 0.3, 0.4, 0.5, None, 0.6, 0.7)
    assert co.exact == (0.1, 0.2, 0.3, 0.4, 0.5)


def test_heeling_magnet_set_at_one_latitude_errs_at_another():
    """docs/theory/heeling-error.md: R/H (permanent) scales with 1/H, (k - e) tan I (induced) with Z/H, so a
    heeling magnet that cancels J at one latitude leaves a heeling error at another, as the
    simulation shows; on the magnetic equator only R acts."""
    home = EarthField.dipole(55.0, 16e-6)
    away = EarthField.dipole(10.0, 30e-6)
    # Induced heeling error (k - e) tan I cancelled at home by a permanent R (the heeling magnet).
    k_minus_e = -0.15
    R = -k_minus_e * home.tan_dip * home.horizontal
    mag = ShipMagnetism.from_parameters(k=k_minus_e, R=R)
    assert mag.coefficients(home).J == pytest.approx(0.0, abs=1e-15)
    j_away = mag.coefficients(away).J
    assert j_away == pytest.approx(R / away.horizontal + k_minus_e * away.tan_dip)
    assert j_away > 0.05
    comp = ElectronicCompass(away, mag, Magnetometer.perfect())
    heel = math.radians(1.5)
    zc = comp.heading(HEADINGS, 0.0, 0.0)
    change = comp.deviation(HEADINGS, heel, 0.0) - comp.deviation(HEADINGS, 0.0, 0.0)
    j_sim = -np.sum(change * np.cos(zc)) / np.sum(np.cos(zc) ** 2) / heel
    assert j_sim == pytest.approx(j_away, rel=0.03)
    # At home the simulated heeling change is second order only.
    comp_home = ElectronicCompass(home, mag, Magnetometer.perfect())
    change_home = comp_home.deviation(HEADINGS, heel, 0.0) - comp_home.deviation(HEADINGS, 0.0, 0.0)
    assert np.max(np.abs(change_home)) < 0.01 * heel
    # On the magnetic equator only R acts.
    equator = EarthField(30e-6, 0.0)
    assert mag.coefficients(equator).J == pytest.approx(R / 30e-6)
