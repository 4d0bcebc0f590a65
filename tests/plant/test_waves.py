"""Sea spectra, sampled components, encounter frequency and wave forcing (plant/waves.py)."""

import math

import numpy as np
import pytest
import scipy.integrate

import plant
from plant import presets
from plant.waves import box_factor


@pytest.mark.parametrize("spectrum", ["jonswap", "pierson-moskowitz"])
@pytest.mark.parametrize("hs,tp", [(2.5, 7.0), (4.0, 11.0)])
def test_spectrum_zeroth_moment_is_hs_squared_over_16(spectrum, hs, tp):
    sea = plant.SeaState(hs, tp, spectrum=spectrum)
    m0 = sum(scipy.integrate.quad(lambda w: sea.spectral_density(w)[()], a, b, limit=200)[0]
             for a, b in ((1e-3, sea.peak_frequency), (sea.peak_frequency, 60.0)))
    assert m0 == pytest.approx(hs**2 / 16.0, rel=1e-6)
    assert sea.m0 == hs**2 / 16.0


def test_spectrum_peaks_at_the_peak_frequency():
    for spectrum in ("jonswap", "pierson-moskowitz"):
        sea = plant.SeaState(3.0, 9.0, spectrum=spectrum)
        w = np.linspace(0.3, 2.0, 20001)
        assert w[np.argmax(sea.spectral_density(w))] == pytest.approx(sea.peak_frequency, abs=1e-3)


def test_pierson_moskowitz_closed_form():
    sea = plant.SeaState(3.0, 9.0, spectrum="pierson-moskowitz")
    w = np.array([0.5, 0.7, 1.2])
    wp = 2 * math.pi / 9.0
    exact = 5.0 / 16.0 * 9.0 * wp**4 / w**5 * np.exp(-1.25 * (wp / w) ** 4)
    np.testing.assert_allclose(sea.spectral_density(w), exact, rtol=1e-14)


@pytest.mark.parametrize("m", [1, 16, 100])
def test_sampled_variance_equals_m0(m):
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 3, 0.1)
    seas = [plant.SeaState(3.0, 9.0), plant.SeaState(1.0, 6.0, spectrum="pierson-moskowitz"),
            plant.SeaState.calm()]
    w = plant.sample_waves(seas, batch, np.random.default_rng(0), n_components=m)
    np.testing.assert_allclose(w.variance(), [9 / 16, 1 / 16, 0.0], rtol=1e-12, atol=0)
    assert w.amplitude.shape == (3, m)


def _band_cdf(sea):
    """The spectrum's cumulative energy over the sampled band, normalised to 1 (independent quadrature)."""
    lo, hi = sea.frequency_range()
    grid = np.linspace(lo, hi, 40001)
    cdf = scipy.integrate.cumulative_trapezoid(sea.spectral_density(grid), grid, initial=0)
    return grid, cdf / cdf[-1]


def test_sampled_energy_follows_the_spectrum():
    """Many components: the sampled energy below any frequency is the spectrum's, to one bin's energy."""
    sea = plant.SeaState(3.0, 9.0)
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 1, 0.1)
    w = plant.sample_waves(sea, batch, np.random.default_rng(1), n_components=2001)
    grid, cdf = _band_cdf(sea)
    order = np.argsort(w.frequency[0])
    energy = 0.5 * w.amplitude[0, order] ** 2 / sea.m0
    below = np.cumsum(energy)  # sampled energy at or below each component's frequency
    want = np.interp(w.frequency[0, order], grid, cdf)
    assert np.max(np.abs(below - want)) <= np.max(energy) + 1e-5  # 1e-5: plant's quadrature against this one
    # the energy median of the components is the spectrum's energy median
    assert w.frequency[0, order][np.searchsorted(below, 0.5)] == pytest.approx(np.interp(0.5, cdf, grid),
                                                                              rel=2e-3)


BIN_SEAS = [plant.SeaState(2.5, 8.0), plant.SeaState(4.0, 10.0, spectrum="pierson-moskowitz"),
            plant.SeaState(1.0, 5.5, gamma=7.0)]


