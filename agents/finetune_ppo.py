"""Fine-tune a trained PPO run on a (new) config: ``python agents/finetune_ppo.py --config FILE
--init-from RUN [--out runs] [--timesteps N] [--name NAME]``.

The config is an ``rx150 train`` config (validated the same way); the policy weights, optimiser
state and observation/return normalisation statistics start from ``RUN`` instead of from
scratch, and the new config's learning-rate schedule, env keywords (``randomize`` say) and
budget apply. Writes the same files as ``rx150 train`` (``model.zip``, ``vecnormalize.pkl``,
``config.yaml``, ``eval.json``, ``evaluations.npz``, monitor CSVs, checkpoints) plus
``finetune.json`` (where it started). Both runs must have the same env observation layout and
network.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import yaml

from rx150_env.training import (
    EVAL_SEED_BASE,
    _seeded_eval_callback,
    _vec_env,
    load_config,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--init-from", required=True, help="a run folder (model.zip, vecnormalize.pkl)")
    ap.add_argument("--out", default="runs")
    ap.add_argument("--timesteps", type=int, default=None)
    ap.add_argument("--name", default=None, help="run folder name (default: the config's)")
    args = ap.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = load_config(args.config)
    if args.timesteps is not None:
        cfg["total_timesteps"] = args.timesteps
    if args.name is not None:
        cfg["name"] = args.name
    init = Path(args.init_from)
    for f in ("model.zip", "vecnormalize.pkl"):
        if not (init / f).is_file():
            raise SystemExit(f"{init} is not a training run: {f} is missing")
    run = Path(args.out) / cfg["name"]
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    (run / "finetune.json").write_text(json.dumps({"init_from": str(init)}, indent=2))
    torch.set_num_threads(cfg["torch_threads"])
    seed, n_envs, norm, p = cfg["seed"], cfg["n_envs"], cfg["normalize"], dict(cfg["ppo"])
    (run / "monitor").mkdir(exist_ok=True)
    # The normalisation statistics carry on from the initial run (and keep adapting).
    venv = VecNormalize.load(
        str(init / "vecnormalize.pkl"), _vec_env(cfg, n_envs, seed * 1000, run / "monitor")
    )
    venv.training, venv.norm_reward = True, norm["reward"]
    eval_env = VecNormalize(
        _vec_env(cfg, cfg["eval"]["n_envs"], EVAL_SEED_BASE, None),
        training=False,
        norm_obs=norm["obs"],
        norm_reward=False,
        clip_obs=norm["clip_obs"],
    )
    lr0 = p.pop("learning_rate")
    schedule = p.pop("lr_schedule")
    pk = dict(cfg["policy_kwargs"])
    pk["activation_fn"] = {
        "tanh": torch.nn.Tanh,
        "relu": torch.nn.ReLU,
        "elu": torch.nn.ELU,
        "leaky_relu": torch.nn.LeakyReLU,
    }[pk["activation_fn"]]
    model = PPO(
        "MlpPolicy",
        venv,
        learning_rate=(lambda f: lr0 * f) if schedule == "linear" else lr0,
        policy_kwargs=pk,
        seed=seed,
        tensorboard_log=str(run / "tb"),
        device="cpu",
        **p,
    )
    model.set_parameters(str(init / "model.zip"), exact_match=True, device="cpu")
    venv.seed(seed * 1000)
    per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731
    callbacks = [
        _seeded_eval_callback(
            EVAL_SEED_BASE,
            eval_env=eval_env,
            n_eval_episodes=cfg["eval"]["n_episodes"],
            eval_freq=per_env(cfg["eval"]["freq"]),
            log_path=str(run),
            best_model_save_path=str(run / "best"),
            deterministic=True,
            verbose=1,
        ),
        CheckpointCallback(
            per_env(cfg["checkpoint_freq"]),
            str(run / "checkpoints"),
            name_prefix="model",
            save_vecnormalize=True,
        ),
    ]
    start = time.perf_counter()
    model.learn(
        cfg["total_timesteps"],
        callback=CallbackList(callbacks),
        progress_bar=False,
        tb_log_name="ppo",
    )
    wall = time.perf_counter() - start
    model.save(run / "model.zip")
    venv.save(str(run / "vecnormalize.pkl"))
    summary = {
        "env_id": cfg["env_id"],
        "seed": seed,
        "init_from": str(init),
        "total_timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "fps": round(model.num_timesteps / wall, 1),
        "eval_seed_base": EVAL_SEED_BASE,
    }
    if (run / "evaluations.npz").is_file():
        data = np.load(run / "evaluations.npz")
        summary["curve"] = {
            "timesteps": data["timesteps"].tolist(),
            "mean_reward": data["results"].mean(axis=1).tolist(),
            "success_rate": data["successes"].mean(axis=1).tolist() if "successes" in data else [],
        }
    (run / "eval.json").write_text(json.dumps(summary, indent=2))
    venv.close()
    eval_env.close()
    print(run)


if __name__ == "__main__":
    main()
