"""The batched vector env (rx150_env.envs.vector_env): physics bit-identity, equivalence with
SyncVectorEnv over the single envs, determinism across thread counts, bad input."""

from __future__ import annotations

import copy
import os

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.arm.kinematics import ee_position_rows, ee_position_single
from rx150_env.envs.batch_physics import BatchPhysics
from rx150_env.envs.vector_env import (
    RX150PickPlaceVectorEnv,
    RX150ReachVectorEnv,
    RX150WaypointsVectorEnv,
)
from rx150_env.missions.mission import mission_from_dict
from rx150_env.registration import ENV_SPECS
from rx150_env.sim.model import asset_path

REACH, WAYPOINTS, PICK = "RX150Reach-v0", "RX150Waypoints-v0", "RX150PickPlace-v0"
VECTOR_CLASSES = {
    REACH: RX150ReachVectorEnv,
    WAYPOINTS: RX150WaypointsVectorEnv,
    PICK: RX150PickPlaceVectorEnv,
}


def short_mission():
    """Out and back in 0.5 s: with settle_time 0.1 an episode is 30 steps."""
    return mission_from_dict(
        {
            "name": "short",
            "waypoints": [[0.25, -0.03, 0.25], [0.22, -0.10, 0.20], [0.25, -0.03, 0.25]],
            "times": [0.0, 0.25, 0.5],
        }
    )


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(asset_path("scene")))


@pytest.mark.parametrize("nthread", [1, 2])
def test_batch_physics_is_bit_identical_to_a_loop_of_mj_step(model, nthread):
    n, fs = 5, 10
    rng = np.random.default_rng(0)
    batch = BatchPhysics(model, n, frame_skip=fs, nthread=nthread)
    datas = [mujoco.MjData(model) for _ in range(n)]
    q0 = np.zeros((n, model.nq))
    q0[:, :5] = rng.uniform(-0.5, 0.5, (n, 5))
    c0 = np.zeros((n, model.nu))
    batch.reset(None, q0, c0)
    for d, q in zip(datas, q0, strict=True):
        mujoco.mj_resetData(model, d)
        d.qpos[:] = q
        mujoco.mj_forward(model, d)
    lo, hi = model.actuator_ctrlrange.T
    for t in range(30):
        ctrl = rng.uniform(lo, hi, (n, model.nu))
        if t == 15:  # reset one world to a given state mid-run
            q = np.zeros(model.nq)
            q[:5] = 0.3
            batch.reset([2], q[None], ctrl[2:3])
            mujoco.mj_resetData(model, datas[2])
            datas[2].qpos[:] = q
            datas[2].ctrl[:] = ctrl[2]
            mujoco.mj_forward(model, datas[2])
        assert batch.step(ctrl).all()
        for d, c in zip(datas, ctrl, strict=True):
            d.ctrl[:] = c
            mujoco.mj_step(model, d, nstep=fs)
        assert np.array_equal(batch.qpos, np.stack([d.qpos for d in datas]))
        assert np.array_equal(batch.qvel, np.stack([d.qvel for d in datas]))


def test_batch_physics_flags_only_the_diverged_world(model):
    batch = BatchPhysics(model, 4, frame_skip=10, nthread=2)
    ref = BatchPhysics(model, 4, frame_skip=10, nthread=1)
    batch.qvel[1] = 1e30
    ok = batch.step(np.zeros((4, model.nu)))
    ref.step(np.zeros((4, model.nu)))
    assert ok.tolist() == [True, False, True, True]
    assert "mjWARN_BADQVEL" in batch.warnings(1)
    keep = [0, 2, 3]
    assert np.array_equal(batch.qpos[keep], ref.qpos[keep])  # the others are undisturbed
    batch.reset([1], np.zeros(model.nq), np.zeros(model.nu))
    assert batch.warnings(1) == {}
    assert batch.step(np.zeros((4, model.nu))).all()


