"""From a sea trial to a tuned autopilot and a deviation card: bring your own ship.

    python examples/from_trial_to_autopilot.py [--out DIR]

1. A trial log. A ship the identification is not told about (a second-order Nomoto cargo ship
   unlike any preset) sails a 10/10 zig-zag, a 20/20 zig-zag and a slow turn (5 deg rudder)
   through 360 deg; its gyro, magnetic compass (a tilt-compensated electronic compass with a
   deviation card and heeling error, WMM2025 field off Southampton), rate-of-turn sensor and
   rudder indicator are written as an NMEA 0183 log (RMC, HDT, HDG, ROT, RSA at 1 Hz), with
   sensor noise.
2. Identify: the log is read back (autopilot.io.nmea) and the first- and second-order Nomoto models
   are fitted by output error (plant.identify), with standard errors; Nomoto's classical analysis
   of the 10/10 zig-zag's summary figures beside it.
3. A ship file: the identified steering with the rest of the ship from the Mariner preset.
4. Tune: the PD autopilot of the ship file, analytically and on the co-simulation, against the
   tuning of the true ship.
5. A deviation card from the same log (HDG against HDT), against the compass's true card.
6. A study: the deviation-impact study of the ship file with the estimated card.

Figures (in --out): trial_fit.png (fit against measured heading and rate), step_response.png
(identified against true step response). Set LUBBERLINE_EXAMPLE_SMALL=1 for a quick run.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import math
import os
import warnings
from pathlib import Path

import numpy as np

import autopilot
import compass
import plant
from autopilot.io import nmea, plots

SMALL = os.environ.get("LUBBERLINE_EXAMPLE_SMALL", "") not in ("", "0")

TRUE_STEERING = plant.NomotoSecondOrder(K=0.15, T1=95.0, T2=9.0, T3=16.0)
"""The ship the identification is not told about: K 1/s, T1, T2, T3 s (T = T1 + T2 - T3 = 88 s)."""

TRUE_CARD = {"A": 0.5, "B": 4.0, "C": -2.5, "D": 1.5, "E": 0.5, "J": 1.0}
"""Its compass's deviation card (deg) and heeling coefficient."""

PLACE = (50.8998, -1.4044)  # Southampton
DATE = dt.date(2026, 6, 1)
HEADING_NOISE = math.radians(0.1)  # gyro, deg -> rad
RATE_NOISE = math.radians(0.02)  # rate-of-turn sensor, rad/s
GAP = 120.0  # s between the manoeuvres in the log


def true_ship() -> plant.Ship:
    """The hidden ship: the Mariner's hull and gear with other steering."""
    mariner = plant.presets.get("mariner")
    return dataclasses.replace(mariner, steering=TRUE_STEERING, name="trial ship",
                               notes="Hidden from the identification: an example ship.")


def make_trial_log(path: Path, ship: plant.Ship, rng: np.random.Generator) -> dict:
    """Sail the manoeuvres, read the instruments and write the NMEA log; the true values back."""
    field = compass.EarthField.from_wmm(*PLACE, DATE)
    magnetism = compass.ShipMagnetism.from_coefficients(
        field, *(math.radians(TRUE_CARD[k]) for k in "ABCDE"), J=TRUE_CARD["J"])
    cmp = compass.ElectronicCompass(field, magnetism, compass.Magnetometer(), compass.Inclinometer(),
                                    mode="tilt-compensated")
    runs = [plant.sampled_zigzag(ship, math.radians(10.0), dt=1.0, reversals=4),
            plant.sampled_zigzag(ship, math.radians(20.0), dt=1.0, reversals=4),
            plant.simulate(ship, math.radians(5.0), dt=1.0, duration=650.0)]
    t_all, parts, start = [], [], 0.0
    for tr in runs:
        t_all.append(start + tr.t)
        parts.append(tr)
        start = t_all[-1][-1] + GAP
    t = np.concatenate(t_all)
    psi = np.concatenate([p.psi for p in parts])
    roll = np.concatenate([p.roll for p in parts])
    pitch = np.concatenate([p.pitch for p in parts])
    rate = np.concatenate([p.r for p in parts])
    rudder = np.concatenate([p.rudder for p in parts])
    heading_c = cmp.heading(psi, roll, pitch, rng)
    deviation = cmp.deviation(np.mod(psi, 2 * np.pi), 0.0, 0.0)
    nmea.write_log(path, t, psi + HEADING_NOISE * rng.standard_normal(t.size), heading_c, deviation,
                   field.declination, rate + RATE_NOISE * rng.standard_normal(t.size), rudder,
                   start=dt.datetime(DATE.year, DATE.month, DATE.day, 10, 0, 0), position=PLACE,
                   speed=ship.speed)
    return {"field": field, "magnetism": magnetism, "runs": runs}


