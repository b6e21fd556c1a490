"""The joint-space recipe options of ``RX150Waypoints-v0``: the IK reference blocks, relative
actions, reference state initialisation, early termination (and its curriculum), the
millimetre reward kernel; and that the batched env gives the same episodes."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import F32_ATOL, REACH, WAYPOINTS, short_mission
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import ee_position_single
from rx150_env.envs.tasks.waypoints import JOINT_REFERENCE_LAYOUT, WAYPOINTS_OBS_LAYOUT
from rx150_env.errors import ConfigError
from rx150_env.rl.training import curriculum_bound, eval_kwargs, validate_config

JOINT_KW = {"joint_reference": True, "action_mode": "relative", "max_delta": 0.15}


def _make(**kw):
    return gym.make(WAYPOINTS, **kw)


def test_joint_reference_blocks_shapes_and_values():
    env = _make(joint_reference=True)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    lay = u.obs_layout
    assert obs.shape == (WAYPOINTS_OBS_LAYOUT.size + JOINT_REFERENCE_LAYOUT.size,) == (77,)
    assert env.observation_space.shape == obs.shape
    for name, size in [
        ("joint_ref", 5),
        ("joint_ref_vel", 5),
        ("joint_ref_minus_joint", 5),
        ("joint_next_minus_joint", 5),
        ("joint_lookahead_minus_joint", 15),
    ]:
        assert obs[lay[name]].shape == (size,)
    t = u.task
    for _ in range(30):
        obs, *_ = env.step(env.action_space.sample())
    k = t.k
    # The IK reference lands on the Cartesian reference.
    for row in (k, k + 1, k + 5, k + 15):
        assert np.allclose(ee_position_single(t.q_ref[row]), t.ref_pos[row], atol=1e-9)
    q = obs[lay["joint_pos"]]
    assert np.allclose(obs[lay["joint_ref"]], t.q_ref[k], atol=F32_ATOL)
    assert np.allclose(obs[lay["joint_ref_minus_joint"]], t.q_ref[k] - q, atol=1e-5)
    assert np.allclose(obs[lay["joint_next_minus_joint"]], t.q_ref[k + 1] - q, atol=1e-5)
    look = obs[lay["joint_lookahead_minus_joint"]].reshape(3, 5)
    assert np.allclose(look[2], t.q_ref[k + 15] - q, atol=1e-5)
    # Joint velocity: the derivative of the IK path, within the servos' pi rad/s.
    fd = (t.q_ref[k + 1] - t.q_ref[k - 1]) / (2 * u.dt)
    assert np.allclose(obs[lay["joint_ref_vel"]], fd, atol=1e-4)
    assert np.abs(t.qd_ref).max() <= math.pi
    # Warm-started from the start pose: the first sample is the reset's IK of waypoint 1.
    assert np.allclose(t.q_ref[0], solve_ik(u.mission.waypoints[0]).q)


def test_relative_action_of_zero_holds_the_reference():
    env = _make(mission="random", **JOINT_KW)
    env.reset(seed=1)
    u = env.unwrapped
    t = u.task
    for _ in range(40):
        k = t.k
        env.step(np.zeros(6))
        assert np.array_equal(u.data.ctrl[:5], t.q_ref[k + 1])  # the servo targets: the reference
        assert u.data.ctrl[5] == pytest.approx(0.0195)
    # A correction moves the target by action * max_delta around it.
    k = t.k
    a = np.array([0.5, -0.2, 0.1, 0.0, 0.3, 0.0])
    env.step(a)
    assert np.allclose(u.data.ctrl[:5], t.q_ref[k + 1] + 0.15 * a[:5])
    assert u.observation_space.shape == (77,)  # relative mode observes prev_action only


def test_relative_mode_is_refused_without_a_reference():
    with pytest.raises(ConfigError, match="relative"):
        gym.make("RX150PickPlace-v0", action_mode="relative")
    with pytest.raises(ConfigError, match="relative"):
        gym.make(REACH, action_mode="relative", obs_mode="goal")


def test_reach_relative_action_is_around_the_target_ik():
    env = gym.make(REACH, action_mode="relative", target_joint=True, max_delta=0.1)
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    lay = u.obs_layout
    assert obs.shape == (36,)
    qt = solve_ik(u.target).q
    assert np.array_equal(obs[lay["target_joint"]], qt.astype(np.float32))
    assert np.allclose(obs[lay["target_joint_minus_joint"]], qt - obs[lay["joint_pos"]], atol=1e-6)
    env.step(np.zeros(6))
    assert np.array_equal(u.data.ctrl[:5], qt)
    a = np.array([0.3, -0.5, 0.2, 0.1, 0.0, 0.0])
    env.step(a)
    assert np.allclose(u.data.ctrl[:5], qt + 0.1 * a[:5])
    # Defaults unchanged: no IK blocks.
    assert gym.make(REACH).observation_space.shape == (26,)


def test_defaults_are_unchanged():
    env = _make()
    assert env.unwrapped.obs_layout.size == 42
    obs, _ = env.reset(seed=0)
    _, _, term, trunc, info = env.step(np.zeros(6))
    assert "reward_kernel" not in info and "reward_termination" not in info
    assert not term


def test_reference_state_initialisation():
    env = _make(mission="random", reference_init=1.0, reset_noise_scale=0.0)
    starts = []
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        t = env.unwrapped.task
        starts.append(t.k)
        assert 0 <= t.k <= t.num_steps - 50
        assert np.allclose(env.unwrapped.data.qpos[:5], t.q_ref[t.k])
        assert np.allclose(env.unwrapped.data.qvel[:5], t.qd_ref[t.k])
        assert info["tracking_error"] < 1e-9  # on the reference
        assert obs[env.unwrapped.obs_layout["phase"]][0] == pytest.approx(
            t.k * env.unwrapped.dt / env.unwrapped.mission.duration, rel=1e-5
        )
    assert len(set(starts)) > 4
    # An RSI episode runs to the mission's end, and has no whole-mission score.
    env.reset(seed=3)
    while True:
        _, _, term, trunc, info = env.step(np.zeros(6))
        if term or trunc:
            break
    assert trunc and "episode_score" not in info and info["is_success"] is False


def test_reference_init_zero_draws_nothing():
    a = _make(mission="random")
    b = _make(mission="random", reference_init=0.0, joint_reference=True)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    la, lb = a.unwrapped.obs_layout, b.unwrapped.obs_layout
    for name in WAYPOINTS_OBS_LAYOUT.names:  # every plain block as without the options
        assert np.array_equal(oa[la[name]], ob[lb[name]]), name


def test_early_termination_and_its_bound():
    env = _make(termination_error=0.01, termination_penalty=7.0)
    env.reset(seed=0)
    a = np.full(6, 0.9)  # drives the arm away from the path
    for _ in range(200):
        _, _, term, trunc, info = env.step(a)
        if term:
            break
    assert term and not trunc and info["tracking_error"] > 0.01
    assert info["early_termination"] and info["reward_termination"] == -7.0
    assert "episode_score" not in info and info["is_success"] is False
    t = env.unwrapped.task
    t.set_termination_error(0.002)
    assert t.termination_error == 0.002
    with pytest.raises(ValueError):
        t.set_termination_error(-1.0)


def test_reward_kernel_has_millimetre_slope():
    env = _make(mission=short_mission(), kernel_weight=1.0, kernel_scale=0.002)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(6))
    d = info["tracking_error"]
    assert info["reward_kernel"] == pytest.approx(math.exp(-d / 0.002))

    def kernel(d):
        return math.exp(-d / 0.002)

    def precision(d):
        return math.exp(-((d / 0.005) ** 2))

    # The kernel's slope at 0.5 mm and 15 mm beats today's precision term's many times over.
    slope = lambda f, d: abs(f(d + 1e-5) - f(d)) / 1e-5  # noqa: E731
    assert slope(kernel, 0.0005) > 5 * slope(precision, 0.0005)
    assert slope(kernel, 0.015) > slope(precision, 0.015)


@pytest.mark.parametrize(
    "kw",
    [
        {
            "mission": "random",
            **JOINT_KW,
            "reference_init": 0.5,
            "termination_error": 0.03,
            "termination_penalty": 5.0,
            "kernel_weight": 1.0,
        },
        {"mission": "random", "joint_reference": True, "action_mode": "delta"},
        {"env_id": REACH, "target_joint": True, "action_mode": "relative", "target_azimuth": True},
        {"env_id": REACH, "target_joint": True, "action_mode": "relative", "kernel_weight": 1.0},
    ],
)
def test_batched_env_matches_sync(kw):
    n = 3
    kw = dict(kw)
    env_id = kw.pop("env_id", WAYPOINTS)
    venv = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", nthread=1, **kw)
    senv = gym.make_vec(env_id, n, vectorization_mode="sync", **kw)
    o1, _ = venv.reset(seed=7)
    o2, _ = senv.reset(seed=7)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(400):
        a = rng.normal(0, 0.4, (n, 6))
        o1, r1, te1, tr1, i1 = venv.step(a)
        o2, r2, te2, tr2, i2 = senv.step(a)
        assert np.allclose(o1, o2, atol=1e-6)
        assert np.allclose(r1, r2, atol=1e-12)
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
        ends += int(te1.sum() + tr1.sum())
    assert ends > 0
    venv.close()
    senv.close()


def test_training_config_fields():
    base = {"env_id": WAYPOINTS, "env_kwargs": {"mission": "random", **JOINT_KW}}
    cfg = validate_config(
        {
            **base,
            "eval_env_kwargs": {"reference_init": 0.0},
            "curriculum": {"start": 0.05, "end": 0.01, "fraction": 0.5},
        }
    )
    assert eval_kwargs(cfg)["reference_init"] == 0.0
    assert curriculum_bound(cfg["curriculum"], 0, 100) == pytest.approx(0.05)
    assert curriculum_bound(cfg["curriculum"], 25, 100) == pytest.approx(math.sqrt(0.05 * 0.01))
    assert curriculum_bound(cfg["curriculum"], 90, 100) == pytest.approx(0.01)
    with pytest.raises(ConfigError, match="curriculum"):
        validate_config({**base, "curriculum": {"start": 0.01, "end": 0.05, "fraction": 0.5}})
    with pytest.raises(ConfigError, match="curriculum"):
        validate_config(
            {"env_id": REACH, "curriculum": {"start": 0.05, "end": 0.01, "fraction": 1}}
        )
    with pytest.raises(ConfigError, match="eval_env_kwargs"):
        validate_config({**base, "eval_env_kwargs": {"reference_init": 2.0}})
    with pytest.raises(ConfigError, match="kernel_scale"):
        validate_config({**base, "env_kwargs": {"kernel_scale": 0.0}})


_BOUNDS_ENV: dict[str, gym.Env] = {}


def _bounds_env(env_id: str) -> gym.Env:
    if env_id not in _BOUNDS_ENV:  # one env for all examples (building one costs ~50 ms)
        kw = JOINT_KW if env_id == WAYPOINTS else {"target_joint": True, "action_mode": "relative"}
        _BOUNDS_ENV[env_id] = gym.make(env_id, **kw)
    return _BOUNDS_ENV[env_id]


@settings(max_examples=30, deadline=None)
@given(
    env_id=st.sampled_from([WAYPOINTS, REACH]),
    seed=st.integers(0, 2**31 - 1),
    action=arrays(np.float64, 6, elements=st.floats(-4.0, 4.0)),
)
def test_relative_targets_are_the_reference_plus_a_bounded_correction(env_id, seed, action):
    env = _bounds_env(env_id)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    r = u.robot
    assert env.observation_space.contains(obs)
    base = r.relative_base.copy()  # the reference the next step corrects
    if env_id == WAYPOINTS:
        assert np.array_equal(base[:5], u.task.q_ref[u.task.k + 1])
    else:
        assert np.array_equal(base[:5], solve_ik(u.target).q)
    obs, *_ = env.step(action)
    ctrl = u.data.ctrl
    expected = np.clip(base + r.delta_scale * np.clip(action, -1, 1), r.ctrl_low, r.ctrl_high)
    assert np.array_equal(ctrl, expected)
    # Within max_delta of the reference (where the actuator range allows) and in range.
    assert np.all(
        np.abs(ctrl[:5] - np.clip(base[:5], r.ctrl_low[:5], r.ctrl_high[:5])) <= 0.15 + 1e-12
    )
    assert np.all((ctrl >= r.ctrl_low) & (ctrl <= r.ctrl_high))
    assert env.observation_space.contains(obs)
    prev = obs[u.obs_layout["prev_action"]]
    assert np.allclose(prev, np.clip(action, -1, 1), atol=1e-6)  # the correction, observed
