"""Training the residual of ``rx150_env.rl.residual``: SB3 PPO on the batched PickPlace env
seen through ``ResidualVecEnv``, its action layer zeroed so the untrained policy is the frozen
base, the replay of hard starts (``HardStarts``: the base's misses on training seeds replayed
at a fraction of the autoresets), and the run's validation evaluations, the best of which is
the run's ``residual.npz``.

``rl.training.train`` calls ``train_residual`` for an ``algorithm: residual_ppo`` config
(``configs/residual_ppo_pickplace.yaml``); the config's fields are ``rl.residual``'s
(``RESIDUAL_DEFAULTS``), and so is everything a trained run is read and scored with.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError
from rx150_env.rl.offpolicy import ACTOR_FILE, ActorPolicy
from rx150_env.rl.residual import (
    BASE_FILE,
    RESIDUAL_FILE,
    ResidualPolicy,
    ResidualVecEnv,
    evaluate_seeds,
    save_residual,
    validate_residual_config,
)
from rx150_env.yaml_io import write_atomic, write_yaml

__all__ = [
    "HardStarts",
    "action_std",
    "hard_start_pool",
    "residual_ppo_model",
    "train_residual",
    "zero_last_layer",
]


def zero_last_layer(model: Any) -> None:
    """Zero a PPO policy's action layer: its mean action is 0, so the residual policy starts
    as its base."""
    import torch

    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.zero_()


def _start_run(cfg: dict[str, Any], out: Path) -> tuple[ActorPolicy, str]:
    """The run folder of a validated ``cfg``: the base copied in, ``config.yaml`` with its run
    id; returns the base policy and the run id."""
    base_dir = Path(cfg["base"])
    if not (base_dir / ACTOR_FILE).is_file():
        raise ConfigError(
            f"config field 'base' must be an off-policy run folder holding {ACTOR_FILE} (the "
            f"clone: agents/pretrained/bc_dagger_pickplace); got {cfg['base']!r}"
        )
    (out / "last").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(base_dir / ACTOR_FILE, out / BASE_FILE)
    run_id = f"{cfg['name']}-seed{cfg['seed']}-{int(time.time())}"
    write_yaml(out / "config.yaml", {**cfg, "run_id": run_id})
    return ActorPolicy(out / BASE_FILE), run_id


class HardStarts:
    """The replay of hard starts: a callable for ``BatchVecEnv.start_seeds`` that gives each
    ended world a seed from ``pool`` with probability ``fraction`` (else None: the world's own
    next draw), from a generator of its own seed, so a run replays the same starts."""

    def __init__(self, pool: list[int], fraction: float, seed: int) -> None:
        if fraction > 0.0 and not pool:
            raise ConfigError("replay: the base missed none of the pool's seeds; set fraction 0")
        self.pool = np.asarray(pool, dtype=np.int64)
        self.fraction = float(fraction)
        self.rng = np.random.default_rng(seed)
        self.replayed = 0

    def __call__(self, ids: NDArray) -> list[int | None]:
        picks = self.rng.random(len(ids)) < self.fraction
        if not self.pool.size:
            return [None] * len(ids)
        seeds = self.rng.choice(self.pool, size=len(ids))
        self.replayed += int(picks.sum())
        return [int(s) if p else None for p, s in zip(picks, seeds, strict=True)]


def hard_start_pool(base: ActorPolicy, cfg: dict[str, Any]) -> dict[str, Any]:
    """The base scored on the replay's training seeds (``evaluate_seeds``): its misses are
    the pool of hard starts."""
    rp = cfg["replay"]
    return evaluate_seeds(base, cfg["env_kwargs"], rp["first_seed"], rp["episodes"])


def residual_ppo_model(
    cfg: dict[str, Any], base: ActorPolicy, pool: list[int] | None = None
) -> Any:
    """SB3 PPO on the batched env wrapped in the residual, its action layer zeroed (so it
    starts as the base) and the gripper's exploration set apart from the moves'; with a
    ``pool``, the env's autoresets replay its starts (``HardStarts``)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from rx150_env.rl.sb3_vec import make_batch_vec_env

    raw = make_batch_vec_env(
        cfg["env_id"], dict(cfg["env_kwargs"]), cfg["n_envs"], seed=cfg["seed"] * 1000, nthread=1
    )
    if pool is not None:
        raw.start_seeds = HardStarts(pool, cfg["replay"]["fraction"], cfg["seed"])
    # Returns of the shaped reward run to ~100: normalised for the critic's regression (the
    # gradient clip is global, so an unscaled value loss would throttle the policy's step).
    venv = VecNormalize(
        ResidualVecEnv(
            raw,
            base,
            np.asarray(cfg["residual_scale"]),
            reward=cfg["reward"],
            close_only=cfg["gripper_residual"] == "close_only",
        ),
        norm_obs=False,
        norm_reward=True,
        gamma=cfg["ppo"]["gamma"],
    )
    p = cfg["policy"]
    model = PPO(
        "MlpPolicy",
        venv,
        seed=cfg["seed"],
        device="cpu",
        verbose=0,
        policy_kwargs={
            "net_arch": {"pi": p["pi"], "vf": p["vf"]},
            "activation_fn": torch.nn.Tanh,
            "log_std_init": p["log_std_init"],
        },
        **cfg["ppo"],
    )
    zero_last_layer(model)
    if p["gripper_log_std"] is not None:
        with torch.no_grad():  # the gripper's column: (actions,) or, with gSDE, (features, actions)
            model.policy.log_std[..., -1] = p["gripper_log_std"]
    return model


