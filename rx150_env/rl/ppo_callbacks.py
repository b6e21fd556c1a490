"""The SB3 callbacks of a PPO run: evaluation, curriculum, checkpoints.

``run_callbacks`` builds them from a validated config: the ``EvalCallback`` on the held-out
seeds from ``EVAL_SEED_BASE``, reseeded before every evaluation so the curve compares like with
like (a resumed run continues its saved curve, and ``on_evaluation`` hears every figure), the
Waypoints termination curriculum (``curriculum_bound``), and checkpoints with their
normalisation statistics in the safe ``.npz`` format (``save_model_and_stats``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.rl.ppo_config import EVAL_SEED_BASE
from rx150_env.rl.ppo_envs import waypoint_tasks
from rx150_env.rl.runs import save_normalization

__all__ = ["run_callbacks", "curriculum_bound", "save_model_and_stats"]


def run_callbacks(
    cfg: dict[str, Any],
    run: Path,
    run_id: str,
    eval_env: Any,
    *,
    resumed: bool,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
) -> list[Any]:
    """The callbacks of a run of ``cfg`` in ``run``: evaluation on ``eval_env`` (``eval.freq``
    > 0; ``resumed``: continuing the curve saved so far), the curriculum (if any) and the
    checkpoints (``checkpoint_freq`` > 0). Frequencies are in total env steps."""
    per_env = lambda steps: max(steps // cfg["n_envs"], 1)  # noqa: E731  SB3 counts calls
    callbacks = []
    if cfg["eval"]["freq"] > 0:
        eval_cb = _seeded_eval_callback(
            EVAL_SEED_BASE,
            eval_env=eval_env,
            n_eval_episodes=cfg["eval"]["n_episodes"],
            eval_freq=per_env(cfg["eval"]["freq"]),
            log_path=str(run),
            best_model_save_path=str(run / "best"),
            deterministic=True,
            verbose=0,
            callback_after_eval=None if on_evaluation is None else _after_eval(on_evaluation),
        )
        if resumed:
            _continue_curve(eval_cb, run / "evaluations.npz")
        callbacks.append(eval_cb)
    if cfg["curriculum"] is not None:
        callbacks.append(_curriculum_callback(cfg["curriculum"], cfg["total_timesteps"]))
    if cfg["checkpoint_freq"] > 0:
        callbacks.append(
            _checkpoint_callback(per_env(cfg["checkpoint_freq"]), run / "checkpoints", run_id)
        )
    return callbacks


def curriculum_bound(cur: dict[str, Any], steps: int, total: int) -> float:
    """The termination bound after ``steps`` of ``total``: geometric from start to end."""
    progress = min(steps / max(cur["fraction"] * total, 1.0), 1.0)
    return float(cur["start"] * (cur["end"] / cur["start"]) ** progress)


def _curriculum_callback(cur: dict[str, Any], total: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class TerminationCurriculum(BaseCallback):
        """Lowers the Waypoints ``termination_error`` of the training envs every rollout."""

        def _apply(self) -> None:
            bound = curriculum_bound(cur, int(self.model.num_timesteps), total)
            for task in waypoint_tasks(self.training_env):
                task.set_termination_error(bound)
            self.logger.record("curriculum/termination_error", bound)

        def _on_training_start(self) -> None:
            self._apply()

        def _on_rollout_start(self) -> None:
            self._apply()

        def _on_step(self) -> bool:
            return True

    return TerminationCurriculum()


def _seeded_eval_callback(eval_seed: int, **kwargs: Any):
    from stable_baselines3.common.callbacks import EvalCallback

    class SeededEvalCallback(EvalCallback):
        """EvalCallback that reseeds its envs before every evaluation, so every evaluation
        runs the same held-out episodes and the curve compares like with like; it also keeps
        the Waypoints episodes' RMS tracking error (``rms_errors``, m, of the last
        evaluation), which SB3's callback does not read."""

        rms_errors: list[float]

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(eval_seed)
                self.rms_errors = []
            return super()._on_step()

        def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
            super()._log_success_callback(locals_, globals_)
            if locals_["done"]:
                rms = episode_rms(locals_["info"])
                if rms is not None:
                    self.rms_errors.append(rms)

    return SeededEvalCallback(**kwargs)


def episode_rms(info: dict[str, Any]) -> float | None:
    """The RMS tracking error (m) of the Waypoints episode an ``info`` ends, or None: from a
    single env's ``episode_score`` or the batched adapter's flattened ``score_rms_error_m``
    (NaN there when the episode ended without a score)."""
    score = info.get("episode_score")
    value = score.get("rms_error_m") if isinstance(score, dict) else info.get("score_rms_error_m")
    if value is None or not np.isfinite(value):
        return None
    return float(value)


def _after_eval(on_evaluation: Callable[[dict[str, Any]], None]):
    """An SB3 callback for ``EvalCallback(callback_after_eval=...)`` that hands the figures of
    the evaluation just done to ``on_evaluation``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AfterEval(BaseCallback):
        def _on_step(self) -> bool:
            ev = self.parent  # the EvalCallback
            successes = ev.evaluations_successes[-1] if ev.evaluations_successes else None
            rms = getattr(ev, "rms_errors", None)
            on_evaluation(
                {
                    "timesteps": int(self.num_timesteps),
                    "mean_reward": float(ev.last_mean_reward),
                    "success_rate": float(np.mean(successes)) if successes else None,
                    # Waypoints: the mean of the episodes' RMS tracking errors (m).
                    "rms_error_m": float(np.mean(rms)) if rms else None,
                }
            )
            return True

    return AfterEval()


def _checkpoint_callback(freq: int, folder: Path, run_id: str):
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        """SB3's CheckpointCallback, with the statistics in the safe ``.npz`` format."""

        def _on_step(self) -> bool:
            if self.n_calls % freq == 0:
                save_model_and_stats(
                    self.model,
                    folder / f"model_{self.num_timesteps}_steps.zip",
                    folder / f"model_vecnormalize_{self.num_timesteps}_steps.npz",
                    run_id,
                )
            return True

    return Checkpoint()


def _continue_curve(eval_cb: Any, npz: Path) -> None:
    """Start a resumed EvalCallback from the curve saved so far (it would overwrite it)."""
    if not npz.is_file():
        return
    with np.load(npz, allow_pickle=False) as data:
        eval_cb.evaluations_timesteps = data["timesteps"].tolist()
        eval_cb.evaluations_results = data["results"].tolist()
        eval_cb.evaluations_length = data["ep_lengths"].tolist()
        if "successes" in data:
            eval_cb.evaluations_successes = data["successes"].tolist()


def save_model_and_stats(model: Any, model_path: Path, stats_path: Path, run_id: str) -> None:
    """Save ``model`` and its ``VecNormalize`` statistics, both stamped with ``run_id``."""
    model.run_id = run_id  # stored in model.zip's data, so the files of a run can be matched
    model_path.parent.mkdir(parents=True, exist_ok=True)
    model.save(model_path)
    save_normalization(model.get_vec_normalize_env(), stats_path, run_id)
