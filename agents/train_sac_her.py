"""SAC + HER on RX150PickPlace-v0 from a validated YAML config.

``python agents/train_sac_her.py --config configs/sac_her_pickplace.yaml --out runs/sac_her``
trains Stable-Baselines3 SAC with a ``HerReplayBuffer`` ('future' goals) and evaluates it every
``eval.freq`` steps on fixed validation seeds (1,000,000 on), deterministic actions, success at
the env's 2 cm threshold. With ``demos.episodes`` > 0 the replay buffer starts with that many
episodes of the scripted expert (``PickPlaceExpert``, reset seeds from 4,000,000, disjoint from
the evaluation's), stored as ordinary transitions that HER relabels like the agent's own (the
"demonstrations in the replay buffer" of Vecerik et al. 2017 and Nair et al. 2018): a sparse
reward the agent would otherwise almost never see. It stops at ``total_timesteps`` or after
``max_minutes`` of wall clock, whichever comes first, and writes ``model.zip``, ``config.yaml``
and ``progress.json`` (one row per evaluation: steps, wall-clock seconds, success rate, mean
final distance).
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
from rx150_env.envs.tasks.pick_place import PICK_PLACE_MAX_EPISODE_STEPS as EPISODE_STEPS
from rx150_env.errors import ConfigError, check_choice, check_keys, check_number
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import load_yaml

EVAL_SEED = VALIDATION_SEED_BASE  # every choice on validation seeds (was 3,000,000)
DEMO_SEED = 4_000_000
_SCHEMA = {
    "env_id": None,
    "env_kwargs": None,
    "seed": (0, 2**31 - 1, True),
    "total_timesteps": (1, 10**9, True),
    "max_minutes": (0.1, 10_000, False),
    "sac": {
        "learning_rate": (1e-6, 1.0, False),
        "buffer_size": (1000, 10**8, True),
        "batch_size": (1, 65536, True),
        "gamma": (0.0, 1.0, False),
        "tau": (0.0, 1.0, False),
        "learning_starts": (0, 10**7, True),
        "train_freq": (1, 10**4, True),
        "gradient_steps": (1, 10**4, True),
    },
    "her": {"n_sampled_goal": (1, 64, True), "goal_selection_strategy": None},
    "net_arch": None,
    "eval": {"freq": (1, 10**8, True), "n_episodes": (1, 10**4, True)},
    "demos": {"episodes": (0, 10**4, True)},
}
#: Sections a config may leave out, and what they mean then.
_OPTIONAL = {"demos": {"episodes": 0}}


def load_config(path: str | Path) -> dict[str, Any]:
    """Read (``rx150_env.yaml_io``) and validate a config: every field checked, none unknown."""
    cfg = load_yaml(path, "SAC+HER config")
    if not isinstance(cfg, dict):
        raise ConfigError(f"config {path}: must be a mapping")
    check_keys(cfg, _SCHEMA, "config")
    for key, default in _OPTIONAL.items():
        cfg.setdefault(key, dict(default))
    for key, rule in _SCHEMA.items():
        if key not in cfg:
            raise ConfigError(f"config: missing field {key!r}")
        if isinstance(rule, dict):
            check_keys(cfg[key], rule, f"config.{key}")
            for sub, r in rule.items():
                if sub not in cfg[key]:
                    raise ConfigError(f"config: missing field {key}.{sub}")
                if r is not None:
                    lo, hi, integer = r
                    cfg[key][sub] = check_number(
                        cfg[key][sub], f"{key}.{sub}", lo, hi, integer=integer
                    )
        elif rule is not None:
            lo, hi, integer = rule
            cfg[key] = check_number(cfg[key], key, lo, hi, integer=integer)
    check_choice(cfg["env_id"], "env_id", ("RX150PickPlace-v0",))
    check_choice(
        cfg["her"]["goal_selection_strategy"],
        "her.goal_selection_strategy",
        ("future", "final", "episode"),
    )
    if not isinstance(cfg["env_kwargs"], dict):
        raise ConfigError("env_kwargs must be a mapping")
    # Demos that overflow the buffer would be overwritten before the first update.
    room = cfg["sac"]["buffer_size"] // EPISODE_STEPS
    if cfg["demos"]["episodes"] > room:
        raise ConfigError(
            f"demos.episodes must be at most sac.buffer_size // {EPISODE_STEPS} = {room} (the "
            f"demos must fit the replay buffer); got {cfg['demos']['episodes']}"
        )
    arch = cfg["net_arch"]
    if not (
        isinstance(arch, list) and arch and all(isinstance(n, int) and 1 <= n <= 4096 for n in arch)
    ):
        raise ConfigError(f"net_arch must be a list of layer sizes in [1, 4096]; got {arch!r}")
    return cfg


def evaluate(model: Any, cfg: dict[str, Any]) -> tuple[float, float]:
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--max-minutes", type=float, help="override max_minutes")
    parser.add_argument("--eval-freq", type=int, help="override eval.freq")
    parser.add_argument("--eval-episodes", type=int, help="override eval.n_episodes")
    args = parser.parse_args()
    cfg = load_config(args.config)
    if args.max_minutes is not None:
        cfg["max_minutes"] = check_number(args.max_minutes, "--max-minutes", 0.1, 10_000)
    if args.eval_freq is not None:
        cfg["eval"]["freq"] = check_number(args.eval_freq, "--eval-freq", 1, 10**8, integer=True)
    if args.eval_episodes is not None:
        n = check_number(args.eval_episodes, "--eval-episodes", 1, 10**4, integer=True)
        cfg["eval"]["n_episodes"] = n
    import torch
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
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
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    rows: list[dict[str, Any]] = []
    if cfg["demos"]["episodes"]:
        t0 = time.perf_counter()
        demos = add_demonstrations(model, cfg)
        demos["wall_s"] = round(time.perf_counter() - t0, 1)
        (out / "demos.json").write_text(json.dumps(demos, indent=2))
        print(json.dumps({"demos": demos}), flush=True)
    # Training wall-clock (max_minutes, progress.json) starts after the demos are in.
    start = time.perf_counter()

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            wall = time.perf_counter() - start
            if self.num_timesteps % cfg["eval"]["freq"] == 0:
                rate, dist = evaluate(self.model, cfg)
                rows.append(
                    {
                        "steps": self.num_timesteps,
                        "wall_s": round(wall, 1),
                        "success_rate": rate,
                        "mean_final_distance_m": dist,
                    }
                )
                (out / "progress.json").write_text(json.dumps(rows, indent=2))
                print(json.dumps(rows[-1]), flush=True)
            return wall < 60.0 * cfg["max_minutes"]

    model.learn(total_timesteps=cfg["total_timesteps"], callback=Progress())
    model.save(out / "model.zip")
    rate, dist = evaluate(model, cfg)
    rows.append(
        {
            "steps": int(model.num_timesteps),
            "wall_s": round(time.perf_counter() - start, 1),
            "success_rate": rate,
            "mean_final_distance_m": dist,
            "final": True,
        }
    )
    (out / "progress.json").write_text(json.dumps(rows, indent=2))
    print(json.dumps(rows[-1]))


if __name__ == "__main__":
    main()
