"""Benchmark: ``reset`` time of ``gymnasium.make("RX150Reach-v0")``, before and after.

Each reset draws a target by rejection sampling through ``solve_ik_batch`` (a batch of 10
candidate points, the reachable ones kept), so an unreachable candidate used to cost the
nearest-point search (tens of milliseconds). Prints one JSON object: p50 / p99 / max of
individually timed resets (seeds 0..N-1), wall clock and process CPU time (the CPU figures
ignore time spent descheduled on a loaded machine), with the current IK and with the IK before
the speed work (``benchmarks/_before.py``, patched into the Reach module for the "before" pass), and
whether both passes drew the same targets (they must: only the failure path changed).

Run: ``python benchmarks/bench_reset.py [--resets N]`` (default 1000; about 10-60 s).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from before_tree import BEFORE_REV, before  # noqa: E402

import rx150_env  # noqa: E402,F401  (registers the ids)
from rx150_env.envs.tasks import reach  # noqa: E402

ENV_ID = "RX150Reach-v0"


def _resets(n: int) -> tuple[dict, np.ndarray]:
    env = gym.make(ENV_ID)
    env.reset(seed=0)  # warm-up
    times = np.empty(n)
    cpu = np.empty(n)
    targets = np.empty((n, 3))
    for i in range(n):
        c0 = time.process_time()
        t0 = time.perf_counter()
        env.reset(seed=i)
        times[i] = time.perf_counter() - t0
        cpu[i] = time.process_time() - c0
        targets[i] = env.unwrapped.task.target
    env.close()
    us = times * 1e6
    stats = {
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "mean_us": float(us.mean()),
        # CPU time of this process: immune to being descheduled on a loaded machine.
        "cpu_p50_us": float(np.percentile(cpu * 1e6, 50)),
        "cpu_p99_us": float(np.percentile(cpu * 1e6, 99)),
    }
    return stats, targets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resets", type=int, default=1000)
    args = parser.parse_args()
    t0 = time.perf_counter()
    result: dict = {"benchmark": f"{ENV_ID} reset", "resets": args.resets}
    after, targets = _resets(args.resets)
    old = before("rx150_env/ik.py")
    if old is not None:
        current = reach.solve_ik_batch
        reach.solve_ik_batch = old.solve_ik_batch
        try:
            before_stats, old_targets = _resets(args.resets)
        finally:
            reach.solve_ik_batch = current
        result["before_rev"] = BEFORE_REV
        result["before"] = before_stats
        result["same_targets"] = bool(np.array_equal(targets, old_targets))
        result["speedup_p50"] = before_stats["p50_us"] / after["p50_us"]
        result["speedup_p99"] = before_stats["p99_us"] / after["p99_us"]
    result["after"] = after
    result["wall_s"] = time.perf_counter() - t0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
