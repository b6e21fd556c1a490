"""Write tests/data/randomize_none_reference.json: episodes of every configuration, recorded
before ``randomize=`` existed (run once, from the commit before the env integration).

``python tests/make_randomize_reference.py`` — the test that reads it is
``test_env_randomization.py::test_randomize_none_is_bit_identical_to_the_envs_before_it``.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from env_helpers import CONFIG_IDS, CONFIGS, quick_kwargs  # noqa: E402

STEPS = 40
OUT = Path(__file__).resolve().parent / "data" / "randomize_none_reference.json"


def record(env_id: str, kwargs: dict, **extra) -> dict:
    """Hashes of an episode's observations and rewards, and its last observation."""
    env = gym.make(env_id, **quick_kwargs(env_id), **kwargs, **extra)
    actions = np.random.default_rng(0).uniform(-1, 1, (STEPS, 6))
    obs, _ = env.reset(seed=123)
    flat = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        flat.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            flat.append(obs)
    env.close()

    def as_array(o):
        return np.concatenate([o[k].ravel() for k in sorted(o)]) if isinstance(o, dict) else o

    obs_bytes = np.stack([as_array(o) for o in flat]).astype(np.float32)
    return {
        "obs_sha256": hashlib.sha256(obs_bytes.tobytes()).hexdigest(),
        "reward_sha256": hashlib.sha256(np.array(rewards, np.float64).tobytes()).hexdigest(),
        "last_obs": obs_bytes[-1].astype(float).tolist(),
        "reward_sum": float(np.sum(rewards)),
    }


if __name__ == "__main__":
    ref = {
        "machine": platform.machine(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "steps": STEPS,
        "episodes": {name: record(i, k) for name, (i, k) in zip(CONFIG_IDS, CONFIGS, strict=True)},
    }
    OUT.write_text(json.dumps(ref, indent=1))
    print(OUT)