def test_per_world_model_fields_run_each_worlds_own_model(model):
    """Each world with its own link masses and servo gains steps as a single MjData on a
    model with those values does (the hook per-world domain randomisation writes through)."""
    n, fs = 3, 10
    batch = BatchPhysics(model, n, frame_skip=fs, nthread=2)
    models = []
    for i in range(n):
        m = copy.copy(model)
        m.body_mass[:] = model.body_mass * (1.0 + 0.3 * i)
        m.actuator_gainprm[:, 0] = model.actuator_gainprm[:, 0] * (1.0 - 0.2 * i)
        m.actuator_biasprm[:, 1] = -m.actuator_gainprm[:, 0]
        batch.copy_model_fields(i, m, ["body_mass", "actuator_gainprm", "actuator_biasprm"])
        models.append(m)
    datas = [mujoco.MjData(m) for m in models]
    q0 = np.zeros(model.nq)
    batch.reset(None, q0, np.zeros(model.nu))
    for m, d in zip(models, datas, strict=True):
        mujoco.mj_forward(m, d)
    ctrl = np.tile(model.actuator_ctrlrange.mean(axis=1) + 0.4, (n, 1))
    for _ in range(10):
        batch.step(ctrl)
        for m, d, c in zip(models, datas, ctrl, strict=True):
            d.ctrl[:] = c
            mujoco.mj_step(m, d, nstep=fs)
    assert np.array_equal(batch.qpos, np.stack([d.qpos for d in datas]))
    assert not np.array_equal(batch.qpos[0], batch.qpos[2])  # the fields did change the physics


@given(arrays(np.float64, (7, 5), elements=st.floats(-3.2, 3.2)))
@settings(max_examples=50, deadline=None)
def test_ee_position_rows_equals_the_single_version_bit_for_bit(q):
    rows = ee_position_rows(q)
    assert rows.tolist() == [list(ee_position_single(r)) for r in q.tolist()]


def _compare(a, b, path, tol):
    """Equal structure, dtypes and masks; floats within ``tol`` (0: bit for bit)."""
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _compare(x, y, f"{path}[{i}]", tol)
        return
    if isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            _compare(a[k], b[k], f"{path}.{k}", tol)
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype, (
        f"{path}: {a.shape}/{a.dtype} vs {b.shape}/{b.dtype}"
    )
    if a.dtype == object:
        for x, y in zip(a.tolist(), b.tolist(), strict=True):
            if isinstance(x, float) and np.isnan(x):
                assert np.isnan(y), path
            elif isinstance(x, (list, float)):
                np.testing.assert_allclose(x, y, rtol=0, atol=tol, err_msg=path)
            else:
                assert x == y, f"{path}: {x!r} != {y!r}"
    elif a.dtype.kind == "f":
        np.testing.assert_allclose(a, b, rtol=0, atol=tol, err_msg=path)
    else:
        assert np.array_equal(a, b), path


# (id, num_envs, env kwargs, steps, world whose physics is forced to diverge, reward
# tolerance (0: bit for bit), fewest episode ends the run must cross)
CASES = [
    (REACH, 1, {}, 210, None, 0.0, 2),
    (REACH, 5, {}, 230, 3, 0.0, 11),
    (REACH, 3, {"action_mode": "delta", "reward_type": "sparse"}, 120, 0, 0.0, 3),
    (REACH, 2, {"obs_mode": "goal"}, 110, None, 0.0, 2),
    (REACH, 3, {"target_azimuth": True}, 110, 1, 0.0, 3),
    (WAYPOINTS, 4, {"mission": "short", "settle_time": 0.1}, 100, 2, 1e-12, 12),
    (
        WAYPOINTS,
        2,
        {"mission": "short", "settle_time": 0.1, "action_mode": "delta"},
        40,
        1,
        1e-12,
        2,
    ),
    (WAYPOINTS, 2, {"mission": "random", "settle_time": 0.0}, 300, None, 1e-12, 2),
    # Pick and place: the cube's contacts in every world, episode ends at 150 steps.
    (PICK, 3, {}, 320, 1, 0.0, 6),
    (PICK, 2, {"reward_type": "dense", "action_mode": "delta"}, 160, None, 0.0, 2),
    # The servo profile runs in every world, on each world's own clock.
    (REACH, 3, {"servo_profile": {"moving_time": 0.1, "accel_time": 0.05}}, 230, 1, 0.0, 6),
    (REACH, 2, {"servo_profile": "interbotix", "action_mode": "delta"}, 120, None, 0.0, 2),
    (
        WAYPOINTS,
        3,
        {
            "mission": "short",
            "settle_time": 0.1,
            "servo_profile": {"moving_time": 0.06, "accel_time": 0.0},
        },
        100,
        2,
        1e-12,
        9,
    ),
]


