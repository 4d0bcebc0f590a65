"""Benchmark: the presets' steering characteristics against the nonlinear ships they come from.

Fits the characteristic H(r) = r + n3 r^3 + n5 r^5 (plant.nomoto) of the ``mariner`` and ``tanker``
presets to the spiral curves of the nonlinear surge-sway-yaw models they are taken from (the
Mariner of MSS mariner.m, the Esso 190 000 dwt tanker of MSS tanker.m; translated in
tests/plant/mariner_reference.py and tests/plant/tanker_reference.py), and prints, for every
preset, the steady rate of turn against the rudder angle and the turning circle at its largest
rudder, beside the nonlinear Mariner's.

What is fitted. The reference ships lose speed in a turn (the Mariner 22 % at 35 deg, the tanker
two thirds); a Nomoto model turns at its one speed U, so no characteristic matches both the rate of
turn r and the diameter 2 U / r of the turn. The fit aims at r_ref sqrt(U0 / U_turn), the geometric
mean of the two (the rate too large and the diameter too large by the same factor), over the rudder
angles 0.5 to 35 deg measured from the straight-running angle, the odd part of the curve (the mean
of the two sides). The tanker preset (the Astrom & Kallstrom tanker, L = 350 m) takes tanker.m's
curve in non-dimensional form, r L / U0 against the rudder, for angles from 3 deg (below, its own
linearisation at straight running decides the loop).

Run: ``python benchmarks/steering_characteristics.py [--fit]`` (about a minute): the table; with
``--fit`` also the least-squares fits whose rounded results plant/presets.py holds.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import scipy.optimize

import plant

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "plant"))
import mariner_reference
import tanker_reference

MARINER_TERMS = ("n3", "n5")
"""The Mariner's characteristic: Norrbin's cubic and the quintic (its rate saturates within a few degrees)."""
TANKER_TERMS = ("n2",)
"""The tanker's: Bech's |r| r alone (its loop turns back at small rates; a cubic and a quintic fit to
zero)."""

ANGLES_DEG = (2.0, 5.0, 10.0, 20.0, 35.0)
"""Rudder angles of the table (from the straight-running angle), deg."""


def mariner_spiral(angles_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nonlinear Mariner's steady rate (rad/s, the mean of both sides) and speed (m/s) at each rudder
    angle (deg from the straight-running angle)."""
    d0 = mariner_reference.straight_running_rudder()
    rates, speeds = [], []
    guess_p = guess_m = None
    for a in angles_deg:
        p = mariner_reference.steady_turn(d0 + math.radians(a), guess_p)
        m = mariner_reference.steady_turn(d0 - math.radians(a), guess_m)
        guess_p, guess_m = p, m
        rates.append(0.5 * (p[2] - m[2]))
        speeds.append(0.5 * (math.hypot(mariner_reference.U0 + p[0], p[1])
                             + math.hypot(mariner_reference.U0 + m[0], m[1])))
    return np.array(rates), np.array(speeds)


