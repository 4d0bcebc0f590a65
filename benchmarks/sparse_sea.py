"""Benchmark: how faithfully a sea of few wave components steers and rolls a ship, episode by episode.

plant.sample_waves draws one sinusoid per bin of the spectrum. The expected forcing is the continuous
sea's whatever the bins; what the bins decide is the scatter between episodes (seeds). This script
measures it for the bins plant uses (equal energy, no bin wider than the frequency ratio
8^(BIN_RATIO_EXPONENT / M)) against equal-energy bins alone, and for other exponents:

- course error: the steady course-error variance of each preset steered by its analytically tuned PD
  (weight 0.1, ideal gear), from each sampled sea: sum over the components of (a c)^2 / 2 |H(j omega_e)|^2,
  H = G / (1 + C G) the loop from the waves' equivalent rudder to the heading, exact for the linear
  loop; divided by the continuous sea's (autopilot.seaway's yaw-forcing spectrum times |H|^2). Hs 2.5 m,
  Tp 8 s, ship heading 0, waves from 105 to 165 deg (stern-quartering: some waves keep pace with the
  ship); mean and 99th percentile over the seeds, the worst case of the ships and directions;
- roll: the linear roll variance (equivalent damping at 5 deg) from each sampled sea, divided by that of a
  4000-component sea of the same spectrum; waves from 60, 90, 120, 150 deg; 1st and 99th percentile;
- frozen energy: the largest fraction of the sea's energy that one episode meets at |omega_e| < 0.02 rad/s,
  over the ships and directions whose frozen frequency g / (U cos mu) lies in 1.86 to 4 omega_p (where
  the continuous sea holds little energy; nearer the peak a frozen wave of much energy is the sea's own).

With ``--simulate`` it also steers the Mariner, frigate-9 and the zeefakkel through 1200 s episodes of
the environment (envs.CourseKeepingVectorEnv, no ship magnetism) behind the Kalman heading observer and
reports the RMS true course error after 300 s: mean, 90th percentile and maximum over 32 seeds.

Run: ``python benchmarks/sparse_sea.py [--seeds N] [--simulate]`` (about a minute; --simulate adds a few
minutes). The figures are statistics of fixed seeds, not timings: the machine's load does not change them.
"""

from __future__ import annotations

import argparse
import functools
import math

import control
import numpy as np

import plant
from autopilot import seaway
from autopilot.control import tuning
from plant import presets
from plant import waves as plant_waves

SHIPS = ("mariner", "frigate-9", "frigate-12", "zeefakkel")
YAW_DIRECTIONS = (105.0, 120.0, 135.0, 150.0, 165.0)
ROLL_DIRECTIONS = (60.0, 90.0, 120.0, 150.0)
SEA = (2.5, 8.0)


def _freezes_in_the_tail(name: str, from_deg: float) -> bool:
    """Whether the frequency g / (U cos mu) that meets the ship at omega_e = 0 lies in 1.86 to 4 omega_p.

    That is the top bin of 16 equal-energy bins: there the continuous sea holds little energy.
    """
    along = presets.get(name).speed * math.cos(math.radians(from_deg) + math.pi)  # the ship heads 0
    sea = plant.SeaState(*SEA)
    return along > 0.0 and 1.86 < 9.81 / along / sea.peak_frequency < 4.0


TAIL_FREEZES = [(n, d) for n in SHIPS for d in YAW_DIRECTIONS if _freezes_in_the_tail(n, d)]


