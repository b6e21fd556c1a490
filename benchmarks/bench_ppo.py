"""PPO training throughput on RX150Reach-v0 next to Gymnasium's Reacher-v5.

Identical SB3 PPO settings, vec env and torch threads for both, measured one after the other in
one run; prints one JSON object with both fps figures and their ratio (aim: >= 0.8, i.e. the
environment is not the bottleneck of training).
"""

from __future__ import annotations

import json
import platform
import sys
import time

import torch  # noqa: F401  (import first; see README "Pitfalls")


def ppo_fps(env_id: str, timesteps: int, n_envs: int) -> float:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    import rx150_env  # noqa: F401

    venv = make_vec_env(env_id, n_envs=n_envs, seed=0)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=512,
        n_epochs=5,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [256, 256]},
        verbose=0,
    )
    model.learn(n_envs * 256)  # warm-up: first rollout and update
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    fps = timesteps / (time.perf_counter() - start)
    venv.close()
    return fps


def main() -> None:

    torch.set_num_threads(1)
    timesteps = int(sys.argv[1]) if len(sys.argv) > 1 else 32768
    n_envs = 8
    ours = ppo_fps("RX150Reach-v0", timesteps, n_envs)
    reacher = ppo_fps("Reacher-v5", timesteps, n_envs)
    print(
        json.dumps(
            {
                "benchmark": "ppo_training_fps",
                "settings": {
                    "n_envs": n_envs,
                    "vec_env": "DummyVecEnv",
                    "n_steps": 256,
                    "batch_size": 512,
                    "n_epochs": 5,
                    "net_arch": [256, 256],
                    "torch_threads": 1,
                    "timesteps": timesteps,
                },
                "rx150_reach_fps": round(ours, 1),
                "reacher_v5_fps": round(reacher, 1),
                "ratio_rx150_over_reacher": round(ours / reacher, 3),
                "machine": {"platform": platform.platform(), "python": platform.python_version()},
            }
        )
    )


if __name__ == "__main__":
    main()
