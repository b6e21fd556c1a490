"""The RX150 env in LeRobot's conventions (rx150_env.demos.lerobot_env): Gymnasium's checker,
LeRobot's observation keys, servo-target actions, end-of-episode success, lazy rendering.

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not installed.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = pytest.mark.lerobot

import rx150_env  # noqa: E402, F401
from rx150_env.demos.lerobot_dataset import JOINT_NAMES  # noqa: E402
from rx150_env.demos.lerobot_env import LeRobotRX150Env  # noqa: E402
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.policies.pick_place import PickPlaceExpert  # noqa: E402


def _expert_targets(seed: int) -> tuple[list[np.ndarray], list[bool]]:
    """The expert's servo targets for the episode of ``seed`` and the task's success per step."""
    env = gym.make("RX150PickPlace-v0")
    expert = PickPlaceExpert(env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    targets, success = [], []
    done = False
    while not done:
        action, _ = expert.predict(obs)
        targets.append(
            env.unwrapped.robot.action_to_ctrl(np.clip(action, -1, 1)).astype(np.float32)
        )
        obs, _, terminated, truncated, info = env.step(action)
        success.append(bool(info["is_success"]))
        done = terminated or truncated
    return targets, success


@pytest.mark.parametrize(
    ("env_id", "cameras", "n_state"),
    [("RX150PickPlace-v0", ("front", "side"), 10), ("RX150Reach-v0", (), 3)],
)
def test_passes_gymnasium_checker(env_id, cameras, n_state, gl_backend) -> None:
    env = LeRobotRX150Env(env_id, cameras=cameras, image_size=32)
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=0)
    assert obs["agent_pos"].shape == (6,) and obs["environment_state"].shape == (n_state,)
    assert set(obs.get("pixels", {})) == set(cameras)
    for image in obs.get("pixels", {}).values():
        assert image.shape == (32, 32, 3) and image.dtype == np.uint8 and image.std() > 0
    assert env.metadata["render_fps"] == 50 == round(1 / env._env.unwrapped.dt)
    assert env.action_space.shape == (6,) and len(env.action_space.shape) == 1
    assert env.state_names == env.action_names == list(JOINT_NAMES)
    assert isinstance(env.task_description, str) and env.task_description
    env.close()


def test_plan_env_state_passes_the_checker_and_observes_the_time() -> None:
    env = LeRobotRX150Env("RX150PickPlace-v0", env_state="plan")
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs["environment_state"].shape == (21,) and obs["environment_state"][10] == 0.0
    obs, *_ = env.step(env.action_space.sample())
    assert obs["environment_state"][10] == pytest.approx(0.02)
    env.close()
    with pytest.raises(ConfigError, match="env_state"):
        LeRobotRX150Env("RX150Reach-v0", env_state="plan")


def test_rendering_contexts_are_created_at_the_first_reset(gl_backend) -> None:
    env = LeRobotRX150Env(cameras=("front",), image_size=32)
    assert env._spec._renderer is None and env._render_spec is None  # nothing at construction
    env.reset(seed=0)
    assert env._spec._renderer is not None and env._render_spec is None
    frame = env.render()
    assert frame.shape == (32, 32, 3)
    env.close()
    state_only = LeRobotRX150Env()
    state_only.reset(seed=0)
    state_only.step(state_only.action_space.sample())
    assert state_only._spec._renderer is None  # a state-only env never creates a GL context
    state_only.close()


@pytest.mark.parametrize("mode", ["end", "any"])
def test_success_is_the_tasks_at_the_end(mode) -> None:
    targets, success = _expert_targets(7)
    assert success[-1]  # the expert places the cube
    wrapped = LeRobotRX150Env(success=mode)
    obs, info = wrapped.reset(seed=7, options={"lerobot_new_rollout": True})
    assert info["is_success"] is False
    seen = []
    for t, target in enumerate(targets):
        obs, _, terminated, truncated, info = wrapped.step(target)
        seen.append(info["is_success"])
        assert truncated == (t == len(targets) - 1) and not terminated
    if mode == "end":
        assert seen == [False] * (len(targets) - 1) + [True]
    else:
        assert seen == success


def test_agent_pos_is_the_arms_joints_and_actions_are_servo_targets() -> None:
    env = LeRobotRX150Env()
    obs, _ = env.reset(seed=3)
    inner = env._env.unwrapped
    np.testing.assert_array_equal(obs["agent_pos"][:5], inner.data.qpos[:5].astype(np.float32))
    target = np.array([0.2, -0.3, 0.4, 0.5, 0.1, 0.03], np.float32)
    for _ in range(60):
        obs, *_ = env.step(target)
    np.testing.assert_allclose(inner.data.ctrl[:5], target[:5], atol=1e-6)
    np.testing.assert_allclose(obs["agent_pos"][:5], target[:5], atol=0.03)  # the servos got there
    assert np.all(env.action_space.low < env.action_space.high)
    with pytest.raises(ConfigError, match="action must have shape"):
        env.step(np.zeros(5))
    env.close()


def test_bad_arguments_name_the_field() -> None:
    with pytest.raises(ConfigError, match="success"):
        LeRobotRX150Env(success="sometimes")
    with pytest.raises(ConfigError, match="env_id"):
        LeRobotRX150Env("CartPole-v1")
    with pytest.raises(ConfigError, match="cameras"):
        LeRobotRX150Env(cameras=("top",))
    with pytest.raises(ConfigError, match="image_size"):
        LeRobotRX150Env(image_size=1000)
