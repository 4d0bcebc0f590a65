"""Benchmark: analytic (Lyapunov) tuning of the PD autopilot against a simulated optimisation.

Measures, for the Mariner (second-order Nomoto with a steering-gear lag):

- one analytic J (autopilot.control.cost: one Lyapunov solve),
- one autopilot.tune() (Newton's method on the exact Lyapunov gradient and
  Hessian; the result's margins, Mr and step figures are computed on first
  access and timed separately),
- one 100 x 100 autopilot.cost_map (10,000 batched Lyapunov solves),

against the reference: the same optimum found by minimising a *simulated* J,
the same linear closed loop integrated by scipy.integrate.solve_ivp (DOP853,
rtol 1e-11) with the cost integral as an extra state, minimised by
Nelder-Mead in log(Kp), log(Td) from the same start. Prints the speed ratio
and the agreement of the two optima (target: tune() >= 1000 x faster, gains
agreeing to 0.1 %).

Run: ``python benchmarks/tuning.py`` (about half a minute).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
import scipy.integrate
import scipy.optimize

import autopilot
from autopilot.control.loop import LinearPlant, closed_loop
from plant import NomotoSecondOrder, SteeringGear

WEIGHT = 0.1
STEP = math.radians(10.0)


def mariner() -> object:
    """plant.presets' Mariner if it exists, else the same ship built here (gear lag 2.5 s)."""
    try:
        from plant import presets

        return presets.get("mariner")
    except (ImportError, AttributeError, KeyError, ValueError):
        return LinearPlant(NomotoSecondOrder(0.185, 118.0, 7.8, 18.5), SteeringGear(time_constant=2.5),
                           "mariner (built here)")


def timed(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` over ``repeat`` runs, s."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def simulated_cost(model: object, kp: float, td: float, horizon: float) -> float:
    """J of the same linear loop by numerical integration (solve_ivp), the cost as an extra state."""
    loop = closed_loop(model, autopilot.PDAutopilot(kp, td))
    a, c = loop.a, loop.rudder
    if np.max(np.linalg.eigvals(a).real) >= 0:
        return math.inf

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        x = y[:-1]
        d = c @ x
        return np.append(a @ x, x[0] ** 2 + WEIGHT * d * d)

    y0 = np.append(loop.x0 * STEP, 0.0)
    sol = scipy.integrate.solve_ivp(rhs, (0.0, horizon), y0, method="DOP853", rtol=1e-11, atol=1e-14)
    return float(sol.y[-1, -1])


def main() -> None:
    model = mariner()
    lp = autopilot.as_linear_plant(model)
    print(f"ship: {lp.name or lp.steering}; gear lag {lp.gear.time_constant} s; lambda = {WEIGHT}, "
          f"step = {math.degrees(STEP):g} deg")
    ctrl = autopilot.PDAutopilot(3.0, 15.0)
    t_cost = timed(lambda: autopilot.cost(model, ctrl, WEIGHT, STEP), 200)
    result = autopilot.tune(model, WEIGHT, STEP)
    t_tune = timed(lambda: autopilot.tune(model, WEIGHT, STEP), 20)
    t_tune_fig = timed(lambda: autopilot.tune(model, WEIGHT, STEP).analysis, 10)
    gains = np.linspace(0.5, 10.0, 100)
    tds = np.linspace(1.0, 60.0, 100)
    t_map = timed(lambda: autopilot.cost_map(model, gains, tds, WEIGHT, STEP), 5)

    # Reference: minimise the simulated J from the same start as tune().
    # Horizon from the ship alone (20 open-loop time constants), not from the analytic optimum.
    st = lp.steering
    t_ship = abs(st.T) if lp.order == 1 else abs(st.equivalent_time_constant)
    horizon = 20.0 * (t_ship + lp.gear.time_constant)
    kp0, td0 = result.start
    t_sim_one = timed(lambda: simulated_cost(model, kp0, td0, horizon), 3)
    evaluations = 0

    def objective(u: np.ndarray) -> float:
        nonlocal evaluations
        evaluations += 1
        return simulated_cost(model, math.exp(u[0]), math.exp(u[1]), horizon)

    t0 = time.perf_counter()
    res = scipy.optimize.minimize(objective, np.log([kp0, td0]), method="Nelder-Mead",
                                  options={"xatol": 1e-7, "fatol": 1e-14, "maxiter": 2000})
    t_sim = time.perf_counter() - t0
    kp_sim, td_sim = np.exp(res.x)

    print(f"one analytic J (Lyapunov)       {1e6 * t_cost:10.1f} us")
    print(f"one simulated J (solve_ivp)     {1e6 * t_sim_one:10.1f} us   ratio {t_sim_one / t_cost:8.0f} x")
    print(f"one tune()                      {1e3 * t_tune:10.2f} ms   ({result.evaluations} evaluations; "
          "J and its parts, figures on demand)")
    print(f"one tune() + .analysis          {1e3 * t_tune_fig:10.2f} ms   (poles, margins, Mr, step figures)")
    print(f"simulated optimisation          {t_sim:10.2f} s    ({evaluations} simulations, "
          f"{res.message})")
    print(f"speed ratio simulated / tune()  {t_sim / t_tune:10.0f} x   (target >= 1000); "
          f"with the figures {t_sim / t_tune_fig:.0f} x")
    print(f"one 100 x 100 cost_map          {1e3 * t_map:10.2f} ms   "
          f"({1e6 * t_map / 1e4:.2f} us per point, {t_cost * 1e4 / t_map:.0f} x faster than 10,000 cost())")
    print(f"optimum analytic   Kp = {result.gain:.8f}  Td = {result.derivative_time:.8f} s  "
          f"J = {result.cost.total:.10f}")
    print(f"optimum simulated  Kp = {kp_sim:.8f}  Td = {td_sim:.8f} s  J = {res.fun:.10f}")
    dk, dt = kp_sim / result.gain - 1.0, td_sim / result.derivative_time - 1.0
    dj = res.fun / result.cost.total - 1.0
    print(f"agreement: Kp {100 * dk:+.2e} %   Td {100 * dt:+.2e} %   J {100 * dj:+.2e} %   (target <= 0.1 %)")


if __name__ == "__main__":
    main()
