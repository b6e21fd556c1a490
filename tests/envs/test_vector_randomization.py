"""Domain randomisation and identified parameters in the batched env, per world: equal to
SyncVectorEnv over the single envs (draws, physics, noisy observations, infos), worlds
drawing apart, a command delay's history, thread-count determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_vector_env import REACH, WAYPOINTS, _compare, short_mission

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.sim.params import ModelParams
from rx150_env.sim.randomization import RANDOMIZED_FIELDS

DELAYED = ModelParams.nominal().replace(delay=0.01)


def _pair(env_id, n, kwargs, nthread=2):
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    vec = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", nthread=nthread, **kwargs
    )
    return sync, vec


# (id, num_envs, env kwargs, steps, world forced to diverge, reward tolerance, fewest ends)
CASES = [
    (REACH, 1, {"randomize": "default"}, 205, None, 0.0, 2),
    (REACH, 3, {"randomize": "default", "action_mode": "delta"}, 205, 1, 0.0, 6),
    (REACH, 8, {"randomize": "default", "obs_mode": "goal"}, 105, 5, 0.0, 8),
    (REACH, 2, {"model_params": DELAYED}, 105, 0, 0.0, 2),
    (REACH, 3, {"model_params": DELAYED, "randomize": "default"}, 105, 2, 0.0, 3),
    (WAYPOINTS, 3, {"randomize": "default", "settle_time": 0.1}, 70, 2, 1e-12, 6),
    (WAYPOINTS, 8, {"randomize": "default", "settle_time": 0.1}, 35, None, 1e-12, 8),
]


@pytest.mark.parametrize(("env_id", "n", "kwargs", "steps", "broken", "tol", "min_ends"), CASES)
def test_randomized_batch_matches_sync(env_id, n, kwargs, steps, broken, tol, min_ends):
    if env_id == WAYPOINTS:
        kwargs = {**kwargs, "mission": short_mission()}
    sync, vec = _pair(env_id, n, kwargs)
    obs_s, info_s = sync.reset(seed=21)
    obs_v, info_v = vec.reset(seed=21)
    _compare(obs_s, obs_v, "reset obs", 0.0)
    _compare(info_s, info_v, "reset info", 0.0)
    randomized = "randomize" in kwargs
    assert ("randomization" in info_v) == randomized
    rng = np.random.default_rng(3)
    ends = 0
    for t in range(steps):
        actions = rng.uniform(-1.2, 1.2, (n, 6)).astype(np.float32)
        if broken is not None and t == steps // 2:
            sync.envs[broken].unwrapped.data.qvel[:] = 1e30
            vec.robot.qvel[broken] = 1e30
        autoreset = vec._autoreset.copy()
        step_s, step_v = sync.step(actions), vec.step(actions)
        _compare(step_s, step_v, f"step {t}", tol)
        info_v = step_v[4]
        if randomized and autoreset.any():  # each autoreset world reports its new draw
            assert np.array_equal(info_v["_randomization"], autoreset), f"step {t}"
        ends += int((step_s[2] | step_s[3]).sum())
        if broken is not None and t == steps // 2:
            assert "MuJoCo diverged" in info_v["physics_error"][broken]
            # The recovered world's whole state, its delay history refilled as recover() does.
            history = vec.robot.physics.history
            data = sync.envs[broken].unwrapped.data
            if history is not None:
                assert np.array_equal(history[broken], data.history)
            assert np.array_equal(vec.robot.qpos[broken], data.qpos)
    assert ends >= min_ends
    sync.close()
    vec.close()


def test_worlds_draw_apart_and_each_equals_its_single_env():
    n = 3
    vec = gym.make_vec(REACH, n, vectorization_mode="vector_entry_point", randomize="default")
    _, info = vec.reset(seed=40)
    draws = info["randomization"]
    assert len({tuple(s) for s in draws["servo_stiffness"]}) == n  # the worlds differ
    for i in range(n):
        single = gym.make(REACH, randomize="default").unwrapped
        _, info_1 = single.reset(seed=40 + i)
        assert {k: v[i] for k, v in draws.items() if not k.startswith("_")} == info_1[
            "randomization"
        ]
        # The world runs the single env's randomised model fields.
        for name in RANDOMIZED_FIELDS:
            single_value = (
                getattr(single.model.opt, name[4:])
                if name.startswith("opt.")
                else getattr(single.model, name)
            )
            assert np.array_equal(vec.robot.physics.expand(name)[i], single_value), name
        single.close()


def test_a_softer_servo_draw_changes_the_physics_as_in_the_single_env():
    """Fixed draws (no set_const anywhere): half the servo stiffness lets the arm sag under
    gravity differently from the nominal world, and exactly as the single env's."""
    soft = {"servo_stiffness": 0.5}
    sync, vec = _pair(REACH, 2, {"randomize": soft})
    nominal = gym.make_vec(REACH, 2, vectorization_mode="vector_entry_point")
    for env in (sync, vec, nominal):
        env.reset(seed=1)
    hold = np.zeros((2, 6))
    hold[:, 1] = 0.6  # shoulder forward: a gravity load
    for _ in range(30):
        sync.step(hold), vec.step(hold), nominal.step(hold)
    q_sync = np.stack([e.unwrapped.data.qpos for e in sync.envs])
    assert np.array_equal(vec.robot.qpos, q_sync)
    assert np.abs(vec.robot.qpos[:, :5] - nominal.robot.qpos[:, :5]).max() > 1e-3


