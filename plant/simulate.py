"""Open-loop simulation of one ship: a rudder command time series in, a trajectory out.

The ship is advanced by :func:`plant.step` (dynamics.py: exact discretisation of the linear
parts, the waves' sinusoids integrated exactly (plant.seaway), the nonlinear terms by the
exponential trapezoidal rule, the gear's exact path). The waves' encounter frequencies and
directional factors are those of the initial heading, the reference course of the sampled sea
(plant.waves): exact for a ship that keeps its course, an approximation for one that turns far
from it.

The track (x north, y east, of midships) is integrated from the speed U and the heading psi,
as a Nomoto model allows (no drift angle): over a step with the heading taken linear in
time, ``dx = U dt cos(psi_mid) sinc(dpsi / 2)`` and ``dy = U dt sin(psi_mid) sinc(dpsi / 2)``,
exact for a constant rate of turn and second-order accurate otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import finite_array, real_scalar
from .dynamics import ShipBatch, initial_state, step
from .ship import Ship
from .waves import SeaState, WaveComponents, sample_waves, wave_response

MAX_STEPS = 10_000_000
"""Most steps one simulation may take (a 1200 s run at 0.1 ms): more is a unit mistake in dt."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Time series of one ship, sampled at t = 0, dt, 2 dt, ... (n + 1 samples).

    Parameters
    ----------
    t : (n + 1,) array
        Time, s.
    psi : (n + 1,) array
        Heading, rad (continuous, not wrapped).
    r : (n + 1,) array
        Rate of turn, rad/s.
    rudder : (n + 1,) array
        Rudder angle, rad.
    command : (n + 1,) array
        Rudder command over the step that starts at each sample, rad (last: repeated).
    roll : (n + 1,) array
        Roll angle phi (starboard down +), rad.
    pitch : (n + 1,) array
        Pitch angle theta (bow up +), rad.
    x : (n + 1,) array
        Track of midships, north, m.
    y : (n + 1,) array
        Track of midships, east, m.
    """

    t: FloatArray
    psi: FloatArray
    r: FloatArray
    rudder: FloatArray
    command: FloatArray
    roll: FloatArray
    pitch: FloatArray
    x: FloatArray
    y: FloatArray


def track_increment(
    speed: float, dt: float, psi0: FloatArray, psi1: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """North and east distance run in a step with the heading linear from psi0 to psi1, m."""
    dpsi = psi1 - psi0
    mid = 0.5 * (psi0 + psi1)
    run = speed * dt * np.sinc(dpsi / (2.0 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
    return run * np.cos(mid), run * np.sin(mid)


def simulate(
    ship: Ship,
    rudder_command: ArrayLike | Callable[[float], float],
    dt: float,
    rng: np.random.Generator | None = None,
    disturbance: SeaState | None = None,
    *,
    duration: float | None = None,
    heading: float = 0.0,
    n_components: int = 32,
    components: WaveComponents | None = None,
) -> Trajectory:
    """Simulate ``ship`` under an open-loop rudder command.

    Parameters
    ----------
    ship : Ship
    rudder_command : (n,) array, float or callable
        Commanded rudder angle, rad: one value per step (n steps), a constant (needs
        ``duration``), or a function of time t (s) called at the start of each step (needs
        ``duration``).
    dt : float
        Step, s (> 0).
    rng : numpy.random.Generator, optional
        Needed when ``disturbance`` has waves.
    disturbance : SeaState, optional
        Waves and weather helm; None for calm water.
    duration : float, optional
        Simulated time, s, for a constant or callable command (rounded to whole steps).
    heading : float, optional
        Initial heading, rad; the ship starts on a straight course.
    n_components : int, optional
        Wave components.
    components : WaveComponents, optional
        Wave components already sampled for one ship of this kind (e.g. an environment's), used
        instead of sampling ``disturbance``'s; their reference course should be ``heading``.

    Returns
    -------
    Trajectory
    """
    if not isinstance(ship, Ship):
        raise TypeError(f"ship must be a Ship, got {type(ship).__name__}")
    dt = real_scalar("dt", dt, positive=True)
    heading = real_scalar("heading", heading)
    if callable(rudder_command) or np.ndim(rudder_command) == 0:
        if duration is None:
            raise ValueError("duration must be given when rudder_command is a constant or a function of time")
        duration = real_scalar("duration", duration, positive=True)
        n = max(1, round(duration / dt))
        if n > MAX_STEPS:
            raise ValueError(f"duration / dt must be at most {MAX_STEPS:,} steps, got duration "
                             f"{duration!r} s and dt {dt!r} s ({n:,} steps): is dt in seconds?")
        if callable(rudder_command):
            commands = np.array([float(rudder_command(k * dt)) for k in range(n)])
            commands = finite_array("rudder_command", commands)
        else:
            commands = np.full(n, float(finite_array("rudder_command", rudder_command)))
    else:
        commands = finite_array("rudder_command", rudder_command, ndim=1)
        n = commands.size
        if n == 0:
            raise ValueError("rudder_command must hold at least one step, got an empty array")
    batch = ShipBatch.from_ship(ship, 1, dt)
    waves = None
    if components is not None:
        if not isinstance(components, WaveComponents):
            raise TypeError(f"components must be WaveComponents or None, got {type(components).__name__}")
        if components.amplitude.shape[0] != 1:
            raise ValueError(f"components must hold one ship, got {components.amplitude.shape[0]}")
        waves = components
    elif disturbance is not None:
        if not isinstance(disturbance, SeaState):
            raise TypeError(f"disturbance must be a SeaState or None, got {type(disturbance).__name__}")
        if disturbance.significant_height > 0 and rng is None:
            raise ValueError("rng must be a numpy.random.Generator when disturbance has waves")
        waves = sample_waves(
            disturbance,
            batch,
            rng if rng is not None else np.random.default_rng(0),
            n_components=n_components,
            course=heading,
        )
    state = initial_state(batch, heading=heading)
    out = np.empty((n + 1, 6))
    out[0] = (state.heading[0], state.yaw_rate[0], state.rudder[0], state.roll[0], state.pitch[0], 0.0)
    response = None if waves is None else wave_response(batch, waves)
    for k in range(n):
        state = step(batch, state, commands[k : k + 1], waves=response, time=k * dt, check=False)
        out[k + 1, :5] = (state.heading[0], state.yaw_rate[0], state.rudder[0], state.roll[0], state.pitch[0])
    psi = out[:, 0]
    dx, dy = track_increment(ship.speed, dt, psi[:-1], psi[1:])
    x = np.concatenate([[0.0], np.cumsum(dx)])
    y = np.concatenate([[0.0], np.cumsum(dy)])
    t = dt * np.arange(n + 1)
    command = np.concatenate([commands, commands[-1:]])
    return Trajectory(
        t, psi.copy(), out[:, 1].copy(), out[:, 2].copy(), command, out[:, 3].copy(), out[:, 4].copy(), x, y
    )