@pytest.mark.parametrize(("env_id", "n", "kwargs", "steps", "broken", "tol", "min_ends"), CASES)
def test_matches_sync_vector_env(env_id, n, kwargs, steps, broken, tol, min_ends):
    if kwargs.get("mission") == "short":
        kwargs = {**kwargs, "mission": short_mission()}
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs)
    vec = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", nthread=2, **kwargs
    )
    assert isinstance(vec, VECTOR_CLASSES[env_id])
    obs_s, info_s = sync.reset(seed=11)
    obs_v, info_v = vec.reset(seed=11)
    _compare(obs_s, obs_v, "reset obs", 0.0)
    _compare(info_s, info_v, "reset info", 0.0)
    rng = np.random.default_rng(5)
    ends = 0
    for t in range(steps):
        actions = rng.uniform(-1.2, 1.2, (n, 6)).astype(np.float32)
        if broken is not None and t == steps // 2:
            sync.envs[broken].unwrapped.data.qvel[:] = 1e30
            vec.robot.qvel[broken] = 1e30
        obs_s, rew_s, term_s, trunc_s, info_s = sync.step(actions)
        obs_v, rew_v, term_v, trunc_v, info_v = vec.step(actions)
        _compare(obs_s, obs_v, f"step {t} obs", 0.0)
        assert rew_v.dtype == np.float64
        np.testing.assert_allclose(rew_v, rew_s, rtol=0, atol=tol, err_msg=f"step {t}")
        assert np.array_equal(term_s, term_v) and np.array_equal(trunc_s, trunc_v), f"step {t}"
        _compare(info_s, info_v, f"step {t} info", tol)
        ends += int((term_s | trunc_s).sum())
        if broken is not None and t == steps // 2:
            assert term_v[broken] and "MuJoCo diverged" in info_v["physics_error"][broken]
            assert info_v["_physics_error"].sum() == 1
    assert ends >= min_ends
    sync.close()
    vec.close()


@pytest.mark.parametrize(
    "env_id", [i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None]
)
def test_every_batched_id_matches_sync_with_its_defaults(env_id):
    """Each registry id with a vector_entry_point, default keywords, a short run."""
    sync = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync")
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    _compare(sync.reset(seed=3), vec.reset(seed=3), "reset", 0.0)
    rng = np.random.default_rng(0)
    for t in range(25):
        a = rng.uniform(-1, 1, (2, 6))
        _compare(sync.step(a), vec.step(a), f"step {t}", 1e-12)