def tanker_spiral() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tanker.m's reverse spiral, odd part: rates r (rad/s), rudder from straight running (rad), speed
    (m/s)."""
    rates = np.radians(np.linspace(0.0, 0.46, 93))
    port, starboard = tanker_reference.spiral(-rates), tanker_reference.spiral(rates)
    return rates, 0.5 * (starboard[:, 1] - port[:, 1]), 0.5 * (starboard[:, 2] + port[:, 2])


_POWER = {"n2": 2, "n3": 3, "n5": 5}


def _fit(steering: plant.NomotoSecondOrder, angles: np.ndarray, target_rates: np.ndarray,
         terms: tuple[str, ...]) -> dict[str, float]:
    """The coefficients ``terms`` (of "n2", "n3", "n5", with the sign of T1 T2) whose steady rates at
    ``angles`` (rad) are closest to ``target_rates`` (rad/s) in the log (least squares)."""
    sign = math.copysign(1.0, steering.T1 * steering.T2)

    def model(log_c: np.ndarray) -> dict[str, float]:
        return {name: sign * float(np.exp(c)) for name, c in zip(terms, log_c, strict=True)}

    def residual(log_c: np.ndarray) -> np.ndarray:
        st = dataclasses.replace(steering, **model(log_c))
        ship = plant.Ship(st, plant.SteeringGear.ideal(), plant.presets.mariner().motions, 100.0, 5.0)
        got = np.array([plant.steady_rate_of_turn(ship, a) for a in angles])
        return np.log(np.abs(got) / target_rates)

    # start where each term alone would double H at a rate of 0.01 rad/s
    start = np.array([(1 - _POWER[name]) * math.log(0.01) for name in terms])
    return model(scipy.optimize.least_squares(residual, start).x)


def fit() -> None:
    """Print the least-squares characteristics of the mariner and tanker presets."""
    angles = np.array([0.5, 1, 1.5, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 35])
    rates, speeds = mariner_spiral(angles)
    target = rates * np.sqrt(mariner_reference.U0 / speeds)
    print("mariner:", _show(_fit(plant.presets.mariner().steering.linear_part(), np.radians(angles), target,
                                 MARINER_TERMS)))
    r, d, u = tanker_spiral()
    u0 = tanker_reference.approach_speed()
    keep = (d >= math.radians(3.0)) & (d <= math.radians(35.0))
    tanker = plant.presets.tanker()
    target = r[keep] * tanker_reference.L / u0 * np.sqrt(u0 / u[keep]) * tanker.speed / tanker.length
    print("tanker:", _show(_fit(tanker.steering.linear_part(), d[keep], target, TANKER_TERMS)))


def _show(coefficients: dict[str, float]) -> str:
    units = {"n2": "s", "n3": "s^2", "n5": "s^4"}
    return ", ".join(f"{k} = {v:.4g} {units[k]}" for k, v in coefficients.items())


def table() -> None:
    """Print the steady rates and turning circles of the presets and of the nonlinear Mariner."""
    rates, _speeds = mariner_spiral(np.array(ANGLES_DEG))
    mariner = plant.presets.mariner()
    print("steady rate of turn, deg/s (rudder from the straight-running angle)")
    print(f"{'rudder deg':>10} {'mariner':>8} {'nonlinear Mariner':>18} {'ratio':>6}")
    for a, r in zip(ANGLES_DEG, rates, strict=True):
        got = plant.steady_rate_of_turn(mariner, math.radians(a))
        print(f"{a:10g} {math.degrees(got):8.3f} {math.degrees(r):18.3f} {got / r:6.3f}")
    sides = [mariner_reference.turning_circle(s * math.radians(35.0)) for s in (1.0, -1.0)]
    ref = {k: 0.5 * (abs(sides[0][k]) + abs(sides[1][k])) for k in sides[0]}
    tc = plant.turning_circle(mariner, math.radians(35.0))
    print("\nturning circle at 35 deg, m (L = 160.93 m)")
    for key in ("advance", "tactical_diameter", "steady_diameter"):
        got = getattr(tc, key)
        print(f"{key:>18} {got:8.0f} {ref[key]:8.0f} ratio {got / ref[key]:6.3f}")
    print("\npresets against IMO MSC.137(76): turning circle at the largest rudder (L), initial turning (L),"
          "\n10/10 zig-zag overshoots and 20/20 first overshoot (deg, IMO limits in brackets), linear range")
    for name in plant.presets.names():
        ship = plant.presets.get(name)
        tc = plant.turning_circle(ship, ship.gear.rudder_limit)
        z10 = plant.zigzag(ship, math.radians(10.0), dt=0.5, max_time=3000.0)
        z20 = plant.zigzag(ship, math.radians(20.0), dt=0.5, max_time=3000.0)
        ell = ship.length
        print(f"{name:>20} {math.degrees(ship.gear.rudder_limit):3.0f} deg: advance {tc.advance / ell:4.2f}, "
              f"TD {tc.tactical_diameter / ell:4.2f}, SD {tc.steady_diameter / ell:4.2f}; initial "
              f"{plant.initial_turning(ship, dt=0.5) / ell:4.2f}; "
              f"10/10 {math.degrees(z10.first_overshoot):5.1f} "
              f"({math.degrees(z10.first_limit):.0f}) {math.degrees(z10.second_overshoot):5.1f} "
              f"({math.degrees(z10.second_limit):.0f}); 20/20 {math.degrees(z20.first_overshoot):5.1f} (25); "
              f"linear to {math.degrees(plant.linear_range(ship.steering)[1]):.2f} deg")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fit", action="store_true", help="also the least-squares fits")
    args = parser.parse_args(argv)
    if args.fit:
        fit()
    table()


if __name__ == "__main__":
    main()
