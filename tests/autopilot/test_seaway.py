"""The seaway as the autopilot sees it: the yaw moment's encounter-frequency spectrum, its shaping filter."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.integrate

import plant
from autopilot.seaway import forcing as seaway

MARINER = plant.presets.get("mariner")
ROUGH = plant.SeaState(4.0, 10.0, direction=math.radians(150.0))


def sampled_coefficients(ship, sea, course, m, seed=0):
    """Each component's yaw forcing per metre of amplitude, through plant's public forcing function."""
    batch = plant.ShipBatch.from_ship(ship, 1, 1.0)
    waves = plant.sample_waves(sea, batch, np.random.default_rng(seed), n_components=m, course=course)
    zeros = np.zeros((1, m))
    coef = np.empty(m)
    for j in range(m):
        one = zeros.copy()
        one[0, j] = 1.0
        coef[j] = plant.wave_forcing_from_phase(batch, waves, zeros, one).yaw[0] - waves.weather_helm[0]
    return waves, coef / waves.amplitude[0]


@pytest.mark.parametrize(
    ("direction_deg", "course_deg"), [(150.0, 30.0), (45.0, 0.0), (200.0, 10.0), (300.0, 80.0)]
)
def test_yaw_transfer_equals_plants_sampled_components(direction_deg, course_deg):
    sea = plant.SeaState(3.0, 9.0, direction=math.radians(direction_deg))
    course = math.radians(course_deg)
    waves, coef = sampled_coefficients(MARINER, sea, course, 48)
    mu = seaway.relative_wave_direction(sea, course)
    mine = seaway._yaw_forcing_transfer(MARINER, waves.frequency[0], mu)
    np.testing.assert_allclose(mine, coef, rtol=1e-12, atol=1e-14 * np.max(np.abs(coef)))
    np.testing.assert_allclose(
        seaway.encounter_frequency(MARINER, sea, course, waves.frequency[0]),
        waves.encounter_frequency[0],
        rtol=1e-13,
    )


def test_spectrum_variance_is_the_integral_of_the_forcing_and_the_sampled_seas_mean():
    course = math.radians(30.0)
    spec = seaway.yaw_forcing_spectrum(MARINER, ROUGH, course)
    mu = seaway.relative_wave_direction(ROUGH, course)
    lo, hi = ROUGH.frequency_range()
    band = scipy.integrate.quad(lambda w: float(ROUGH.spectral_density(w)[()]), lo, hi, limit=200)[0]

    def energy(w):
        return float(
            ROUGH.spectral_density(w)[()] * seaway._yaw_forcing_transfer(MARINER, np.array([w]), mu)[0] ** 2
        )

    pts = np.linspace(lo, hi, 9)
    exact = sum(
        scipy.integrate.quad(energy, a, b, limit=200)[0] for a, b in itertools.pairwise(pts)
    )
    exact *= ROUGH.m0 / band  # plant's components share m0 over the sampled band
    assert spec.variance == pytest.approx(exact, rel=1e-4)
    # plant's realisations: sum (a c)^2 / 2 averages to the same variance
    sampled = [
        0.5 * np.sum((w.amplitude[0] * c) ** 2)
        for w, c in (sampled_coefficients(MARINER, ROUGH, course, 512, seed) for seed in range(3))
    ]
    assert np.mean(sampled) == pytest.approx(exact, rel=3e-3)


def test_the_spectrum_is_folded_onto_the_encounter_frequency():
    # stern-quartering sea: the energy meets the ship between 0 and the fold omega_e = g / (4 U cos mu)
    course = math.radians(30.0)
    spec = seaway.yaw_forcing_spectrum(MARINER, ROUGH, course)
    mu = seaway.relative_wave_direction(ROUGH, course)
    fold = 9.81 / (4.0 * MARINER.speed * math.cos(mu))
    assert np.all(spec.density[spec.frequency > fold + spec.bin_width] == 0.0)
    # most of the energy near the encounter frequency of the sea's peak (the fold's singular bin aside)
    p = spec.peak_encounter_frequency
    assert spec.band_variance(0.8 * p, 1.2 * p) > 0.8 * spec.variance


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 180.0, 270.0])
def test_no_yaw_moment_in_head_following_and_beam_seas(direction_deg):
    sea = plant.SeaState(4.0, 10.0, direction=math.radians(direction_deg))
    spec = seaway.yaw_forcing_spectrum(MARINER, sea, 0.0)
    assert spec.variance == 0.0
    fit = seaway.fit_shaping_filter(spec)
    assert fit.order == 0 and fit.fitted_variance() == 0.0


def test_calm_water_has_no_forcing():
    spec = seaway.yaw_forcing_spectrum(MARINER, plant.SeaState.calm(), 0.3)
    assert spec.variance == 0.0


@pytest.mark.parametrize(("direction_deg", "course_deg"), [(150.0, 30.0), (45.0, 0.0), (120.0, 0.0)])
def test_shaping_filter_fits_the_spectrum(direction_deg, course_deg):
    sea = plant.SeaState(4.0, 10.0, direction=math.radians(direction_deg))
    spec = seaway.yaw_forcing_spectrum(MARINER, sea, math.radians(course_deg))
    fit = seaway.fit_shaping_filter(spec)
    assert fit.order == 4 * fit.b.shape[1] <= 24
    assert np.all(np.linalg.eigvals(fit.a).real < 0.0)
    # the state space's spectrum is the fitted one: its integral is the Lyapunov variance
    dense = np.linspace(0.0, 6.0 * spec.frequency[-1], 60001)
    integral = scipy.integrate.trapezoid(fit.spectral_density(dense), dense)
    assert integral == pytest.approx(fit.fitted_variance(), rel=2e-3)
    rel = np.sqrt(
        np.sum((fit.spectral_density(spec.frequency) - spec.density) ** 2) / np.sum(spec.density**2)
    )
    assert rel == pytest.approx(fit.relative_error, rel=1e-9)
    assert fit.weighted_error < 0.1
    assert fit.relative_error < 0.25
    assert abs(fit.variance_error) < 0.2
    assert fit.variance == spec.variance


def test_bad_input():
    spec = seaway.yaw_forcing_spectrum(MARINER, ROUGH, 0.5)
    with pytest.raises(ValueError, match="resonances"):
        seaway.fit_shaping_filter(spec, 0)
    with pytest.raises(ValueError, match="bins"):
        seaway.yaw_forcing_spectrum(MARINER, ROUGH, 0.5, bins=3)
    with pytest.raises(TypeError, match="ship"):
        seaway.yaw_forcing_spectrum("mariner", ROUGH, 0.5)
    with pytest.raises(ValueError, match="course"):
        seaway.yaw_forcing_spectrum(MARINER, ROUGH, math.nan)
    with pytest.raises(TypeError, match="spectrum"):
        seaway.fit_shaping_filter(ROUGH)
