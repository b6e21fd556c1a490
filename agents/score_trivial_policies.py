"""Reference points for the reward scales: zero, random and hold-still policies.

``python agents/score_trivial_policies.py`` scores each on 10 random missions and the seed
mission (RX150Waypoints-v0) and on 100 targets (RX150Reach-v0), seeds from 3,000,000, and writes
``results/trivial_policies.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np

import rx150_env  # noqa: F401
from rx150_env.rl.evaluation import run_episode, summarize


class Zero:
    """Action 0: every joint at the middle of its range."""

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        return np.zeros(6, np.float32), None


class Random:
    """Uniform random actions from a seeded action space."""

    def __init__(self, env: gym.Env) -> None:
        self.space = env.action_space
        self.space.seed(0)

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        return self.space.sample(), None


class Hold:
    """Keep commanding the start pose."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env.unwrapped

    def predict(self, obs, deterministic=True):  # noqa: ANN001, ANN201
        action = self.env.robot.ctrl_to_action(self.env.data.ctrl)
        return np.clip(action, -1, 1).astype(np.float32), None


def main() -> None:
    suites = [
        ("RX150Waypoints-v0", {"mission": "random"}, 10),
        ("RX150Waypoints-v0", {"mission": "seed"}, 1),
        ("RX150Reach-v0", {}, 100),
    ]
    out = {}
    for env_id, kwargs, n in suites:
        for name, make in (("zero", lambda e: Zero()), ("random", Random), ("hold", Hold)):
            env = gym.make(env_id, **kwargs)
            logs = [run_episode(env, make(env), 3_000_000 + i) for i in range(n)]
            key = f"{env_id}/{kwargs.get('mission', '')}/{name}"
            out[key] = summarize(logs)
            print(key, {k: round(v, 4) if isinstance(v, float) else v for k, v in out[key].items()})
    path = Path("results/trivial_policies.json")
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
