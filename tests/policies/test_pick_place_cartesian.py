"""The Cartesian pick-and-place expert: it places the cube, acts on the observation alone."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401
from rx150_env.errors import ConfigError
from rx150_env.policies.pick_place_cartesian import YAW_BRANCHES, CartesianPickPlaceExpert
from rx150_env.rl.offpolicy import grasp_yaw_features, grasp_yaw_index

PICK = "RX150PickPlace-v0"


@pytest.mark.parametrize("branch", YAW_BRANCHES)
def test_places_the_cube(branch: str) -> None:
    env = gym.make(PICK, action_mode="cartesian")
    expert = CartesianPickPlaceExpert(env, yaw_branch=branch)
    for seed in (0, 1, 2):  # seed 1 carries the cube past the base (the arc move)
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(expert.predict(obs)[0])
            done = term or trunc
        assert info["is_success"], (seed, info)
    env.close()


def test_markov_batch_predict() -> None:
    env = gym.make(PICK, action_mode="cartesian")
    expert = CartesianPickPlaceExpert(env)
    obs, _ = env.reset(seed=3)
    one, _ = expert.predict(obs)
    two, _ = expert.predict({k: np.stack([v, v]) for k, v in obs.items()})
    np.testing.assert_array_equal(two[0], one)
    np.testing.assert_array_equal(two[1], one)
    assert one.shape == (5,) and np.all(np.abs(one) <= 1)


def test_needs_cartesian_mode() -> None:
    with pytest.raises(ConfigError, match="cartesian"):
        CartesianPickPlaceExpert(gym.make(PICK))


def test_yaw_branches_on_the_diagonal() -> None:
    """Waist 0.8 rad over a cube at yaw 0, the wrist already at 0.7: "wrap" turns it back to
    0.8 - pi/2, "nearest" on to 0.8; next to wrist_rotate's limit "nearest" falls back."""
    env = gym.make(PICK, action_mode="cartesian")
    wrap = CartesianPickPlaceExpert(env)
    near = CartesianPickPlaceExpert(env, yaw_branch="nearest")
    assert wrap._grasp_yaw(0.8, 0.0, 0.7) == pytest.approx(0.8 - np.pi / 2)
    assert near._grasp_yaw(0.8, 0.0, 0.7) == pytest.approx(0.8)
    assert near._grasp_yaw(0.8, 0.0, 0.7 + np.pi / 2) == pytest.approx(0.8 + np.pi / 2)
    assert near._grasp_yaw(3.0, 0.0, 3.0) == pytest.approx(3.0 - np.pi)  # past pi - 0.3
    with pytest.raises(ConfigError, match="yaw_branch"):
        CartesianPickPlaceExpert(env, yaw_branch="closest")


def test_nearest_turn_is_the_clones_yaw_feature() -> None:
    """Before the grasp, the "nearest" expert's yaw channel is clip(e / yaw_step): a function
    of the feature ``e`` the clone is given (``grasp_yaw_features``), so nothing to average."""
    env = gym.make(PICK, action_mode="cartesian")
    expert = CartesianPickPlaceExpert(env, yaw_branch="nearest")
    index = grasp_yaw_index(env)
    checked = 0
    for seed in (4, 5):
        obs, _ = env.reset(seed=seed)
        for _ in range(60):
            action, _ = expert.predict(obs)
            if action[4] > 0:  # the gripper open: the approach, before any closing
                e = grasp_yaw_features(obs["observation"][None], index, np)[0, 0] * 0.1
                turn = np.clip(e / expert.yaw_step, -1, 1)
                assert action[3] == pytest.approx(turn, abs=1e-5)
                checked += 1
            obs, *_ = env.step(action)
    assert checked >= 40