@pytest.mark.parametrize("sea", BIN_SEAS, ids=["jonswap", "pm", "peaked"])
@pytest.mark.parametrize("m", [1, 2, 5, 16, 32, 64, 256])
def test_sampling_bins_hold_equal_energy_or_the_widest_ratio(sea, m):
    """Each component lies in its bin; a bin holds the common energy E or spans the ratio limit (less energy).

    The bins are read back from the components' amplitudes (a^2 / 2 = the bin's energy) and mapped to
    frequencies through an independent quadrature of the spectrum.
    """
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 1, 0.1)
    w = plant.sample_waves(sea, batch, np.random.default_rng(4), n_components=m)
    share = 0.5 * w.amplitude[0] ** 2 / sea.m0
    edges_f = np.concatenate([[0.0], np.cumsum(share)])
    assert edges_f[-1] == pytest.approx(1.0, rel=1e-12)
    grid, cdf = _band_cdf(sea)
    edges = np.interp(edges_f, cdf, grid)
    ratio = edges[1:] / edges[:-1]
    limit = plant.waves.bin_ratio_limit(m)
    assert limit == pytest.approx(8.0 ** (1.5 / m), rel=1e-15)
    # in log frequency; 1e-4: the two quadratures' resolution
    np.testing.assert_array_less(np.log(ratio), np.log(limit) + 1e-4)
    free = np.log(ratio) < 0.99 * np.log(limit)  # bins the ratio did not end: all hold the largest energy
    assert free.any()
    np.testing.assert_allclose(share[free], share.max(), rtol=1e-9)
    np.testing.assert_array_less(share[~free], share.max() * (1 + 1e-9))
    f = w.frequency[0]
    tol = 1e-3 * f
    assert np.all(f >= edges[:-1] - tol) and np.all(f <= edges[1:] + tol)
    if m == 1:
        assert share[0] == pytest.approx(1.0) and ratio[0] == pytest.approx(8.0, rel=1e-3)


def test_sampled_sea_is_unbiased():
    """The mean over seeds of the components' slope variance sum(a^2 k^2 / 2) is the spectrum's integral.

    The wave slope weighs the thin upper tail by omega^4, where the bins differ most from equal energy.
    """
    sea = plant.SeaState(2.5, 8.0)
    lo, hi = sea.frequency_range()
    band = scipy.integrate.quad(lambda x: sea.spectral_density(x)[()], lo, hi, limit=400)[0]
    exact = scipy.integrate.quad(lambda x: sea.spectral_density(x)[()] * (x * x / 9.81) ** 2, lo, hi,
                                 limit=400)[0] * sea.m0 / band
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 4000, 1.0)
    for m in (16, 64):
        w = plant.sample_waves(sea, batch, np.random.default_rng(8), n_components=m)
        slope = 0.5 * np.sum((w.amplitude * w.wavenumber) ** 2, axis=1)
        assert slope.mean() == pytest.approx(exact, rel=3.0 * slope.std() / math.sqrt(slope.size) / exact)
        assert slope.mean() == pytest.approx(exact, rel=0.01)


# ship and direction the waves come from (ship heading 0) whose frozen frequency g / (U cos mu) lies in the
# top equal-energy bin of 16, 1.86 to 4 omega_p (Tp 8 s)
STERN_QUARTERING = [("mariner", 120.0), ("mariner", 135.0), ("mariner", 150.0), ("frigate-9", 120.0),
                    ("frigate-9", 135.0), ("frigate-12", 120.0), ("zeefakkel", 135.0), ("zeefakkel", 150.0),
                    ("zeefakkel", 165.0)]


@pytest.mark.parametrize(("name", "from_deg"), STERN_QUARTERING)
def test_a_sparse_sea_freezes_no_more_than_a_narrow_bin(name, from_deg):
    """16 components, stern-quartering seas: the energy an episode meets at |omega_e| < 0.02 rad/s.

    Waves near g / (U cos mu) keep pace with the ship and act as a slowly varying yaw moment. The
    continuous sea holds little energy there; equal-energy bins put the top bin's sixteenth of the sea
    (1.86 to 4 omega_p) there in up to 9 % of the episodes. With the ratio limit an episode meets there
    at most the energy of the narrow bin around g / (U cos mu), under 4 % of the sea, and the mean over
    seeds is still the continuous sea's.
    """
    ship = presets.get(name)
    sea = plant.SeaState(2.5, 8.0, direction=math.radians(from_deg))
    batch = plant.ShipBatch.from_ship(ship, 4000, 1.0)
    w = plant.sample_waves(sea, batch, np.random.default_rng(2), n_components=16, course=0.0)
    slow = np.abs(w.encounter_frequency) < 0.02
    frozen = np.sum(0.5 * w.amplitude**2 * slow, axis=1) / sea.m0
    assert frozen.max() < 0.04
    grid, cdf = _band_cdf(sea)
    mu = math.radians(from_deg) + math.pi  # the waves travel towards from + pi; the ship heads 0
    assert 1.86 < 9.81 / (ship.speed * math.cos(mu)) / sea.peak_frequency < 4.0
    omega_e = grid - grid**2 / 9.81 * ship.speed * math.cos(mu)
    density = np.gradient(cdf, grid)
    want = scipy.integrate.trapezoid(density * (np.abs(omega_e) < 0.02), grid)
    assert frozen.mean() == pytest.approx(want, rel=4.0 * frozen.std() / math.sqrt(frozen.size) / want)


