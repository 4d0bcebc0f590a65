"""envs.episode_sea: the compiled drawing of an episode's waves equals plant's numpy functions."""

from __future__ import annotations

import math

import numpy as np
import pytest

import plant
from envs import episode_sea
from envs.cosim import _calm_response
from envs.episode_sea import EpisodeSeas
from plant import presets


@pytest.mark.parametrize("name", ["mariner", "mariner-first-order", "frigate-12", "zeefakkel"])
def test_the_compiled_seas_are_plants_components_and_gains(name):
    ship = presets.get(name)
    n, m, dt = 12, 16, 1.0
    rng = np.random.default_rng(5)
    seas = [plant.SeaState(hs, tp, direction=math.radians(d), weather_helm=helm)
            for hs, tp, d, helm in zip(rng.uniform(0.5, 5.0, n), rng.choice([6.0, 8.0, 11.0], n),
                                       rng.uniform(0.0, 360.0, n), rng.uniform(-0.01, 0.01, n), strict=True)]
    course = rng.uniform(-math.pi, math.pi, n)
    uniforms = rng.random((n, 2 * m))
    batch = plant.ShipBatch.from_ship(ship, n, dt)
    want = plant.wave_response(batch, plant.waves_from_uniforms(seas, batch, uniforms, course))

    # into a larger batch's arrays at some rows, the others untouched
    big = 20
    rows = np.array([0, 2, 3, 5, 7, 8, 11, 12, 13, 16, 18, 19])
    response = _calm_response(big, m, dt / float(batch.substeps[0]))
    z_re, z_im = np.full((big, m), 7.0), np.full((big, m), 7.0)
    sampler = EpisodeSeas(plant.ShipBatch.from_ship(ship, big, dt))
    sampler.draw(rows, seas, course, uniforms, response, z_re, z_im)
    for field in ("frequency", "phase", "weights", "weather_helm", "gain_re", "gain_im", "rotation_re",
                  "rotation_im", "substep"):
        got, expected = getattr(response, field)[rows], getattr(want, field)
        scale = np.abs(expected).max()
        # the gains are stored in float32 (plant.seaway.GAIN_DTYPE): the two float64 computations, equal
        # to 1e-12, may round to neighbouring float32 numbers, one float32 ulp (2^-23) apart
        rtol = 2.0**-23 if field.startswith("gain") else 1e-12
        np.testing.assert_allclose(got, expected, rtol=rtol, atol=1e-13 * scale, err_msg=field)
    np.testing.assert_allclose(z_re[rows], np.cos(want.phase), rtol=0, atol=1e-15)
    np.testing.assert_allclose(z_im[rows], np.sin(want.phase), rtol=0, atol=1e-15)
    assert response.gain_re.dtype == response.gain_im.dtype == plant.seaway.GAIN_DTYPE
    others = np.setdiff1d(np.arange(big), rows)
    assert (z_re[others] == 7.0).all() and (response.gain_re[others] == 0.0).all()


def test_a_following_sea_with_encounter_frequencies_near_zero_has_finite_gains():
    """Waves overtaking the ship at its speed meet it at omega_e ~ 0: the heading's row stays regular."""
    ship = presets.get("mariner")
    n, m = 4, 32
    batch = plant.ShipBatch.from_ship(ship, n, 1.0)
    seas = [plant.SeaState(2.5, 8.0, direction=math.pi)] * n  # from astern: travelling towards 0
    uniforms = np.random.default_rng(2).random((n, 2 * m))
    response = _calm_response(n, m, 1.0 / float(batch.substeps[0]))
    z = np.zeros((n, m)), np.zeros((n, m))
    EpisodeSeas(batch).draw(np.arange(n), seas, np.zeros(n), uniforms, response, *z)
    assert np.isfinite(response.gain_re).all() and np.isfinite(response.gain_im).all()
    assert np.abs(response.frequency).min() < 0.1  # near zero indeed
    want = plant.wave_response(batch, plant.waves_from_uniforms(seas, batch, uniforms, 0.0))
    scale = np.abs(want.gain_re).max()
    np.testing.assert_allclose(response.gain_re, want.gain_re, rtol=1e-12, atol=1e-13 * scale)


def test_the_search_within_a_bin_is_numpys_interp():
    """The frequency of a cumulative energy, searched between the ranks of its bin's ends, is numpy.interp's
    number bit for bit: inside bins, on their edges, on the table's points and where the table is flat
    (a spectrum's tail whose energy underflows repeats its cumulative values)."""
    rng = np.random.default_rng(3)
    parts = [np.zeros(5), rng.random(300), [0.5] * 4, rng.uniform(0.5, 1.0, 200), np.ones(6)]
    cdf = np.concatenate(parts)
    cdf.sort()
    grid = np.linspace(0.3, 3.0, cdf.size)
    edges = np.sort(np.concatenate([[0.0, 0.5, 1.0], rng.random(14)]))  # 0.5: an edge on the flat part
    lower, share = edges[:-1], np.diff(edges)
    first = np.searchsorted(cdf, lower, side="right")
    last = np.searchsorted(cdf, lower + share, side="right")
    table_x, table_f = cdf[None, :], grid[None, :]
    for q in range(len(lower)):
        u = np.concatenate([[0.0, np.nextafter(1.0, 0.0)], rng.random(50)])
        on_table = cdf[(cdf >= lower[q]) & (cdf <= lower[q] + share[q])]
        points = np.concatenate([lower[q] + u * share[q], on_table])
        for x in points:
            got = episode_sea._interp_within(x, table_x, table_f, 0, first[q], last[q])
            assert got == np.interp(x, cdf, grid), (q, x)


def test_one_sea_for_all_ships_is_a_list_of_it():
    ship = presets.get("mariner")
    n, m = 6, 16
    batch = plant.ShipBatch.from_ship(ship, n, 1.0)
    sea = plant.SeaState(2.0, 7.0, direction=1.0, weather_helm=0.003)
    rng = np.random.default_rng(9)
    course, uniforms = rng.uniform(-math.pi, math.pi, n), rng.random((n, 2 * m))
    out = []
    for seas in (sea, [sea] * n):
        response = _calm_response(n, m, 1.0 / float(batch.substeps[0]))
        z = np.zeros((n, m)), np.zeros((n, m))
        EpisodeSeas(batch).draw(np.arange(n), seas, course, uniforms, response, *z)
        out.append([response.gain_re, response.gain_im, response.frequency, response.weather_helm, *z])
    for a, b in zip(*out, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_list_of_seas_must_have_one_per_ship():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 3, 1.0)
    response = _calm_response(3, 16, 1.0 / float(batch.substeps[0]))
    with pytest.raises(ValueError, match=r"seas must be a plant.SeaState or a list of 3 \(one per row\)"):
        EpisodeSeas(batch).draw(np.arange(3), [plant.SeaState(2.0, 7.0)] * 2, np.zeros(3), np.zeros((3, 32)),
                                response, np.zeros((3, 16)), np.zeros((3, 16)))
