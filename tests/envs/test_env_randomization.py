"""``randomize=`` and ``servo_profile=`` on every registered configuration.

Off by default and then bit-identical to leaving them out (the defaults' behaviour across
machines is pinned by ``test_fingerprints.py``); on, the checkers still pass, the
draw is in ``info["randomization"]``, the same seed draws the same values, and the task's own
draws (targets, missions) do not move.
"""

from __future__ import annotations

import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import CONFIG_IDS, CONFIGS, ENV_IDS, REACH, WAYPOINTS, obs_equal, quick_kwargs
from env_helpers import run_episode as run

from rx150_env.arm.kinematics import ee_position_single
from rx150_env.errors import ConfigError

RANDOMIZED = [(i, {**k, "randomize": "default"}) for i, k in CONFIGS]
PROFILED = [
    (i, {**k, "servo_profile": {"moving_time": 0.1, "accel_time": 0.05}}) for i, k in CONFIGS
]


def _flat(o):
    return np.concatenate([o[k].ravel() for k in sorted(o)]) if isinstance(o, dict) else o


def _record(env_id: str, kwargs: dict, steps: int = 40) -> dict:
    env = gym.make(env_id, **quick_kwargs(env_id), **kwargs)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 6))
    obs, _ = env.reset(seed=123)
    flat, rewards = [obs], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        flat.append(obs)
        rewards.append(r)
        if term or trunc:
            obs, _ = env.reset()
            flat.append(obs)
    env.close()
    return {"obs": np.stack([_flat(o) for o in flat]).tobytes(), "rewards": rewards}


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_randomize_none_is_bit_identical_to_the_default(env_id, kwargs):
    # Byte for byte, within one process. What the default does across machines and releases
    # is pinned, with a tolerance, by the id's fingerprint (tests/envs/test_fingerprints.py).
    explicit = _record(env_id, {**kwargs, "randomize": None, "servo_profile": None})
    assert explicit == _record(env_id, kwargs)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    RANDOMIZED + PROFILED,
    ids=[f"randomized-{c}" for c in CONFIG_IDS] + [f"profiled-{c}" for c in CONFIG_IDS],
)
def test_checkers_pass_with_randomisation_and_the_servo_profile(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env as gym_check

    try:
        from stable_baselines3.common.env_checker import check_env as sb3_check
    except ImportError:  # no train extra (torch), as in make test-compat: Gymnasium's alone
        sb3_check = None

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, **kwargs).unwrapped
        gym_check(env, skip_render_check=True)
        if sb3_check is not None:
            sb3_check(env, warn=True)
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_draw_is_in_info_and_the_same_seed_draws_the_same(env_id):
    kwargs = {**quick_kwargs(env_id, 1.0, 0.2), "randomize": "default"}
    actions = np.random.default_rng(0).uniform(-1, 1, (60, 6))
    a, b = (run(gym.make(env_id, **kwargs), 77, actions) for _ in range(2))
    draw = a["infos"][0]["randomization"]
    json.dumps(draw)  # plain Python
    assert draw == b["infos"][0]["randomization"]
    assert all(obs_equal(x, y) for x, y in zip(a["obs"], b["obs"], strict=True))
    assert a["rewards"] == b["rewards"]
    other = gym.make(env_id, **kwargs).reset(seed=78)[1]["randomization"]
    assert other != draw
    assert "randomization" not in gym.make(env_id, **quick_kwargs(env_id)).reset(seed=77)[1]


def test_the_task_draws_first_so_targets_and_missions_do_not_move():
    for seed in (0, 1, 2):
        nominal = gym.make(REACH).unwrapped
        randomized = gym.make(REACH, randomize="default").unwrapped
        nominal.reset(seed=seed)
        randomized.reset(seed=seed)
        assert np.array_equal(nominal.target, randomized.target)
        assert np.array_equal(nominal.data.qpos, randomized.data.qpos)  # same start pose
        w0 = gym.make(WAYPOINTS, mission="random").unwrapped
        w1 = gym.make(WAYPOINTS, mission="random", randomize="default").unwrapped
        w0.reset(seed=seed)
        w1.reset(seed=seed)
        assert np.array_equal(w0.mission.waypoints, w1.mission.waypoints)


def test_the_env_model_varies_per_episode_and_returns_to_nominal():
    env = gym.make(REACH, randomize="default").unwrapped
    fresh = gym.make(REACH, randomize="default").unwrapped  # never reset: nominal
    kp0 = fresh.model.actuator_gainprm[:, 0].copy()
    seen = set()
    for seed in range(20):
        info = env.reset(seed=seed)[1]["randomization"]
        kp = env.model.actuator_gainprm[:, 0]
        assert np.array_equal(kp, kp0 * np.array(info["servo_stiffness"]))
        assert env.model.actuator_delay[0] == pytest.approx(
            max(info["command_delay"] - 0.001, 0.0)
        )  # k steps are stored as (k - 1/2) steps: see DomainRandomizer.apply
        seen.add(round(info["command_delay"], 6))
    assert len(seen) > 2
    env.robot.randomizer.restore()
    for f in ("actuator_gainprm", "actuator_biasprm", "body_mass", "body_inertia", "dof_damping"):
        assert np.array_equal(getattr(env.model, f), getattr(fresh.model, f)), f
    assert np.array_equal(env.model.opt.gravity, fresh.model.opt.gravity)


