"""The Gymnasium environments against their spec: RX150Waypoints-v0 and RX150Reach-v0.

Covers registration, the action mapping (absolute and delta), the observation tables in the
class docstrings, the reward terms and the DH episode score, missions, determinism, physics
divergence, vector envs, pickling, constructor validation, and real clients (Gymnasium's and
SB3's env checkers, wrappers, SAC + HER and PPO). Rendering lives in ``test_rendering.py``.

Kept fast for 2 shared cores: short custom missions where the spec allows, pre-sampled actions,
and the 10,000-step stress runs on RX150Reach-v0.
"""

from __future__ import annotations

import functools
import json
import math
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils import seeding
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import rx150_env
from rx150_env.envs.reach import REACH_OBS_LAYOUT
from rx150_env.envs.waypoints import WAYPOINTS_OBS_LAYOUT
from rx150_env.ik import solve_ik
from rx150_env.kinematics import ARM_JOINT_NAMES, ee_position_single
from rx150_env.mission import Mission, load_mission, mission_from_dict, random_mission
from rx150_env.scoring import score_episode

WAYPOINTS = "RX150Waypoints-v0"
REACH = "RX150Reach-v0"
ENV_IDS = (WAYPOINTS, REACH)
#: Every configuration that the checkers must accept: (id, keyword arguments).
CONFIGS = [
    (WAYPOINTS, {"action_mode": "absolute"}),
    (WAYPOINTS, {"action_mode": "delta"}),
    (REACH, {"action_mode": "absolute"}),
    (REACH, {"action_mode": "delta"}),
    (REACH, {"obs_mode": "goal"}),
]
CONFIG_IDS = [f"{i.removeprefix('RX150')}-{'-'.join(map(str, k.values()))}" for i, k in CONFIGS]
GRIPPER_HOME = 0.0195
F32_ATOL = 1e-6  # float32 observations of quantities of order 1 m


def short_mission(duration: float = 1.0) -> Mission:
    """A small reachable 3-waypoint mission (out and back) for quick episodes."""
    return mission_from_dict(
        {
            "name": "short",
            "waypoints": [[0.25, -0.03, 0.25], [0.22, -0.10, 0.20], [0.25, -0.03, 0.25]],
            "times": [0.0, duration / 2, duration],
        }
    )


def gravity_ctrl(env: gym.Env, q: np.ndarray) -> np.ndarray:
    """Servo targets that hold the arm at ``q``: q plus gravity torque / kp (position servos)."""
    u = env.unwrapped
    d = mujoco.MjData(u.model)
    d.qpos[:5] = q
    d.qpos[u.robot.finger_qpos_adr : u.robot.finger_qpos_adr + 2] = (GRIPPER_HOME, -GRIPPER_HOME)
    mujoco.mj_forward(u.model, d)
    return np.append(q + d.qfrc_bias[:5] / u.robot.kp[:5], GRIPPER_HOME)


def tracking_actions(env: gym.Env, lead: float = 0.04) -> np.ndarray:
    """Absolute actions of an IK feed-forward controller for the current Waypoints episode.

    The reference ``lead`` seconds ahead, through IK (warm-started) and gravity compensation.
    Call right after ``reset``.
    """
    u = env.unwrapped
    task = u.task
    ref = u.mission.reference(task.times[1 : task.num_steps + 1] + lead)[0]
    guess = u.data.qpos[:5].copy()
    actions = np.empty((task.num_steps, 6))
    for i, p in enumerate(ref):
        guess = solve_ik(p, q_guess=guess).q
        actions[i] = u.robot.ctrl_to_action(gravity_ctrl(env, guess))
    return actions


def fresh_site_xpos(env: gym.Env) -> np.ndarray:
    """ee_gripper site position for the current qpos (mj_step leaves site_xpos one step stale)."""
    u = env.unwrapped
    d = mujoco.MjData(u.model)
    d.qpos[:] = u.data.qpos
    mujoco.mj_kinematics(u.model, d)
    return d.site("ee_gripper").xpos.copy()


def run_episode(env: gym.Env, seed: int | None, actions: np.ndarray) -> dict:
    """Reset with ``seed`` and step through ``actions`` until the episode ends."""
    obs, info = env.reset(seed=seed)
    out = {"obs": [obs], "rewards": [], "terminated": [], "truncated": [], "infos": [info]}
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["rewards"].append(r)
        out["terminated"].append(term)
        out["truncated"].append(trunc)
        out["infos"].append(info)
        if term or trunc:
            break
    return out


def obs_equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


# --------------------------------------------------------------------------------------------
# Registration and MujocoEnv-style attributes


def test_import_registers_both_ids_with_episode_limits():
    assert set(ENV_IDS) <= set(gym.registry)
    assert gym.spec(WAYPOINTS).max_episode_steps == 3000
    assert gym.spec(REACH).max_episode_steps == 100
    assert rx150_env.ENV_SPECS[WAYPOINTS][1] == 3000
    rx150_env.register_envs()  # idempotent
    env = gym.make(REACH)
    assert env.spec.max_episode_steps == 100
    env.close()


