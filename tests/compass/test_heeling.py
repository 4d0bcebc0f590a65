"""compass.heeling.predicted_heeling_error against the compass itself: heeled minus upright heading."""

import math

import numpy as np
import pytest

from compass import EarthField, ElectronicCompass, Magnetometer, ShipMagnetism, wrap_angle
from compass.heeling import predicted_heeling_error

FIELD = EarthField.dipole(52.0, 17e-6, declination=-0.05)
HEADINGS = np.linspace(-np.pi, np.pi, 360, endpoint=False)


@pytest.mark.parametrize("params", [
    dict(a=0.03, e=0.03, k=-0.1, R=3e-6),
    dict(a=0.08, e=0.08, k=-0.2, R=0.0, Q=1e-6),
])
def test_the_small_angle_law_describes_the_compass_heeled_and_pitched(params):
    mag = ShipMagnetism.from_parameters(**params)
    co = mag.coefficients(FIELD)
    comp = ElectronicCompass(FIELD, mag, Magnetometer.perfect(), mode="tilt-compensated")
    angle = math.radians(1.0)
    zc = comp.heading(HEADINGS, 0.0, 0.0)
    for roll, pitch, coefficient in ((angle, 0.0, co.J), (0.0, angle, co.I)):
        measured = wrap_angle(comp.heading(HEADINGS, roll, pitch) - zc)
        predicted = predicted_heeling_error(co, roll, pitch, zc)
        # first order in the angle: within 8 % of the amplitude (the residue is second order)
        assert np.max(np.abs(measured - predicted)) < 0.08 * abs(coefficient) * angle


def test_one_heading_and_many_agree_and_bad_coefficients_are_refused():
    co = ShipMagnetism.from_parameters(a=0.03, e=0.03, k=-0.1, R=3e-6).coefficients(FIELD)
    roll, pitch = np.array([0.01, -0.02]), np.array([0.005, 0.0])
    one = predicted_heeling_error(co, roll, pitch, 0.7)
    assert one == pytest.approx(co.J * roll * math.cos(0.7) - co.I * pitch * math.sin(0.7), abs=0.0)
    np.testing.assert_allclose(predicted_heeling_error(co, roll, pitch, np.full(2, 0.7)), one, rtol=1e-15)
    with pytest.raises(TypeError, match=r"coefficients must be a compass\.DeviationCoefficients"):
        predicted_heeling_error({"J": 1.0, "I": 0.0}, roll, pitch, 0.7)
