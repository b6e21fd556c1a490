"""Helpers shared by the environment tests: the registry's configurations, short missions,
an IK feed-forward controller, and an episode runner."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.arm.ik import solve_ik
from rx150_env.missions.mission import Mission, mission_from_dict
from rx150_env.registration import ENV_SPECS

WAYPOINTS = "RX150Waypoints-v0"
REACH = "RX150Reach-v0"
RESIDUAL = "RX150WaypointsResidual-v0"
#: Every registered id: a new entry in the registry is picked up by every test over these.
ENV_IDS = tuple(ENV_SPECS)
#: Every configuration that the checkers must accept: each id with its defaults and with
#: each of its registered variants.
CONFIGS = [(i, {}) for i in ENV_IDS] + [
    (i, dict(v)) for i, e in ENV_SPECS.items() for v in e.variants
]
CONFIG_IDS = [
    f"{i.removeprefix('RX150')}-{'-'.join(map(str, k.values())) or 'default'}" for i, k in CONFIGS
]
#: The ids that accept delta actions.
DELTA_IDS = tuple(i for i, e in ENV_SPECS.items() if {"action_mode": "delta"} in e.variants)
GRIPPER_HOME = 0.0195
F32_ATOL = 1e-6  # float32 observations of quantities of order 1 m


def is_waypoints(env_id: str) -> bool:
    return ENV_SPECS[env_id].task == "waypoints"


def short_mission(duration: float = 1.0) -> Mission:
    """A small reachable 3-waypoint mission (out and back) for quick episodes."""
    return mission_from_dict(
        {
            "name": "short",
            "waypoints": [[0.25, -0.03, 0.25], [0.22, -0.10, 0.20], [0.25, -0.03, 0.25]],
            "times": [0.0, duration / 2, duration],
        }
    )


def quick_kwargs(env_id: str, duration: float = 0.6, settle: float = 0.2) -> dict:
    """Keywords that make a Waypoints-family episode short (none for the others)."""
    if is_waypoints(env_id):
        return {"mission": short_mission(duration), "settle_time": settle}
    return {}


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


#: A tiny PPO Reach run: two rollouts of 4 batched worlds x 32 steps, an evaluation after each
#: (seconds). The sweep and fail-loudly tests read it, never change it.
TINY_TRAINING = {
    "name": "tiny",
    "env_id": "RX150Reach-v0",
    "n_envs": 4,
    "vec_env": "batch",
    "total_timesteps": 256,
    "ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 1},
    "policy_kwargs": {"net_arch": [16]},
    "eval": {"freq": 128, "n_episodes": 2, "n_envs": 2},
    "checkpoint_freq": 0,
}
