"""Benchmark: the analytically tuned PD on the nonlinear Mariner, against the best PD there.

The PD autopilot tuned analytically for the ``mariner`` preset (``autopilot.tune``: the linear loop
at straight running, lambda = 0.1) steers the nonlinear Mariner of MSS mariner.m
(tests/plant/mariner_reference.py: surge, sway and yaw, the Chislett & Stroem-Tejsen derivatives)
through a 10 and a 60 deg course change, with the preset's gear (35 deg, 2.32 deg/s; integrated as a
0.2 s lag within the rate limit) and the rudder measured from the ship's straight-running angle (the
autopilot's rudder offset trimmed). For each change the script prints J = int (e^2 + lambda delta^2) dt
over 1200 s, the overshoot, and the best PD on the same ship (Nelder-Mead in log Kp, log Td from the
analytic gains), and the same for the preset (plant.step at 0.25 s), so that the preset's error in the
closed loop is seen beside the model's.

Run: ``python benchmarks/nonlinear_mariner_pd.py`` (a few minutes).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.optimize

import autopilot
import plant

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "plant"))
import mariner_reference as ref

WEIGHT = 0.1
"""lambda, dimensionless."""
DURATION = 1200.0
"""s."""
GEAR_LAG = 0.2
"""s: the ideal rate-limited gear integrated as a short lag (the ODE needs a continuous rudder rate)."""


def reference_run(kp: float, td: float, change: float, samples: int = 2401) -> dict[str, float]:
    """J, the overshoot (fraction of the change) and the peak rudder of the PD on mariner.m."""
    gear = plant.SteeringGear()
    d0 = ref.straight_running_rudder()
    u0, v0, r0 = ref.steady_turn(d0)

    def rhs(t, s):
        u, v, r, psi, delta, _cost = s
        du, dv, dr, _speed = ref.hull(u, v, r, delta)
        e = psi - change
        command = d0 + float(np.clip(-kp * (e + td * r), -gear.rudder_limit, gear.rudder_limit))
        rate = float(np.clip((command - delta) / GEAR_LAG, -gear.rate_limit, gear.rate_limit))
        return [du, dv, dr, r, rate, e * e + WEIGHT * (delta - d0) ** 2]

    t = np.linspace(0.0, DURATION, samples)
    sol = scipy.integrate.solve_ivp(rhs, (0.0, DURATION), [u0, v0, r0, 0.0, d0, 0.0], t_eval=t, rtol=1e-8,
                                    atol=1e-10, max_step=1.0)
    psi = sol.y[3]
    return {"J": float(sol.y[5, -1]), "overshoot": float(psi.max() / change - 1.0),
            "peak_rudder": float(np.abs(sol.y[4] - d0).max())}


def preset_run(kp: float, td: float, change: float, dt: float = 0.25) -> dict[str, float]:
    """The same on the mariner preset (plant.step; J by the trapezoidal rule)."""
    ship = plant.presets.get("mariner")
    batch = plant.ShipBatch.from_ship(ship, 1, dt)
    state = plant.initial_state(batch)
    costs, psi = [], []
    for _ in range(round(DURATION / dt)):
        e = float(state.heading[0]) - change
        costs.append(e * e + WEIGHT * float(state.rudder[0]) ** 2)
        psi.append(float(state.heading[0]))
        command = float(np.clip(-kp * (e + td * float(state.yaw_rate[0])), -ship.gear.rudder_limit,
                                ship.gear.rudder_limit))
        state = plant.step(batch, state, command, check=False)
    costs = np.array(costs)
    return {"J": float(dt * (costs.sum() - 0.5 * costs[0])), "overshoot": float(max(psi) / change - 1.0)}


def best(run, kp: float, td: float, change: float) -> tuple[float, float, float]:
    """The PD (Kp, Td) of least J for ``run`` from (kp, td), and that J."""
    res = scipy.optimize.minimize(lambda v: run(math.exp(v[0]), math.exp(v[1]), change)["J"],
                                  [math.log(kp), math.log(td)], method="Nelder-Mead",
                                  options={"xatol": 1e-3, "fatol": 1e-6})
    return math.exp(res.x[0]), math.exp(res.x[1]), float(res.fun)


def main() -> None:
    tuned = autopilot.tune("mariner", weight=WEIGHT)
    kp, td = tuned.gain, tuned.derivative_time
    print(f"analytic PD for the mariner preset: Kp = {kp:.4g}, Td = {td:.4g} s (lambda = {WEIGHT})")
    for change_deg in (10.0, 60.0):
        change = math.radians(change_deg)
        print(f"\ncourse change {change_deg:g} deg")
        for label, run in (("nonlinear Mariner (mariner.m)", reference_run), ("mariner preset", preset_run)):
            got = run(kp, td, change)
            bkp, btd, bj = best(run, kp, td, change)
            print(f"  {label}: analytic PD J = {got['J']:.5g} rad^2 s, overshoot "
                  f"{100 * got['overshoot']:.2f} % of the change; best PD Kp = {bkp:.4g}, Td = {btd:.4g} s, "
                  f"J = {bj:.5g}: the analytic PD's J is {100 * (got['J'] / bj - 1):.2f} % above")


if __name__ == "__main__":
    main()
