"""plant: the ship. Nomoto steering models, steering gear, roll and pitch, waves, presets.

plant imports nothing else of lubberline: a ship model knows nothing of magnetism; plant and
compass meet only in envs.
"""

from importlib import metadata as _metadata

from . import kinematics, presets, seaway
from .characteristic import CharacteristicFit, identify_characteristic, linear_range, steady_points
from .dynamics import Forcing, ShipBatch, ShipState, accelerations, continuous_model, initial_state, step
from .gear import DEFAULT_RATE_LIMIT, DEFAULT_RUDDER_LIMIT, SteeringGear
from .identification import IdentificationResult, PoorlyExcitedTrialWarning, identify
from .manoeuvres import (
    SpiralResult,
    TurningCircleResult,
    ZigZagResult,
    imo_first_overshoot_limit,
    imo_second_overshoot_limit,
    initial_turning,
    reverse_spiral,
    spiral,
    steady_rate_of_turn,
    turning_circle,
    zigzag,
)
from .motions import ShipMotions, quadratic_roll_damping
from .nomoto import NomotoFirstOrder, NomotoSecondOrder, SteeringModel
from .nondimensional import at_speed, nondimensional
from .presets import as_ship
from .ship import Ship
from .simulate import Trajectory, simulate
from .trial import Trial, sampled_zigzag
from .waves import (
    SeaState,
    WaveComponents,
    WaveResponse,
    sample_waves,
    sample_waves_per_ship,
    wave_forcing,
    wave_forcing_from_phase,
    wave_response,
    waves_from_uniforms,
)
from .zigzag_analysis import ZigZagNomoto, ZigZagSummary, nomoto_from_zigzag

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
    "SpiralResult",
    "SteeringGear",
    "SteeringModel",
    "Trajectory",
    "TurningCircleResult",
    "WaveComponents",
    "WaveResponse",
    "ZigZagResult",
    "accelerations",
    "continuous_model",
    "imo_first_overshoot_limit",
    "imo_second_overshoot_limit",
    "initial_state",
    "initial_turning",
    "kinematics",
    "presets",
    "quadratic_roll_damping",
    "reverse_spiral",
    "sample_waves",
    "sample_waves_per_ship",
    "seaway",
    "simulate",
    "spiral",
    "steady_rate_of_turn",
    "step",
    "turning_circle",
    "wave_forcing",
    "wave_forcing_from_phase",
    "wave_response",
    "waves_from_uniforms",
    "zigzag",
]

# Bringing your own ship: identification from a trial, the ship file, non-dimensional forms.
__all__ += [
    "CharacteristicFit",
    "IdentificationResult",
    "PoorlyExcitedTrialWarning",
    "Trial",
    "ZigZagNomoto",
    "ZigZagSummary",
    "as_ship",
    "at_speed",
    "identify",
    "identify_characteristic",
    "linear_range",
    "nomoto_from_zigzag",
    "nondimensional",
    "sampled_zigzag",
    "steady_points",
]

try:  # the installed distribution's version (importlib.metadata reads it; nothing heavy is imported)
    __version__: str = _metadata.version("lubberline")
except _metadata.PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
