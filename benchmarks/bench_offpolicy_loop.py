"""Benchmark: the pick-and-place off-policy training loop's steps/s, before and after.

Prints one JSON object. Both loops train on ``RX150PickPlace-v0`` with HER ('future', 4 goals),
batch 256, one torch thread, for ``--steps`` env steps after ``learning_starts`` (timed from
the first update), one after the other in this process (repeat ``--rounds`` times, alternating,
medians reported), so machine load hits them alike:

* ``before``: ``configs/sac_her_pickplace.yaml``'s loop: SB3 SAC, joint-position actions,
  net [256, 256, 256], one gradient step per env step;
* ``after``: ``configs/tqc_her_pickplace.yaml``'s loop: sb3-contrib TQC with the LayerNorm
  critic and a 50 % demonstration share of every batch, Cartesian actions, net [256, 256, 256],
  one gradient step per 2 env steps (``train_freq`` 2).

``after_over_before`` is the ratio of env steps per second.
Run: ``python benchmarks/bench_offpolicy_loop.py [--steps N] [--rounds R]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import gymnasium as gym
import numpy as np

import rx150_env  # noqa: F401
from rx150_env.rl.offpolicy import collect_episodes, layer_norm_policy

STARTS = 300  # two full episodes before the first update


def _before(steps: int) -> float:
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make("RX150PickPlace-v0")
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        policy_kwargs=dict(net_arch=[256, 256, 256]),
        learning_rate=1e-3,
        batch_size=256,
        gamma=0.95,
        tau=0.05,
        learning_starts=STARTS,
        train_freq=1,
        gradient_steps=1,
        buffer_size=100_000,
        seed=0,
    )
    return _timed(model, steps)


def _after(steps: int) -> float:
    from sb3_contrib import TQC

    from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert
    from rx150_env.rl.offpolicy import DemoShareReplayBuffer

    env = gym.make("RX150PickPlace-v0", action_mode="cartesian")
    model = TQC(
        layer_norm_policy(),
        env,
        replay_buffer_class=DemoShareReplayBuffer,
        replay_buffer_kwargs=dict(
            n_sampled_goal=4, goal_selection_strategy="future", demo_fraction=0.5, demo_size=3000
        ),
        policy_kwargs=dict(net_arch=[256, 256, 256]),
        learning_rate=3e-4,
        batch_size=256,
        gamma=0.95,
        tau=0.05,
        learning_starts=STARTS,
        train_freq=2,
        gradient_steps=1,
        buffer_size=100_000,
        seed=0,
    )
    expert = CartesianPickPlaceExpert(env)
    demos = collect_episodes(env, lambda o: expert.predict(o)[0], [0, 1])
    model.replay_buffer.add_demonstrations(demos["episodes"])
    return _timed(model, steps)


def _timed(model, steps: int) -> float:
    model.learn(STARTS + 2)  # fill past learning_starts (the first updates, torch warm-up)
    t = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    before, after = [], []
    for r in range(args.rounds):
        for name in ("before", "after") if r % 2 == 0 else ("after", "before"):
            (before if name == "before" else after).append(
                _before(args.steps) if name == "before" else _after(args.steps)
            )
    b, a = statistics.median(before), statistics.median(after)
    print(
        json.dumps(
            {
                "benchmark": "pick-and-place off-policy training loop, env steps per second",
                "steps": args.steps,
                "rounds": args.rounds,
                "machine": platform.processor() or platform.machine(),
                "before_sac_joint_steps_per_s": b,
                "after_tqc_cartesian_steps_per_s": a,
                "after_over_before": a / b,
                "before_all": before,
                "after_all": after,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
