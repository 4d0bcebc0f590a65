"""autopilot: the PD autopilot, its tuning, studies of deviation, and the command line.

Layers, each importing only those before it: :mod:`autopilot.control` (the PD law, the linear
loop, its exact cost and analytic tuning), :mod:`autopilot.seaway` (wave filters, the seaway cost
and the tuning for a sea), :mod:`autopilot.simulation` (rollouts on envs, simulated tuning,
studies), :mod:`autopilot.io` (NMEA 0183, plots) and the command line (autopilot.cli). Theory:
'Nomoto models and the steering gear' (docs/theory/steering.md) and 'The PD autopilot and its
optimal tuning' (docs/theory/autopilot.md).

Public API (each name is imported from its layer when first used, so ``import autopilot`` loads
neither envs, numba, gymnasium, matplotlib nor python-control):

- :class:`PDAutopilot`, :class:`FilterRatio`, :class:`PDState`, :class:`PDPolicy`: the control law,
  its explicit state and its policy interface for envs/; :class:`TurningPD` and
  :class:`TurningPolicy`: the PD that follows a turn's reference (envs.TurnReference) with the
  rudder of the turn fed forward through the ship's Nomoto inverse.
- :func:`cost`, :func:`cost_map`: J = int (e^2 + lambda delta^2) dt of a course change, exact by
  Lyapunov equations (one loop, or a grid in one batched call).
- :func:`tune`: the optimal gain and derivative time (``method="analytic"``, ``"simulation"``;
  other methods register with :func:`register_method`), a :class:`TuningResult`.
- :func:`analyse`: poles, damping, margins, resonance peak and step-response figures of a loop.
- :func:`closed_loop_system`: the loop as a python-control ``StateSpace`` with named signals (built by
  ``control.interconnect``); :func:`steering_systems` (ship and gear), :meth:`PDAutopilot.to_control`,
  :func:`nomoto_model` (a python-control rate system read as a Nomoto model, which :func:`tune` takes).
- At sea: :class:`HeadingObserver` (the Kalman wave filter), :class:`NotchFilter`, :class:`FilteredPD`
  (the PD behind either, and its batched policy), :func:`seaway_cost` (the stationary cost of course
  keeping in waves), ``tune(..., sea_state=...)``, :func:`sensor_noise`, :func:`expected_heeling_error`
  and :func:`heading_observer` (from an environment's configuration), :mod:`autopilot.seaway` (the
  wave yaw moment's spectrum and its shaping filter).
"""

from importlib import metadata as _metadata

from ._lazy import lazy_attributes

# Public name -> the module that holds it, imported when the name is first used (PEP 562), so
# that importing the package loads none of its dependencies.
# "simulated" and "studies": the modules of autopilot.simulation under their former names.
_LAZY = {
    "LoopAnalysis": ".control.analysis",
    "StepFigures": ".control.analysis",
    "analyse": ".control.analysis",
    "resonance_peak": ".control.analysis",
    "step_figures": ".control.analysis",
    "FilterRatio": ".control.controller",
    "PDAutopilot": ".control.controller",
    "PDPolicy": ".control.controller",
    "PDState": ".control.controller",
    "TurningPD": ".control.turning",
    "TurningPolicy": ".control.turning",
    "DEFAULT_STEP": ".control.cost",
    "DEFAULT_WEIGHT": ".control.cost",
    "CostMap": ".control.cost",
    "CostResult": ".control.cost",
    "batched_lyapunov": ".control.cost",
    "cost": ".control.cost",
    "cost_map": ".control.cost",
    "ClosedLoop": ".control.loop",
    "closed_loop_system": ".control.systems",
    "steering_systems": ".control.systems",
    "nomoto_model": ".control.nomoto_form",
    "LinearPlant": ".control.loop",
    "as_linear_plant": ".control.loop",
    "closed_loop": ".control.loop",
    "loop_transfer_function": ".control.loop",
    "DEFAULT_BOUNDS": ".control.tuning",
    "TuningError": ".control.tuning",
    "TuningResult": ".control.tuning",
    "first_order_optimum": ".control.tuning",
    "register_method": ".control.tuning",
    "methods": ".simulation.tuning",
    "tune": ".simulation.tuning",
    "LoopDiagnostics": ".simulation.simulated",
    "SimulatedTuningResult": ".simulation.simulated",
    "simulate_gains": ".simulation.simulated",
    "SeawayCost": ".seaway.cost",
    "seaway_cost": ".seaway.cost",
    "FilteredPD": ".seaway.filtered",
    "FilteredPDPolicy": ".seaway.filtered",
    "NotchFilter": ".seaway.notch",
    "HeadingObserver": ".seaway.observer",
    "SensorNoise": ".seaway.noise",
    "expected_heeling_error": ".simulation.sensing",
    "heading_observer": ".simulation.sensing",
    "sensor_noise": ".simulation.sensing",
    "control": ".control:module",
    "seaway": ".seaway:module",
    "simulation": ".simulation:module",
    "io": ".io:module",
    "simulated": ".simulation.simulated:module",
    "studies": ".simulation.studies:module",
}

# The layers are attributes (autopilot.control, ...) but not in __all__: their names are documented once,
# under autopilot (API reference), or in their modules.
__all__ = sorted(name for name in _LAZY if name not in ("control", "simulation", "io"))
__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())

try:  # the installed distribution's version (importlib.metadata reads it; nothing heavy is imported)
    __version__: str = _metadata.version("lubberline")
except _metadata.PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
