"""Fine-tune a trained PPO run on a (new) config: ``python agents/finetune_ppo.py --config FILE
--init-from RUN [--out runs] [--timesteps N] [--name NAME]``.

The config is an ``rx150 train`` config (validated the same way); the policy weights, optimiser
state and observation/return normalisation statistics start from ``RUN`` instead of from
scratch, and the new config's learning-rate schedule, env keywords (``randomize`` say) and
budget apply. Loading is safe like ``rx150 evaluate``'s: the statistics from ``RUN``'s
``vecnormalize.npz``, the weights through SB3's ``set_parameters`` (tensors only). Writes the
same files as ``rx150 train`` (``model.zip``, ``vecnormalize.npz``, ``config.yaml``,
``eval.json``, ``evaluations.npz``, monitor CSVs, checkpoints, one run id on all of them) plus
``finetune.json`` (where it started). Both runs must have the same observation layout and
network.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import yaml

from rx150_env.rl.runs import CONFIG_FILE, MODEL_FILE, STATS_FILE, load_normalization, new_run_id
from rx150_env.rl.training import (
    EVAL_SEED_BASE,
    _checkpoint_callback,
    _finish,
    _learning_rate,
    _policy_kwargs,
    _seeded_eval_callback,
    _vec_env,
    load_config,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--init-from", required=True, help="a run folder (model.zip, vecnormalize.npz)")
    ap.add_argument("--out", default="runs")
    ap.add_argument("--timesteps", type=int, default=None)
    ap.add_argument("--name", default=None, help="run folder name (default: the config's)")
    args = ap.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = load_config(args.config)
    if args.timesteps is not None:
        cfg["total_timesteps"] = args.timesteps
    if args.name is not None:
        cfg["name"] = args.name
    init = Path(args.init_from)
    for f in (MODEL_FILE, STATS_FILE):
        if not (init / f).is_file():
            raise SystemExit(f"{init} is not a training run: {f} is missing")
    run = Path(args.out) / cfg["name"]
    if run.exists():
        raise SystemExit(f"run folder {run} exists; choose another --name or remove it")
    run.mkdir(parents=True)
    run_id = new_run_id()
    (run / CONFIG_FILE).write_text(yaml.safe_dump({**cfg, "run_id": run_id}, sort_keys=False))
    (run / "finetune.json").write_text(json.dumps({"init_from": str(init)}, indent=2))
    torch.set_num_threads(cfg["torch_threads"])
    seed, n_envs, norm, p = cfg["seed"], cfg["n_envs"], cfg["normalize"], dict(cfg["ppo"])
    (run / "monitor").mkdir()
    # The normalisation statistics carry on from the initial run (and keep adapting).
    venv = load_normalization(
        init / STATS_FILE, _vec_env(cfg, n_envs, seed * 1000, run / "monitor")
    )
    venv.training, venv.norm_reward = True, norm["reward"]
    eval_env = VecNormalize(
        _vec_env(cfg, cfg["eval"]["n_envs"], EVAL_SEED_BASE, None),
        training=False,
        norm_obs=norm["obs"],
        norm_reward=False,
        clip_obs=norm["clip_obs"],
    )
    p.pop("learning_rate")
    p.pop("lr_schedule")
    model = PPO(
        "MlpPolicy",
        venv,
        learning_rate=_learning_rate(cfg["ppo"]),
        policy_kwargs=_policy_kwargs(cfg),
        seed=seed,
        tensorboard_log=str(run / "tb"),
        device="cpu",
        **p,
    )
    model.set_parameters(str(init / MODEL_FILE), exact_match=True, device="cpu")
    model.run_id = run_id
    venv.seed(seed * 1000)
    per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731  SB3 counts calls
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
        _checkpoint_callback(per_env(cfg["checkpoint_freq"]), run / "checkpoints", run_id),
    ]
    start = time.perf_counter()
    model.learn(cfg["total_timesteps"], callback=CallbackList(callbacks), progress_bar=False)
    _finish(run, cfg, model, run_id, time.perf_counter() - start, 0, "complete")
    summary = json.loads((run / "eval.json").read_text())
    (run / "eval.json").write_text(json.dumps({**summary, "init_from": str(init)}, indent=2))
    venv.close()
    eval_env.close()
    print(run)


if __name__ == "__main__":
    main()
