"""``RX150Reach-v0``: the observation table (state and goal modes), dense and sparse rewards,
``compute_reward`` for HER, reset options, its constructor keywords, and SB3 on the goal obs."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import F32_ATOL, REACH, fresh_site_xpos, gravity_ctrl

from rx150_env.arm.ik import solve_ik
from rx150_env.errors import ConfigError
from rx150_env.arm.kinematics import ee_position_single
from rx150_env.envs.tasks.reach import (
    GOAL_BLOCKS,
    REACH_OBS_LAYOUT,
    REACH_TASK_LAYOUT,
    ReachConfig,
    sample_reach_targets,
)

# --------------------------------------------------------------------------------------------
# Observations


def test_observation_layout_is_the_documented_table():
    assert REACH_OBS_LAYOUT.size == 26
    assert [(s, n) for s, n, _, _ in REACH_OBS_LAYOUT.table()] == [
        ("0-4", "joint_pos"),
        ("5-9", "joint_vel"),
        ("10", "gripper_pos"),
        ("11-13", "ee_pos"),
        ("14-16", "target_pos"),
        ("17-19", "target_minus_ee"),
        ("20-25", "prev_action"),
    ]
    env = gym.make(REACH)
    assert env.unwrapped.obs_layout == REACH_OBS_LAYOUT
    assert env.unwrapped.task.obs_layout == REACH_TASK_LAYOUT
    doc = type(env.unwrapped).__doc__
    assert all(f"| {name} |" in doc for name in (*REACH_OBS_LAYOUT.names, "servo_target"))
    goal = gym.make(REACH, obs_mode="goal").observation_space
    assert isinstance(goal, gym.spaces.Dict)
    assert set(goal.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert goal["observation"].shape == (17,)
    assert goal["achieved_goal"].shape == goal["desired_goal"].shape == (3,)
    assert all(s.dtype == np.float32 for s in goal.spaces.values())


def test_state_observation_means_what_the_table_says():
    env = gym.make(REACH)
    obs, _ = env.reset(seed=11)
    u = env.unwrapped
    L = u.obs_layout
    action = u.robot.ctrl_to_action(u.data.ctrl)
    rng = np.random.default_rng(2)
    f32 = np.float32
    for step in range(100):
        assert env.observation_space.contains(obs)
        o = L.split(obs)
        d = u.data
        assert np.array_equal(o["joint_pos"], d.qpos[:5].astype(f32))
        assert np.array_equal(o["joint_vel"], d.qvel[:5].astype(f32))
        assert o["gripper_pos"][0] == f32(d.qpos[u.robot.finger_qpos_adr])
        ee = np.array(ee_position_single(d.qpos[:5]))
        assert np.array_equal(o["ee_pos"], ee.astype(f32))
        np.testing.assert_allclose(o["ee_pos"], fresh_site_xpos(env), rtol=0, atol=F32_ATOL)
        assert np.array_equal(o["prev_action"], np.clip(action, -1, 1).astype(f32))
        assert np.array_equal(o["target_pos"], u.target.astype(f32))
        np.testing.assert_allclose(o["target_minus_ee"], u.target - ee, atol=F32_ATOL)
        if step % 20 == 0:
            action = rng.uniform(-1, 1, 6)
        obs, _, term, trunc, _ = env.step(action)
        assert not term
    assert trunc
    env.close()


@pytest.mark.parametrize("action_mode", ["absolute", "delta"])
def test_target_azimuth_observes_the_waist_angle_that_faces_the_target(action_mode):
    plain = gym.make(REACH, action_mode=action_mode)
    env = gym.make(REACH, action_mode=action_mode, target_azimuth=True)
    L = env.unwrapped.obs_layout
    assert L.names == (
        *plain.unwrapped.obs_layout.names[:6],
        "target_azimuth",
        *plain.unwrapped.obs_layout.names[6:],
    )
    assert env.observation_space.shape == (plain.observation_space.shape[0] + 1,)
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        ref, _ = plain.reset(seed=seed)
        target = env.unwrapped.target
        az = L.split(obs)["target_azimuth"][0]
        assert az == np.float32(np.arctan2(target[1], target[0]))
        # Aiming the waist there puts the target in the arm's vertical plane.
        q = solve_ik(target).q
        assert abs(az - q[0]) < 1e-6
        # Every other entry is the plain env's, episode for episode.
        keep = np.delete(obs, L["target_azimuth"])
        assert np.array_equal(keep, ref)
        a = np.random.default_rng(seed).uniform(-1, 1, 6)
        o1, r1, *_ = env.step(a)
        o0, r0, *_ = plain.step(a)
        assert r1 == r0 and np.array_equal(np.delete(o1, L["target_azimuth"]), o0)
    env.close()
    plain.close()


@pytest.mark.parametrize("action_mode", ["absolute", "delta"])
def test_goal_observation_is_the_state_vector_split_by_name(action_mode):
    state_env = gym.make(REACH, action_mode=action_mode)
    goal_env = gym.make(REACH, obs_mode="goal", action_mode=action_mode)
    L = state_env.unwrapped.obs_layout
    assert goal_env.unwrapped.task.goal_layout.names == tuple(
        n for n in L.names if n not in GOAL_BLOCKS
    )
    keep = L.indices(goal_env.unwrapped.task.goal_layout.names)
    s, _ = state_env.reset(seed=5)
    g, _ = goal_env.reset(seed=5)
    rng = np.random.default_rng(3)
    for _ in range(30):
        assert goal_env.observation_space.contains(g)
        assert np.array_equal(g["observation"], s[keep])
        assert np.array_equal(g["achieved_goal"], s[L["ee_pos"]])
        assert np.array_equal(g["desired_goal"], s[L["target_pos"]])
        a = rng.uniform(-1, 1, 6)
        s, *_ = state_env.step(a)
        g, *_ = goal_env.step(a)
    state_env.close()
    goal_env.close()


def test_reset_option_target_places_the_target_and_keeps_the_random_stream():
    env = gym.make(REACH)
    free, _ = env.reset(seed=4)
    L = env.unwrapped.obs_layout
    target = np.array([0.2, 0.1, 0.15])
    placed, info = env.reset(seed=4, options={"target": target})
    assert np.array_equal(env.unwrapped.target, target)
    assert np.array_equal(placed[L["target_pos"]], target.astype(np.float32))
    # Same start pose as without the option: the target is still drawn, then replaced.
    assert np.array_equal(placed[L["joint_pos"]], free[L["joint_pos"]])
    assert info["distance"] == pytest.approx(np.linalg.norm(placed[L["target_minus_ee"]]), 1e-6)
    with pytest.raises(ValueError, match="out of the arm's reach"):
        env.reset(seed=4, options={"target": [2.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="3 finite numbers"):
        env.reset(seed=4, options={"target": [0.2, np.nan, 0.1]})
    env.close()


def test_different_seeds_differ():
    env = gym.make(REACH)
    L = env.unwrapped.obs_layout
    r1, _ = env.reset(seed=1)
    r2, _ = env.reset(seed=2)
    assert not np.array_equal(r1[L["target_pos"]], r2[L["target_pos"]])
    assert not np.array_equal(r1[L["joint_pos"]], r2[L["joint_pos"]])
    env.close()


# --------------------------------------------------------------------------------------------
# Rewards


def reach_hold_action(env: gym.Env) -> np.ndarray:
    u = env.unwrapped
    q = solve_ik(u.target, q_guess=u.data.qpos[:5]).q
    return u.robot.ctrl_to_action(gravity_ctrl(env, q))


def test_dense_reward_bonuses_and_success_within_5_mm():
    env = gym.make(REACH)
    env.reset(seed=3)
    a = reach_hold_action(env)
    seen_far = seen_success = False
    for _ in range(100):
        _, r, term, trunc, info = env.step(a)
        d = info["distance"]
        bonus = 0.1 * ((d < 0.010) + (d < 0.005))
        assert info["reward_distance"] == pytest.approx(-d + bonus, abs=1e-12)
        assert r == pytest.approx(info["reward_distance"] + info["reward_smoothness"], abs=1e-12)
        assert info["is_success"] == (d < 0.005)
        seen_far |= d > 0.05
        seen_success |= info["is_success"]
    assert seen_far and seen_success and info["is_success"]
    assert info["reward_distance"] == pytest.approx(0.2 - info["distance"])
    env.close()


def test_kernel_term_adds_a_sub_millimetre_slope():
    env = gym.make(REACH, kernel_weight=2.0, kernel_scale=0.001)
    env.reset(seed=3)
    a = reach_hold_action(env)
    near = []
    for _ in range(100):
        _, r, _, _, info = env.step(a)
        d = info["distance"]
        assert info["reward_kernel"] == pytest.approx(2.0 * np.exp(-d / 0.001), rel=1e-12)
        parts = info["reward_distance"] + info["reward_smoothness"] + info["reward_kernel"]
        assert r == pytest.approx(parts, abs=1e-12)
        near.append(d)
    assert min(near) < 0.001  # the hold reaches the kernel's scale, where its slope is
    # Off by default (the default info keeps its keys) and never part of a sparse reward.
    for kw in ({}, {"reward_type": "sparse", "kernel_weight": 2.0}):
        plain = gym.make(REACH, **kw)
        plain.reset(seed=3)
        assert "reward_kernel" not in plain.step(a)[4]
        plain.close()
    env.close()


def test_target_sampling_radius_thickens_the_inner_edge():
    """``target_sampling="radius"``: the same draws (so the same start noise after them), the
    radius uniform instead of the area; the default leaves every target where it was."""
    rng_a, rng_r = np.random.default_rng(0), np.random.default_rng(0)
    area = sample_reach_targets(rng_a, 4000)
    radius = sample_reach_targets(rng_r, 4000, "radius")
    r_area, r_radius = np.hypot(*area[:, :2].T), np.hypot(*radius[:, :2].T)
    assert r_area.min() >= 0.10 and r_radius.max() <= 0.40
    inner_area, inner_radius = np.mean(r_area < 0.15), np.mean(r_radius < 0.15)
    assert 1.6 < inner_radius / inner_area < 3.0, (inner_area, inner_radius)
    envs = [gym.make(REACH), gym.make(REACH, target_sampling="radius")]
    starts = [e.reset(seed=11)[0] for e in envs]
    default = gym.make(REACH, target_sampling="area")
    np.testing.assert_array_equal(default.reset(seed=11)[0], starts[0])
    joints = slice(0, 5)
    np.testing.assert_array_equal(starts[0][joints], starts[1][joints])  # same noise draw
    assert not np.array_equal(envs[0].unwrapped.target, envs[1].unwrapped.target)
    with pytest.raises(ConfigError, match="target_sampling"):
        gym.make(REACH, target_sampling="volume")
    for e in (*envs, default):
        e.close()


def test_sparse_reward():
    env = gym.make(REACH, reward_type="sparse")
    env.reset(seed=3)
    a = reach_hold_action(env)
    values = set()
    for _ in range(100):
        _, r, _, _, info = env.step(a)
        assert info["reward_distance"] == (-1.0 if info["distance"] > 0.005 else 0.0)
        assert r == info["reward_distance"] + info["reward_smoothness"]
        values.add(info["reward_distance"])
    assert values == {-1.0, 0.0}
    env.close()


@pytest.mark.parametrize("action_mode", ["absolute", "delta"])
def test_smoothness_term_starts_from_the_reset_action(action_mode):
    env = gym.make(REACH, action_mode=action_mode)
    env.reset(seed=0)
    u = env.unwrapped
    start = u.robot.ctrl_to_action(u.data.ctrl) if action_mode == "absolute" else np.zeros(6)
    a = np.full(6, 0.5)
    _, _, _, _, info = env.step(a)
    assert info["reward_smoothness"] == pytest.approx(-0.05 * float((a - start) @ (a - start)))
    env.close()


def test_state_mode_has_no_compute_reward():
    # SB3's check_env treats any env with compute_reward as a GoalEnv.
    assert not hasattr(gym.make(REACH).unwrapped, "compute_reward")


@pytest.mark.parametrize(
    ("reward_type", "kernel"), [("dense", 0.0), ("sparse", 0.0), ("dense", 0.5), ("sparse", 0.5)]
)
def test_goal_compute_reward_equals_the_step_reward_single_and_batched(reward_type, kernel):
    env = gym.make(REACH, obs_mode="goal", reward_type=reward_type, kernel_weight=kernel)
    env.reset(seed=3)
    u = env.unwrapped
    hold = reach_hold_action(env)
    rng = np.random.default_rng(4)
    ag, dg, infos, rewards = [], [], [], []
    for i in range(40):  # random moves, then holding at the target (bonuses, success)
        a = rng.uniform(-1, 1, 6) if i < 10 else hold
        obs, r, _, _, info = env.step(a)
        assert r == u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        ag.append(obs["achieved_goal"])
        dg.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(r)
    ag, dg, rewards = np.array(ag), np.array(dg), np.array(rewards)
    batch_infos = np.array(infos)  # HerReplayBuffer passes an object array of dicts
    assert batch_infos.dtype == object and batch_infos.shape == (40,)
    batch = u.compute_reward(ag, dg, batch_infos)
    assert batch.shape == (40,)
    assert np.array_equal(batch, rewards)
    two_d = u.compute_reward(ag.reshape(4, 10, 3), dg.reshape(4, 10, 3), batch_infos.reshape(4, 10))
    assert np.array_equal(two_d, rewards.reshape(4, 10))
    # Relabelled goals (HER "future"/"final"): the goal is where the arm is.
    smooth = np.array([i["reward_smoothness"] for i in infos])
    relabelled = u.compute_reward(ag, ag, batch_infos)
    expected_distance = 0.2 + kernel if reward_type == "dense" else 0.0  # exp(0) = 1
    np.testing.assert_allclose(relabelled, expected_distance + smooth, rtol=0, atol=1e-12)
    env.close()


# --------------------------------------------------------------------------------------------
# Constructor keywords of the task

BAD_KWARGS = [
    ({"reset_noise_scale": 1.0}, r"reset_noise_scale.*\[0, 0.5\]"),
    ({"reward_type": "shaped"}, r"reward_type.*dense.*sparse"),
    ({"obs_mode": "pixels"}, r"obs_mode.*state.*goal"),
    ({"distance_threshold": 0.0}, r"distance_threshold.*\(0, 0.1\]"),
    ({"distance_threshold": 0.5}, r"distance_threshold.*\(0, 0.1\]"),
    ({"precision_bonus": -0.1}, r"precision_bonus.*\[0, 1e\+06\]"),
    ({"smoothness_weight": float("nan")}, r"smoothness_weight.*finite"),
    ({"target_azimuth": 1}, r"target_azimuth must be True or False"),
    ({"kernel_scale": 0.0}, r"kernel_scale.*\(0, 0.1\]"),
    ({"kernel_weight": -1.0}, r"kernel_weight.*\[0, 1e\+06\]"),
    ({"target_azimuth": True, "obs_mode": "goal"}, r"target_azimuth must be False with obs_mode"),
]


@pytest.mark.parametrize(("kwargs", "match"), BAD_KWARGS)
def test_bad_task_keywords_raise_value_error_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(REACH, **kwargs)


# --------------------------------------------------------------------------------------------
# Real clients on the goal observation


def test_flatten_observation_on_the_goal_obs():
    from gymnasium.wrappers import FlattenObservation

    env = FlattenObservation(gym.make(REACH, obs_mode="goal"))
    assert env.observation_space.shape == (23,)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(env.action_space.sample())
    goal = gym.spaces.flatten(
        gym.make(REACH, obs_mode="goal").observation_space,
        gym.make(REACH, obs_mode="goal").reset(seed=0)[0],
    )
    assert np.array_equal(env.reset(seed=0)[0], goal)
    env.close()


def test_sb3_sac_with_her_on_the_goal_obs():
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make(REACH, obs_mode="goal")
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=64,
        buffer_size=1000,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(150)  # one whole 100-step episode for HER, then 50 gradient steps
    assert model.num_timesteps == 150
    buffer = model.replay_buffer
    assert buffer.size() == 150
    samples = buffer.sample(64, env=None)
    assert np.isfinite(samples.rewards.numpy()).all()
    assert (samples.rewards.numpy() <= 0.2 + 1e-9).all()
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    env.close()


def test_sb3_ppo_multi_input_policy_on_the_goal_obs():
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    from stable_baselines3 import PPO

    env = gym.make(REACH, obs_mode="goal")
    model = PPO(
        "MultiInputPolicy",
        env,
        n_steps=128,
        batch_size=64,
        n_epochs=2,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(256)
    assert model.num_timesteps == 256
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs)
    assert action.shape == (6,)
    env.close()


def test_task_config_is_a_frozen_validated_dataclass():
    cfg = ReachConfig(distance_threshold=np.float32(0.01), obs_mode="goal")
    assert cfg.distance_threshold == pytest.approx(0.01) and type(cfg.distance_threshold) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.obs_mode = "state"
    with pytest.raises(ValueError, match=r"reward_type must be one of \('dense', 'sparse'\)"):
        dataclasses.replace(cfg, reward_type=True)
    env = gym.make(REACH, reward_type="sparse")
    assert env.unwrapped.task.config == ReachConfig(reward_type="sparse")
    env.close()
