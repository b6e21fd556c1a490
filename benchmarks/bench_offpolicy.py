"""Benchmark: off-policy collection + learning on one world against many batched worlds.

Prints one JSON object. Every loop is ``configs/tqc_her_pickplace.yaml``'s TQC + HER
(Cartesian actions, LayerNorm critic, net [256, 256, 256], batch 256, 50 % demonstrations in
every batch, one torch thread), built by ``rx150_env.rl.offpolicy.make_tqc``, timed over env
steps after ``learning_starts`` (the buffer allocation, the demonstrations and the first
updates are not timed); they run one after the other in this process, alternating over
``--rounds`` (medians reported), so machine load hits them alike:

* ``before``: today's route, one world (``vec_env: dummy``, ``n_envs`` 1), the shipped
  update-to-data ratio (``train_freq`` 2, ``gradient_steps`` 1: 0.5 updates per env step);
* ``after``: ``--worlds`` batched worlds (``vec_env: batch``) at each ``--utd`` ratio (updates
  per env step; ``train_freq`` rises where one batched step would need less than one update);
* ``after_same_utd``: the batched worlds at the shipped ratio 0.5 (what the batching alone buys
  when the gradient steps stay per env step);
* ``collect_single`` / ``collect_batch``: collection alone (random actions, no learning), one
  world against the batched worlds: the physics' share.

The ratios (``after_over_before`` and the others) are what travels between machines.
Run: ``python benchmarks/bench_offpolicy.py [--worlds N] [--utd U] [--steps S] [--rounds R]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

import rx150_env  # noqa: F401
from rx150_env.rl.offpolicy import (
    collect_episodes,
    load_offpolicy_config,
    make_offpolicy_env,
    make_tqc,
    set_observation_stats,
    update_to_data_ratio,
    validate_offpolicy_config,
)

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "tqc_her_pickplace.yaml"
EPISODE = 150


def _config(vec_env: str, n: int, utd: float | None, starts: int) -> dict[str, Any]:
    cfg = load_offpolicy_config(CONFIG)
    cfg.update(vec_env=vec_env, n_envs=n, demos={"episodes": 2, "fraction": 0.5})
    cfg["tqc"].update(learning_starts=starts, buffer_size=200_000)
    if utd is not None:  # the ratio replaces the shipped gradient_steps
        cfg["tqc"].pop("gradient_steps")
        cfg["tqc"]["train_freq"] = max(1, round(1.0 / (utd * n)))
        cfg.update(utd_ratio=utd, physics_threads=min(2, os.cpu_count() or 1))
    return validate_offpolicy_config(cfg)


def _learning(vec_env: str, n: int, utd: float | None, steps: int) -> dict[str, float]:
    """Env steps per second of collection + learning, and the ratio it ran at."""
    from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert

    # Past learning_starts with one full episode in every world (HER samples ended episodes).
    starts = n * (EPISODE + 2)
    cfg = _config(vec_env, n, utd, starts)
    env, single = make_offpolicy_env(cfg)
    model = make_tqc(cfg, env, single)
    expert = CartesianPickPlaceExpert(single)
    demos = collect_episodes(single, lambda o: expert.predict(o)[0], [0, 1])
    model.replay_buffer.add_demonstrations(demos["episodes"])
    set_observation_stats(model, demos["episodes"])
    model.learn(starts + 2 * n)  # the first updates (torch warm-up) untimed
    updates = model._n_updates
    t = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t
    env.close()
    return {
        "steps_per_s": steps / wall,
        "utd_ratio": update_to_data_ratio(cfg),
        "updates_per_s": (model._n_updates - updates) / wall,
    }


def _collect(vec_env: str, n: int, steps: int) -> float:
    """Env steps per second of collection alone (random actions through the SB3 VecEnv)."""
    cfg = _config(vec_env, n, None if vec_env == "dummy" else 1.0 / n, 0)
    env, _ = make_offpolicy_env(cfg)
    env.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (max(steps // n, 1), n, 5)).astype(np.float32)
    t = time.perf_counter()
    for a in actions:
        env.step(a)
    wall = time.perf_counter() - t
    env.close()
    return len(actions) * n / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=64, help="batched worlds (default 64)")
    parser.add_argument(
        "--utd",
        type=float,
        nargs="+",
        default=[1 / 32, 1 / 64, 1 / 128],
        help="updates per env step of the batched runs (default 1/32 1/64 1/128)",
    )
    parser.add_argument("--steps", type=int, default=300, help="timed env steps, one world")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    n = args.worlds
    batch_steps = max(args.steps, 16 * n)
    ratios = {f"after_utd_{u:.6g}": u for u in args.utd}
    ratios["after_same_utd"] = 0.5
    runs: dict[str, list[Any]] = {k: [] for k in ("before", *ratios)}
    collect: dict[str, list[float]] = {"single": [], "batch": []}
    for r in range(args.rounds):
        order = list(runs)
        for name in order if r % 2 == 0 else order[::-1]:
            if name == "before":
                runs[name].append(_learning("dummy", 1, None, args.steps))
            else:
                runs[name].append(_learning("batch", n, ratios[name], batch_steps))
        collect["single"].append(_collect("dummy", 1, args.steps))
        collect["batch"].append(_collect("batch", n, batch_steps))

    def med(name: str) -> float:
        return statistics.median(x["steps_per_s"] for x in runs[name])

    b = med("before")
    cs, cb = statistics.median(collect["single"]), statistics.median(collect["batch"])
    print(
        json.dumps(
            {
                "benchmark": "pick-and-place TQC + HER, collection + learning, env steps per s",
                "machine": platform.processor() or platform.machine(),
                "cpus": os.cpu_count(),
                "load_average_1min": os.getloadavg()[0],
                "worlds": n,
                "rounds": args.rounds,
                "timed_steps": {"before": args.steps, "after": batch_steps},
                "before_one_world_steps_per_s": b,
                **{f"{k}_steps_per_s": med(k) for k in ratios},
                **{f"{k}_over_before": med(k) / b for k in ratios},
                "utd_ratio": {k: v[0]["utd_ratio"] for k, v in runs.items()},
                "updates_per_s": {
                    k: statistics.median(x["updates_per_s"] for x in v) for k, v in runs.items()
                },
                "collect_only_one_world_steps_per_s": cs,
                "collect_only_batched_steps_per_s": cb,
                "collect_batched_over_one_world": cb / cs,
                "all": runs,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
