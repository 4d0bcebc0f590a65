"""autopilot.control: the PD autopilot and its design on the linear loop.

The PD law (controller), the loop of Nomoto model, gear and PD as python-control and state-space
objects (loop), the loop as named python-control systems built by interconnect (systems), a
python-control steering system read as a Nomoto model (nomoto_form), the exact cost J of a course
change by Lyapunov equations (cost), poles, margins and step figures (analysis), and the analytic
optimal tuning (tuning), and the PD that follows a turn's reference with the feed-forward through the
ship's Nomoto inverse (turning). Sources: the theory pages 'Nomoto models and the steering gear' and 'The
PD autopilot and its optimal tuning'.
"""

from .._lazy import lazy_attributes

# Public name -> the module that holds it, imported when the name is first used (PEP 562), so
# that importing the package loads none of its dependencies.
_LAZY = {  # "cost" is the module (autopilot.control.cost the function)
    "LoopAnalysis": ".analysis",
    "StepFigures": ".analysis",
    "analyse": ".analysis",
    "resonance_peak": ".analysis",
    "step_figures": ".analysis",
    "analysis": ".analysis:module",
    "FilterRatio": ".controller",
    "PDAutopilot": ".controller",
    "PDPolicy": ".controller",
    "PDState": ".controller",
    "controller": ".controller:module",
    "DEFAULT_STEP": ".cost",
    "DEFAULT_WEIGHT": ".cost",
    "CostMap": ".cost",
    "CostResult": ".cost",
    "batched_lyapunov": ".cost",
    "cost_map": ".cost",
    "cost": ".cost:module",
    "ClosedLoop": ".loop",
    "closed_loop_system": ".systems",
    "steering_systems": ".systems",
    "nomoto_model": ".nomoto_form",
    "LinearPlant": ".loop",
    "as_linear_plant": ".loop",
    "closed_loop": ".loop",
    "loop_transfer_function": ".loop",
    "loop": ".loop:module",
    "systems": ".systems:module",
    "nomoto_form": ".nomoto_form:module",
    "DEFAULT_BOUNDS": ".tuning",
    "TuningError": ".tuning",
    "TuningResult": ".tuning",
    "first_order_optimum": ".tuning",
    "methods": ".tuning",
    "register_method": ".tuning",
    "tune": ".tuning",
    "tuning": ".tuning:module",
    "REFERENCE_KEYS": ".turning",
    "TurningPD": ".turning",
    "TurningPolicy": ".turning",
    "feed_forward": ".turning",
    "turning": ".turning:module",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
