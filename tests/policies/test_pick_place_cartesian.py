"""The Cartesian pick-and-place expert: it places the cube, acts on the observation alone."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401
from rx150_env.errors import ConfigError
from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert

PICK = "RX150PickPlace-v0"


def test_places_the_cube() -> None:
    env = gym.make(PICK, action_mode="cartesian")
    expert = CartesianPickPlaceExpert(env)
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
