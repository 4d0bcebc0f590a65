"""The sea trial the hostile command-line and NMEA tests start from: a 10/10 zig-zag of the frigate-6's
linear first-order model (which a linear fit recovers exactly; the preset itself turns on its
characteristic), sampled at 1 Hz with gyro noise 0.05 deg and rate noise 0.01 deg/s (seed 0)."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

import plant

_PRESET = plant.presets.get("frigate-6")
SHIP = dataclasses.replace(_PRESET, steering=_PRESET.steering.linear_part())


@functools.lru_cache(maxsize=1)
def trial() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Time (s), measured heading (rad, unwrapped), rudder angle (rad) and measured rate (rad/s)."""
    tr = plant.sampled_zigzag(SHIP, math.radians(10.0), dt=1.0, reversals=4)
    rng = np.random.default_rng(0)
    psi = tr.psi + math.radians(0.05) * rng.standard_normal(tr.t.size)
    rate = tr.r + math.radians(0.01) * rng.standard_normal(tr.t.size)
    return tr.t, psi, tr.rudder, rate
