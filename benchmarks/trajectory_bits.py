"""Record the environments' trajectories, or compare two records bit for bit.

Which code changes the numbers: run ``python benchmarks/trajectory_bits.py record A.npz`` on one
checkout and ``... record B.npz`` on another (same venv, e.g. ``PYTHONPATH=/path/to/other/checkout``),
then ``python benchmarks/trajectory_bits.py compare A.npz B.npz``. Recorded: the single env
(``gymnasium.make``) in the default and the strapdown configuration for 300 steps of random
actions with resets, and the native vector env of 16 ships for 300 steps (observations, rewards,
the last info's scalars).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the environments)

STEPS = 300


def record(path: str) -> None:
    """Write the trajectories to ``path`` (numpy .npz)."""
    out = {}
    for name, keywords in {"default": {}, "strapdown": {"heading_mode": "strapdown"}}.items():
        env = gym.make("lubberline/CourseKeeping-v0", **keywords)
        obs, info = env.reset(seed=7)
        rng = np.random.default_rng(1)
        rows, rewards = [obs], []
        for _ in range(STEPS):
            obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            rows.append(obs)
            rewards.append(reward)
            if terminated or truncated:
                obs, info = env.reset()
        out[name + "_obs"], out[name + "_rew"] = np.array(rows), np.array(rewards)
        out[name + "_info"] = np.array([info[k] for k in sorted(info) if np.isscalar(info[k])], dtype=float)
    vector = gym.make_vec("lubberline/CourseKeeping-v0", num_envs=16, vectorization_mode="vector_entry_point")
    obs, _ = vector.reset(seed=3)
    rng = np.random.default_rng(2)
    rows, rewards = [obs], []
    for _ in range(STEPS):
        obs, reward, *_ = vector.step(rng.uniform(-1, 1, (16, 1)).astype(np.float32))
        rows.append(obs)
        rewards.append(reward)
    out["vector_obs"], out["vector_rew"] = np.array(rows), np.array(rewards)
    np.savez(path, **out)
    print(f"{path}: {len(out)} arrays")


def compare(first: str, second: str) -> int:
    """Print, per array, whether the two records are identical; 0 when all are."""
    a, b = np.load(first), np.load(second)
    same = True
    for key in sorted(set(a.files) | set(b.files)):
        equal = key in a.files and key in b.files and np.array_equal(a[key], b[key])
        worst = "" if equal or key not in a.files or key not in b.files else \
            f" (largest difference {np.max(np.abs(a[key] - b[key])):.3g})"
        print(f"{key:16s} {'identical' if equal else 'DIFFERENT'}{worst}")
        same &= equal
    return 0 if same else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    sub.add_parser("record").add_argument("path")
    both = sub.add_parser("compare")
    both.add_argument("first")
    both.add_argument("second")
    args = parser.parse_args()
    if args.what == "record":
        record(args.path)
        return 0
    return compare(args.first, args.second)


if __name__ == "__main__":
    raise SystemExit(main())
