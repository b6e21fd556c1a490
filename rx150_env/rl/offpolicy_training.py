"""TQC + HER with demonstrations, start to end: BC pre-training, DAgger, then RL fine-tuning.

``train_offpolicy`` runs the pick-and-place recipe of a validated off-policy config
(``rx150_env.rl.offpolicy_config``) into a new run folder:

1. ``demos.episodes`` episodes of the Cartesian scripted expert (``CartesianPickPlaceExpert``,
   reset seeds from ``DEMO_SEED``) go into the demonstration half of a
   ``DemoShareReplayBuffer`` (``demos.fraction`` of every batch, HER-relabelled like the
   agent's own transitions);
2. with ``bc.epochs`` > 0 the actor is first cloned from them (``behaviour_clone``), then
   ``bc.dagger_rounds`` times it acts on ``bc.dagger_episodes`` new seeds (from
   ``DAGGER_SEED``), the expert labels the states it visited, and it is cloned again on
   everything (DAgger);
3. TQC (sb3-contrib) trains for ``total_timesteps`` or ``max_minutes``, the actor frozen for its
   first ``actor_warmup`` gradient steps, collecting from one world (``vec_env: dummy``,
   ``n_envs: 1``) or from ``n_envs`` batched worlds (``vec_env: batch``), ``utd_ratio``
   gradient steps per env step.

Every ``eval.freq`` steps (and after each BC stage, at step 0) the deterministic actor runs on
validation seeds from ``EVAL_SEED`` (``rx150_env.rl.seeds``: the best stage is a choice, so
``rx150 evaluate``'s test range stays unseen);
``progress.json`` holds steps, wall-clock seconds and success. The run folder gets
``config.yaml``, ``policy.npz`` (the best evaluation's actor, plain NumPy, what
``rx150 evaluate RUN`` runs), ``policy_last.npz`` and ``progress.json``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.rl.offpolicy import (
    ACTOR_FILE,
    ActorPolicy,
    behaviour_clone,
    collect_episodes,
    make_offpolicy_env,
    make_tqc,
    save_actor,
    set_observation_stats,
)
from rx150_env.rl.offpolicy_config import update_to_data_ratio, validate_offpolicy_config
from rx150_env.rl.runs import new_run_id
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import write_json, write_yaml

__all__ = [
    "EVAL_SEED",
    "DEMO_SEED",
    "DAGGER_SEED",
    "PROGRESS_FILE",
    "train_offpolicy",
    "evaluate_actor",
]

#: First reset seed of the held-out evaluation, of the expert's demonstrations and of DAgger.
EVAL_SEED = VALIDATION_SEED_BASE  # every choice on validation seeds (was 3,000,000)
DEMO_SEED = 4_000_000
DAGGER_SEED = 5_000_000
#: The run's curve: the settings, then one row per evaluation.
PROGRESS_FILE = "progress.json"


def evaluate_actor(policy: Any, env: gym.Env, n: int) -> tuple[float, float]:
    """Success rate and mean final distance (m) of ``policy.predict`` on held-out seeds."""
    out = collect_episodes(env, lambda o: policy.predict(o)[0], [EVAL_SEED + i for i in range(n)])
    dist = [ep[-1][6].get("distance", float("nan")) for ep in out["episodes"]]
    return float(np.mean(out["success"])), float(np.nanmean(dist))


class _Run:
    """The run folder of one ``train_offpolicy``: its model, summary and curve as they grow."""

    def __init__(
        self,
        cfg: dict[str, Any],
        out: Path,
        echo: Callable[[str], None],
        on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        self.cfg, self.out, self.echo = cfg, out, echo
        self.on_evaluation = on_evaluation
        self.run_id = new_run_id()
        self.start = time.perf_counter()
        self.best = -1.0
        self.progress: list[dict[str, Any]] = []
        self.summary: dict[str, Any] = {
            "run_id": self.run_id,
            "vec_env": cfg["vec_env"],
            "n_envs": cfg["n_envs"],
            "utd_ratio": update_to_data_ratio(cfg),
        }

    def record(self, model: Any, eval_env: gym.Env, steps: int, stage: str) -> None:
        """Save the actor, evaluate it, keep it as ``policy.npz`` if it is the best so far."""
        meta = {"steps": steps, "stage": stage}
        save_actor(model, self.out / "policy_last.npz", self.run_id, meta)
        rate, dist = evaluate_actor(
            ActorPolicy(self.out / "policy_last.npz"), eval_env, self.cfg["eval"]["n_episodes"]
        )
        row = {
            "steps": steps,
            "stage": stage,
            "wall_s": time.perf_counter() - self.start,
            "success_rate": rate,
            "mean_final_distance_m": dist,
        }
        self.progress.append(row)
        self.echo(json.dumps(row))
        if rate > self.best:
            self.best = rate
            save_actor(model, self.out / ACTOR_FILE, self.run_id, meta)
        self.write()
        if self.on_evaluation is not None:  # after the write: a hook that stops keeps the row
            self.on_evaluation(dict(row))

    def write(self) -> None:
        write_json(self.out / PROGRESS_FILE, {**self.summary, "progress": self.progress})


def _print(line: str) -> None:
    print(line, flush=True)


def train_offpolicy(
    cfg: dict[str, Any],
    out: str | Path,
    echo: Callable[[str], None] | None = _print,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the recipe of the module docstring into the new folder ``out``; returns the summary
    (``progress.json`` without its rows). ``echo`` hears one line per stage (None: silence);
    ``on_evaluation`` gets each stage's row once ``progress.json`` holds it (an exception it
    raises ends the run there, the folder as written).

    Raises:
        ConfigError: a bad config (validated here).
        FileExistsError: ``out`` exists.
    """
    import torch

    from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert

    cfg = validate_offpolicy_config(cfg)
    torch.set_num_threads(cfg["torch_threads"])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=False)
    run = _Run(cfg, out, echo or (lambda line: None), on_evaluation)
    write_yaml(out / "config.yaml", cfg)
    # vec_env: dummy with n_envs 1 is one world; vec_env: batch collects from n_envs batched
    # worlds (HER relabels through the env's one compute_reward either way).
    env, single = make_offpolicy_env(cfg)
    eval_env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    expert = CartesianPickPlaceExpert(eval_env, yaw_branch=cfg["expert"]["yaw_branch"])
    model = make_tqc(cfg, env, single)
    demos = _add_demonstrations(run, model, eval_env, expert)
    if cfg["bc"]["epochs"]:
        _clone_with_dagger(run, model, eval_env, expert, list(demos["episodes"]))
    _fine_tune(run, model, eval_env)
    run.summary["wall_s"] = time.perf_counter() - run.start
    run.summary["best_success_rate"] = run.best
    run.write()
    run.echo("done " + json.dumps({k: v for k, v in run.summary.items() if k != "progress"}))
    return dict(run.summary)


