"""The shipped ACT policy (agents/pretrained/act_pick_place) through rx150's LeRobot policy
adapter (rx150_env.demos.lerobot_policy): it reads the ``plan`` environment state from the
checkpoint's input size and places the cube on held-out seeds.

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path

import gymnasium as gym
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = pytest.mark.lerobot
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import rx150_env  # noqa: E402, F401
from rx150_env.demos.lerobot_policy import LeRobotPolicy  # noqa: E402
from rx150_env.rl.rollout import rollout  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[2] / "agents" / "pretrained" / "act_pick_place"


def test_the_shipped_act_policy_places_the_cube_on_held_out_seeds() -> None:
    env = gym.make("RX150PickPlace-v0")
    policy = LeRobotPolicy(env, SHIPPED)
    assert policy.spec.env_state == "plan"  # 21 inputs: the checkpoint was trained on it
    placed = 0
    for seed in range(2_000_000, 2_000_010):
        info: dict = {}
        for step in rollout(env, policy, seed):
            info = step.info
        placed += bool(info["is_success"])
    policy.close()
    env.close()
    # lerobot-eval on the same seeds: 9 of 10 (91 of 100); a kernel's last bits may move one.
    assert placed >= 7, f"{placed} of 10 held-out seeds placed"