def test_random_missions_longer_than_the_plan_slots_grow_them():
    """Per-world plans of random missions: slots sized for a 10-step plan must grow at the
    first reset (and keep the other worlds' plans and logs) without changing any result."""
    kwargs = {"mission": "random", "settle_time": 0.0}
    sync = gym.make_vec(WAYPOINTS, num_envs=2, vectorization_mode="sync", **kwargs)
    vec = gym.make_vec(WAYPOINTS, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    vec.task._alloc(2, 10, 2)
    vec.task.joint_log = np.zeros((2, 11, 5))
    _compare(sync.reset(seed=4), vec.reset(seed=4), "reset", 0.0)
    rng = np.random.default_rng(0)
    for t in range(40):
        a = rng.uniform(-1, 1, (2, 6))
        _compare(sync.step(a), vec.step(a), f"step {t}", 1e-12)
    assert vec.task.ref_pos.shape[1] > 11


def test_reset_options_and_reset_mask_as_sync():
    """Options reach every world's explicit reset (not the autoresets after it), as in
    SyncVectorEnv; reset_mask resets only the masked worlds."""
    sync = gym.make_vec(REACH, num_envs=3, vectorization_mode="sync")
    vec = gym.make_vec(REACH, num_envs=3, vectorization_mode="vector_entry_point")
    options = {"target": [0.22, -0.05, 0.18]}
    _compare(sync.reset(seed=2, options=options), vec.reset(seed=2, options=options), "reset", 0)
    rng = np.random.default_rng(0)
    for t in range(105):
        a = rng.uniform(-1, 1, (3, 6))
        _compare(sync.step(a), vec.step(a), f"step {t}", 0.0)
    mask = np.array([False, True, False])
    _compare(
        sync.reset(options={"reset_mask": mask.copy()}),
        vec.reset(options={"reset_mask": mask.copy()}),
        "masked reset",
        0.0,
    )
    with pytest.raises(ValueError, match="reset options"):
        vec.reset(options={"tagret": [0.2, 0, 0.2]})


@pytest.mark.parametrize("env_id", [REACH, "RX150PickPlace-v0"])
def test_reset_now_with_a_start_seed_replays_that_start_and_keeps_the_worlds_stream(env_id):
    """A world given a start seed begins the episode ``reset(seed=...)`` would begin (the
    replay of hard starts), and its own generator's next draw is the one it had before."""
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    plain = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    replayed = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point")
    vec.reset(seed=5)
    plain.reset(seed=5)
    obs, _ = vec.unwrapped.reset_now(np.array([1]), starts=[123])
    want, _ = replayed.reset(seed=123)
    np.testing.assert_array_equal(_rows_of(obs, 0), _rows_of(want, 0))
    # World 1's own next episode is the one the plain env's world 1 starts next.
    obs_next, _ = vec.unwrapped.reset_now(np.array([1]))
    plain_next, _ = plain.unwrapped.reset_now(np.array([1]))
    np.testing.assert_array_equal(_rows_of(obs_next, 0), _rows_of(plain_next, 0))
    assert not np.array_equal(_rows_of(obs_next, 0), _rows_of(want, 0))
    with pytest.raises(ValueError, match="starts must hold one seed or None per world"):
        vec.unwrapped.reset_now(np.array([0, 1]), starts=[1])
    with pytest.raises(ValueError, match=r"starts\[0\]"):
        vec.unwrapped.reset_now(np.array([0]), starts=[-3])


def _rows_of(obs, row):
    """Row ``row`` of a batched observation, Box or Dict (flattened to one array)."""
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(obs[k][row]).ravel() for k in sorted(obs)])
    return np.asarray(obs[row])