@pytest.mark.parametrize("name", ["mariner", "frigate-9", "frigate-12", "zeefakkel"])
def test_sparse_sea_course_error_scatter(name):
    """16 components, waves from 105 to 165 deg: the scatter over seeds of a PD-steered ship's course error.

    Each component's steady response is the closed loop's at its encounter frequency, so a sea's course-error
    variance is sum (a c)^2 / 2 |H(j omega_e)|^2, H = G / (1 + C G) from the equivalent rudder of the waves to
    the heading (G the Nomoto model, C the analytically tuned PD, ideal gear); the continuous sea's is the
    integral of autopilot.seaway's yaw-forcing spectrum times |H|^2. Over 400 seeds the mean agrees within
    6 % and the 99th percentile stays below 3 times the continuous value (2.3 at worst; with equal-energy
    bins alone 4.4, the top bin's sixteenth of the sea meeting the ship near omega_e = 0).
    """
    control = pytest.importorskip("control")
    from autopilot import seaway
    from autopilot.control import tuning

    ship = presets.get(name)
    pd = tuning.tune(ship, weight=0.1, step=math.radians(10.0)).controller
    feedback = control.feedback(ship.steering.transfer_function(), pd.transfer_function())

    def loop(s):
        return np.reshape(feedback(np.ravel(s)), np.shape(s))

    batch = plant.ShipBatch.from_ship(ship, 400, 1.0)
    for from_deg in (105.0, 120.0, 135.0, 150.0, 165.0):
        sea = plant.SeaState(2.5, 8.0, direction=math.radians(from_deg))
        spectrum = seaway.yaw_forcing_spectrum(ship, sea, 0.0, bins=4000)
        want = spectrum.band_variance(0.0, weight=np.abs(loop(1j * spectrum.frequency)) ** 2)
        w = plant.sample_waves(sea, batch, np.random.default_rng(0), n_components=16, course=0.0)
        yaw = plant.wave_forcing_from_phase(batch, w, np.zeros_like(w.phase), np.ones_like(w.phase)).yaw
        coef = w._coef["w_yaw"]  # each component's equivalent rudder amplitude, rad
        np.testing.assert_allclose(coef.sum(axis=1), yaw, rtol=1e-12, atol=1e-15)
        got = 0.5 * np.sum(coef**2 * np.abs(loop(1j * np.abs(w.encounter_frequency))) ** 2, axis=1) / want
        assert got.mean() == pytest.approx(1.0, abs=0.06), from_deg
        assert np.percentile(got, 99) < 3.0, from_deg


def test_encounter_frequency():
    ship = presets.get("mariner")
    batch = plant.ShipBatch.from_ship(ship, 1, 0.1)
    for came_from, sign in ((0.0, +1), (math.pi, -1), (math.pi / 2, 0)):  # head, following, beam
        w = plant.sample_waves(plant.SeaState(2.0, 8.0, direction=came_from), batch, np.random.default_rng(2),
                               n_components=8, course=0.0)
        k = w.frequency**2 / 9.81
        np.testing.assert_allclose(w.encounter_frequency, w.frequency + sign * k * ship.speed, atol=1e-12)


def test_determinism_with_seeded_generator():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 2, 0.1)
    sea = plant.SeaState(3.0, 8.0, direction=1.0)
    a = plant.sample_waves(sea, batch, np.random.default_rng(42))
    b = plant.sample_waves(sea, batch, np.random.default_rng(42))
    c = plant.sample_waves(sea, batch, np.random.default_rng(43))
    for name in ("amplitude", "frequency", "phase", "encounter_frequency"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.phase, c.phase)
    fa = plant.wave_forcing(batch, a, 12.3, np.array([0.1, 0.2]))
    fb = plant.wave_forcing(batch, b, 12.3, np.array([0.1, 0.2]))
    for x, y in zip(fa, fb, strict=True):
        np.testing.assert_array_equal(x, y)


