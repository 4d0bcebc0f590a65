"""plant: the ship. Nomoto steering models, steering gear, roll and pitch, waves, presets.

plant imports nothing else of lubberline: a ship model knows nothing of magnetism; plant and
compass meet only in envs.
"""

from . import presets
from .dynamics import Forcing, ShipBatch, ShipState, continuous_model, initial_state, step
from .gear import DEFAULT_RATE_LIMIT, DEFAULT_RUDDER_LIMIT, SteeringGear
from .manoeuvres import (
    TurningCircleResult,
    ZigZagResult,
    imo_first_overshoot_limit,
    imo_second_overshoot_limit,
    initial_turning,
    steady_rate_of_turn,
    turning_circle,
    zigzag,
)
from .motions import ShipMotions
from .nomoto import NomotoFirstOrder, NomotoSecondOrder, SteeringModel
from .ship import Ship
from .simulate import Trajectory, simulate
from .waves import (
    SeaState,
    WaveComponents,
    sample_waves,
    sample_waves_per_ship,
    wave_forcing,
    wave_forcing_from_phase,
)

__all__ = [
    "DEFAULT_RATE_LIMIT",
    "DEFAULT_RUDDER_LIMIT",
    "Forcing",
    "NomotoFirstOrder",
    "NomotoSecondOrder",
    "SeaState",
    "Ship",
    "ShipBatch",
    "ShipMotions",
    "ShipState",
    "SteeringGear",
    "SteeringModel",
    "Trajectory",
    "TurningCircleResult",
    "WaveComponents",
    "ZigZagResult",
    "continuous_model",
    "imo_first_overshoot_limit",
    "imo_second_overshoot_limit",
    "initial_state",
    "initial_turning",
    "presets",
    "sample_waves",
    "sample_waves_per_ship",
    "simulate",
    "steady_rate_of_turn",
    "step",
    "turning_circle",
    "wave_forcing",
    "wave_forcing_from_phase",
    "zigzag",
]
