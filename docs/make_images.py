"""Draw the README's figures into docs/images/ (or --out), from the commands the README prints.

Each figure is what its README command writes, scaled to at most 900 pixels wide and reduced to a
palette so that the repository carries small PNGs:

- ``tuning.png``: ``lubberline tune mariner --plot tuning.png`` (the cost's contours over the two
  gains and the loop's Bode plot);
- ``deviation.png``: ``lubberline study --plot deviation.png`` (steady true course error and dynamic
  heading error per ordered course and heading mode; about a minute on two cores);
- ``environment.png``: one episode of ``lubberline/CourseKeeping-v0`` steered by the tuned PD, the
  baseline of the reinforcement-learning use: on course by its compass, off course by the deviation;
- ``trial_fit.png`` and ``step_response.png`` (docs/results/identification.md):
  ``python examples/from_trial_to_autopilot.py`` (the identified model against the trial, and its
  step response against the true ship's).

Usage (from the repository root, with lubberline installed)::

    python docs/make_images.py               # rewrites the five PNGs in docs/images (a few minutes)
    python docs/make_images.py --out /tmp/x  # elsewhere
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

IMAGES = Path(__file__).resolve().parent / "images"
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "from_trial_to_autopilot.py"
WIDTH = 900  # pixels: the README's column
COMMANDS = {
    "tuning.png": ["lubberline", "tune", "mariner", "--plot"],
    "deviation.png": ["lubberline", "study", "--plot"],
}


def shrink(source: Path, target: Path, width: int = WIDTH) -> Path:
    """Write ``source`` to ``target`` at most ``width`` pixels wide, as a 128-colour palette PNG."""
    from PIL import Image

    with Image.open(source) as image:
        image = image.convert("RGB")
        if image.width > width:
            image = image.resize((width, round(image.height * width / image.width)), Image.LANCZOS)
        image.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(target, optimize=True)
    return target


def command_figure(name: str, out: Path, workdir: Path) -> Path:
    """Run the README's command for figure ``name`` and keep its plot, shrunk."""
    raw = workdir / name
    subprocess.run([*COMMANDS[name], str(raw)], check=True, stdout=subprocess.DEVNULL)
    return shrink(raw, out / name)


def trial_figures(out: Path, workdir: Path) -> list[Path]:
    """The identification example's two figures, shrunk."""
    subprocess.run([sys.executable, str(EXAMPLE), "--out", str(workdir)], check=True,
                   stdout=subprocess.DEVNULL)
    return [shrink(workdir / name, out / name) for name in ("trial_fit.png", "step_response.png")]


def environment_figure(out: Path, workdir: Path, seed: int = 3) -> Path:
    """One episode of the default environment under the tuned PD: true and compass course error, rudder."""
    import gymnasium as gym
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import autopilot
    import envs
    import plant

    env = gym.make(envs.ENV_ID)
    policy = autopilot.tune(plant.presets.get("mariner"), weight=0.1).controller.policy()
    observation, info = env.reset(seed=seed)
    rows = []
    done = False
    while not done:
        observation, _, terminated, truncated, info = env.step(policy(observation))
        rows.append((info["time"], info["true_error"], info["compass_error"], info["rudder"]))
        done = terminated or truncated
    env.close()
    rows = np.array(rows)
    t = rows[:, 0]
    true_error, compass_error, rudder = np.degrees(rows[:, 1:]).T
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 3.6), sharex=True, layout="constrained")
    ax1.plot(t, compass_error, color="tab:red", lw=1, label="course error by the compass")
    ax1.plot(t, true_error, color="tab:blue", lw=1.2, label="true course error")
    ax1.axhline(0.0, color="k", lw=0.5)
    ax1.set_ylabel("deg")
    ax1.set_ylim(-5, 5)
    ax1.legend(loc="lower right", fontsize=8, ncols=2)
    ax1.set_title(f"{envs.ENV_ID}, seed {seed}: the tuned PD (Kp, Td for lambda 0.1) steering "
                  f"by the compass", fontsize=9)
    ax2.plot(t, rudder, color="tab:green", lw=0.8)
    ax2.set_ylabel("rudder (deg)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    raw = workdir / "environment.png"
    fig.savefig(raw, dpi=120)
    plt.close(fig)
    return shrink(raw, out / "environment.png")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=IMAGES,
                        help="directory for the PNGs (default docs/images)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        written = [command_figure(name, args.out, work) for name in COMMANDS]
        written.append(environment_figure(args.out, work))
        written += trial_figures(args.out, work)
    for path in written:
        print(f"{path}: {path.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
