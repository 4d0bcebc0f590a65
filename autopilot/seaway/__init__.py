"""autopilot.seaway: the autopilot at sea, on the linear loop.

The wave yaw moment's spectrum and its shaping filter (forcing), the wave filters that keep the
first-order wave motion off the rudder (wave_filter, notch, the Kalman heading observer), the PD
behind a wave filter (filtered), the stationary cost of course keeping in waves (cost) and the
tuning for a seaway (tuning). Sources: the theory pages 'The seaway' and 'The heading observer
and the seaway cost'. Imports the control layer, never envs.
"""

from .._lazy import lazy_attributes

# Public name -> the module that holds it, imported when the name is first used (PEP 562), so
# that importing the package loads none of its dependencies.
_LAZY = {
    "DEFAULT_RESONANCES": ".forcing",
    "LOOP_BANDWIDTH": ".forcing",
    "NO_YAW_TOLERANCE": ".forcing",
    "ShapingFilter": ".forcing",
    "YawForcingSpectrum": ".forcing",
    "encounter_frequency": ".forcing",
    "fit_shaping_filter": ".forcing",
    "rate_transfer": ".forcing",
    "relative_wave_direction": ".forcing",
    "yaw_forcing_spectrum": ".forcing",
    "forcing": ".forcing:module",
    "FilterMatrices": ".wave_filter",
    "WaveFilter": ".wave_filter",
    "heading_response": ".wave_filter",
    "rate_response": ".wave_filter",
    "wave_filter": ".wave_filter:module",
    "NotchFilter": ".notch",
    "notch": ".notch:module",
    "HeadingObserver": ".observer",
    "ObserverModel": ".observer",
    "discretise": ".observer",
    "rudder_held": ".observer",
    "observer": ".observer:module",
    "SensorNoise": ".noise",
    "noise": ".noise:module",
    "FilteredPD": ".filtered",
    "FilteredPDPolicy": ".filtered",
    "filtered": ".filtered:module",
    "SeawayCost": ".cost",
    "SeawayLoop": ".cost",
    "SeawayProblem": ".cost",
    "cost_of_loop": ".cost",
    "seaway_cost": ".cost",
    "shaping_filter": ".cost",
    "cost": ".cost:module",
    "OBJECTIVES": ".tuning",
    "SEAWAY_OPTIONS": ".tuning",
    "SeawayTuningResult": ".tuning",
    "tune": ".tuning",
    "tune_for_seaway": ".tuning",
    "tuning": ".tuning:module",
}

# The former module autopilot.seaway was the wave yaw forcing (now forcing.py): its functions and
# classes are the package's public API; the other modules are reached as autopilot.seaway.MODULE.
__all__ = [name for name, where in _LAZY.items() if where == ".forcing" and not name.isupper()]
__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
