"""Physics divergence: extreme actions stay finite, and a forced blow-up ends the episode
cleanly (last finite state, ``info["physics_error"]``, the failure reward), for every id."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from env_helpers import ENV_IDS, REACH, WAYPOINTS, short_mission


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


def _finite(obs) -> bool:
    """Every entry finite (a goal-conditioned id's Dict observation: every key)."""
    parts = obs.values() if isinstance(obs, dict) else [obs]
    return all(np.isfinite(p).all() for p in parts)


def diverge(env: gym.Env, how: str) -> tuple:
    """Three good steps, then break the state ``how`` and step until the episode ends."""
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(6, dtype=np.float32))
    good_qpos = env.unwrapped.data.qpos.copy()
    DIVERGENCES[how](env)
    # A broken state fails at once; a huge timestep may take a few steps to blow up (MuJoCo 3.x
    # needs three at 1 s), and until then every observation must stay finite.
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.ones(6, dtype=np.float32))
        assert _finite(obs)
        if term:
            break
    return obs, r, term, trunc, info, good_qpos


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("how", list(DIVERGENCES))
def test_forced_divergence_terminates_cleanly(env_id, how):
    env = gym.make(env_id)
    u = env.unwrapped
    timestep = u.model.opt.timestep
    obs, r, term, trunc, info, good_qpos = diverge(env, how)
    assert term and not trunc
    assert isinstance(info["physics_error"], str) and "diverged" in info["physics_error"]
    assert info["is_success"] is False
    assert _finite(obs) and env.observation_space.contains(obs)
    # The failure penalty (each id's default), documented as the only reward term of that step.
    assert r == -u.task.failure_penalty < 0 and info["reward_failure"] == r
    assert [k for k in info if k.startswith("reward_")] == ["reward_failure"]
    assert np.isfinite(u.data.qpos).all() and np.isfinite(u.data.qvel).all()
    assert not u.data.qvel.any()  # the last finite state, at rest
    # The env recovers on reset.
    u.model.opt.timestep = timestep
    env.reset(seed=0)
    obs, r, term, _, info = env.step(np.zeros(6, dtype=np.float32))
    assert not term and "physics_error" not in info and _finite(obs)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_failure_penalty_is_a_keyword(env_id):
    env = gym.make(env_id, failure_penalty=7.5)
    *_, r, term, _, info, _ = diverge(env, "nan_qvel")
    assert term and r == -7.5 == info["reward_failure"]
    env.close()
    env = gym.make(env_id, failure_penalty=0)
    *_, r, term, _, info, _ = diverge(env, "nan_qvel")
    assert term and r == 0.0
    env.close()


def test_a_monitored_reach_episode_ended_by_a_physics_error_records_its_keywords(tmp_path):
    # Monitor(info_keywords=...) reads the keys on the final step: a diverged episode must
    # carry them too (it raised KeyError on "distance").
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(
        gym.make("RX150Reach-v0"), str(tmp_path / "m"), info_keywords=("is_success", "distance")
    )
    *_, term, _, info, _ = diverge(env, "nan_qvel")
    assert term and np.isfinite(info["distance"]) and info["episode"]["r"] < 0
    env.close()
