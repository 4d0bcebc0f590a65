"""The sea trial the hostile command-line and NMEA tests start from: a 10/10 zig-zag of the frigate-6's
linear first-order model (which a linear fit recovers exactly; the preset itself turns on its
characteristic), sampled at 1 Hz with gyro noise 0.05 deg and rate noise 0.01 deg/s (seed 0), and the
same trial as an NMEA 0183 log."""

from __future__ import annotations

import dataclasses
import datetime as dt
import functools
import io
import math

import numpy as np

import plant
from autopilot.io import nmea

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


@functools.lru_cache(maxsize=1)
def nmea_lines() -> tuple[str, ...]:
    """The trial as NMEA lines (RMC, HDT, HDG, ROT, RSA each second; from 08:00 UTC on 1 March 2026)."""
    t, psi, rudder, rate = trial()
    buf = io.StringIO()
    nmea.write_log(buf, t, psi, psi, np.zeros(t.size), 0.0, rate, rudder,
                   start=dt.datetime(2026, 3, 1, 8, 0, 0), position=(50.0, -1.0), speed=SHIP.speed)
    return tuple(buf.getvalue().splitlines())


def sentence(body: str) -> str:
    """An NMEA sentence of ``body`` with its checksum."""
    checksum = functools.reduce(lambda a, c: a ^ ord(c), body, 0)
    return f"${body}*{checksum:02X}"
