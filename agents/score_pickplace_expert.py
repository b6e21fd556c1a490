"""The scripted pick-and-place expert's success on held-out seeds.

``python agents/score_pickplace_expert.py [--episodes 500] [--first-seed 100000]
[--object-size 0.03] [--out FILE]`` runs ``PickPlaceExpert`` on ``RX150PickPlace-v0`` (default
keywords but the cube's size) for seeds first-seed,
first-seed + 1, ... and writes ``results/pickplace_expert.json``: the success rate at the
registered 2 cm threshold on the final step, final distances, the step at which each episode
first succeeded, the failures' seeds, and the wall-clock time. The tests use seeds 0-7;
seeds from 100,000 were never used while the expert was tuned.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import rx150_env  # noqa: F401
from rx150_env.policies.pick_place import PickPlaceExpert
from rx150_env.rl.rollout import rollout

ENV_ID = "RX150PickPlace-v0"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--first-seed", type=int, default=100_000)
    parser.add_argument("--object-size", type=float, default=0.03, help="cube edge (m)")
    parser.add_argument(
        "--out", default=str(Path(__file__).parents[1] / "results" / "pickplace_expert.json")
    )
    args = parser.parse_args()
    env = gym.make(ENV_ID, object_size=args.object_size)
    expert = PickPlaceExpert(env)
    final, first, in_air, failures = [], [], [], []
    start = time.perf_counter()
    for i in range(args.episodes):
        seed = args.first_seed + i
        hit = None
        for step in rollout(env, expert, seed):
            if step.index == 0:
                in_air.append(bool(step.obs["desired_goal"][2] > env.unwrapped.task.half + 1e-6))
            elif hit is None and step.info["is_success"]:
                hit = step.index
            info = step.info
        final.append(info["distance"])
        first.append(hit)
        if not info["is_success"]:
            failures.append(
                {
                    "seed": seed,
                    "final_distance_m": info["distance"],
                    **({"physics_error": info["physics_error"]} if "physics_error" in info else {}),
                }
            )
    wall = time.perf_counter() - start
    env.close()
    d = np.array(final)
    reached = [f for f in first if f is not None]
    air = np.array(in_air)
    ok = d < env.spec.kwargs.get("distance_threshold", 0.02)
    result = {
        "env": ENV_ID,
        "policy": "PickPlaceExpert (rx150_env.policies.pick_place), default ExpertTiming",
        "object_size_m": args.object_size,
        "episodes": args.episodes,
        "seeds": [args.first_seed, args.first_seed + args.episodes - 1],
        "success_threshold_m": 0.02,
        "success_rate": float(ok.mean()),
        "success_rate_in_air_targets": float(ok[air].mean()) if air.any() else None,
        "success_rate_table_targets": float(ok[~air].mean()) if (~air).any() else None,
        "in_air_fraction": float(air.mean()),
        "final_distance_m": {
            "mean": float(d.mean()),
            "median": float(np.median(d)),
            "p99": float(np.quantile(d, 0.99)),
            "max": float(d.max()),
        },
        "first_success_step": {
            "median": float(np.median(reached)) if reached else None,
            "max": int(max(reached)) if reached else None,
            "episode_steps": int(env.spec.max_episode_steps),
        },
        "failures": failures,
        "wall_s": round(wall, 1),
        "wall_s_per_episode": round(wall / args.episodes, 4),
        "machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}",
        "mujoco": mujoco.__version__,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("success_rate", "final_distance_m", "wall_s")}))


if __name__ == "__main__":
    main()
