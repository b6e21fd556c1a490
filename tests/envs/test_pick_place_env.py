"""RX150PickPlace-v0 against its spec, and the scripted expert on a fixed seed set.

The generic checks (Gymnasium's and SB3's checkers, pickling, bad actions) run for every
registered id in the registry-wide tests; here: the goal-conditioned observation and reward,
the scene the task builds, current object poses, determinism, the keywords, and the expert.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import rx150_env  # noqa: F401
from rx150_env.arm.grasp import OBJECT_REGION
from rx150_env.envs.tasks.pick_place import PICK_PLACE_TASK_LAYOUT, RX150PickPlaceEnv
from rx150_env.errors import ConfigError
from rx150_env.policies.pick_place import ExpertTiming, PickPlaceExpert, quat_yaw

ENV_ID = "RX150PickPlace-v0"
#: The expert's fixed test seeds; results/pickplace_expert.json has 500 held-out ones.
EXPERT_SEEDS = range(8)


@pytest.fixture(scope="module")
def env() -> gym.Env:
    e = gym.make(ENV_ID)
    yield e
    e.close()


def _rollout(env: gym.Env, seed: int, actions: np.ndarray) -> list:
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
    return out


def test_registered_with_a_3_s_limit_on_the_table_scene(env: gym.Env) -> None:
    assert env.spec.max_episode_steps == 150
    u = env.unwrapped
    assert isinstance(u, RX150PickPlaceEnv)
    assert u.dt == pytest.approx(0.02) and u.model.opt.timestep == pytest.approx(0.001)
    assert u.model.geom("table").size[2] > 0 and u.model.nmocap == 1


def test_dict_observation_slices_by_name(env: gym.Env) -> None:
    obs, _ = env.reset(seed=3)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert env.observation_space.contains(obs)
    u = env.unwrapped
    layout = u.task.goal_layout
    flat = obs["observation"]
    assert flat.shape == (layout.size,) and "target_pos" not in layout.names
    assert set(PICK_PLACE_TASK_LAYOUT.names) - {"target_pos"} <= set(layout.names)
    d = u.data
    np.testing.assert_allclose(flat[layout["object_pos"]], d.qpos[7:10], atol=1e-7)
    np.testing.assert_allclose(obs["achieved_goal"], d.qpos[7:10], atol=1e-7)
    np.testing.assert_allclose(obs["desired_goal"], u.target, atol=1e-7)
    np.testing.assert_allclose(
        flat[layout["object_minus_ee"]], d.qpos[7:10] - np.array(u.robot.ee), atol=1e-6
    )
    quat = flat[layout["object_quat"]]
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-6)
    # The marker shows the target.
    np.testing.assert_allclose(d.site("target").xpos, u.target, atol=1e-12)


def test_object_pose_is_current_after_each_step(env: gym.Env) -> None:
    """After mj_step, xpos is one step stale; the observation must not be."""
    u = env.unwrapped
    env.reset(seed=5)
    # Drop the cube from 10 cm so that it moves fast.
    u.data.qpos[9] += 0.1
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample() * 0)
        fresh = mujoco.MjData(u.model)
        fresh.qpos[:] = u.data.qpos
        mujoco.mj_kinematics(u.model, fresh)
        np.testing.assert_allclose(obs["achieved_goal"], fresh.body("cube0_cube").xpos, atol=1e-7)


def test_reward_is_compute_reward_sparse_and_dense() -> None:
    for reward_type in ("sparse", "dense"):
        e = gym.make(ENV_ID, reward_type=reward_type)
        steps = _rollout(e, 11, np.zeros((20, 6), np.float32))
        ach = np.stack([s[0]["achieved_goal"] for s in steps[1:]])
        des = np.stack([s[0]["desired_goal"] for s in steps[1:]])
        infos = [s[2] for s in steps[1:]]
        rewards = np.array([s[1] for s in steps[1:]])
        batch = e.unwrapped.compute_reward(ach, des, infos)
        np.testing.assert_array_equal(batch, rewards)  # bit for bit (HER relabels with it)
        dist = np.array([i["distance"] for i in infos])
        if reward_type == "sparse":
            np.testing.assert_array_equal(rewards, -(dist > 0.02).astype(float))
        else:
            np.testing.assert_allclose(rewards, -dist)
        # One relabelled goal: the achieved goal itself is a success.
        assert e.unwrapped.compute_reward(ach[0], ach[0], infos[0]) == 0.0
        e.close()


def test_success_is_within_2_cm(env: gym.Env) -> None:
    u = env.unwrapped
    env.reset(seed=2)
    u.data.qpos[7:10] = u.target + (0.0, 0.0199, 0.0)
    u.data.qvel[7:] = 0
    _, _, _, _, info = env.step(u.robot.ctrl_to_action(u.data.ctrl).astype(np.float32))
    # The cube may settle a little in one step; the threshold is what is tested.
    assert info["is_success"] == (info["distance"] < 0.02)
    assert 0.0 < info["distance"] < 0.03


def test_start_states_follow_the_sampling_rules(env: gym.Env) -> None:
    u = env.unwrapped
    half = u.task.half
    air = 0
    for seed in range(60):
        obs, info = env.reset(seed=seed)
        obj, goal = obs["achieved_goal"], obs["desired_goal"]
        assert OBJECT_REGION.contains(obj[:2]) and obj[2] == pytest.approx(half, abs=1e-6)
        assert OBJECT_REGION.contains(goal[:2]) and half - 1e-6 <= goal[2] <= half + 0.15
        assert np.linalg.norm(goal - obj) >= 0.05 - 1e-6 and not info["is_success"]
        air += goal[2] > half + 1e-6
    assert 15 <= air <= 45  # half in the air (binomial(60, 0.5): 4 sigma)


def test_same_seed_same_bytes() -> None:
    a, b = gym.make(ENV_ID), gym.make(ENV_ID)
    actions = np.random.default_rng(0).uniform(-1, 1, (30, 6)).astype(np.float32)
    ra, rb = _rollout(a, 7, actions), _rollout(b, 7, actions)
    for (oa, ra_, _), (ob, rb_, _) in zip(ra, rb, strict=True):
        for k in oa:
            assert oa[k].tobytes() == ob[k].tobytes()
        assert ra_ == rb_
    a.close()
    b.close()


@pytest.mark.parametrize("size", [0.02, 0.04])
def test_object_size_resizes_the_cube_and_its_mass(size: float) -> None:
    e = gym.make(ENV_ID, object_size=size)
    m = e.unwrapped.model
    assert m.geom("cube0_geom").size == pytest.approx([size / 2] * 3)
    assert m.body("cube0_cube").mass[0] == pytest.approx(1040 * size**3)
    obs, _ = e.reset(seed=0)
    assert obs["achieved_goal"][2] == pytest.approx(size / 2, abs=1e-6)
    e.close()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"reward_type": "shaped"}, "reward_type"),
        ({"distance_threshold": 0.0}, "distance_threshold"),
        ({"distance_threshold": float("nan")}, "distance_threshold"),
        ({"air_probability": 1.2}, "air_probability"),
        ({"max_target_height": 0.5}, "max_target_height"),
        ({"object_size": 0.05}, "object_size"),
        ({"object_size": True}, "object_size"),
        ({"reset_noise_scale": -1}, "reset_noise_scale"),
        ({"failure_penalty": float("inf")}, "failure_penalty"),
        ({"frame_skip": 0}, "frame_skip"),
    ],
)
def test_bad_keywords_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        gym.make(ENV_ID, **kwargs)


def test_quat_yaw() -> None:
    for yaw in (-3.0, -1.0, 0.0, 0.4, 2.9):
        assert quat_yaw(np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])) == pytest.approx(
            yaw
        )


def test_expert_timing_validates() -> None:
    assert ExpertTiming().total == pytest.approx(2.2)
    with pytest.raises(ConfigError, match="carry"):
        ExpertTiming(carry=0.0)


def test_expert_places_every_cube_of_the_fixed_seed_set(env: gym.Env) -> None:
    expert = PickPlaceExpert(env)
    finals = []
    for seed in EXPERT_SEEDS:
        obs, _ = env.reset(seed=seed)
        expert.reset()
        done = False
        while not done:
            action, _ = expert.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        finals.append(info["distance"])
    assert max(finals) < 0.02, finals
    assert np.median(finals) < 0.002  # it places the cube, not just near it


def test_expert_refuses_delta_mode() -> None:
    e = gym.make(ENV_ID, action_mode="delta")
    with pytest.raises(ConfigError, match="absolute"):
        PickPlaceExpert(e)
    e.close()
