"""python-control's step figures of the closed loop beside lubberline's own, per preset.

For each preset, the tuned PD's loop from ``autopilot.closed_loop_system`` (psi_ref to psi)
is given to ``control.step_info`` on three time grids: the grid of lubberline's own step
figures (``TuningResult.step_response``), one ten times finer, and python-control's
automatic grid. Printed: lubberline's overshoot and the differences of overshoot, rise and
settling time. Then ``tune`` of a python-control first-order ship against ``tune`` of the
same Nomoto model, and the overshoot of ``control.feedback(L, 1)`` (derivative on the error)
beside the autopilot's (derivative on the measured rate).

Run: ``python benchmarks/control_step_info.py``.
"""

import control
import numpy as np

import autopilot
import plant


def main() -> None:
    for name in plant.presets.names():
        ship = plant.presets.get(name)
        result = autopilot.tune(ship)
        figures = result.step_response
        loop = autopilot.closed_loop_system(ship, result)["psi", "psi_ref"]
        same = control.step_info(loop, T=figures.time)
        fine = control.step_info(loop, T=np.linspace(0.0, figures.time[-1], 10 * figures.time.size))
        auto = control.step_info(loop)
        print(f"{name:20s} overshoot {100 * figures.overshoot:.5f} %"
              f" | same grid: overshoot {abs(same['Overshoot'] / 100 - figures.overshoot):.1e},"
              f" rise {abs(same['RiseTime'] - figures.rise_time):.1e} s,"
              f" settling {abs(same['SettlingTime'] - figures.settling_time):.1e} s"
              f" | 10x finer: overshoot {abs(fine['Overshoot'] / 100 - figures.overshoot):.1e}"
              f" | automatic: overshoot {abs(auto['Overshoot'] / 100 - figures.overshoot):.1e},"
              f" rise {auto['RiseTime'] - figures.rise_time:+.2f} s,"
              f" settling {auto['SettlingTime'] - figures.settling_time:+.2f} s")
    gain, time_constant = 0.185, 107.3
    from_control = autopilot.tune(control.tf([gain], [time_constant, 1.0]))
    from_nomoto = autopilot.tune(plant.NomotoFirstOrder(gain, time_constant))
    print("tune(control.tf) - tune(NomotoFirstOrder): gain", from_control.gain - from_nomoto.gain,
          "derivative time", from_control.derivative_time - from_nomoto.derivative_time,
          "J", from_control.cost.total - from_nomoto.cost.total)
    mariner = plant.presets.get("mariner")
    tuned = autopilot.tune(mariner)
    loop_tf = autopilot.loop_transfer_function(mariner, tuned.controller)
    textbook = control.step_info(control.feedback(loop_tf, 1))["Overshoot"]
    print(f"mariner: feedback(L, 1) overshoots {textbook:.2f} %,"
          f" the autopilot's loop {100 * tuned.step_response.overshoot:.4f} %")


if __name__ == "__main__":
    main()
