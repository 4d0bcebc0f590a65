"""plant.seaway.wave_increment over spans of ships (ships last): the complex sum it stands for, and the
same numbers whatever span a ship is in (plant.step steps each ship alone, the environments in tiles)."""

import numba
import numpy as np

from plant import seaway
from plant.compiled import inlined

_inlined = inlined(seaway.wave_increment, numba.njit(inline="always"))


@numba.njit
def _increment(lo, hi, z_re, z_im, rot_re, rot_im, gain_re, gain_im, w):
    _inlined(lo, hi, z_re, z_im, rot_re, rot_im, gain_re, gain_im, w)


def _waves(n, m, seed):
    rng = np.random.default_rng(seed)
    theta, omega_h = rng.uniform(0.0, 2 * np.pi, (m, n)), rng.uniform(-1.0, 1.0, (m, n))
    gains = rng.normal(size=(7, m, n)) + 1j * rng.normal(size=(7, m, n))
    return (np.cos(theta), np.sin(theta), np.cos(omega_h), np.sin(omega_h), gains.real.copy(),
            gains.imag.copy())


def test_the_increment_is_the_real_part_of_the_gains_times_the_phasors():
    n, m = 13, 5
    z_re, z_im, rot_re, rot_im, g_re, g_im = _waves(n, m, 1)
    z = z_re + 1j * z_im
    w = np.full((7, n), np.nan)
    _increment(0, n, z_re, z_im, rot_re, rot_im, g_re, g_im, w)
    want = np.einsum("skn,kn->sn", g_re + 1j * g_im, z).real
    np.testing.assert_allclose(w, want, rtol=0, atol=1e-14 * np.abs(want).max())
    np.testing.assert_allclose(z_re + 1j * z_im, z * (rot_re + 1j * rot_im), rtol=0, atol=1e-15)


def test_a_ships_numbers_do_not_depend_on_its_span():
    n, m = 23, 7
    whole = _waves(n, m, 2)
    alone = [a.copy() for a in whole]
    w_whole = np.empty((7, n))
    _increment(0, n, *whole, w_whole)
    w_alone = np.empty((7, n))
    for lo, hi in ((0, 1), (1, 9), (9, 10), (10, n)):  # spans of one and more, the columns lo.. of w
        part = np.empty((7, hi - lo))
        _increment(lo, hi, *alone, part)
        w_alone[:, lo:hi] = part
    np.testing.assert_array_equal(w_alone, w_whole)
    for a, b in zip(alone, whole, strict=True):
        np.testing.assert_array_equal(a, b)


def test_calm_water_adds_nothing():
    w = np.full((7, 3), np.nan)
    empty = np.empty((0, 3))
    _increment(0, 3, empty, empty, empty, empty, np.empty((7, 0, 3)), np.empty((7, 0, 3)), w)
    np.testing.assert_array_equal(w, 0.0)
