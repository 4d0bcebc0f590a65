"""autopilot.simulation: the autopilot on the co-simulation (envs).

The bridge's alarms (alarms), batched rollouts of candidate controllers (rollout), the sensors'
noise and heeling error measured on an environment and the heading observer designed from them
(sensing), the tuning on the co-simulation (simulated) and ``tune`` over every method (tuning),
the deviation-impact studies and their sweeps over executors (studies; Ray: ray_executor).
Sources: the theory pages 'Simulated tuning', 'Deviation coefficients' and 'The bridge's alarms'.
"""

from .._lazy import lazy_attributes

# Public name -> the module that holds it, imported when the name is first used (PEP 562), so
# that importing the package loads none of its dependencies.
_LAZY = {
    "AlarmSettings": ".alarms",
    "alarms": ".alarms:module",
    "RolloutGroup": ".rollout",
    "RolloutStats": ".rollout",
    "episode_seeds": ".rollout",
    "run_groups": ".rollout",
    "rollout": ".rollout:module",
    "expected_heeling_error": ".sensing",
    "heading_observer": ".sensing",
    "sensor_noise": ".sensing",
    "sensing": ".sensing:module",
    "LoopDiagnostics": ".simulated",
    "SimulatedTuningResult": ".simulated",
    "simulate_gains": ".simulated",
    "tune_by_simulation": ".simulated",
    "simulated": ".simulated:module",
    "StudyTable": ".studies",
    "deviation_impact": ".studies",
    "sweep": ".studies",
    "studies": ".studies:module",
    "methods": ".tuning",
    "tune": ".tuning",
    "tuning": ".tuning:module",
    "RayExecutor": ".ray_executor",
    "ray_executor": ".ray_executor:module",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
