"""SAC + HER on RX150PickPlace-v0 from a validated config, with demonstrations in the buffer.

``train_sac_her`` trains Stable-Baselines3 SAC with a ``HerReplayBuffer`` ('future' goals) and
evaluates it every ``eval.freq`` steps on fixed validation seeds (from ``EVAL_SEED``,
``rx150_env.rl.seeds``), deterministic actions, success at the env's 2 cm threshold. With
``demos.episodes`` > 0 the replay buffer starts with that many episodes of the scripted expert
(``PickPlaceExpert``, reset seeds from ``DEMO_SEED``, disjoint from the evaluation's), stored as
ordinary transitions that HER relabels like the agent's own (the "demonstrations in the replay
buffer" of Vecerik et al. 2017 and Nair et al. 2018). It stops at ``total_timesteps`` or after
``max_minutes`` of wall clock, whichever comes first, and writes ``model.zip``, ``config.yaml``,
``demos.json`` and ``progress.json`` (one row per evaluation: steps, wall-clock seconds, success
rate, mean final distance).

The config (``configs/sac_her_pickplace.yaml``) is in the package's one grammar
(``rx150_env.errors``): every field but ``demos`` is required (``SAC_HER_DEFAULTS``), each is
checked by its rule in ``SAC_HER_RULES``, and no key is unknown.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.envs.tasks.pick_place import PICK_PLACE_MAX_EPISODE_STEPS as EPISODE_STEPS
from rx150_env.errors import (
    REQUIRED,
    Choice,
    ConfigError,
    Keywords,
    Number,
    Sizes,
    check_fields,
    fill_defaults,
)
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import load_yaml, write_yaml

__all__ = [
    "EVAL_SEED",
    "DEMO_SEED",
    "SAC_HER_DEFAULTS",
    "SAC_HER_RULES",
    "validate_sac_her_config",
    "load_sac_her_config",
    "evaluate_sac",
    "add_demonstrations",
    "train_sac_her",
]

#: First reset seed of the held-out evaluation and of the expert's demonstrations.
EVAL_SEED = VALIDATION_SEED_BASE  # every choice on validation seeds (was 3,000,000)
DEMO_SEED = 4_000_000

#: Every key of a SAC + HER config; all are required but ``demos`` (none by default).
SAC_HER_DEFAULTS: dict[str, Any] = {
    "env_id": REQUIRED,
    "env_kwargs": REQUIRED,
    "seed": REQUIRED,
    "total_timesteps": REQUIRED,
    "max_minutes": REQUIRED,
    "sac": {
        k: REQUIRED
        for k in (
            "learning_rate",
            "buffer_size",
            "batch_size",
            "gamma",
            "tau",
            "learning_starts",
            "train_freq",
            "gradient_steps",
        )
    },
    "her": {"n_sampled_goal": REQUIRED, "goal_selection_strategy": REQUIRED},
    "net_arch": REQUIRED,
    "eval": {"freq": REQUIRED, "n_episodes": REQUIRED},
    "demos": {"episodes": 0},
}
#: The rule of each field (dotted key), checked in this order.
SAC_HER_RULES: dict[str, Any] = {
    "env_id": Choice(("RX150PickPlace-v0",)),
    "env_kwargs": Keywords(),
    "seed": Number(0, 2**31 - 1, integer=True),
    "total_timesteps": Number(1, 10**9, integer=True),
    "max_minutes": Number(0.1, 10_000),
    "sac.learning_rate": Number(1e-6, 1.0),
    "sac.buffer_size": Number(1000, 10**8, integer=True),
    "sac.batch_size": Number(1, 65536, integer=True),
    "sac.gamma": Number(0.0, 1.0),
    "sac.tau": Number(0.0, 1.0),
    "sac.learning_starts": Number(0, 10**7, integer=True),
    "sac.train_freq": Number(1, 10**4, integer=True),
    "sac.gradient_steps": Number(1, 10**4, integer=True),
    "her.n_sampled_goal": Number(1, 64, integer=True),
    "her.goal_selection_strategy": Choice(("future", "final", "episode")),
    "net_arch": Sizes(64, 4096),
    "eval.freq": Number(1, 10**8, integer=True),
    "eval.n_episodes": Number(1, 10**4, integer=True),
    "demos.episodes": Number(0, 10**4, integer=True),
}


def validate_sac_her_config(config: Any) -> dict[str, Any]:
    """Fill the defaults and check every field; returns the resolved config.

    Raises:
        ConfigError: naming the first bad, missing or unknown field.
    """
    cfg = fill_defaults(config, SAC_HER_DEFAULTS, "a SAC + HER config", free=("env_kwargs",))
    check_fields(cfg, SAC_HER_RULES)
    # Demos that overflow the buffer would be overwritten before the first update.
    room = cfg["sac"]["buffer_size"] // EPISODE_STEPS
    if cfg["demos"]["episodes"] > room:
        raise ConfigError(
            f"demos.episodes must be at most sac.buffer_size // {EPISODE_STEPS} = {room} (the "
            f"demos must fit the replay buffer); got {cfg['demos']['episodes']}"
        )
    return cfg


def load_sac_her_config(path: str | Path) -> dict[str, Any]:
    """Read (``rx150_env.yaml_io``) and validate a SAC + HER config file."""
    cfg = load_yaml(path, "SAC+HER config")
    if not isinstance(cfg, dict):
        raise ConfigError(f"config {path}: must be a mapping")
    return validate_sac_her_config(cfg)


def evaluate_sac(model: Any, cfg: dict[str, Any]) -> tuple[float, float]:
    """Success rate and mean final distance (m) of ``model`` on the held-out seeds."""
    env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    ok, dist = [], []
    for i in range(cfg["eval"]["n_episodes"]):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        ok.append(bool(info["is_success"]))
        dist.append(float(info["distance"]))
    env.close()
    return float(np.mean(ok)), float(np.mean(dist))


def add_demonstrations(model: Any, cfg: dict[str, Any]) -> dict[str, float]:
    """Put ``cfg["demos"]["episodes"]`` scripted-expert episodes into ``model.replay_buffer``.

    Each transition goes in as SB3's off-policy collection stores one (batch of one env; the
    last step of an episode is ``done`` and, being the time limit, ``TimeLimit.truncated``), so
    HER samples its goals within the expert's episodes. Returns the expert's success rate.
    """
    from rx150_env.policies.pick_place import PickPlaceExpert

    env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    expert = PickPlaceExpert(env)
    buffer = model.replay_buffer
    ok = []
    for i in range(cfg["demos"]["episodes"]):
        obs, _ = env.reset(seed=DEMO_SEED + i)
        expert.reset()
        done = False
        while not done:
            action, _ = expert.predict(obs)
            next_obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            info = {**info, "TimeLimit.truncated": truncated and not terminated}
            buffer.add(
                {k: v[None] for k, v in obs.items()},
                {k: v[None] for k, v in next_obs.items()},
                action[None],
                np.array([reward]),
                np.array([done]),
                [info],
            )
            obs = next_obs
        ok.append(bool(info["is_success"]))
    env.close()
    return {"episodes": len(ok), "success_rate": float(np.mean(ok)) if ok else float("nan")}


def _print(line: str) -> None:
    print(line, flush=True)


def train_sac_her(
    cfg: dict[str, Any], out: str | Path, echo: Callable[[str], None] | None = _print
) -> list[dict[str, Any]]:
    """Train as the module docstring says into ``out``; returns the ``progress.json`` rows.
    ``echo`` hears one JSON line per evaluation (None: silence).

    Raises:
        ConfigError: a bad config (validated here).
    """
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.logger import Logger

    cfg = validate_sac_her_config(cfg)
    echo = echo or (lambda line: None)
    torch.set_num_threads(1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_yaml(out / "config.yaml", cfg)
    env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    env.reset(seed=cfg["seed"])
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(cfg["her"]),
        policy_kwargs={"net_arch": list(cfg["net_arch"])},
        seed=cfg["seed"],
        device="cpu",
        verbose=0,
        **cfg["sac"],
    )
    # No default SB3 logger: it would leave an empty SB3-<date> folder in the temp folder.
    model.set_logger(Logger(folder=None, output_formats=[]))
    if cfg["demos"]["episodes"]:
        t0 = time.perf_counter()
        demos = add_demonstrations(model, cfg)
        demos["wall_s"] = round(time.perf_counter() - t0, 1)
        (out / "demos.json").write_text(json.dumps(demos, indent=2))
        echo(json.dumps({"demos": demos}))
    # Training wall-clock (max_minutes, progress.json) starts after the demos are in.
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []

    def evaluate_into_rows(**extra: Any) -> None:
        rate, dist = evaluate_sac(model, cfg)
        rows.append(
            {
                "steps": int(model.num_timesteps),
                "wall_s": round(time.perf_counter() - start, 1),
                "success_rate": rate,
                "mean_final_distance_m": dist,
                **extra,
            }
        )
        (out / "progress.json").write_text(json.dumps(rows, indent=2))
        echo(json.dumps(rows[-1]))

    model.learn(
        total_timesteps=cfg["total_timesteps"],
        callback=_progress_callback(cfg, start, evaluate_into_rows),
    )
    model.save(out / "model.zip")
    evaluate_into_rows(final=True)
    return rows


def _progress_callback(cfg: dict[str, Any], start: float, evaluate: Callable[[], None]) -> Any:
    """An SB3 callback: ``evaluate()`` every ``eval.freq`` steps, stop after ``max_minutes``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            wall = time.perf_counter() - start
            if self.num_timesteps % cfg["eval"]["freq"] == 0:
                evaluate()
            return wall < 60.0 * cfg["max_minutes"]

    return Progress()
