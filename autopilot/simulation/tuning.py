"""``autopilot.tune``: every tuning method of the PD autopilot behind one function.

The analytic tuning of the linear loop (autopilot.control.tuning), the tuning for a seaway
(autopilot.seaway.tuning, with ``sea_state``) and the tuning on the co-simulation
(``method="simulation"``, autopilot.simulation.simulated, which registers itself when first
imported: here, when that method is asked for).
"""

from __future__ import annotations

from ..control import tuning as _control
from ..control.cost import DEFAULT_STEP, DEFAULT_WEIGHT
from ..control.tuning import DEFAULT_BOUNDS, Bounds, TuningResult
from ..seaway import tuning as _seaway


def _load_methods(method: object = None) -> None:
    """Import the simulated tuning (registering "simulation") unless ``method`` is registered already."""
    if method is None or not isinstance(method, str) or method not in _control.methods():
        from . import simulated  # noqa: F401


def methods() -> tuple[str, ...]:
    """Names of the tuning methods ``tune(method=...)`` accepts, e.g. ("analytic", "simulation").

    Returns
    -------
    tuple of str
        The registered methods' names, "simulation" included.
    """
    _load_methods()
    return _control.methods()


def tune(
    model: object,
    weight: float = DEFAULT_WEIGHT,
    step: float = DEFAULT_STEP,
    method: str = "analytic",
    bounds: Bounds = DEFAULT_BOUNDS,
    **options: object,
) -> TuningResult:
    """Optimal gain and derivative time of the PD autopilot for ``model``.

    Parameters
    ----------
    model : NomotoFirstOrder, NomotoSecondOrder, plant.Ship, str, os.PathLike or control.LTI
        The ship (a bare Nomoto model has an ideal gear; a Ship's gear lag
        enters the loop and its limits are checked against the step response),
        a preset name or the path of a ship file (plant.as_ship), or a python-control
        system of the steering from rudder angle to yaw rate, K/(T s + 1) or
        K (1 + T3 s)/((1 + T1 s)(1 + T2 s)), with an ideal gear (autopilot.nomoto_model).
    weight : float, optional
        Rudder weight lambda (>= 0, dimensionless). Default 0.1.
    step : float, optional
        Course change, rad (non-zero). Default 10 deg. The analytic optimum does
        not depend on it (J scales as E^2); the saturation check does.
    method : str, optional
        "analytic" (default), "simulation" (minimise J measured on the co-simulation,
        autopilot.simulation.simulated; needs a plant.Ship or a preset name, returns a
        SimulatedTuningResult) or a method registered with :func:`autopilot.register_method`.
    bounds : ((float, float), (float, float)), optional
        Search box for (Kp, Td), Td in s. Default ((1e-3, 1e3), (1e-2, 1e4)).
    **options
        Passed to the method. analytic: ``derivative_filter`` (None, Tf in s or
        FilterRatio) and ``integral_time`` (None or Ti in s), held fixed;
        ``start`` (Kp, Td) to override the closed-form start; ``sea_state`` (a plant.SeaState) tunes
        for a seaway instead, with ``objective`` ("course-change", "seaway" or "both", the default),
        ``wave_filter`` (a HeadingObserver or NotchFilter, or None), ``keeping_time`` (s), ``course``
        (rad), ``dt`` (s), ``noise`` (SensorNoise) and ``resonances``: see autopilot.seaway.tuning,
        which returns a SeawayTuningResult. simulation: also
        ``episodes`` (int, default 8) or ``seeds`` (one int per episode; or ``seed``,
        the first of ``episodes`` consecutive ones, default 0), ``env_kwargs`` (keywords of
        envs.CourseKeepingVectorEnv: compass, sea state, dt, scenario, ``turn`` for a course
        change at a preset rate, which the candidates then follow with its feed-forward, ...), ``tolerance``
        (relative resolution of the gains, default 0.01), ``max_batches`` (default 40),
        ``progress`` (a callable ``progress(done, total)`` or a tqdm-like object) and
        ``executor`` (any concurrent.futures.Executor: the candidates' episodes run there, the
        result unchanged).

    Returns
    -------
    TuningResult
        The optimal controller (Kp, Td s), J and its parts (rad^2 s), and the loop's figures
        (:class:`SimulatedTuningResult` for ``method="simulation"``).

    Raises
    ------
    ValueError
        Unknown method, or bad weight, step or bounds, or a python-control system not of Nomoto's form.
    TypeError
        A model of the wrong kind.
    TuningError
        No stabilising gains within the bounds, or no convergence.
    """
    _load_methods(method)
    return _seaway.tune(model, weight, step, method, bounds, **options)
