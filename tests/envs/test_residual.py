"""``RX150WaypointsResidual-v0``: a real env class whose actions correct a base policy."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import RESIDUAL, WAYPOINTS, short_mission

from rx150_env.envs.tasks.residual import RX150WaypointsResidualEnv
from rx150_env.envs.tasks.waypoints import RX150WaypointsEnv
from rx150_env.policies import COMPENSATED, NAIVE, ScriptedBaseline, compensated_baseline
from rx150_env.rl.evaluation import run_episode


class Zero:
    def predict(self, obs, *args, **kwargs):
        return np.zeros(6, dtype=np.float32), None


def test_the_id_is_the_residual_env_itself():
    env = gym.make(RESIDUAL)
    assert type(env.unwrapped) is RX150WaypointsResidualEnv
    assert isinstance(env.unwrapped, RX150WaypointsEnv)
    assert isinstance(env.unwrapped.base_policy, ScriptedBaseline)
    assert env.unwrapped.base_policy.config == COMPENSATED
    env.close()


def test_zero_residual_reproduces_the_base_policy_bit_for_bit():
    kwargs = {"mission": "random"}
    plain = gym.make(WAYPOINTS, **kwargs)
    policy = ScriptedBaseline(plain, COMPENSATED)
    base = run_episode(plain, policy, seed=3, on_reset=policy.reset)
    residual = gym.make(RESIDUAL, **kwargs)
    zero = run_episode(residual, Zero(), seed=3)
    assert base.mission == zero.mission
    assert np.array_equal(base.joints, zero.joints)
    assert base.score == zero.score and base.total_reward == zero.total_reward
    plain.close()
    residual.close()


def test_action_is_base_plus_scaled_residual_clipped():
    env = gym.make(RESIDUAL, mission=short_mission(), residual_scale=0.05).unwrapped
    shadow = ScriptedBaseline(env, COMPENSATED)  # a second copy of the base, same state
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-2, 2, 6)
        expected = np.clip(shadow.predict(obs)[0] + 0.05 * np.clip(a, -1, 1), -1, 1)
        obs, *_ = env.step(a)
        np.testing.assert_allclose(env.data.ctrl, env.robot.action_to_ctrl(expected), atol=1e-12)
        assert np.array_equal(obs[env.obs_layout["prev_action"]], expected.astype(np.float32))


def test_base_policy_as_object_or_factory():
    # A factory gets the env; an object with predict is used as it is.
    env = gym.make(RESIDUAL, base_policy=lambda e: ScriptedBaseline(e, NAIVE))
    assert env.unwrapped.base_policy.config == NAIVE
    zero = Zero()
    env = RX150WaypointsResidualEnv(base_policy=zero, mission=short_mission())
    assert env.base_policy is zero
    env.reset(seed=0)
    env.step(np.zeros(6))
    np.testing.assert_allclose(env.data.ctrl, env.robot.ctrl_center)
    assert compensated_baseline(env).config == COMPENSATED


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"residual_scale": 0.0}, r"residual_scale.*\(0, 1\]"),
        ({"residual_scale": 1.5}, r"residual_scale.*\(0, 1\]"),
        ({"action_mode": "delta"}, r"action_mode='absolute'"),
        ({"base_policy": None}, r"base_policy is required"),
        ({"base_policy": lambda env: object()}, r"base_policy must have a predict method"),
    ],
)
def test_bad_keywords_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(RESIDUAL, **kwargs)


def test_step_before_reset_says_reset():
    env = RX150WaypointsResidualEnv(base_policy=Zero(), mission=short_mission())
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6))
