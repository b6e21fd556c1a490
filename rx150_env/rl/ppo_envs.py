"""The envs a PPO run trains and evaluates on, as SB3 vec envs.

``make_vec_env`` builds the vec env of a validated config (``rx150_env.rl.ppo_config``):
``DummyVecEnv`` or ``SubprocVecEnv`` over ``make_env_fn`` factories (the env, the Waypoints
score flattened by ``EpisodeScoreInfo``, SB3's ``Monitor`` with ``monitor_keywords``), or one
batched env of ``n`` worlds (``vec_env: batch``, ``rx150_env.rl.sb3_vec``). ``waypoint_tasks``
reaches the Waypoints tasks behind any of them (the curriculum), ``close_vec_env`` closes one,
also after Ctrl-C.
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Any

import gymnasium as gym

from rx150_env.registration import ENV_SPECS

__all__ = [
    "EpisodeScoreInfo",
    "is_waypoints",
    "monitor_keywords",
    "make_env_fn",
    "make_vec_env",
    "waypoint_tasks",
    "close_vec_env",
]


class EpisodeScoreInfo(gym.Wrapper):
    """Copies the Waypoints env's ``info["episode_score"]`` fields to top-level ``score_*`` keys
    on the final step, so SB3's ``Monitor(info_keywords=...)`` can log them."""

    FIELDS = ("rms_error_m", "max_error_m", "waypoints_reached", "lag_s")

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        score = info.get("episode_score")
        if score is not None:
            info.update({f"score_{k}": score[k] for k in self.FIELDS})
        elif terminated or truncated:
            info.update({f"score_{k}": float("nan") for k in self.FIELDS})
            info.setdefault("is_success", False)
        return obs, reward, terminated, truncated, info


def is_waypoints(env_id: str) -> bool:
    """True for the waypoint-tracking ids (plain and residual): the registry's task."""
    return ENV_SPECS[env_id].task == "waypoints"


def monitor_keywords(env_id: str) -> tuple[str, ...]:
    """The info keys ``Monitor`` records at the end of each episode for this env id."""
    if is_waypoints(env_id):
        return ("is_success", *(f"score_{k}" for k in EpisodeScoreInfo.FIELDS))
    return ("is_success", "distance")


def make_env_fn(
    env_id: str,
    env_kwargs: dict[str, Any],
    monitor_file: str | None = None,
    append: bool = False,
):
    """A picklable factory for SB3 vec envs: the env, score flattening, and ``Monitor``
    (``append``: continue an existing monitor file, as a resumed run does)."""

    def _make() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = gym.make(env_id, **env_kwargs)
        if is_waypoints(env_id):
            env = EpisodeScoreInfo(env)
        return Monitor(
            env,
            monitor_file,
            info_keywords=monitor_keywords(env_id),
            override_existing=not append,
        )

    return _make


def make_vec_env(
    cfg: dict[str, Any],
    n: int,
    seed: int,
    monitor_dir: Path | None,
    append: bool = False,
    nthread: int | None = None,
):
    """The SB3 vec env of a validated config: ``n`` envs (or one batched env of ``n`` worlds
    with ``vec_env: batch``) seeded from ``seed``, with monitors in ``monitor_dir``."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if cfg["vec_env"] == "batch":  # all worlds in one batched env (rx150_env.rl.sb3_vec)
        from rx150_env.rl.sb3_vec import make_batch_vec_env

        return make_batch_vec_env(
            cfg["env_id"],
            cfg["env_kwargs"],
            n,
            seed,
            info_keywords=monitor_keywords(cfg["env_id"]),
            flatten_score=is_waypoints(cfg["env_id"]),
            monitor_file=None if monitor_dir is None else str(monitor_dir / "batch"),
            append=append,
            nthread=nthread,
        )
    fns = [
        make_env_fn(
            cfg["env_id"],
            cfg["env_kwargs"],
            None if monitor_dir is None else str(monitor_dir / f"env{i}"),
            append,
        )
        for i in range(n)
    ]
    if cfg["vec_env"] == "subproc" and n > 1:
        venv = _subproc_ignoring_ctrl_c(fns)
    else:
        venv = DummyVecEnv(fns)
    venv.seed(seed)
    return venv


def _subproc_ignoring_ctrl_c(fns: list[Any]) -> Any:
    """A ``SubprocVecEnv`` whose workers ignore SIGINT (they inherit the ignored disposition):
    Ctrl-C then stops only the main process, which saves the run and closes the workers,
    instead of every worker dying with its own traceback."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if threading.current_thread() is not threading.main_thread():
        return SubprocVecEnv(fns, start_method="spawn")
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return SubprocVecEnv(fns, start_method="spawn")
    finally:
        signal.signal(signal.SIGINT, previous)


def waypoint_tasks(venv: Any) -> list[Any]:
    """The Waypoints task objects behind an SB3 vec env (batched: the one shared task)."""
    while hasattr(venv, "venv") and not hasattr(venv, "single_env"):
        venv = venv.venv  # VecNormalize and other wrappers
    if hasattr(venv, "single_env"):  # BatchVecEnv: its RX150VectorEnv
        return [venv.single_env.task]
    inner = getattr(venv, "venv", None)
    if inner is not None and hasattr(inner, "single_env"):
        return [inner.single_env.task]
    return [env.unwrapped.task for env in venv.envs]


def close_vec_env(env: Any, force: bool = False) -> None:
    """Close a vec env. ``force`` (after Ctrl-C): terminate subprocess workers instead, since
    an interrupted ``step_wait`` leaves some replies read and others not, and SB3's graceful
    close would then wait forever for replies that never come."""
    inner = getattr(env, "venv", env)  # VecNormalize wraps the vec env
    processes = getattr(inner, "processes", None)
    if force and processes:
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(timeout=10)
        inner.closed = True
        return
    try:
        env.close()
    except (EOFError, OSError):  # workers already gone
        pass
