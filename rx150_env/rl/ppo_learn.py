"""The learning loop of a PPO run: envs, model, callbacks, ``model.learn``, the saved result.

``learn`` trains a prepared run folder (``rx150_env.rl.training.train`` makes it) from scratch,
from another run's weights (fine-tuning) or from the run's own latest save (resuming), and
finishes it with ``model.zip``, ``vecnormalize.npz`` and ``eval.json``; on Ctrl-C it saves the
same and raises ``TrainingInterrupted``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.errors import RX150Error
from rx150_env.rl.ppo_callbacks import run_callbacks, save_model_and_stats
from rx150_env.rl.ppo_config import EVAL_SEED_BASE, eval_kwargs
from rx150_env.rl.ppo_envs import close_vec_env, make_vec_env
from rx150_env.rl.ppo_model import new_model, resumed_model
from rx150_env.rl.runs import EVAL_FILE, MODEL_FILE, STATS_FILE, new_run_id
from rx150_env.yaml_io import write_json

__all__ = ["learn", "TrainingInterrupted"]


class TrainingInterrupted(RX150Error):
    """Training stopped on Ctrl-C; the latest model and statistics were saved.

    Attributes:
        run: The run folder.
        timesteps: Environment steps done.
    """

    def __init__(self, run: Path, timesteps: int) -> None:
        self.run, self.timesteps = run, timesteps
        super().__init__(
            f"interrupted after {timesteps} steps; saved {run / MODEL_FILE} and "
            f"{run / STATS_FILE}; continue with: rx150 train --resume {run}"
        )


def learn(
    run: Path,
    cfg: dict[str, Any],
    run_id: str | None,
    resume_from: tuple[Path, Path, bool] | None,
    progress_bar: bool,
    verbose: int,
    init_from: Path | None = None,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    """Train the run folder ``run`` (its ``config.yaml`` written) on the validated ``cfg``.

    Args:
        run: The run folder.
        cfg: The validated config (its inputs embedded).
        run_id: The run's id (None: a new one).
        resume_from: ``(model.zip, statistics, trust_pickle)`` of the save to continue, or
            None for a new run.
        progress_bar, verbose: SB3's.
        init_from: A run folder whose weights and statistics a new run starts from.
        on_evaluation, physics_threads: As in ``rx150_env.rl.training.train``.

    Raises:
        TrainingInterrupted: on Ctrl-C, after saving the latest model and statistics.
    """
    import torch
    from stable_baselines3.common.callbacks import CallbackList

    torch.set_num_threads(cfg["torch_threads"])
    seed = cfg["seed"]
    run_id = run_id or new_run_id()
    base, eval_env = _run_envs(cfg, run, resume_from is not None, physics_threads)
    try:
        if resume_from is None:
            model, venv = new_model(cfg, base, run, verbose, init_from)
        else:
            model, venv = resumed_model(cfg, base, run, *resume_from)
        model.run_id = run_id
        # PPO(seed=...) reseeds the env with seed + i; restore the documented seed * 1000 + i so
        # that runs with neighbouring seeds never share reset seeds (applied at the next reset).
        venv.seed(seed * 1000)
        callbacks = run_callbacks(
            cfg,
            run,
            run_id,
            eval_env,
            resumed=resume_from is not None,
            on_evaluation=on_evaluation,
        )
        done_before = model.num_timesteps
        start = time.perf_counter()
        elapsed = lambda: time.perf_counter() - start  # noqa: E731
        try:
            model.learn(
                cfg["total_timesteps"] - done_before,
                callback=CallbackList(callbacks),
                progress_bar=progress_bar,
                tb_log_name="ppo",
                reset_num_timesteps=resume_from is None,
            )
        except (KeyboardInterrupt, EOFError, BrokenPipeError, ConnectionResetError):
            # Ctrl-C reaches the subprocess workers too; the main process may see them exit
            # (EOFError) before its own KeyboardInterrupt. Either way: save, then say where.
            _finish(run, cfg, model, run_id, elapsed(), done_before, "interrupted")
            raise TrainingInterrupted(run, int(model.num_timesteps)) from None
        _finish(run, cfg, model, run_id, elapsed(), done_before, "complete")
    except BaseException:
        for env in (base, eval_env):
            close_vec_env(env, force=True)
        raise
    for env in (base, eval_env):
        close_vec_env(env, force=False)
    return run


def _run_envs(
    cfg: dict[str, Any], run: Path, resumed: bool, physics_threads: int | None
) -> tuple[Any, Any]:
    """The training envs (seeds ``seed * 1000 + i``, monitors in ``run/monitor``, continued
    when ``resumed``) and the frozen, normalised evaluation envs (from ``EVAL_SEED_BASE``)."""
    from stable_baselines3.common.vec_env import VecNormalize

    norm = cfg["normalize"]
    (run / "monitor").mkdir(exist_ok=True)
    base = make_vec_env(
        cfg,
        cfg["n_envs"],
        cfg["seed"] * 1000,
        run / "monitor",
        append=resumed,
        nthread=physics_threads,
    )
    eval_cfg = {**cfg, "env_kwargs": eval_kwargs(cfg)}
    eval_env = VecNormalize(
        make_vec_env(
            eval_cfg, cfg["eval"]["n_envs"], EVAL_SEED_BASE, None, nthread=physics_threads
        ),
        training=False,
        norm_obs=norm["obs"],
        norm_reward=False,
        clip_obs=norm["clip_obs"],
    )
    return base, eval_env


def _finish(
    run: Path,
    cfg: dict[str, Any],
    model: Any,
    run_id: str,
    wall: float,
    done_before: int,
    status: str,
) -> None:
    """Save model.zip, the statistics and eval.json (with ``status``)."""
    save_model_and_stats(model, run / MODEL_FILE, run / STATS_FILE, run_id)
    steps = int(model.num_timesteps) - done_before
    summary: dict[str, Any] = {
        "run_id": run_id,
        "status": status,
        "env_id": cfg["env_id"],
        "seed": cfg["seed"],
        "total_timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "fps": round(steps / wall, 1) if wall > 0 else 0.0,
        "eval_seed_base": EVAL_SEED_BASE,
    }
    npz = run / "evaluations.npz"
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as data:
            summary["curve"] = {
                "timesteps": data["timesteps"].tolist(),
                "mean_reward": data["results"].mean(axis=1).tolist(),
                "success_rate": data["successes"].mean(axis=1).tolist()
                if "successes" in data and data["successes"].size
                else [],
            }
    write_json(run / EVAL_FILE, summary)
    best = run / "best"
    if best.is_dir() and not any(best.iterdir()):  # no evaluation ran: no best model either
        best.rmdir()
