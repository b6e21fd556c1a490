"""TQC + HER on RX150PickPlace-v0 with demonstrations: BC pre-training, then RL fine-tuning.

``python agents/train_tqc_her.py --config configs/tqc_her_pickplace.yaml --out runs/tqc``

1. ``demos.episodes`` episodes of the Cartesian scripted expert (``CartesianPickPlaceExpert``,
   reset seeds from 4,000,000) go into the demonstration half of a ``DemoShareReplayBuffer``
   (``demos.fraction`` of every batch, HER-relabelled like the agent's own transitions);
2. with ``bc.epochs`` > 0 the actor is first cloned from them (``behaviour_clone``), then
   ``bc.dagger_rounds`` times it acts on ``bc.dagger_episodes`` new seeds, the expert labels the
   states it visited, and it is cloned again on everything (DAgger);
3. TQC (sb3-contrib) trains for ``total_timesteps`` or ``max_minutes``, the actor frozen for
   its first ``actor_warmup`` gradient steps (the critic learns the cloned policy's values first),
   collecting from one world (``vec_env: dummy``, ``n_envs: 1``) or from ``n_envs`` batched
   worlds (``vec_env: batch``), ``utd_ratio`` gradient steps per env step.

Every ``eval.freq`` steps (and after the BC stage, at step 0) the deterministic actor runs on
validation seeds from 1,000,000 (``rx150_env.rl.seeds``: every choice, here the best stage, is
made there; ``rx150 evaluate``'s test range from 6,000,000 stays unseen); ``progress.json``
holds steps, wall-clock seconds and success. The run folder gets ``config.yaml``, ``policy.npz``
(the best evaluation's actor, plain NumPy, what ``rx150 evaluate OUT`` runs), ``policy_last.npz``
and ``progress.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import rx150_env  # noqa: F401
from rx150_env.errors import check_number
from rx150_env.rl.offpolicy import (
    ACTOR_FILE,
    ActorPolicy,
    behaviour_clone,
    collect_episodes,
    load_offpolicy_config,
    make_offpolicy_env,
    make_tqc,
    save_actor,
    set_observation_stats,
    update_to_data_ratio,
)
from rx150_env.rl.runs import new_run_id
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import write_atomic, write_json

EVAL_SEED = VALIDATION_SEED_BASE  # the best stage is chosen here (was 3,000,000 before issue 33)
DEMO_SEED = 4_000_000
DAGGER_SEED = 5_000_000
EPISODE_STEPS = 150


def evaluate(policy: Any, env: gym.Env, n: int) -> tuple[float, float]:
    """Success rate and mean final distance (m) of ``policy.predict`` on held-out seeds."""
    out = collect_episodes(env, lambda o: policy.predict(o)[0], [EVAL_SEED + i for i in range(n)])
    dist = [ep[-1][6].get("distance", float("nan")) for ep in out["episodes"]]
    return float(np.mean(out["success"])), float(np.nanmean(dist))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--max-minutes", type=float, help="override max_minutes")
    parser.add_argument("--total-timesteps", type=int, help="override total_timesteps")
    args = parser.parse_args()
    cfg = load_offpolicy_config(args.config)
    if args.max_minutes is not None:
        cfg["max_minutes"] = check_number(args.max_minutes, "--max-minutes", 0.1, 10_000)
    if args.total_timesteps is not None:
        cfg["total_timesteps"] = check_number(
            args.total_timesteps, "--total-timesteps", 1, 10**9, integer=True
        )
    import torch

    from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert

    torch.set_num_threads(cfg["torch_threads"])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=False)
    run_id = new_run_id()
    write_atomic(out / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
    start = time.perf_counter()
    # vec_env: dummy with n_envs 1 is one world; vec_env: batch collects from n_envs batched
    # worlds (HER relabels through the env's one compute_reward either way).
    env, single = make_offpolicy_env(cfg)
    eval_env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    expert = CartesianPickPlaceExpert(eval_env)
    n_demo = cfg["demos"]["episodes"]
    model = make_tqc(cfg, env, single)
    progress: list[dict[str, Any]] = []
    summary: dict[str, Any] = {
        "run_id": run_id,
        "vec_env": cfg["vec_env"],
        "n_envs": cfg["n_envs"],
        "utd_ratio": update_to_data_ratio(cfg),
    }
    if n_demo:
        demos = collect_episodes(
            eval_env, lambda o: expert.predict(o)[0], [DEMO_SEED + i for i in range(n_demo)]
        )
        model.replay_buffer.add_demonstrations(demos["episodes"])
        if cfg["normalize_obs"]:
            set_observation_stats(model, demos["episodes"])
        summary["demos"] = {
            "episodes": n_demo,
            "success_rate": float(np.mean(demos["success"])),
            "wall_s": time.perf_counter() - start,
        }
        print("demos", summary["demos"], flush=True)
    bc = cfg["bc"]
    best = -1.0

    def record(steps: int, stage: str) -> None:
        nonlocal best
        save_actor(model, out / "policy_last.npz", run_id, {"steps": steps, "stage": stage})
        pol = ActorPolicy(out / "policy_last.npz")
        rate, dist = evaluate(pol, eval_env, cfg["eval"]["n_episodes"])
        row = {
            "steps": steps,
            "stage": stage,
            "wall_s": time.perf_counter() - start,
            "success_rate": rate,
            "mean_final_distance_m": dist,
        }
        progress.append(row)
        print(json.dumps(row), flush=True)
        if rate > best:
            best = rate
            save_actor(model, out / ACTOR_FILE, run_id, {"steps": steps, "stage": stage})
        write_json(out / "progress.json", {**summary, "progress": progress})

    if bc["epochs"]:
        data = list(demos["episodes"])
        losses = behaviour_clone(
            model, data, bc["epochs"], bc["batch_size"], bc["learning_rate"], cfg["seed"]
        )
        summary.setdefault("bc_loss", []).append(losses[-1])
        record(0, "bc")
        for r in range(bc["dagger_rounds"]):
            pol = ActorPolicy(out / "policy_last.npz")
            seeds = [
                DAGGER_SEED + r * bc["dagger_episodes"] + i for i in range(bc["dagger_episodes"])
            ]
            more = collect_episodes(
                eval_env,
                lambda o, p=pol: p.predict(o)[0],
                seeds,
                label=lambda o: expert.predict(o)[0],
            )
            data += more["episodes"]
            losses = behaviour_clone(
                model,
                data,
                bc["epochs"],
                bc["batch_size"],
                bc["learning_rate"],
                cfg["seed"] + r + 1,
            )
            summary["bc_loss"].append(losses[-1])
            record(0, f"dagger{r + 1}")
    steps = 0
    deadline = start + 60 * cfg["max_minutes"]
    while steps < cfg["total_timesteps"] and time.perf_counter() < deadline:
        chunk = min(cfg["eval"]["freq"], cfg["total_timesteps"] - steps)
        t0 = time.perf_counter()
        model.learn(chunk, reset_num_timesteps=False)
        steps += chunk
        summary["steps_per_s"] = chunk / (time.perf_counter() - t0)
        record(steps, "tqc")
    summary["wall_s"] = time.perf_counter() - start
    summary["best_success_rate"] = best
    write_json(out / "progress.json", {**summary, "progress": progress})
    print("done", json.dumps({k: v for k, v in summary.items() if k != "progress"}), flush=True)


if __name__ == "__main__":
    main()