def test_readings_carry_the_offsets_and_the_physics_keeps_the_truth():
    recipe = {"calibration_offset": [-0.01, 0.01]}
    env = gym.make(REACH, randomize=recipe).unwrapped
    obs, info = env.reset(seed=5)
    offset = np.array(info["randomization"]["calibration_offset"])
    layout = env.obs_layout
    true_q = env.data.qpos[:5]
    assert np.allclose(obs[layout["joint_pos"]], true_q + offset, atol=1e-6)
    ee_seen = ee_position_single(true_q + offset)
    assert np.allclose(obs[layout["ee_pos"]], ee_seen, atol=1e-6)
    assert np.allclose(obs[layout["target_minus_ee"]], env.target - ee_seen, atol=1e-6)
    # The task scores the true end effector, not the reading.
    obs, _, _, _, step_info = env.step(np.zeros(6))
    true_ee = np.array(ee_position_single(env.data.qpos[:5]))
    assert step_info["distance"] == pytest.approx(float(np.linalg.norm(true_ee - env.target)))


def test_goal_mode_achieves_the_true_end_effector_for_her():
    env = gym.make(REACH, obs_mode="goal", randomize={"calibration_offset": [0.01, 0.01]})
    obs, _ = env.reset(seed=2)
    obs, reward, _, _, info = env.step(np.zeros(6))
    u = env.unwrapped
    assert np.allclose(obs["achieved_goal"], ee_position_single(u.data.qpos[:5]), atol=1e-6)
    assert reward == u.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)


def test_a_delayed_env_starts_without_a_kick():
    # The history is filled with the start targets: holding them keeps the arm where it is.
    for recipe in (None, {"command_delay": 0.01}):
        env = gym.make(REACH, randomize=recipe).unwrapped
        env.reset(seed=3)
        hold = env.robot.ctrl_to_action(env.data.ctrl.copy())
        q0 = env.data.qpos[:5].copy()
        env.step(hold)
        assert np.abs(env.data.qpos[:5] - q0).max() < 5e-3


def test_randomised_and_profiled_envs_pickle_and_continue_identically():
    env = gym.make(
        REACH, randomize="default", servo_profile={"moving_time": 0.1, "accel_time": 0.05}
    )
    env.reset(seed=8)
    for _ in range(5):
        env.step(env.action_space.sample())
    copy = pickle.loads(pickle.dumps(env))
    assert copy.unwrapped.robot.randomizer.model is copy.unwrapped.model
    for a in np.random.default_rng(1).uniform(-1, 1, (10, 6)):
        out_a, out_b = env.step(a), copy.step(a)
        assert obs_equal(out_a[0], out_b[0]) and out_a[1:] == out_b[1:]
    assert copy.reset(seed=9)[1]["randomization"] == env.reset(seed=9)[1]["randomization"]


def test_servo_profile_slows_the_arm_and_delta_mode_adds_to_the_goals():
    def waist_after(kwargs: dict, steps: int = 3) -> float:
        env = gym.make(REACH, **kwargs).unwrapped
        env.reset(seed=0)
        target = env.robot.ctrl_to_action(env.data.ctrl.copy())
        target[0] = 0.3  # waist 0.3 * pi rad
        for _ in range(steps):
            env.step(target)
        return float(env.data.qpos[0])

    fast = waist_after({})
    slow = waist_after({"servo_profile": {"moving_time": 0.5, "accel_time": 0.1}})
    assert 0.0 < slow < 0.5 * fast
    env = gym.make(REACH, action_mode="delta", servo_profile="interbotix").unwrapped
    env.reset(seed=0)
    goal0 = env.robot.targets.copy()
    env.step(np.array([1.0, 0, 0, 0, 0, 0]))
    env.step(np.array([1.0, 0, 0, 0, 0, 0]))
    # Two deltas of max_delta on the goal, though the profile has hardly moved the servo target.
    assert env.robot.targets[0] == pytest.approx(goal0[0] + 2 * env.robot.max_delta)
    assert abs(env.data.ctrl[0] - goal0[0]) < 0.01


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"randomize": {"masses": 1.1}}, "unknown key 'masses'"),
        ({"randomize": {"servo_stiffness": [0.0, 1.0]}}, r"servo_stiffness\[0\] must be in"),
        ({"randomize": "wild"}, "randomize must be"),
        ({"servo_profile": {"moving_time": 0.1}}, "needs 'accel_time'"),
        ({"servo_profile": "fast"}, "servo_profile must be"),
    ],
)
def test_bad_keywords_are_refused_at_make(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        gym.make(REACH, **kwargs)