def test_make_with_module_prefix_in_a_fresh_subprocess():
    code = (
        "import json, sys\n"
        "import gymnasium as gym\n"
        "assert 'rx150_env' not in sys.modules\n"
        "env = gym.make('rx150_env:RX150Waypoints-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "print(json.dumps({'steps': env.spec.max_episode_steps, 'shape': list(obs.shape),"
        " 'id': env.spec.id}))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out == {"steps": 3000, "shape": [42], "id": "RX150Waypoints-v0"}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unwrapped_exposes_model_data_frame_skip_and_dt(env_id):
    env = gym.make(env_id)
    u = env.unwrapped
    assert isinstance(u.model, mujoco.MjModel)
    assert isinstance(u.data, mujoco.MjData)
    assert u.frame_skip == 10
    assert u.dt == pytest.approx(0.02, abs=1e-15)
    assert u.metadata["render_fps"] == 50
    assert u.fullpath.is_file()
    env.close()


# --------------------------------------------------------------------------------------------
# Actions


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_action_space_is_a_normalised_float32_box(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    assert space.shape == (6,) and space.dtype == np.float32
    assert np.all(space.low == -1.0) and np.all(space.high == 1.0)
    env.close()


def test_actuator_ranges_are_the_joint_ranges():
    u = gym.make(REACH).unwrapped
    m = u.model
    for i, name in enumerate((*ARM_JOINT_NAMES, "left_finger")):
        # inheritrange="1": the same range, up to the compiler's rounding.
        np.testing.assert_allclose(
            m.actuator_ctrlrange[i], m.jnt_range[m.joint(name).id], rtol=0, atol=1e-12
        )


@pytest.fixture(scope="module")
def reach_absolute():
    env = gym.make(REACH).unwrapped  # no TimeLimit: hypothesis may step it many times
    env.reset(seed=0)
    yield env
    env.close()


@settings(max_examples=60, deadline=None)
@given(action=arrays(np.float64, 6, elements=st.floats(-3.0, 3.0)))
def test_absolute_action_maps_linearly_onto_joint_ranges(reach_absolute, action):
    env = reach_absolute
    lo, hi = env.model.actuator_ctrlrange.T
    env.step(action)
    a = np.clip(action, -1.0, 1.0)
    expected = lo + (a + 1.0) / 2.0 * (hi - lo)
    np.testing.assert_allclose(env.data.ctrl, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_absolute_action_corners(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    lo, hi = env.unwrapped.model.actuator_ctrlrange.T
    for a, expected in ((-np.ones(6), lo), (np.ones(6), hi), (np.zeros(6), (lo + hi) / 2)):
        env.step(a.astype(np.float32))
        np.testing.assert_allclose(env.unwrapped.data.ctrl, expected, rtol=0, atol=1e-12)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_delta_action_adds_to_the_targets_and_clips_at_the_limits(env_id):
    max_delta = 0.2
    env = gym.make(env_id, action_mode="delta", max_delta=max_delta)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    lo, hi = u.model.actuator_ctrlrange.T
    # Arm joints move max_delta rad per unit action; the gripper the same share of pi as a
    # fraction of its 22 mm range (robot.py).
    scale = np.full(6, max_delta)
    scale[5] = max_delta / np.pi * (hi[5] - lo[5])
    rng = np.random.default_rng(1)
    for _ in range(20):
        a = rng.uniform(-1, 1, 6)
        before = u.data.ctrl.copy()
        env.step(a)
        np.testing.assert_allclose(u.data.ctrl, np.clip(before + scale * a, lo, hi), atol=1e-12)
    for sign, limit in ((1.0, hi), (-1.0, lo)):
        for _ in range(40):  # 40 * 0.2 rad > any joint range: saturates
            env.step(np.full(6, sign, dtype=np.float32))
        np.testing.assert_array_equal(u.data.ctrl, limit)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_delta_mode_previous_action_starts_at_zero(env_id):
    env = gym.make(env_id, action_mode="delta")
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs[-6:], np.zeros(6, np.float32))
    a = np.full(6, 0.5)
    _, _, _, _, info = env.step(a)
    w = 0.1 if env_id == WAYPOINTS else 0.05
    assert info["reward_smoothness"] == pytest.approx(-w * float(a @ a), rel=1e-12)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_out_of_range_actions_are_clipped(env_id, kwargs):
    big = np.array([5.0, -7.0, 1.5, -1.01, 100.0, -3.0])
    env_a, env_b = gym.make(env_id, **kwargs), gym.make(env_id, **kwargs)
    env_a.reset(seed=3)
    env_b.reset(seed=3)
    out_a = env_a.step(big)
    out_b = env_b.step(np.clip(big, -1, 1))
    assert obs_equal(out_a[0], out_b[0])
    assert out_a[1:] == out_b[1:]
    np.testing.assert_array_equal(env_a.unwrapped.data.ctrl, env_b.unwrapped.data.ctrl)
    env_a.close()
    env_b.close()


BAD_ACTIONS = [
    (np.array([0.0, np.nan, 0, 0, 0, 0]), "NaN or inf"),
    (np.array([0.0, 0, np.inf, 0, 0, 0]), "NaN or inf"),
    (np.array([-np.inf, 0, 0, 0, 0, 0]), "NaN or inf"),
    (np.zeros(5), r"shape \(6,\).*got shape \(5,\)"),
    (np.zeros(7), r"got shape \(7,\)"),
    (np.zeros((2, 6)), r"got shape \(2, 6\)"),
    (np.zeros((6, 1)), r"got shape \(6, 1\)"),
    (0.5, r"got shape \(\)"),
]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(("action", "match"), BAD_ACTIONS)
def test_bad_actions_raise_value_error_naming_the_problem(env_id, action, match):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)
    with pytest.raises(ValueError, match=match):
        env.unwrapped.step(action)
    env.close()


# --------------------------------------------------------------------------------------------
# Observations


def test_observation_layouts_match_the_spaces():
    assert sum(n for _, n, _ in WAYPOINTS_OBS_LAYOUT) == 42
    assert sum(n for _, n, _ in REACH_OBS_LAYOUT) == 26
    for env_id, shape in ((WAYPOINTS, (42,)), (REACH, (26,))):
        space = gym.make(env_id).observation_space
        assert isinstance(space, gym.spaces.Box)
        assert space.shape == shape and space.dtype == np.float32
    goal = gym.make(REACH, obs_mode="goal").observation_space
    assert isinstance(goal, gym.spaces.Dict)
    assert set(goal.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert goal["observation"].shape == (17,)
    assert goal["achieved_goal"].shape == goal["desired_goal"].shape == (3,)
    assert all(s.dtype == np.float32 for s in goal.spaces.values())


def check_common_entries(env: gym.Env, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
    """Check indices 0-13 and the trailing previous action; return the DH ee position."""
    u = env.unwrapped
    d = u.data
    f32 = np.float32
    assert obs.dtype == np.float32
    assert np.array_equal(obs[0:5], d.qpos[:5].astype(f32))
    assert np.array_equal(obs[5:10], d.qvel[:5].astype(f32))
    assert obs[10] == f32(d.qpos[u.robot.finger_qpos_adr])
    ee = np.array(ee_position_single(d.qpos[:5]))
    assert np.array_equal(obs[11:14], ee.astype(f32))
    np.testing.assert_allclose(obs[11:14], fresh_site_xpos(env), rtol=0, atol=F32_ATOL)
    assert np.array_equal(obs[-6:], np.clip(action, -1, 1).astype(f32))
    return ee


def test_waypoints_observation_means_what_the_table_says():
    env = gym.make(WAYPOINTS)
    obs, info = env.reset(seed=7)
    u = env.unwrapped
    m = u.mission
    assert m == load_mission("seed")
    rng = np.random.default_rng(0)
    action = u.robot.ctrl_to_action(u.data.ctrl)
    t = 0.0
    steps = 0
    while True:
        assert env.observation_space.contains(obs)
        ee = check_common_entries(env, obs, action)
        pos, vel, _ = m.reference(t)
        np.testing.assert_allclose(obs[14:17], pos, atol=F32_ATOL)
        np.testing.assert_allclose(obs[17:20], vel, atol=F32_ATOL)
        np.testing.assert_allclose(obs[20:23], pos - ee, atol=F32_ATOL)
        for i, lead in enumerate((0.1, 0.2, 0.3)):
            ahead = m.reference(t + lead)[0]
            np.testing.assert_allclose(obs[23 + 3 * i : 26 + 3 * i], ahead - ee, atol=F32_ATOL)
        nxt = next((i for i, tw in enumerate(m.times) if tw > t), m.num_waypoints - 1)
        np.testing.assert_allclose(obs[32:35], m.waypoints[nxt] - ee, atol=F32_ATOL)
        assert obs[35] == pytest.approx(t / m.duration, abs=1e-6)
        if steps % 50 == 0:  # a new random action now and then: moving, but not only jitter
            action = rng.uniform(-1, 1, 6)
        obs, _, term, trunc, info = env.step(action)
        steps += 1
        t = info["time"]
        assert t == pytest.approx(steps * u.dt, abs=1e-12)
        if term or trunc:
            break
    check_common_entries(env, obs, action)
    assert steps == 550 and obs[35] > 1.0  # settling after the mission: phase exceeds 1
    env.close()


def test_reach_state_observation_means_what_the_table_says():
    env = gym.make(REACH)
    obs, _ = env.reset(seed=11)
    u = env.unwrapped
    action = u.robot.ctrl_to_action(u.data.ctrl)
    rng = np.random.default_rng(2)
    for step in range(100):
        assert env.observation_space.contains(obs)
        ee = check_common_entries(env, obs, action)
        assert np.array_equal(obs[14:17], u.target.astype(np.float32))
        np.testing.assert_allclose(obs[17:20], u.target - ee, atol=F32_ATOL)
        if step % 20 == 0:
            action = rng.uniform(-1, 1, 6)
        obs, _, term, trunc, _ = env.step(action)
        assert not term
    assert trunc
    env.close()


def test_reach_goal_observation_is_the_state_vector_split():
    state_env, goal_env = gym.make(REACH), gym.make(REACH, obs_mode="goal")
    s, _ = state_env.reset(seed=5)
    g, _ = goal_env.reset(seed=5)
    rng = np.random.default_rng(3)
    keep = np.r_[0:11, 20:26]
    for _ in range(30):
        assert goal_env.observation_space.contains(g)
        assert np.array_equal(g["observation"], s[keep])
        assert np.array_equal(g["achieved_goal"], s[11:14])
        assert np.array_equal(g["desired_goal"], s[14:17])
        a = rng.uniform(-1, 1, 6)
        s, *_ = state_env.step(a)
        g, *_ = goal_env.step(a)
    state_env.close()
    goal_env.close()


# --------------------------------------------------------------------------------------------
# Rewards and the episode score

WAYPOINT_TERMS = ("tracking", "precision", "smoothness", "joint_limit", "waypoint")
SCORE_KEYS = {
    "rms_error_m",
    "max_error_m",
    "waypoint_errors_m",
    "waypoints_reached",
    "lag_s",
    "success",
}


@pytest.fixture(scope="module")
def tracked_seed_episode():
    """One seed-mission episode under the IK controller, with the test's own joint log."""
    env = gym.make(WAYPOINTS)
    env.reset(seed=0)
    actions = tracking_actions(env)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    qlog = [u.data.qpos[:5].copy()]
    steps = []
    prev = u.robot.ctrl_to_action(u.data.ctrl)
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        qlog.append(u.data.qpos[:5].copy())
        steps.append((obs, r, term, trunc, info, np.clip(a, -1, 1), prev, u.data.qpos[:5].copy()))
        prev = np.clip(a, -1, 1)
        if term or trunc:
            break
    yield env, steps, np.array(qlog)
    env.close()


def test_waypoints_reward_terms_sum_to_the_reward(tracked_seed_episode):
    env, steps, _ = tracked_seed_episode
    u = env.unwrapped
    m = u.mission
    lo, hi = u.robot.joint_low, u.robot.joint_high
    for _, r, _, _, info, a, prev, q in steps:
        terms = {f"reward_{n}": info[f"reward_{n}"] for n in WAYPOINT_TERMS}
        assert r == pytest.approx(sum(terms.values()), rel=1e-12, abs=1e-12)
        d = info["tracking_error"]
        ee = np.array(ee_position_single(q))
        assert d == pytest.approx(np.linalg.norm(ee - m.reference(info["time"])[0]), abs=1e-9)
        assert terms["reward_tracking"] == pytest.approx(-10.0 * d, rel=1e-12)
        assert terms["reward_precision"] == pytest.approx(0.5 * math.exp(-((d / 0.005) ** 2)))
        assert terms["reward_smoothness"] == pytest.approx(-0.1 * float((a - prev) @ (a - prev)))
        depth = np.maximum(lo + 0.05 - q, 0) + np.maximum(q - (hi - 0.05), 0)
        assert terms["reward_joint_limit"] == pytest.approx(-depth.sum() / 0.05, abs=1e-12)
        assert terms["reward_waypoint"] in (0.0, 5.0)


def test_waypoints_tracking_error_every_step_and_score_on_the_last(tracked_seed_episode):
    env, steps, qlog = tracked_seed_episode
    u = env.unwrapped
    assert len(steps) == 550
    for _, _, term, trunc, info, *_ in steps[:-1]:
        assert not term and not trunc
        assert "tracking_error" in info and "episode_score" not in info
    _, _, term, trunc, info, *_ = steps[-1]
    assert trunc and not term
    score = info["episode_score"]
    assert SCORE_KEYS <= set(score)
    assert info["is_success"] == score["success"]
    assert len(score["waypoint_errors_m"]) == u.mission.num_waypoints == 5
    # The IK controller tracks closely but misses the fast return to waypoint 5.
    assert score["waypoints_reached"] >= 4
    assert score["rms_error_m"] < 0.005 and abs(score["lag_s"]) < 0.05
    assert score["max_error_m"] >= max(s[4]["tracking_error"] for s in steps) - 1e-12


def test_episode_score_is_the_dh_score_of_the_logged_joints(tracked_seed_episode):
    env, steps, qlog = tracked_seed_episode
    u = env.unwrapped
    info = steps[-1][4]
    # The env's own log, and an independent log of data.qpos taken by this test.
    n = len(steps)
    env_log = score_episode(u.task.times[: n + 1], u.task.joint_log[: n + 1], u.mission)
    assert env_log.to_dict() == info["episode_score"]
    times = np.arange(n + 1) * u.dt
    own = score_episode(times, qlog, u.mission, tolerance_m=0.005)
    assert own.to_dict() == info["episode_score"]
    # Each waypoint after t = 0 pays its bonus exactly when the score counts it as reached.
    bonus = sum(s[4]["reward_waypoint"] for s in steps)
    reached_later = sum(e <= 0.005 for e in own.waypoint_errors_m[1:])
    assert bonus == 5.0 * reached_later


def test_waypoints_success_on_an_easy_mission():
    env = gym.make(WAYPOINTS, mission=short_mission(3.0), settle_time=0.5)
    env.reset(seed=0)
    actions = tracking_actions(env)
    out = run_episode(env, 0, actions)
    info = out["infos"][-1]
    assert out["truncated"][-1] and len(out["rewards"]) == 175
    assert info["is_success"] is True and info["episode_score"]["success"] is True
    assert info["episode_score"]["waypoints_reached"] == 3
    assert sum(i["reward_waypoint"] for i in out["infos"][1:]) == 10.0  # waypoints 2 and 3
    env.close()


def test_waypoints_joint_limit_penalty_near_a_limit():
    env = gym.make(WAYPOINTS, mission=short_mission(), reset_noise_scale=0.0)
    env.reset(seed=0)
    a = np.zeros(6)
    a[0] = 1.0  # waist target at its upper limit (just under +pi)
    for _ in range(40):
        _, _, _, _, info = env.step(a)
    q = env.unwrapped.data.qpos[0]
    high = env.unwrapped.model.jnt_range[0, 1]
    assert q > high - 0.05
    assert info["reward_joint_limit"] == pytest.approx(-(q - (high - 0.05)) / 0.05, rel=1e-9)
    env.close()


def reach_hold_action(env: gym.Env) -> np.ndarray:
    u = env.unwrapped
    q = solve_ik(u.target, q_guess=u.data.qpos[:5]).q
    return u.robot.ctrl_to_action(gravity_ctrl(env, q))


def test_reach_dense_reward_bonuses_and_success_within_5_mm():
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


def test_reach_sparse_reward():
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


def test_reach_state_mode_has_no_compute_reward():
    # SB3's check_env treats any env with compute_reward as a GoalEnv.
    assert not hasattr(gym.make(REACH).unwrapped, "compute_reward")


@pytest.mark.parametrize("reward_type", ["dense", "sparse"])
def test_goal_compute_reward_equals_the_step_reward_single_and_batched(reward_type):
    env = gym.make(REACH, obs_mode="goal", reward_type=reward_type)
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
    expected_distance = 0.2 if reward_type == "dense" else 0.0
    np.testing.assert_allclose(relabelled, expected_distance + smooth, rtol=0, atol=1e-12)
    env.close()


# --------------------------------------------------------------------------------------------
# Missions and episode length


def count_steps(env: gym.Env, seed: int = 0) -> tuple[int, dict]:
    env.reset(seed=seed)
    a = np.zeros(6, dtype=np.float32)
    n = 0
    while True:
        _, _, term, trunc, info = env.step(a)
        n += 1
        assert not term
        if trunc:
            return n, info


def test_seed_mission_is_the_default_and_lasts_550_steps():
    env = gym.make(WAYPOINTS)  # with the registered TimeLimit (3000) around it
    _, info = env.reset(seed=0)
    assert info["mission"] == "seed" and 0 <= info["tracking_error"] < 0.01
    n, info = count_steps(env)
    assert env.unwrapped.mission == load_mission("seed")
    assert n == 550 and "episode_score" in info and info["time"] == pytest.approx(11.0)
    env.close()


def test_random_missions_come_from_np_random_and_change_every_reset():
    env = gym.make(WAYPOINTS, mission="random")
    env.reset(seed=5)
    first = env.unwrapped.mission
    assert first == random_mission(seeding.np_random(5)[0])  # the first draw after seeding
    env.reset()
    second = env.unwrapped.mission
    env.reset()
    third = env.unwrapped.mission
    assert first != second and second != third and third != first
    env.reset(seed=5)
    assert env.unwrapped.mission == first
    env.close()


def test_random_mission_episode_length_follows_the_mission():
    env = gym.make(WAYPOINTS, mission="random", settle_time=0.2)
    n, info = count_steps(env, seed=9)
    m = env.unwrapped.mission
    assert n == int(math.ceil((m.duration + 0.2) / 0.02 - 1e-9))
    assert info["time"] == pytest.approx(n * 0.02)
    env.close()


def test_yaml_mission_path(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(
        "name: tiny\n"
        "description: out and back\n"
        "waypoints: [[0.25, -0.03, 0.25], [0.2, -0.1, 0.2], [0.25, -0.03, 0.25]]\n"
        "times: [0.0, 1.0, 2.0]\n"
    )
    for mission in (path, str(path)):
        env = gym.make(WAYPOINTS, mission=mission)
        n, info = count_steps(env)
        assert env.unwrapped.mission == load_mission(path)
        assert env.unwrapped.mission.name == "tiny"
        assert n == 150  # (2 s mission + 1 s settle) / 20 ms
        assert len(info["episode_score"]["waypoint_errors_m"]) == 3
        env.close()


def test_mission_object_and_settle_time():
    mission = short_mission(2.0)
    env = gym.make(WAYPOINTS, mission=mission, settle_time=0.5)
    n, _ = count_steps(env)
    assert env.unwrapped.mission == mission
    assert n == 125
    env.close()
    env = gym.make(WAYPOINTS, mission=mission, settle_time=0.0)
    assert count_steps(env)[0] == 100
    env.close()


# --------------------------------------------------------------------------------------------
# Reliability: checkers, determinism, stress, divergence


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_sb3_check_env_passes_without_warnings(env_id, kwargs):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_make_reset_step_close_emit_no_warnings(env_id, kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        for _ in range(3):
            env.step(env.action_space.sample())
        env.close()


DETERMINISM = [
    (WAYPOINTS, {}),
    (WAYPOINTS, {"mission": "random", "action_mode": "delta"}),
    (REACH, {}),
    (REACH, {"obs_mode": "goal", "reward_type": "sparse"}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), DETERMINISM)
def test_same_seed_and_actions_give_bit_identical_episodes(env_id, kwargs):
    actions = np.random.default_rng(0).uniform(-1, 1, (1000, 6)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(env_id, **kwargs)
        runs.append(run_episode(env, 1234, actions))
        env.close()
    # ... and again on the first env's twin after other episodes: reset(seed) re-seeds fully.
    env = gym.make(env_id, **kwargs)
    run_episode(env, 99, actions[:50])
    runs.append(run_episode(env, 1234, actions))
    env.close()
    a = runs[0]
    assert a["truncated"][-1]
    if env_id == WAYPOINTS:
        assert "episode_score" in a["infos"][-1]
    for b in runs[1:]:
        assert len(a["obs"]) == len(b["obs"])
        assert all(obs_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
        assert a["rewards"] == b["rewards"]
        assert a["terminated"] == b["terminated"] and a["truncated"] == b["truncated"]
        assert a["infos"] == b["infos"]


def test_different_seeds_differ():
    # Random missions.
    env = gym.make(WAYPOINTS, mission="random")
    o1, _ = env.reset(seed=1)
    m1 = env.unwrapped.mission
    o2, _ = env.reset(seed=2)
    assert env.unwrapped.mission != m1 and not np.array_equal(o1, o2)
    env.close()
    # Reset noise on the fixed seed mission: only the start joints differ.
    env = gym.make(WAYPOINTS)
    q = [env.reset(seed=s)[0][:5] for s in (1, 2)]
    assert not np.array_equal(q[0], q[1])
    assert np.abs(q[0] - q[1]).max() <= 2 * 0.003 + 1e-7
    env.close()
    env = gym.make(WAYPOINTS, reset_noise_scale=0.0)
    assert np.array_equal(env.reset(seed=1)[0], env.reset(seed=2)[0])
    env.close()
    # Reach: targets and start noise.
    env = gym.make(REACH)
    r1, _ = env.reset(seed=1)
    r2, _ = env.reset(seed=2)
    assert not np.array_equal(r1[14:17], r2[14:17]) and not np.array_equal(r1[:5], r2[:5])
    env.close()


def extreme_actions(pattern: str, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if pattern == "uniform":
        return rng.uniform(-1, 1, (n, 6)).astype(np.float32)
    # Bang-bang: each actuator jumps between its two limits every 2-6 steps, phases shuffled.
    period = rng.integers(2, 7, 6)
    phase = rng.integers(0, 6, 6)
    k = np.arange(n)[:, None]
    return np.where(((k + phase) // period) % 2 == 0, 1.0, -1.0).astype(np.float32)


def stress(env: gym.Env, actions: np.ndarray) -> tuple[int, int]:
    """Step through ``actions``, resetting at episode ends; (episodes, physics errors)."""
    space = env.observation_space
    obs, _ = env.reset(seed=0)
    obs_log = np.empty((len(actions), *space.shape), dtype=np.float32)
    rewards = np.empty(len(actions))
    episodes = errors = 0
    for i, a in enumerate(actions):
        obs, rewards[i], term, trunc, info = env.step(a)
        obs_log[i] = obs
        if term:
            assert "physics_error" in info, info
            errors += 1
        if term or trunc:
            episodes += 1
            obs, _ = env.reset()
    assert np.isfinite(obs_log).all(), "non-finite observation"
    assert np.isfinite(rewards).all(), "non-finite reward"
    assert space.contains(obs_log.min(axis=0)) and space.contains(obs_log.max(axis=0))
    return episodes, errors


@pytest.mark.parametrize("pattern", ["bang_bang", "uniform"])
def test_extreme_actions_for_10000_steps_stay_finite(pattern):
    env = gym.make(REACH)
    episodes, errors = stress(env, extreme_actions(pattern, 10_000))
    assert episodes >= 100 - errors
    env.close()


@pytest.mark.parametrize("action_mode", ["absolute", "delta"])
def test_extreme_actions_on_waypoints(action_mode):
    env = gym.make(WAYPOINTS, mission=short_mission(0.5), settle_time=0.1, action_mode=action_mode)
    episodes, _ = stress(env, extreme_actions("bang_bang", 1500, seed=1))
    assert episodes >= 1500 // 30 - 1
    env.close()


def _huge_qvel(env):
    env.unwrapped.data.qvel[:] = 1e12


def _large_qvel(env):
    env.unwrapped.data.qvel[:] = 1e7


def _nan_qvel(env):
    env.unwrapped.data.qvel[2] = np.nan


def _nan_qpos(env):
    env.unwrapped.data.qpos[1] = np.nan


def _huge_timestep(env):
    env.unwrapped.model.opt.timestep = 1.0


DIVERGENCES = {
    "huge_qvel": _huge_qvel,
    "large_qvel": _large_qvel,
    "nan_qvel": _nan_qvel,
    "nan_qpos": _nan_qpos,
    "huge_timestep": _huge_timestep,
}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("how", list(DIVERGENCES))
def test_forced_divergence_terminates_cleanly(env_id, how):
    env = gym.make(env_id)
    u = env.unwrapped
    timestep = u.model.opt.timestep
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(6, dtype=np.float32))
    DIVERGENCES[how](env)
    # A broken state fails at once; a huge timestep may take a few steps to blow up (MuJoCo 3.x
    # needs three at 1 s), and until then every observation must stay finite.
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.ones(6, dtype=np.float32))
        assert np.isfinite(obs).all()
        if term:
            break
    assert term and not trunc
    assert isinstance(info["physics_error"], str) and "diverged" in info["physics_error"]
    assert info["is_success"] is False
    assert np.isfinite(obs).all() and env.observation_space.contains(obs)
    assert r == 0.0
    assert np.isfinite(u.data.qpos).all() and np.isfinite(u.data.qvel).all()
    # The env recovers on reset.
    u.model.opt.timestep = timestep
    env.reset(seed=0)
    obs, r, term, _, info = env.step(np.zeros(6, dtype=np.float32))
    assert not term and "physics_error" not in info and np.isfinite(obs).all()
    env.close()


# --------------------------------------------------------------------------------------------
# Vector envs, close, pickling


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_make_vec(env_id, mode):
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
    obs, infos = venv.reset(seed=[1, 2])
    assert obs.shape == (2, *gym.make(env_id).observation_space.shape)
    assert not np.array_equal(obs[0], obs[1])
    for _ in range(5):
        obs, rewards, term, trunc, infos = venv.step(venv.action_space.sample())
    assert np.isfinite(obs).all() and rewards.shape == (2,) and np.isfinite(rewards).all()
    assert not term.any()
    venv.close()
    venv.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_subproc_vec_env(env_id):
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # The children import the package through the id's module prefix.
    venv = SubprocVecEnv([functools.partial(gym.make, f"rx150_env:{env_id}")] * 2)
    venv.seed(0)
    obs = venv.reset()
    actions = np.stack([venv.action_space.sample() for _ in range(2)])
    for _ in range(5):
        obs, rewards, dones, infos = venv.step(actions)
    assert obs.shape == (2, *venv.observation_space.shape) and np.isfinite(obs).all()
    assert rewards.shape == (2,) and not dones.any()
    assert venv.get_attr("frame_skip") == [10, 10]
    venv.close()
    venv.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_close_twice_is_safe(env_id):
    env = gym.make(env_id)
    env.close()
    env.close()
    env = gym.make(env_id)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    env.close()
    env.close()
    env.unwrapped.close()


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_env_pickles_and_the_copy_continues_identically(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=8)
    for _ in range(5):
        env.step(env.action_space.sample())
    copy = pickle.loads(pickle.dumps(env))
    assert copy.unwrapped is not env.unwrapped
    actions = np.random.default_rng(1).uniform(-1, 1, (10, 6))
    for a in actions:
        out_a, out_b = env.step(a), copy.step(a)
        assert obs_equal(out_a[0], out_b[0]) and out_a[1:] == out_b[1:]
    # The copy owns its own MjData and random generator.
    copy.unwrapped.data.qpos[0] += 0.1
    assert env.unwrapped.data.qpos[0] != copy.unwrapped.data.qpos[0]
    assert copy.reset()[0] is not None
    env.close()
    copy.close()


# --------------------------------------------------------------------------------------------
# Constructor validation

NOT_MJCF = "not_mjcf"
NOT_RX150 = "not_rx150"
BAD_KWARGS = [
    (WAYPOINTS, {"frame_skip": 0}, r"frame_skip.*\[1, 1000\]"),
    (REACH, {"frame_skip": 2.5}, r"frame_skip.*\[1, 1000\]"),
    (WAYPOINTS, {"action_mode": "velocity"}, r"action_mode.*absolute.*delta"),
    (REACH, {"max_delta": 0.0}, r"max_delta.*\(0, 1\]"),
    (WAYPOINTS, {"max_delta": 1.5}, r"max_delta.*\(0, 1\]"),
    (REACH, {"render_mode": "rgb"}, r"render_mode.*rgb_array"),
    (WAYPOINTS, {"width": 0}, r"width.*\[1, 4096\]"),
    (REACH, {"height": 5000}, r"height.*\[1, 4096\]"),
    (REACH, {"width": 64.0}, r"width.*\[1, 4096\]"),
    (WAYPOINTS, {"camera_name": "top"}, r"camera_name.*front"),
    (WAYPOINTS, {"mission": 42}, r"mission.*'seed', 'random', a YAML path or a Mission"),
    (WAYPOINTS, {"mission": "no_such_mission.yaml"}, r"mission.*named mission.*YAML file"),
    (WAYPOINTS, {"settle_time": -1.0}, r"settle_time.*\[0, 10\]"),
    (WAYPOINTS, {"settle_time": 11}, r"settle_time.*\[0, 10\]"),
    (WAYPOINTS, {"waypoint_tolerance": 0.0}, r"waypoint_tolerance.*\(0, 0.1\]"),
    (WAYPOINTS, {"tracking_weight": -1.0}, r"tracking_weight.*>= 0"),
    (WAYPOINTS, {"precision_weight": float("nan")}, r"precision_weight.*>= 0"),
    (WAYPOINTS, {"smoothness_weight": "0.1"}, r"smoothness_weight.*>= 0"),
    (WAYPOINTS, {"joint_limit_weight": float("inf")}, r"joint_limit_weight.*>= 0"),
    (WAYPOINTS, {"waypoint_bonus": -5}, r"waypoint_bonus.*>= 0"),
    (WAYPOINTS, {"reset_noise_scale": -0.1}, r"reset_noise_scale.*\[0, 0.5\]"),
    (REACH, {"reset_noise_scale": 1.0}, r"reset_noise_scale.*\[0, 0.5\]"),
    (REACH, {"reward_type": "shaped"}, r"reward_type.*dense.*sparse"),
    (REACH, {"obs_mode": "pixels"}, r"obs_mode.*state.*goal"),
    (REACH, {"distance_threshold": 0.0}, r"distance_threshold.*\(0, 0.1\]"),
    (REACH, {"distance_threshold": 0.5}, r"distance_threshold.*\(0, 0.1\]"),
    (REACH, {"precision_bonus": -0.1}, r"precision_bonus.*>= 0"),
    (REACH, {"smoothness_weight": float("nan")}, r"smoothness_weight.*>= 0"),
    (REACH, {"xml_file": "/no/such/scene.xml"}, r"xml_file.*does not exist"),
    (WAYPOINTS, {"xml_file": NOT_MJCF}, r"xml_file.*not a valid MJCF"),
    (REACH, {"xml_file": NOT_RX150}, r"xml_file.*not an RX150 model.*waist"),
]


# gym.make itself warns about an unknown render_mode before the constructor raises.
@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes:UserWarning")
@pytest.mark.parametrize(("env_id", "kwargs", "match"), BAD_KWARGS)
def test_bad_constructor_values_raise_value_error(env_id, kwargs, match, tmp_path):
    if kwargs.get("xml_file") == NOT_MJCF:
        kwargs = {"xml_file": tmp_path / "bad.xml"}
        kwargs["xml_file"].write_text("this is not XML")
    elif kwargs.get("xml_file") == NOT_RX150:
        kwargs = {"xml_file": tmp_path / "pendulum.xml"}
        kwargs["xml_file"].write_text(
            '<mujoco><worldbody><body><joint name="hinge"/><geom size="0.1"/></body>'
            "</worldbody></mujoco>"
        )
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_unknown_keyword_is_rejected():
    with pytest.raises(TypeError, match="unexpected keyword argument 'mision'"):
        gym.make(WAYPOINTS, mision="seed")


# --------------------------------------------------------------------------------------------
# Real clients: Gymnasium's utilities and wrappers, SB3's algorithms


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_check_mujoco_reset_state(env_id, kwargs):
    from gymnasium.envs.mujoco.utils import check_mujoco_reset_state

    env = gym.make(env_id, **kwargs)
    check_mujoco_reset_state(env)
    env.close()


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


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_normalize_observation(env_id):
    from gymnasium.wrappers import NormalizeObservation

    env = NormalizeObservation(gym.make(env_id))
    env.reset(seed=0)
    for _ in range(50):
        obs, r, *_ = env.step(env.action_space.sample())
        assert np.isfinite(obs).all() and obs.dtype == np.float32
    assert env.obs_rms.count > 50
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_episode_statistics(env_id):
    from gymnasium.wrappers import RecordEpisodeStatistics

    kwargs = {"mission": short_mission(0.6), "settle_time": 0.2} if env_id == WAYPOINTS else {}
    env = RecordEpisodeStatistics(gym.make(env_id, **kwargs))
    out = run_episode(env, 0, np.zeros((200, 6), dtype=np.float32))
    info = out["infos"][-1]
    steps = len(out["rewards"])
    assert steps == (40 if env_id == WAYPOINTS else 100)
    assert info["episode"]["l"] == steps
    assert info["episode"]["r"] == pytest.approx(sum(out["rewards"]))
    env.close()


def test_sb3_sac_with_her_on_the_goal_obs():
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
    model.learn(300)
    assert model.num_timesteps == 300
    buffer = model.replay_buffer
    assert buffer.size() == 300
    samples = buffer.sample(64, env=None)
    assert np.isfinite(samples.rewards.numpy()).all()
    assert (samples.rewards.numpy() <= 0.2 + 1e-9).all()
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    env.close()


def test_sb3_ppo_multi_input_policy_on_the_goal_obs():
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


def test_stepping_past_the_end_of_the_mission_says_reset():
    env = gym.make(WAYPOINTS).unwrapped
    env.reset(seed=0)
    for _ in range(env.task.num_steps):
        env.step(np.zeros(6, dtype=np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6, dtype=np.float32))
