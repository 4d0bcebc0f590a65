"""autopilot: the PD autopilot, its tuning, studies of deviation, and the command line.

Public API (the theory pages 'Nomoto models and the steering gear' (docs/theory/steering.md)
and 'The PD autopilot and its optimal tuning' (docs/theory/autopilot.md)):

- :class:`PDAutopilot`, :class:`FilterRatio`, :class:`PDState`, :class:`PDPolicy`: the control law,
  its explicit state and its policy interface for envs/.
- :func:`cost`, :func:`cost_map`: J = int (e^2 + lambda delta^2) dt of a course change, exact by
  Lyapunov equations (one loop, or a grid in one batched call).
- :func:`tune`: the optimal gain and derivative time (``method="analytic"``; other methods register
  with :func:`register_method`), a :class:`TuningResult`.
- :func:`analyse`: poles, damping, margins, resonance peak and step-response figures of a loop.
- At sea: :class:`HeadingObserver` (the Kalman wave filter), :class:`NotchFilter`, :class:`FilteredPD`
  (the PD behind either, and its batched policy), :func:`seaway_cost` (the stationary cost of course
  keeping in waves), ``tune(..., sea_state=...)``, :func:`sensor_noise` and
  :func:`expected_heeling_error` (from an environment's configuration), :mod:`autopilot.seaway` (the
  wave yaw moment's spectrum and its shaping filter).
"""

from .analysis import LoopAnalysis, StepFigures, analyse, resonance_peak, step_figures
from .controller import FilterRatio, PDAutopilot, PDPolicy, PDState
from .cost import DEFAULT_STEP, DEFAULT_WEIGHT, CostMap, CostResult, batched_lyapunov, cost, cost_map
from .loop import ClosedLoop, LinearPlant, as_linear_plant, closed_loop, loop_transfer_function
from .tuning import (
    DEFAULT_BOUNDS,
    TuningError,
    TuningResult,
    first_order_optimum,
    methods,
    register_method,
    tune,
)

__all__ = [
    "DEFAULT_BOUNDS",
    "DEFAULT_STEP",
    "DEFAULT_WEIGHT",
    "ClosedLoop",
    "CostMap",
    "CostResult",
    "FilterRatio",
    "LinearPlant",
    "LoopAnalysis",
    "PDAutopilot",
    "PDPolicy",
    "PDState",
    "StepFigures",
    "TuningError",
    "TuningResult",
    "analyse",
    "as_linear_plant",
    "batched_lyapunov",
    "closed_loop",
    "cost",
    "cost_map",
    "first_order_optimum",
    "loop_transfer_function",
    "methods",
    "register_method",
    "resonance_peak",
    "step_figures",
    "tune",
]

# Simulated tuning (tune(..., method="simulation")) and the deviation-impact studies.
from . import simulated, studies  # registers the "simulation" tuning method
from .simulated import LoopDiagnostics, SimulatedTuningResult, simulate_gains

__all__ += ["LoopDiagnostics", "SimulatedTuningResult", "simulate_gains", "simulated", "studies"]

# The autopilot at sea: wave filters (heading observer, notch), the seaway's yaw forcing and the
# stationary steering cost in waves.
from . import seaway  # noqa: E402
from .course_keeping_cost import SeawayCost, seaway_cost  # noqa: E402
from .filtered import FilteredPD, FilteredPDPolicy  # noqa: E402
from .notch import NotchFilter  # noqa: E402
from .observer import HeadingObserver  # noqa: E402
from .sensors import SensorNoise, expected_heeling_error, sensor_noise  # noqa: E402

__all__ += ["FilteredPD", "FilteredPDPolicy", "HeadingObserver", "NotchFilter", "SeawayCost", "SensorNoise",
            "expected_heeling_error", "seaway", "seaway_cost", "sensor_noise"]