def test_masked_reset_and_reset_now_draw_noise_only_for_their_worlds():
    kwargs = {"randomize": "default"}
    sync, vec = _pair(REACH, 3, kwargs)
    _compare(sync.reset(seed=8), vec.reset(seed=8), "reset", 0.0)
    rng = np.random.default_rng(0)
    for t in range(10):
        a = rng.uniform(-1, 1, (3, 6))
        _compare(sync.step(a), vec.step(a), f"step {t}", 0.0)
    mask = np.array([False, True, False])
    _compare(
        sync.reset(options={"reset_mask": mask.copy()}),
        vec.reset(options={"reset_mask": mask.copy()}),
        "masked reset",
        0.0,
    )
    # reset_now (the SB3 adapter's) for world 2: the others' noise streams stay untouched.
    obs_now, infos = vec.reset_now(np.array([2]))
    obs_1, info_1 = sync.envs[2].reset()
    assert np.array_equal(obs_now[0], obs_1) and infos[0] == info_1
    for t in range(10):
        a = rng.uniform(-1, 1, (3, 6))
        _compare(sync.step(a), vec.step(a), f"after step {t}", 0.0)


def test_randomized_worlds_are_deterministic_across_nthread():
    kwargs = {"mission": short_mission(), "settle_time": 0.1, "randomize": "default"}
    runs = []
    for nthread in (1, 3):
        vec = gym.make_vec(WAYPOINTS, 5, nthread=nthread, **kwargs)
        obs, _ = vec.reset(seed=7)
        rng = np.random.default_rng(1)
        chunks = [obs.tobytes()]
        for _ in range(40):
            obs, rew, term, trunc, _ = vec.step(rng.uniform(-1, 1, (5, 6)))
            chunks += [obs.tobytes(), rew.tobytes(), term.tobytes(), trunc.tobytes()]
        runs.append(b"".join(chunks))
    assert runs[0] == runs[1]


def test_recover_refills_a_delayed_worlds_history_as_the_single_robot():
    """A forced divergence leaves zero targets (MuJoCo's own reset), so recover the worlds of
    equal states with non-zero targets directly: the history restarts on them in both."""
    kwargs = {"model_params": DELAYED, "randomize": "default"}
    sync, vec = _pair(REACH, 2, kwargs)
    sync.reset(seed=5), vec.reset(seed=5)
    a = np.full((2, 6), 0.4)
    for _ in range(3):
        sync.step(a), vec.step(a)
    single = sync.envs[1].unwrapped.robot
    single.recover()
    vec.robot.recover(np.array([1]))
    assert np.abs(single.data.ctrl[:5]).max() > 0.1  # non-zero targets: a zero refill would show
    assert np.array_equal(vec.robot.physics.history[1], single.data.history)
    assert np.array_equal(vec.robot.qpos[1], single.data.qpos)