def step_figure(true: plant.Ship, identified: dict[str, plant.Ship], path: Path) -> str:
    """Heading and rate after a 10 deg rudder step: the true ship against the identified ones."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ideal = plant.SteeringGear.ideal()
    styles = ("C1--", "C3:")
    curves = [("true (second order)", true, "k-"),
              *[(f"identified {k}", s, ls) for (k, s), ls in zip(identified.items(), styles, strict=True)]]
    for label, ship, style in curves:
        tr = plant.simulate(dataclasses.replace(ship, gear=ideal), math.radians(10.0), dt=1.0, duration=400.0)
        ax1.plot(tr.t, np.degrees(tr.psi), style, label=label)
        ax2.plot(tr.t, np.degrees(tr.r), style, label=label)
    ax1.set_ylabel("heading (deg)")
    ax2.set_ylabel("rate of turn (deg/s)")
    ax2.set_xlabel("time after a 10 deg rudder step (s)")
    ax1.set_title("Step response: identified against true ship (ideal gear)")
    ax1.legend()
    ax1.grid(True)
    ax2.grid(True)
    plots.save(fig, path)
    return str(path)


def fit_figure(result: plant.IdentificationResult, path: Path) -> str:
    """The fitted model against the measured heading and rate, run by run."""
    import matplotlib.pyplot as plt

    trial = result.trial
    slices = trial.run_slices()
    fig, axes = plt.subplots(2, len(slices), figsize=(4 * len(slices), 6), squeeze=False)
    for j, sl in enumerate(slices):
        t = trial.time[sl] - trial.time[sl][0]
        axes[0, j].plot(t, np.degrees(trial.heading[sl]), "k.", ms=2, label="measured (HDT)")
        axes[0, j].plot(t, np.degrees(result.fitted["heading"][sl]), "C1-", label="model")
        axes[1, j].plot(t, np.degrees(trial.rate[sl]), "k.", ms=2, label="measured (ROT)")
        axes[1, j].plot(t, np.degrees(result.fitted["rate"][sl]), "C1-", label="model")
        axes[0, j].set_title(f"run {trial.runs[j]}")
        axes[1, j].set_xlabel("time (s)")
        for ax in axes[:, j]:
            ax.grid(True)
    axes[0, 0].set_ylabel("heading (deg)")
    axes[1, 0].set_ylabel("rate of turn (deg/s)")
    axes[0, 0].legend()
    fig.suptitle(f"{result.structure} model fitted to the trial log: heading fit "
                 f"{result.fit_percent['heading']:.1f} %, rate fit {result.fit_percent['rate']:.1f} %")
    plots.save(fig, path)
    return str(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."), help="directory for the files written")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2026)
    ship = true_ship()

    # 1. the trial log
    log_path = args.out / "trial.nmea"
    truth = make_trial_log(log_path, ship, rng)
    log = nmea.read_log(log_path)
    print(f"1. trial log {log_path}: {log.report()}")

    # 2. identify
    trial = log.trial()
    print(f"   {len(trial.runs)} runs, {trial.n} samples, speed {trial.mean_speed:.2f} m/s")
    results = {}
    for model in ("first-order", "second-order"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", plant.PoorlyExcitedTrialWarning)
            results[model] = plant.identify(trial, model)
    second, first = results["second-order"], results["first-order"]
    print("2. identification (output error):")
    for res in (first, second):
        print("   " + res.summary().replace("\n", "\n   "))
    print("   parameter errors of the second-order fit (estimate - truth, in standard errors):")
    for name in ("K", "T1", "T2", "T3"):
        true_v = getattr(TRUE_STEERING, name)
        err = second.value(name) - true_v
        print(f"     {name}: {second.value(name):.5g} (true {true_v:g}), error {100 * err / true_v:+.2f} %, "
              f"{err / second.std(name):+.2f} sigma")
    print(f"   first order: K {first.model.K:.4g} 1/s, T {first.model.T:.4g} s against the true ship's "
          f"K {TRUE_STEERING.K:g}, T1 + T2 - T3 = {TRUE_STEERING.equivalent_time_constant:g} s")
    summary = plant.ZigZagSummary.from_result(plant.zigzag(ship, math.radians(10.0)), ship.gear.rate_limit)
    classical = plant.nomoto_from_zigzag(summary)
    print(f"   Nomoto's classical analysis of the 10/10 zig-zag figures: K {classical.K:.4g} 1/s, "
          f"T {classical.T:.4g} s (K between extremes {classical.K_direct:.4g})")

    # 3. the ship file
    ship_path = args.out / "trial_ship.toml"
    identified = second.ship(plant.presets.get("mariner"), name="trial ship (identified)")
    identified.to_toml(ship_path)
    print(f"3. ship file {ship_path} (steering identified, the rest from the mariner preset)")

    # 4. tune
    analytic = autopilot.tune(str(ship_path))
    reference = autopilot.tune(ship)
    print(f"4. analytic tuning: identified Kp {analytic.gain:.4f}, Td {analytic.derivative_time:.3f} s; "
          f"true ship Kp {reference.gain:.4f}, Td {reference.derivative_time:.3f} s "
          f"(Td {100 * (analytic.derivative_time / reference.derivative_time - 1):+.2f} %)")
    j_true = autopilot.cost(ship, analytic.controller).total
    print(f"   J on the true ship with the identified gains {j_true:.5g} rad^2 s, with its own optimum "
          f"{reference.cost.total:.5g} ({100 * (j_true / reference.cost.total - 1):+.3f} %)")
    episodes = 2 if SMALL else 8
    simulated = autopilot.tune(str(ship_path), method="simulation", episodes=episodes,
                               env_kwargs={"episode_duration": 200.0 if SMALL else 600.0})
    print(f"   simulated tuning ({episodes} episodes): Kp {simulated.gain:.4f}, Td "
          f"{simulated.derivative_time:.3f} s, "
          f"J {simulated.simulated_cost:.4g} rad^2 s")

    # 5. the deviation card from the same log
    z, dev, sources = log.deviation_table()
    card = compass.analyse_deviation(z, dev)
    co = truth["magnetism"].coefficients(truth["field"])
    exact = dict(zip("ABCDE", np.degrees(co.exact), strict=True))
    print(f"5. deviation card from HDG against HDT ({z.size} samples; variation from {sources}):")
    for name, value in card.degrees().items():
        print(f"     {name} {value:+7.3f} deg   (true {exact[name]:+7.3f})")
    print(f"   residual standard deviation after A..E: {math.degrees(card.residual_std[-1]):.3f} deg "
          "(heeling error in the turn and sensor noise)")

    # 6. a study with the ship file and the estimated card
    estimated_card = {**card.degrees(), "J": TRUE_CARD["J"]}
    courses = [0.0, math.pi / 2] if SMALL else [k * math.pi / 4 for k in range(8)]
    table = autopilot.simulation.studies.deviation_impact(
        str(ship_path), analytic, courses=courses, modes=["tilt-compensated"],
        deviation_card={k: estimated_card[k] for k in ("A", "B", "C", "D", "E", "J")},
        episodes=1 if SMALL else 4, duration=300.0 if SMALL else 600.0)
    print("6. deviation-impact study of the ship file with the estimated card:")
    for row in table.to_rows():
        print(f"     course {math.degrees(row['course']) % 360.0:05.1f}: steady error "
              f"{math.degrees(row['steady_error']):+.2f}"
              f" deg (deviation there {math.degrees(row['deviation']):+.2f})")

    figs = [fit_figure(second, args.out / "trial_fit.png"),
            step_figure(ship, {"second order": identified,
                               "first order": dataclasses.replace(identified, steering=first.model)},
                        args.out / "step_response.png")]
    print("figures: " + ", ".join(figs))


if __name__ == "__main__":
    main()