def _add_demonstrations(run: _Run, model: Any, env: gym.Env, expert: Any) -> dict[str, Any]:
    """The expert's ``demos.episodes`` episodes into the demo buffer (and the observation
    statistics); ``{"episodes": [], ...}`` when the config has none."""
    n_demo = run.cfg["demos"]["episodes"]
    if not n_demo:
        return {"episodes": [], "success": []}
    demos = collect_episodes(
        env, lambda o: expert.predict(o)[0], [DEMO_SEED + i for i in range(n_demo)]
    )
    model.replay_buffer.add_demonstrations(demos["episodes"])
    if run.cfg["normalize_obs"]:
        set_observation_stats(model, demos["episodes"])
    run.summary["demos"] = {
        "episodes": n_demo,
        "success_rate": float(np.mean(demos["success"])),
        "wall_s": time.perf_counter() - run.start,
    }
    run.echo(f"demos {run.summary['demos']}")
    return demos


def _clone_with_dagger(
    run: _Run, model: Any, env: gym.Env, expert: Any, data: list[list[tuple]]
) -> None:
    """BC on the demonstrations, then ``bc.dagger_rounds`` rounds of DAgger, each evaluated."""
    bc, seed = run.cfg["bc"], run.cfg["seed"]
    losses = behaviour_clone(model, data, bc["epochs"], bc["batch_size"], bc["learning_rate"], seed)
    run.summary.setdefault("bc_loss", []).append(losses[-1])
    run.record(model, env, 0, "bc")
    for r in range(bc["dagger_rounds"]):
        pol = ActorPolicy(run.out / "policy_last.npz")
        first = DAGGER_SEED + r * bc["dagger_episodes"]
        more = collect_episodes(
            env,
            lambda o, p=pol: p.predict(o)[0],
            [first + i for i in range(bc["dagger_episodes"])],
            label=lambda o: expert.predict(o)[0],
        )
        data += more["episodes"]
        losses = behaviour_clone(
            model, data, bc["epochs"], bc["batch_size"], bc["learning_rate"], seed + r + 1
        )
        run.summary["bc_loss"].append(losses[-1])
        run.record(model, env, 0, f"dagger{r + 1}")


def _fine_tune(run: _Run, model: Any, env: gym.Env) -> None:
    """TQC in chunks of ``eval.freq`` steps, each evaluated, up to the steps or the minutes."""
    cfg, steps = run.cfg, 0
    deadline = run.start + 60 * cfg["max_minutes"]
    while steps < cfg["total_timesteps"] and time.perf_counter() < deadline:
        chunk = min(cfg["eval"]["freq"], cfg["total_timesteps"] - steps)
        t0 = time.perf_counter()
        model.learn(chunk, reset_num_timesteps=False)
        steps += chunk
        run.summary["steps_per_s"] = chunk / (time.perf_counter() - t0)
        run.record(model, env, steps, "tqc")