def action_std(model: Any) -> list[float]:
    """The policy's exploration per action: ``exp(log_std)``; with gSDE (a matrix, features x
    actions) its mean over the features, the scale of each action's noise weights."""
    std = model.policy.log_std.detach().exp().numpy()
    return (std.mean(axis=0) if std.ndim == 2 else std).round(4).tolist()


class _Evaluations:
    """The run's evaluations: each saves the residual, scores it on the validation seeds,
    keeps the best (ties: the earliest) as ``residual.npz`` and rewrites ``progress.json``."""

    def __init__(
        self, cfg: dict[str, Any], out: Path, base: ActorPolicy, run_id: str, progress: bool
    ) -> None:
        self.cfg, self.out, self.base, self.progress = cfg, out, base, progress
        self.record: dict[str, Any] = {"run_id": run_id, "config": cfg["name"], "evaluations": []}
        # The training episodes (stochastic actions) since the last evaluation: ended, succeeded.
        self.ended = [0, 0]
        self.t0 = time.perf_counter()

    def __call__(self, model: Any, steps: int) -> None:
        cfg, out, ev = self.cfg, self.out, self.cfg["eval"]
        close_only = cfg["gripper_residual"] == "close_only"
        last = out / "last" / RESIDUAL_FILE
        scale = np.asarray(cfg["residual_scale"])
        save_residual(
            model, last, scale, self.record["run_id"], {"steps": steps, "close_only": close_only}
        )
        t = time.perf_counter()
        score = evaluate_seeds(
            ResidualPolicy(self.base, last), cfg["env_kwargs"], ev["first_seed"], ev["episodes"]
        )
        row = {
            "steps": steps,
            "wall_s": round(time.perf_counter() - self.t0, 1),
            "eval_s": round(time.perf_counter() - t, 1),
            "success_rate": score["success_rate"],
            "mean_final_distance_m": score["mean_final_distance_m"],
            "train_success_rate": self.ended[1] / self.ended[0] if self.ended[0] else None,
            "action_std": action_std(model),
        }
        self.ended[:] = [0, 0]
        evaluations = self.record["evaluations"]
        best = max((r["success_rate"] for r in evaluations), default=-1.0)
        evaluations.append(row)
        if row["success_rate"] > best:
            shutil.copyfile(last, out / RESIDUAL_FILE)
            self.record["best"] = row
        write_atomic(out / "progress.json", json.dumps(self.record, indent=2))
        if self.progress:
            print(json.dumps(row), flush=True)

    def callback(self) -> Any:
        """An SB3 callback: an evaluation every ``eval.freq`` steps, the training episodes
        counted, a stop after ``max_minutes``."""
        from stable_baselines3.common.callbacks import BaseCallback

        runs = self

        class _Every(BaseCallback):
            def __init__(self) -> None:
                super().__init__()
                self.next = runs.cfg["eval"]["freq"]

            def _on_rollout_start(self) -> None:
                # After the previous rollout's update: the policy evaluated is the one trained
                # on every step counted.
                if self.num_timesteps >= self.next:
                    self.next += runs.cfg["eval"]["freq"]
                    runs(self.model, self.num_timesteps)

            def _on_step(self) -> bool:
                for info in self.locals["infos"]:
                    if "episode" in info:
                        runs.ended[0] += 1
                        runs.ended[1] += bool(info.get("is_success", False))
                return time.perf_counter() - runs.t0 < 60.0 * runs.cfg["max_minutes"]

        return _Every()


def train_residual(cfg: dict[str, Any], out_dir: str | Path, progress: bool = True) -> dict:
    """Train the residual of ``cfg`` (validated) into ``out_dir``; returns ``progress.json``.

    Every ``eval.freq`` steps (and at the start: the base alone) the deterministic policy is
    scored on ``eval.episodes`` validation seeds from ``eval.first_seed``; the best of those
    evaluations (ties: the earliest) is ``residual.npz``, the last ``last/residual.npz``.
    """
    import torch

    cfg = validate_residual_config(cfg)
    torch.set_num_threads(cfg["torch_threads"])
    out = Path(out_dir)
    base, run_id = _start_run(cfg, out)
    pool = None
    if cfg["replay"]["fraction"] > 0.0:
        scored = hard_start_pool(base, cfg)
        pool = scored["misses"]
        if progress:
            print(json.dumps({"replay_pool": len(pool), "of": scored["episodes"]}), flush=True)
    model = residual_ppo_model(cfg, base, pool)
    evaluate = _Evaluations(cfg, out, base, run_id, progress)
    if pool is not None:
        evaluate.record["replay"] = {"pool": pool, "base_success_rate": scored["success_rate"]}
    evaluate(model, 0)
    model.learn(cfg["total_timesteps"], callback=evaluate.callback())
    record = evaluate.record
    if record["evaluations"][-1]["steps"] != model.num_timesteps:
        evaluate(model, model.num_timesteps)
    record["wall_s"] = round(time.perf_counter() - evaluate.t0, 1)
    record["steps"] = int(model.num_timesteps)
    record["steps_per_s"] = round(model.num_timesteps / record["wall_s"], 1)
    starts = model.get_env().venv.venv.start_seeds  # VecNormalize -> residual -> BatchVecEnv
    if starts is not None:
        record["replay"]["replayed_episodes"] = starts.replayed
    write_atomic(out / "progress.json", json.dumps(record, indent=2))
    model.get_env().close()
    return record