def test_forcing_at_reference_course_equals_fast_path():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 2, 0.1)
    w = plant.sample_waves(plant.SeaState(3.0, 8.0, direction=2.0), batch, np.random.default_rng(5),
                           course=np.array([0.3, -1.0]))
    for t in (0.0, 17.0):
        slow = plant.wave_forcing(batch, w, t, np.array([0.3, -1.0]))
        fast = plant.wave_forcing(batch, w, t)
        for x, y in zip(slow, fast, strict=True):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-15)


def test_forcing_directions():
    """Head seas: no roll, no yaw; beam seas: no pitch, no yaw (symmetric hull)."""
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 1, 0.1)
    head = plant.sample_waves(plant.SeaState(3.0, 8.0, direction=0.0), batch, np.random.default_rng(1))
    beam_sea = plant.SeaState(3.0, 8.0, direction=math.pi / 2)
    beam = plant.sample_waves(beam_sea, batch, np.random.default_rng(1))
    for t in np.linspace(0, 100, 7):
        f = plant.wave_forcing(batch, head, t, np.zeros(1))
        assert abs(f.roll[0]) < 1e-15 and abs(f.yaw[0]) < 1e-14
        g = plant.wave_forcing(batch, beam, t, np.zeros(1))
        assert abs(g.pitch[0]) < 1e-15 and abs(g.yaw[0]) < 1e-14


def test_weather_helm_is_a_constant_yaw_forcing():
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 1, 0.1)
    w = plant.sample_waves(plant.SeaState.calm(weather_helm=0.05), batch, np.random.default_rng(0))
    f = plant.wave_forcing(batch, w, 3.0, np.zeros(1))
    assert f.yaw[0] == 0.05 and f.roll[0] == 0.0


def test_box_factor():
    x = np.array([0.0, 0.01, 0.049, 0.051, 1.0, 4.4934094579])  # last: first zero, tan x = x
    f = box_factor(x)
    exact = np.array([1.0] + [3 * (math.sin(v) - v * math.cos(v)) / v**3 for v in x[1:]])
    np.testing.assert_allclose(f, exact, rtol=1e-9, atol=1e-9)


def test_wave_roll_in_a_moderate_sea_is_a_few_degrees():
    """Mariner in beam seas, Hs = 3 m, Tp = 9 s: significant roll amplitude 1 to 6 deg."""
    ship = presets.get("mariner")
    batch = plant.ShipBatch.from_ship(ship, 4, 0.25)
    w = plant.sample_waves(plant.SeaState(3.0, 9.0, direction=math.pi / 2), batch, np.random.default_rng(11),
                           n_components=48)
    s = plant.initial_state(batch)
    rolls = []
    for k in range(4800):
        s = plant.step(batch, s, 0.0, plant.wave_forcing(batch, w, (k + 0.5) * 0.25))
        if k >= 800:
            rolls.append(s.roll)
    amp = np.degrees(2.0 * np.std(np.array(rolls)))
    assert 1.0 < amp < 6.0


def test_bad_sea_states():
    with pytest.raises(ValueError, match="significant_height"):
        plant.SeaState(-1.0)
    with pytest.raises(ValueError, match="peak_period"):
        plant.SeaState(1.0, 0.0)
    with pytest.raises(ValueError, match="spectrum"):
        plant.SeaState(1.0, 8.0, spectrum="bretschneider")
    with pytest.raises(ValueError, match="gamma"):
        plant.SeaState(1.0, 8.0, gamma=0.5)
    with pytest.raises(ValueError, match="omega"):
        plant.SeaState(1.0).spectral_density([0.0])
    batch = plant.ShipBatch.from_ship(presets.get("mariner"), 2, 0.1)
    with pytest.raises(TypeError, match="rng"):
        plant.sample_waves(plant.SeaState(1.0), batch, 42)
    with pytest.raises(ValueError, match="sea_states"):
        plant.sample_waves([plant.SeaState(1.0)] * 3, batch, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_components"):
        plant.sample_waves(plant.SeaState(1.0), batch, np.random.default_rng(0), n_components=0)
    w = plant.sample_waves(plant.SeaState(1.0), batch, np.random.default_rng(0))
    with pytest.raises(ValueError, match="heading"):
        plant.wave_forcing(batch, w, 0.0, np.zeros(3))
