"""``RX150Waypoints-v0``: the observation table, the reward terms, the DH episode score,
missions and episode length, and its constructor keywords."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import (
    F32_ATOL,
    WAYPOINTS,
    fresh_site_xpos,
    obs_equal,
    run_episode,
    short_mission,
    tracking_actions,
)
from gymnasium.utils import seeding

from rx150_env.arm.kinematics import ee_position_single
from rx150_env.envs.tasks.waypoints import (
    WAYPOINTS_OBS_LAYOUT,
    WAYPOINTS_TASK_LAYOUT,
    WaypointsConfig,
)
from rx150_env.missions.mission import load_mission, mission_from_dict, random_mission
from rx150_env.missions.scoring import score_episode

# --------------------------------------------------------------------------------------------
# Observations


def test_observation_layout_is_the_documented_table():
    assert WAYPOINTS_OBS_LAYOUT.size == 42
    assert [(s, n) for s, n, _, _ in WAYPOINTS_OBS_LAYOUT.table()] == [
        ("0-4", "joint_pos"),
        ("5-9", "joint_vel"),
        ("10", "gripper_pos"),
        ("11-13", "ee_pos"),
        ("14-16", "ref_pos"),
        ("17-19", "ref_vel"),
        ("20-22", "ref_minus_ee"),
        ("23-31", "lookahead_minus_ee"),
        ("32-34", "next_waypoint_minus_ee"),
        ("35", "phase"),
        ("36-41", "prev_action"),
    ]
    env = gym.make(WAYPOINTS)
    assert env.unwrapped.obs_layout == WAYPOINTS_OBS_LAYOUT
    assert env.unwrapped.task.obs_layout == WAYPOINTS_TASK_LAYOUT
    assert env.observation_space.shape == (42,)
    delta = gym.make(WAYPOINTS, action_mode="delta").unwrapped.obs_layout
    assert delta.names == (*WAYPOINTS_OBS_LAYOUT.names, "servo_target")
    # The table in the class docstring names every block.
    doc = type(env.unwrapped).__doc__
    assert all(f"| {name} |" in doc for name in delta.names)


def test_observation_means_what_the_table_says():
    env = gym.make(WAYPOINTS)
    obs, info = env.reset(seed=7)
    u = env.unwrapped
    L = u.obs_layout
    m = u.mission
    assert m == load_mission("seed")
    rng = np.random.default_rng(0)
    action = u.robot.ctrl_to_action(u.data.ctrl)
    t = 0.0
    steps = 0
    f32 = np.float32
    while True:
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
        pos, vel, _ = m.reference(t)
        np.testing.assert_allclose(o["ref_pos"], pos, atol=F32_ATOL)
        np.testing.assert_allclose(o["ref_vel"], vel, atol=F32_ATOL)
        np.testing.assert_allclose(o["ref_minus_ee"], pos - ee, atol=F32_ATOL)
        for i, lead in enumerate((0.1, 0.2, 0.3)):
            ahead = m.reference(t + lead)[0]
            got = o["lookahead_minus_ee"][3 * i : 3 * i + 3]
            np.testing.assert_allclose(got, ahead - ee, atol=F32_ATOL)
        nxt = next((i for i, tw in enumerate(m.times) if tw > t), m.num_waypoints - 1)
        np.testing.assert_allclose(
            o["next_waypoint_minus_ee"], m.waypoints[nxt] - ee, atol=F32_ATOL
        )
        assert o["phase"][0] == pytest.approx(t / m.duration, abs=1e-6)
        if steps % 50 == 0:  # a new random action now and then: moving, but not only jitter
            action = rng.uniform(-1, 1, 6)
        obs, _, term, trunc, info = env.step(action)
        steps += 1
        t = info["time"]
        assert t == pytest.approx(steps * u.dt, abs=1e-12)
        if term or trunc:
            break
    assert steps == 550 and obs[L["phase"]][0] > 1.0  # settling after the mission: phase > 1
    env.close()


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


def test_reward_terms_sum_to_the_reward(tracked_seed_episode):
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


def test_tracking_error_every_step_and_score_on_the_last(tracked_seed_episode):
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


def test_success_on_an_easy_mission():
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


def test_waypoint_bonus_is_paid_at_the_step_nearest_the_waypoint_time():
    """Off the 20 ms grid, the bonus goes to the sample nearest where the score measures."""
    # Waypoint 2 at 1.509 s: nearest step 75 (1.50 s), not 76 (the first step after it).
    mission = mission_from_dict(
        {
            "name": "off-grid",
            "waypoints": short_mission().waypoints.tolist(),
            "times": [0.0, 1.509, 3.0],
        }
    )
    env = gym.make(WAYPOINTS, mission=mission, settle_time=0.5)
    assert env.unwrapped.task.wp_step.tolist() == [0, 75, 150]
    env.reset(seed=0)
    out = run_episode(env, 0, tracking_actions(env))
    paid = [k for k, i in enumerate(out["infos"][1:], start=1) if i["reward_waypoint"]]
    score = out["infos"][-1]["episode_score"]
    assert paid == [75, 150] and score["waypoints_reached"] == 3
    for k, t in zip(paid, mission.times[1:], strict=True):
        assert abs(k * 0.02 - t) <= 0.01
    env.close()


def test_joint_limit_penalty_near_a_limit():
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


def test_random_mission_episodes_are_bit_identical_for_a_seed():
    actions = np.random.default_rng(0).uniform(-1, 1, (3000, 6)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = gym.make(WAYPOINTS, mission="random", action_mode="delta")
        runs.append(run_episode(env, 1234, actions))
        env.close()
    a, b = runs
    assert a["truncated"][-1] and "episode_score" in a["infos"][-1]
    assert all(obs_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
    assert a["rewards"] == b["rewards"] and a["infos"] == b["infos"]


def test_different_seeds_differ():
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


def test_stepping_past_the_end_of_the_mission_says_reset():
    env = gym.make(WAYPOINTS).unwrapped
    env.reset(seed=0)
    for _ in range(env.task.num_steps):
        env.step(np.zeros(6, dtype=np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6, dtype=np.float32))


# --------------------------------------------------------------------------------------------
# Constructor keywords of the task

BAD_KWARGS = [
    ({"mission": 42}, r"mission.*'seed', 'random', a YAML path or a Mission"),
    ({"mission": "no_such_mission.yaml"}, r"mission.*named mission.*YAML file"),
    ({"settle_time": -1.0}, r"settle_time.*\[0, 10\]"),
    ({"settle_time": 11}, r"settle_time.*\[0, 10\]"),
    ({"waypoint_tolerance": 0.0}, r"waypoint_tolerance.*\(0, 0.1\]"),
    ({"tracking_weight": -1.0}, r"tracking_weight.*\[0, 1e\+06\]"),
    ({"precision_weight": float("nan")}, r"precision_weight.*finite"),
    ({"smoothness_weight": "0.1"}, r"smoothness_weight.*a number"),
    ({"joint_limit_weight": float("inf")}, r"joint_limit_weight.*finite"),
    ({"waypoint_bonus": -5}, r"waypoint_bonus.*\[0, 1e\+06\]"),
    ({"reset_noise_scale": -0.1}, r"reset_noise_scale.*\[0, 0.5\]"),
    ({"failure_penalty": -1.0}, r"failure_penalty.*\[0, 1e\+06\]"),
    ({"mission": short_mission(59.5)}, r"beyond the registered limit of 3000 steps"),
]


@pytest.mark.parametrize(("kwargs", "match"), BAD_KWARGS)
def test_bad_task_keywords_raise_value_error_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(WAYPOINTS, **kwargs)


def test_task_config_is_a_frozen_validated_dataclass():
    cfg = WaypointsConfig(settle_time=np.float32(0.5), tracking_weight=np.array(3))
    assert cfg == WaypointsConfig(settle_time=0.5, tracking_weight=3.0)
    assert type(cfg.settle_time) is float and type(cfg.tracking_weight) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.settle_time = 2.0
    with pytest.raises(ValueError, match=r"waypoint_bonus.*\[0, 1e\+06\]"):
        dataclasses.replace(cfg, waypoint_bonus=1e308)
    env = gym.make(WAYPOINTS, settle_time=0.5, tracking_weight=3)
    assert env.unwrapped.task.config == cfg
    env.close()