def _equal_energy(spectrum: str, gamma: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Equal-energy bins alone: the reference rule (lower cumulative energy and share of each bin)."""
    return np.arange(m) / m, np.full(m, 1.0 / m)


_PLANT_BINS = plant_waves._bins
_PLANT_EXPONENT = plant_waves.BIN_RATIO_EXPONENT


class Bins:
    """Context: plant samples with equal-energy bins alone (``exponent`` None) or the ratio limit."""

    def __init__(self, exponent: float | None) -> None:
        self.exponent = exponent

    def __enter__(self) -> Bins:
        self.saved = (plant_waves._bins, plant_waves.BIN_RATIO_EXPONENT)
        if self.exponent is None:
            plant_waves._bins = _equal_energy
        else:
            plant_waves._bins = _PLANT_BINS
            plant_waves.BIN_RATIO_EXPONENT = self.exponent
        _PLANT_BINS.cache_clear()
        return self

    def __exit__(self, *exc: object) -> None:
        plant_waves._bins, plant_waves.BIN_RATIO_EXPONENT = self.saved
        _PLANT_BINS.cache_clear()


@functools.cache
def _loop(name: str) -> control.TransferFunction:
    ship = presets.get(name)
    pd = tuning.tune(ship, weight=0.1, step=math.radians(10.0)).controller
    return control.feedback(ship.steering.transfer_function(), pd.transfer_function())


def _response(loop: control.TransferFunction, omega: np.ndarray) -> np.ndarray:
    return np.reshape(np.abs(loop(1j * np.ravel(omega))) ** 2, np.shape(omega))


@functools.cache
def _continuous_course(name: str, from_deg: float) -> float:
    sea = plant.SeaState(*SEA, direction=math.radians(from_deg))
    spectrum = seaway.yaw_forcing_spectrum(presets.get(name), sea, 0.0, bins=4000)
    return spectrum.band_variance(0.0, weight=_response(_loop(name), spectrum.frequency))


def course_ratio(name: str, from_deg: float, m: int, seeds: int) -> np.ndarray:
    """Per-seed steady course-error variance over the continuous sea's."""
    ship = presets.get(name)
    sea = plant.SeaState(*SEA, direction=math.radians(from_deg))
    batch = plant.ShipBatch.from_ship(ship, seeds, 1.0)
    w = plant.sample_waves(sea, batch, np.random.default_rng(0), n_components=m, course=0.0)
    got = 0.5 * np.sum(w._coef["w_yaw"] ** 2 * _response(_loop(name), np.abs(w.encounter_frequency)), axis=1)
    return got / _continuous_course(name, from_deg)


def frozen_fraction(name: str, from_deg: float, m: int, seeds: int) -> np.ndarray:
    ship = presets.get(name)
    sea = plant.SeaState(*SEA, direction=math.radians(from_deg))
    batch = plant.ShipBatch.from_ship(ship, seeds, 1.0)
    w = plant.sample_waves(sea, batch, np.random.default_rng(2), n_components=m, course=0.0)
    slow = np.abs(w.encounter_frequency) < 0.02
    return np.sum(0.5 * w.amplitude**2 * slow, axis=1) / sea.m0


def _roll_variance(name: str, from_deg: float, m: int, seeds: int) -> np.ndarray:
    ship = presets.get(name)
    mo = ship.motions
    zeta = mo.equivalent_roll_damping(math.radians(5.0))
    sea = plant.SeaState(*SEA, direction=math.radians(from_deg))
    batch = plant.ShipBatch.from_ship(ship, seeds, 1.0)
    w = plant.sample_waves(sea, batch, np.random.default_rng(0), n_components=m, course=0.0)
    wn, we = mo.roll_frequency, w.encounter_frequency
    h = wn**2 / (wn**2 - we**2 + 2j * zeta * wn * we)
    return 0.5 * np.sum(w._coef["w_roll"] ** 2 * np.abs(h) ** 2, axis=1)


@functools.cache
def _continuous_roll(name: str, from_deg: float) -> float:
    with Bins(_PLANT_EXPONENT):
        return float(_roll_variance(name, from_deg, 4000, 1)[0])


def roll_ratio(name: str, from_deg: float, m: int, seeds: int) -> np.ndarray:
    """Per-seed linear roll variance over that of a 4000-component sea."""
    return _roll_variance(name, from_deg, m, seeds) / _continuous_roll(name, from_deg)


def table(seeds: int) -> None:
    exponents = (1.1, 1.25, 1.5, 2.0, 3.0)  # 1 or less: geometric bins alone, or none fit
    rules = [("equal energy alone", None)] + [(f"ratio limit, exponent {e:g}", e) for e in exponents]
    print(f"Hs {SEA[0]} m, Tp {SEA[1]} s, {seeds} seeds; ships {', '.join(SHIPS)}")
    print(f"{'M':>3} {'bins':28s} {'course: worst mean':>19} {'worst p99':>10} {'median p99':>11} "
          f"{'roll: worst p1':>15} {'worst p99':>10} {'frozen max':>11}")
    for m in (16, 32, 64):
        for label, exponent in rules:
            with Bins(exponent):
                course = [course_ratio(n, d, m, seeds) for n in SHIPS for d in YAW_DIRECTIONS]
                roll = [roll_ratio(n, d, m, seeds) for n in SHIPS for d in ROLL_DIRECTIONS]
                frozen = max(float(frozen_fraction(n, d, m, 4 * seeds).max()) for n, d in TAIL_FREEZES)
            mean_dev = max(abs(float(c.mean()) - 1.0) for c in course)
            p99 = [float(np.percentile(c, 99)) for c in course]
            print(f"{m:3d} {label:28s} {1.0 + mean_dev:19.3f} {max(p99):10.2f} {float(np.median(p99)):11.2f} "
                  f"{min(float(np.percentile(r, 1)) for r in roll):15.2f} "
                  f"{max(float(np.percentile(r, 99)) for r in roll):10.2f} {frozen:11.3f}")


def simulate(episodes: int = 32) -> None:
    import envs
    from autopilot.seaway.filtered import FilteredPD
    from autopilot.simulation.recording import record_course_change as run_course_change
    from autopilot.simulation.sensing import heading_observer

    print(f"\nobserver-PD in the environment, 1200 s, RMS true course error after 300 s over {episodes} "
          "seeds (deg): mean / 90th percentile / maximum")
    for name in ("mariner", "frigate-9", "zeefakkel"):
        ship = presets.get(name)
        pd = tuning.tune(ship, weight=0.1, step=math.radians(10.0)).controller
        for from_deg in (0.0, 30.0, 120.0, 135.0, 150.0):
            row = f"{name:10s} waves from {from_deg:5.1f}:"
            for m in (16, 64):
                for label, exponent in (("equal", None), ("limit", _PLANT_EXPONENT)):
                    sea = plant.SeaState(*SEA, direction=math.radians(from_deg))
                    kw = dict(ship=ship, sea_state=sea, dt=1.0, episode_duration=1200.0,
                              scenario=envs.Scenario.fixed(0.0, 0.0), weight=0.1, wave_components=m,
                              deviation_card=(0, 0, 0, 0, 0, 0))
                    with Bins(exponent):
                        config = envs.CourseKeepingConfig.from_keywords(**kw)
                        controller = FilteredPD(pd, heading_observer(config, 0.0))
                        run = run_course_change(controller, episodes, 0, kw)
                    keep = run.info["time"][0] >= 300.0
                    rms = np.degrees(np.sqrt(np.mean(run.info["true_error"][:, keep] ** 2, axis=1)))
                    row += (f"  M{m} {label}: {rms.mean():.2f} / {np.percentile(rms, 90):.2f} / "
                            f"{rms.max():.2f}")
            print(row, flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=400, help="seas per ship and direction (default 400)")
    parser.add_argument("--simulate", action="store_true", help="also steer ships behind the observer (slow)")
    args = parser.parse_args()
    table(args.seeds)
    if args.simulate:
        simulate()


if __name__ == "__main__":
    main()
