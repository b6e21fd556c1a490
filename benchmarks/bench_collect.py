"""Benchmark: recording scripted RX150PickPlace-v0 episodes as a Minari dataset.

Prints one JSON object:

* ``collect``: ``rx150_env.demos.minari_datasets.collect_dataset`` of ``--episodes`` scripted
  episodes (default 1,000, no images) into a temporary folder: wall-clock seconds, episodes/s,
  env steps/s, and whether it met the aim (1,000 episodes in under 600 s on 2 cores).
* ``rollout_only``: the same policy and env for ``--compare`` episodes (default 100, the
  first seeds of the same set) without recording, and ``record_overhead``: the ratio of the
  per-episode times, measured in the same run (machine load varies; compare ratios).
* ``dataset``: steps and size on disk; ``machine``: CPU, cores, load average, versions.

Run: ``python benchmarks/bench_collect.py [--episodes 1000] [--compare 100]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import gymnasium as gym

import rx150_env  # noqa: F401
from rx150_env.demos.minari_datasets import collect_dataset, load_collected
from rx150_env.policies.pick_place import PickPlaceExpert

ENV_ID = "RX150PickPlace-v0"
AIM_S = 600.0
AIM_EPISODES = 1000


def _machine() -> dict:
    import platform

    import minari
    import mujoco

    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        "cpu": platform.processor() or platform.machine(),
        "cpus_usable": usable,
        "loadavg": [round(x, 2) for x in os.getloadavg()],
        "mujoco": mujoco.__version__,
        "minari": minari.__version__,
    }


def _rollouts(episodes: int) -> float:
    env = gym.make(ENV_ID)
    expert = PickPlaceExpert(env)
    t0 = time.perf_counter()
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        expert.reset()
        done = False
        while not done:
            action, _ = expert.predict(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    wall = time.perf_counter() - t0
    env.close()
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=AIM_EPISODES)
    parser.add_argument("--compare", type=int, default=100)
    args = parser.parse_args()
    machine = _machine()
    compare_wall = _rollouts(args.compare)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = collect_dataset(ENV_ID, PickPlaceExpert, args.episodes, tmp)
        wall = time.perf_counter() - t0
        dataset = load_collected(path)
        steps = int(dataset.total_steps)
        metas = list(dataset.storage.get_episode_metadata(range(args.episodes)))
        size = sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())
    per_episode = wall / args.episodes
    machine["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    result = {
        "env": ENV_ID,
        "policy": "PickPlaceExpert",
        "collect": {
            "episodes": args.episodes,
            "wall_s": round(wall, 1),
            "episodes_per_s": round(args.episodes / wall, 2),
            "steps_per_s": round(steps / wall, 1),
            "projected_1000_episodes_s": round(per_episode * AIM_EPISODES, 1),
            "aim_s": AIM_S,
            "meets_aim": per_episode * AIM_EPISODES < AIM_S,
            "success_rate": sum(bool(m["success"]) for m in metas) / args.episodes,
        },
        "rollout_only": {
            "episodes": args.compare,
            "wall_s": round(compare_wall, 1),
            "s_per_episode": round(compare_wall / args.compare, 4),
        },
        "record_overhead": round(per_episode / (compare_wall / args.compare), 3),
        "dataset": {"steps": steps, "bytes": size},
        "machine": machine,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
