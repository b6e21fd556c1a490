"""Benchmark: ``rx150 sweep`` trials per hour with 1 and with 2 concurrent trials.

Prints one JSON object. One local Ray (``--num-cpus``, default 2) runs the same grid (2
learning rates x 2 seeds of a small PPO Reach budget on the batched env, each trial trained
then evaluated on held-out episodes as ``rx150 sweep`` does) with ``max_concurrent`` 1 and 2,
in alternating rounds (1, 2, 1, 2, ...) so machine load hits both alike. Per concurrency:
the sweeps' wall-clock (Ray already running), trials per hour, and the mean wall-clock of one
trial (its own process: imports, env build, training, evaluation). ``speedup`` is trials per
hour at 2 over at 1: what a second core (or a second machine, each running one trial) buys.

Run: ``python benchmarks/bench_sweep.py [--rounds 1] [--timesteps 4096] [--num-cpus 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

BASE = {
    "name": "bench",
    "env_id": "RX150Reach-v0",
    "env_kwargs": {"smoothness_weight": 0.2},
    "n_envs": 16,
    "vec_env": "batch",
    "ppo": {"n_steps": 128, "batch_size": 512, "n_epochs": 10},
    "eval": {"freq": 2048, "n_episodes": 8, "n_envs": 4},
    "checkpoint_freq": 0,
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=1, help="sweeps per concurrency (default 1)")
    p.add_argument("--timesteps", type=int, default=4096, help="training steps per trial")
    p.add_argument("--episodes", type=int, default=16, help="held-out episodes per trial")
    p.add_argument("--num-cpus", type=int, default=2)
    args = p.parse_args()

    import ray

    from rx150_env.rl import sweep

    cfg = {**BASE, "total_timesteps": args.timesteps}
    grid = {"ppo.learning_rate": [3e-4, 1e-3]}
    seeds = [0, 1]
    started = sweep.init_ray(None, args.num_cpus)
    walls: dict[int, list[float]] = {1: [], 2: []}
    trial_walls: dict[int, list[float]] = {1: [], 2: []}
    trials = len(grid["ppo.learning_rate"]) * len(seeds)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.rounds):
                for conc in (1, 2):
                    out = Path(tmp) / f"c{conc}_r{r}"
                    t0 = time.perf_counter()
                    table = sweep.run_sweep(
                        cfg, grid, seeds, out, episodes=args.episodes, max_concurrent=conc
                    )
                    walls[conc].append(time.perf_counter() - t0)
                    bad = [t["trial"] for t in table["trials"] if t["status"] != "complete"]
                    if bad:
                        raise SystemExit(f"trials did not complete: {bad}")
                    trial_walls[conc] += [t["wall_s"] for t in table["trials"]]
    finally:
        if started:
            ray.shutdown()
    per_hour = {c: 3600 * trials * len(w) / sum(w) for c, w in walls.items()}
    result = {
        "benchmark": "sweep_trials_per_hour",
        "machine": {
            "cpus": os.cpu_count(),
            "ray_num_cpus": args.num_cpus,
            "loadavg_1min": os.getloadavg()[0],
            "python": platform.python_version(),
            "ray": ray.__version__,
        },
        "trial": {
            "env_id": cfg["env_id"],
            "total_timesteps": args.timesteps,
            "n_envs": cfg["n_envs"],
            "vec_env": cfg["vec_env"],
            "held_out_episodes": args.episodes,
            "torch_threads": 1,
        },
        "trials_per_sweep": trials,
        "rounds": args.rounds,
        "concurrency": {
            str(c): {
                "sweep_wall_s": [round(w, 1) for w in walls[c]],
                "trials_per_hour": round(per_hour[c], 1),
                "trial_wall_s_mean": round(statistics.mean(trial_walls[c]), 1),
            }
            for c in (1, 2)
        },
        "speedup_2_over_1": round(per_hour[2] / per_hour[1], 2),
    }
    json.dump(result, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
