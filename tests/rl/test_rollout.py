"""The one episode loop: reset order, end condition, and equality with a hand-written loop."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401
from rx150_env.registration import scripted_policy
from rx150_env.rl.evaluation import run_episode
from rx150_env.rl.rollout import rollout


class _Recorder:
    """A stateful policy that records when it was reset relative to the env's reset."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env
        self.calls: list[str] = []

    def reset(self) -> None:
        self.calls.append(f"reset@{self.env.unwrapped.data.time:.3f}")

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls.append("predict")
        return np.zeros(self.env.action_space.shape, dtype=np.float64), None


def test_rollout_yields_the_reset_then_every_step_to_the_end() -> None:
    env = gym.make("RX150Reach-v0")
    policy = _Recorder(env)
    steps = list(rollout(env, policy, seed=3))
    assert steps[0].index == 0 and steps[0].action is None and steps[0].reward == 0.0
    assert [s.index for s in steps] == list(range(len(steps)))
    assert steps[-1].done and not any(s.done for s in steps[:-1])
    assert len(steps) - 1 == env.spec.max_episode_steps
    # The policy is reset once, after the env's reset (time 0), before its first action.
    assert policy.calls[0] == "reset@0.000" and policy.calls[1:] == ["predict"] * (len(steps) - 1)
    # The action is stepped as the policy returned it, unless a dtype is asked for.
    assert steps[1].action.dtype == np.float64
    cast = list(rollout(env, _Recorder(env), seed=3, action_dtype=np.float32))
    assert cast[1].action.dtype == np.float32


@pytest.mark.parametrize("env_id", ["RX150Waypoints-v0", "RX150PickPlace-v0"])
def test_rollout_equals_a_hand_written_loop_bit_for_bit(env_id: str) -> None:
    env = gym.make(env_id)
    policy = scripted_policy(env_id)(env)
    obs, _ = env.reset(seed=11)
    policy.reset()
    expected = [obs]
    rewards = []
    done = False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, _ = env.step(action)
        expected.append(obs)
        rewards.append(reward)
        done = terminated or truncated
    steps = list(rollout(env, scripted_policy(env_id)(env), seed=11))
    got = [s.obs for s in steps]
    assert len(got) == len(expected)
    flat = (
        (lambda o: np.concatenate([o[k] for k in sorted(o)]))
        if isinstance(obs, dict)
        else np.asarray
    )
    assert all(np.array_equal(flat(a), flat(b)) for a, b in zip(got, expected, strict=True))
    assert [s.reward for s in steps[1:]] == [float(r) for r in rewards]


def test_run_episode_keeps_a_frame_every_render_every_steps_and_the_last() -> None:
    env = gym.make("RX150Reach-v0", render_mode="rgb_array", width=32, height=24)
    policy = _Recorder(env)
    n = env.spec.max_episode_steps  # 100 steps: frames at 0, 30, 60, 90 and the end
    log = run_episode(env, policy, seed=0, render_every=30)
    assert len(log.frames) == len(range(0, n, 30)) + 1
    assert len(log.times) == n + 1 and log.joints.shape == (n + 1, 5)
    log = run_episode(env, policy, seed=0, render_every=25)  # 100 % 25 == 0: no extra frame
    assert len(log.frames) == n // 25 + 1