def test_deterministic_across_nthread():
    kwargs = {"mission": short_mission(), "settle_time": 0.1}
    runs = []
    for nthread in (1, 2, 3):
        vec = gym.make_vec(WAYPOINTS, 6, nthread=nthread, **kwargs)  # default: the batched env
        obs, _ = vec.reset(seed=7)
        rng = np.random.default_rng(1)
        chunks = [obs.tobytes()]
        for _ in range(40):
            obs, rew, term, trunc, info = vec.step(rng.uniform(-1, 1, (6, 6)))
            chunks += [obs.tobytes(), rew.tobytes(), term.tobytes(), trunc.tobytes()]
        assert isinstance(vec, RX150WaypointsVectorEnv) and vec.nthread == nthread
        runs.append(b"".join(chunks))
    assert runs[0] == runs[1] == runs[2]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_envs": 0}, r"num_envs.*\[1, 16384\]"),
        ({"num_envs": 10**9}, r"num_envs.*\[1, 16384\]"),
        ({"num_envs": 2.0}, r"num_envs.*integer"),
        ({"num_envs": 2, "nthread": 0}, r"nthread.*\[1, 1024\]"),
        ({"num_envs": 2, "render_mode": "rgb_array"}, r"render_mode must be None"),
        ({"num_envs": 2, "frame_skip": 0}, r"frame_skip"),
    ],
)
def test_bad_construction_arguments(kwargs, match):
    n = kwargs.pop("num_envs")
    with pytest.raises(ValueError, match=match):
        gym.make_vec(REACH, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def test_the_default_nthread_is_the_usable_cores_and_4096_worlds_run():
    # Waypoints with a short fixed mission: the cheapest reset (4096 Reach resets, one IK
    # target search each, take about 2.5x as long).
    vec = RX150WaypointsVectorEnv(4096, mission=short_mission(), settle_time=0.0)
    assert vec.nthread == len(os.sched_getaffinity(0))
    obs, _ = vec.reset(seed=0)
    obs, rew, term, trunc, _ = vec.step(np.zeros((4096, 6)))
    assert obs.shape == (4096, 42) and np.isfinite(obs).all() and not (term | trunc).any()


def test_bad_actions_name_the_shape_and_the_world():
    vec = RX150ReachVectorEnv(4, nthread=1)
    with pytest.raises(ValueError, match="reset"):
        vec.step(np.zeros((4, 6)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4, 6\).*got shape \(6,\)"):
        vec.step(np.zeros(6))
    with pytest.raises(ValueError, match=r"shape \(4, 6\).*got shape \(3, 6\)"):
        vec.step(np.zeros((3, 6)))
    bad = np.zeros((4, 6))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"world\(s\) \[2\] contain NaN"):
        vec.step(bad)
    with pytest.raises(ValueError, match=r"seed must be None, an int or a list of 4"):
        vec.reset(seed=[1, 2])


def test_the_servo_profile_moves_the_batched_worlds_through_the_profile():
    # Not a plain step to the target: a 2 s profile barely moves the arm in one control step.
    kw = {"servo_profile": "interbotix"}
    vec = gym.make_vec("RX150Reach-v0", 2, vectorization_mode="vector_entry_point", **kw)
    plain = gym.make_vec("RX150Reach-v0", 2, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    plain.reset(seed=0)
    a = np.ones((2, 6), np.float32)
    q_prof = vec.step(a)[0][:, :5]
    q_plain = plain.step(a)[0][:, :5]
    start = vec.robot.servos.goal  # the goals are the commanded targets
    assert np.allclose(start[:, :5], vec.robot.single.ctrl_high[:5])
    assert np.abs(q_plain - q_prof).max() > 0.05


def test_identified_parameters_run_in_every_world_as_in_the_single_env():
    from rx150_env.sim.params import ModelParams

    nominal = ModelParams.nominal()
    # Identified gains and friction (with a command delay: test_vector_randomization.py).
    params = nominal.replace(
        kp=tuple(0.85 * k for k in nominal.kp),
        frictionloss=tuple(2 * f for f in nominal.frictionloss),
    )
    kwargs = {"model_params": params}
    batch = gym.make_vec("RX150Reach-v0", 2, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec("RX150Reach-v0", 2, vectorization_mode="sync", **kwargs)
    actions = np.random.default_rng(1).uniform(-1, 1, (30, 2, 6)).astype(np.float32)
    ob, _ = batch.reset(seed=7)
    os_, _ = sync.reset(seed=7)
    assert np.array_equal(ob, os_)
    for a in actions:
        ob, rb, *_ = batch.step(a)
        os_, rs, *_ = sync.step(a)
        assert np.array_equal(ob, os_) and np.array_equal(rb, rs)
    batch.close()
    sync.close()
