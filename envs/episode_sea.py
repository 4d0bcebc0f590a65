"""The sea of each new episode, compiled: wave components from the ships' uniforms, and their step gains.

At a reset every ship draws its wave components (plant.waves_from_uniforms: M frequencies within
the spectrum's sampling bins, M phases) and the co-simulation needs their exact step gains
(plant.wave_response). Written in numpy, over a batch of 65,536 ships of 16 components, that is
some sixty passes over a million complex numbers (seconds); here one compiled loop computes
each component in registers, from plant's own formulas compiled from their source:
plant.waves.component_forcing (wavenumber, encounter frequency, directional weights),
plant.seaway.state_phasors, rotation_and_integral and step_gains (the exact increment of the
linear ship over a substep). What is restated is the bookkeeping only: the interpolation of a
frequency in the spectrum's cumulative energy within its bin (np.interp in plant.waves.sampling_bins,
as plant.waves_from_uniforms does), the amplitude sqrt(2 m0 E_j) of a bin of energy
share E_j, the phase 2 pi u, the phasor at t = 0, and plant.waves.box_factor and length_factor for
numbers (plant's are written for arrays). tests/envs/test_episode_sea.py pins the result to
plant.waves_from_uniforms followed by plant.wave_response.

The results are written into the co-simulation's arrays at the resetting ships' rows, so a
partial reset copies nothing else.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

import plant
from plant import seaway
from plant.waves import component_forcing, component_hull

from . import compilation, threads

_jit = compilation.njit(nogil=True, error_model="numpy")
_inline = compilation.njit(nogil=True, error_model="numpy", inline="always")


@_inline
def _box_factor(x):
    """plant.waves.box_factor of a number (its np.where would make arrays of every number here)."""
    if abs(x) < 0.05:
        x2 = x * x
        return 1.0 - x2 / 10.0 + x2 * x2 / 280.0
    return 3.0 * (math.sin(x) - x * math.cos(x)) / (x * x * x)


@_inline
def _length_factor(x):
    """plant.waves.length_factor of a number, sin(x) / x (1 at 0)."""
    return 1.0 if x == 0.0 else math.sin(x) / x


# plant's formula, compiled from its source with the two factors of a number
_forcing = _inline(compilation.with_globals(component_forcing, box_factor=_box_factor,
                                            length_factor=_length_factor))
_phasors = _inline(seaway.state_phasors)
_rotation_and_integral = _inline(seaway.rotation_and_integral)
_step_gains = _inline(seaway.step_gains)
_TWO_PI = 2.0 * math.pi


@_inline
def _interp_within(x, xp, fp, g, first, last):
    """numpy.interp(x, xp[g], fp[g]) at one point x of increasing xp[g], its place searched in [first, last].

    The place is numpy.searchsorted(xp[g], x, side="right"), the first index whose xp exceeds x; the
    caller knows it lies in [first, last] (the ranks of the ends of x's sampling bin), so the
    bisection takes the bin's few hundred points instead of the whole table (without branches to
    mispredict: each halving selects), and ends at the index numpy finds. Then numpy's formula.
    (numba's np.interp checks the whole table at every call; indexing row g in place makes no view.)
    """
    place, count = first, last - first
    while count > 0:  # the first index in [place, place + count] whose xp exceeds x
        half = count >> 1
        beyond = xp[g, place + half] <= x
        place = place + half + 1 if beyond else place
        count = count - half - 1 if beyond else half
    j = place - 1
    if j >= xp.shape[1] - 1:
        return fp[g, -1]
    if j < 0:
        return fp[g, 0]
    slope = (fp[g, j + 1] - fp[g, j]) / (xp[g, j + 1] - xp[g, j])
    return slope * (x - xp[g, j]) + fp[g, j]


@_jit
def _seas_span(lo, hi, rows, uniforms, group, cdf, grid, lower, share, ranks, m0, towards, course, hull, yaw,
               roll, pitch, phi, h, frequency, phase, weights, gain_re, gain_im, rot_re, rot_im, z_re, z_im):
    """Components and gains of ships rows[j], lo <= j < hi, from uniforms[j] (the jitter's M, then the
    phases' M) into row rows[j] of the outputs. ``group[j]``: the row of ``cdf``/``grid`` (the cumulative
    energy and its frequencies), of ``lower``/``share`` (the bins' lower edges and energy shares) and of
    ``ranks`` (numpy.searchsorted of each bin's ends in ``cdf``, side "right") of ship j's spectrum;
    ``m0``, ``towards``, ``course``: its sea's variance (m^2), the direction its waves
    travel towards and its reference course (rad)."""
    m = frequency.shape[1]
    speed, half_beam, half_length, draught, r_eff, yaw_scale = hull
    for j in range(lo, hi):
        i = rows[j]
        g = group[j]
        mu = towards[j] - course[j]
        for q in range(m):
            energy = lower[g, q] + uniforms[j, q] * share[g, q]  # the frequency's cumulative energy
            omega = _interp_within(energy, cdf, grid, g, ranks[g, q, 0], ranks[g, q, 1])
            amp = np.sqrt(2.0 * m0[j] * share[g, q])
            _, omega_e, _, _, _, _, _, w_roll, w_pitch, w_yaw = _forcing(
                omega, amp, mu, speed, half_beam, half_length, draught, r_eff, yaw_scale)
            x = _phasors(omega_e, w_yaw, w_roll, w_pitch, yaw, roll, pitch)
            rotation, e1 = _rotation_and_integral(omega_e, h)
            gains = _step_gains(x, rotation, e1, phi)
            eps = 0.0 + _TWO_PI * uniforms[j, m + q]
            frequency[i, q] = omega_e
            phase[i, q] = eps
            weights[i, 0, q] = w_yaw
            weights[i, 1, q] = w_roll
            weights[i, 2, q] = w_pitch
            for s in range(7):
                gain_re[i, s, q] = gains[s].real
                gain_im[i, s, q] = gains[s].imag
            rot_re[i, q] = rotation.real
            rot_im[i, q] = rotation.imag
            z_re[i, q] = math.cos(eps)
            z_im[i, q] = math.sin(eps)


def _seas_chunks(chunks, rows, uniforms, group, cdf, grid, lower, share, ranks, m0, towards, course, hull,
                 yaw, roll, pitch, phi, h, frequency, phase, weights, gain_re, gain_im, rot_re, rot_im, z_re,
                 z_im):
    """:func:`_seas_span` over the ships ``rows`` in ``chunks`` spans (one after the other, or on numba's
    threads in the parallel build: the ships are independent, the numbers the same)."""
    n = rows.shape[0]
    for c in numba.prange(chunks):
        _seas_span(c * n // chunks, (c + 1) * n // chunks, rows, uniforms, group, cdf, grid, lower, share,
                   ranks, m0, towards, course, hull, yaw, roll, pitch, phi, h, frequency, phase, weights,
                   gain_re, gain_im, rot_re, rot_im, z_re, z_im)


_seas = _jit(_seas_chunks)
_seas_parallel = compilation.njit(nogil=True, error_model="numpy", parallel=True)(
    compilation.renamed(_seas_chunks, "_parallel"))


class EpisodeSeas:
    """The compiled drawing of new episodes' seas for a batch of one ship kind.

    Parameters
    ----------
    batch : plant.ShipBatch
        The co-simulation's ships (copies of one ship: its first ship's hull and substep are used).
    """

    def __init__(self, batch: plant.ShipBatch) -> None:
        a, b, bf = batch.continuous
        self._yaw, self._roll, self._pitch = seaway.response_blocks(a[0], b[0], bf[0])
        self._phi = np.ascontiguousarray(batch.phi[0])
        self._h = float(batch.dt / batch.substeps[0])
        self._hull = tuple(float(v[0]) for v in component_hull(_first(batch)))

    def draw(self, rows: NDArray[np.int64], seas: plant.SeaState | list[plant.SeaState],
             course: NDArray[np.float64], uniforms: NDArray[np.float64], response: plant.WaveResponse,
             z_re: NDArray[np.float64], z_im: NDArray[np.float64], choice: threads.ThreadChoice | None = None,
             chunks: int = 1) -> None:
        """Write the new episodes' waves of ships ``rows`` into ``response`` and the phasors z at t = 0.

        Parameters
        ----------
        rows : (k,) int64 array
            The resetting ships.
        seas : plant.SeaState or list of k plant.SeaState
            Their seas: one for all of them, or one each.
        course : (k,) array
            Their reference courses, rad.
        uniforms : (k, 2 M) array
            Their uniforms in [0, 1): the positions within the bins, then the phases / 2 pi.
        response : plant.WaveResponse
            The co-simulation's wave response (N ships), overwritten at ``rows``.
        z_re, z_im : (N, M) arrays
            The phasors cos and sin of the phases, overwritten at ``rows`` (their values at t = 0).
        choice : envs.threads.ThreadChoice, optional
            The co-simulation's choice between numba's threads and serial (default serial).
        chunks : int, optional
            Spans the ships are cut into (numba's threads, when the choice is parallel).
        """
        k = len(rows)
        one = isinstance(seas, plant.SeaState)  # one sea for all: the common case, no per-ship Python
        if not one and len(seas) != k:
            raise ValueError(f"seas must be a plant.SeaState or a list of {k} (one per row), got {len(seas)}")
        groups: dict[tuple, int] = {}
        first: list[plant.SeaState] = []  # each group's first sea
        group = np.zeros(k, dtype=np.int64)
        for j, s in enumerate([seas] if one else seas):
            group[j] = groups.setdefault((s.peak_period, s.spectrum, s.gamma), len(groups))
            if group[j] == len(first):
                first.append(s)
        m = response.frequency.shape[1]
        bins = [plant.waves.sampling_bins(s, m) for s in first]
        cdf = np.array([b.cdf for b in bins])
        grid = np.array([b.frequency for b in bins])
        lower = np.array([b.lower for b in bins])
        share = np.array([b.share for b in bins])
        # where each bin's ends rank in its table: a frequency drawn in the bin is searched between them
        ranks = np.empty((*lower.shape, 2), dtype=np.int64)
        for g in range(len(groups)):
            ranks[g, :, 0] = np.searchsorted(cdf[g], lower[g], side="right")
            ranks[g, :, 1] = np.searchsorted(cdf[g], lower[g] + share[g], side="right")
        if one:
            m0 = np.full(k, seas.m0)
            towards = np.full(k, seas.direction + math.pi)
            helm = seas.weather_helm
        else:
            m0 = np.array([s.m0 for s in seas])
            towards = np.array([s.direction + math.pi for s in seas])
            helm = np.array([s.weather_helm for s in seas])
        r = response
        args = (rows, uniforms, group, cdf, grid, lower, share, ranks, m0, towards, course, self._hull,
                self._yaw, self._roll, self._pitch, self._phi, self._h, r.frequency, r.phase, r.weights,
                r.gain_re, r.gain_im, r.rotation_re, r.rotation_im, z_re, z_im)
        if choice is None:
            _seas(1, *args)
        else:
            threads.run(_seas_parallel, _seas, choice, chunks, *args, timing=False)
        r.weather_helm[rows] = helm


def _first(batch: plant.ShipBatch) -> plant.ShipBatch:
    """A batch of the first ship alone (component_hull reads every ship of its batch)."""
    return plant.ShipBatch.from_ship(batch.ships[0], 1, batch.dt)
