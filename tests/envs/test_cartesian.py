"""The Cartesian action mode (rx150_env.envs.cartesian): a zero action holds the pose, a unit
action moves the end effector the stated distance, bounds, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.envs.cartesian import CARTESIAN_BOUNDS, CARTESIAN_YAW_STEP, CartesianCommand
from rx150_env.errors import ConfigError

PICK = "RX150PickPlace-v0"
OPEN = 1.0
#: After settling, a unit move lands within this of ``cartesian_step`` (the servos' gravity
#: droop changes a little with the pose; measured at most 0.8 mm for a 1 cm step).
UNIT_TOLERANCE_M = 1.5e-3


def _settle(env, n: int = 40) -> None:
    for _ in range(n):
        env.step(np.array([0.0, 0.0, 0.0, 0.0, OPEN]))


@pytest.fixture(scope="module")
def env():
    e = gym.make(PICK, action_mode="cartesian").unwrapped
    yield e
    e.close()


def test_spaces_and_layout(env) -> None:
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (5,)
    layout = env.task.goal_layout
    assert layout["ee_command"].stop - layout["ee_command"].start == 4
    assert obs["observation"].shape == env.observation_space["observation"].shape
    # The commanded pose starts on the arm's own pose: DH position of the start targets.
    np.testing.assert_allclose(
        obs["observation"][layout["ee_command"]][:3], env.robot.cartesian.pose[:3], atol=1e-6
    )


def test_zero_action_holds_the_pose(env) -> None:
    env.reset(seed=1)
    _settle(env, 80)
    q0 = env.data.qpos[:5].copy()
    cmd0 = env.robot.cartesian.pose.copy()
    ee0 = np.array(env.robot.ee)
    _settle(env, 50)
    np.testing.assert_array_equal(env.robot.cartesian.pose, cmd0)
    # Settled: the servos creep well under a millimetre (their droop is constant, not a drift).
    assert np.abs(np.array(env.robot.ee) - ee0).max() < 5e-4
    assert np.abs(env.data.qpos[:5] - q0).max() < 1e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_unit_action_moves_the_stated_distance(env, axis: int, sign: float) -> None:
    env.reset(seed=2)
    env.step(np.array([-1.0, 0.0, -1.0, 0.0, OPEN]))  # off the start pose: gripper pointing down
    _settle(env)
    ee0 = np.array(env.robot.ee)
    action = np.zeros(5)
    action[axis], action[4] = sign, OPEN
    env.step(action)
    _settle(env)
    moved = np.array(env.robot.ee) - ee0
    expected = np.zeros(3)
    expected[axis] = sign * env.robot.cartesian.step
    assert np.abs(moved - expected).max() < UNIT_TOLERANCE_M, moved


def test_yaw_channel_turns_the_wrist(env) -> None:
    env.reset(seed=3)
    _settle(env, 5)
    before = env.robot.cartesian.pose[3]
    env.step(np.array([0.0, 0.0, 0.0, 1.0, OPEN]))
    assert env.robot.cartesian.pose[3] == pytest.approx(before + CARTESIAN_YAW_STEP)
    _settle(env)
    assert env.data.qpos[4] == pytest.approx(before + CARTESIAN_YAW_STEP, abs=2e-3)


def test_step_size_keyword() -> None:
    e = gym.make(PICK, action_mode="cartesian", cartesian_step=0.005).unwrapped
    e.reset(seed=4)
    start = e.robot.cartesian.pose.copy()
    e.step(np.array([1.0, 0.0, 0.0, 0.0, OPEN]))
    assert e.robot.cartesian.pose[0] == pytest.approx(start[0] + 0.005)
    e.close()


def test_bounds_clip_the_command() -> None:
    cmd = CartesianCommand(0.05)
    cmd.reset(np.array([0.0, 0.0, 0.0, 1.4, 0.0]))  # pointing down near the base
    for _ in range(100):
        cmd.joint_targets(np.array([0.0, 0.0, -1.0, 0.0, 0.0]))
    assert cmd.pose[2] >= CARTESIAN_BOUNDS[2, 0]
    for _ in range(100):
        cmd.joint_targets(np.array([1.0, 1.0, 1.0, 1.0, 0.0]))
    assert np.all(cmd.pose[:3] <= CARTESIAN_BOUNDS[:, 1])
    assert np.all(np.isfinite(cmd.q))
    # An unreachable corner is refused: the commanded pose stays reachable (IK exact).
    from rx150_env.arm.kinematics import ee_position_single

    np.testing.assert_allclose(ee_position_single(cmd.q), cmd.pose[:3], atol=1e-6)


def test_bad_input() -> None:
    with pytest.raises(ConfigError, match="cartesian_step"):
        gym.make(PICK, action_mode="cartesian", cartesian_step=0.5)
    with pytest.raises(ConfigError, match="cartesian_step"):
        gym.make(PICK, cartesian_step=-1.0)
    with pytest.raises(ConfigError, match="action_mode"):
        gym.make(PICK, action_mode="cartesain")
    e = gym.make(PICK, action_mode="cartesian")
    e.reset(seed=0)
    with pytest.raises(ConfigError, match=r"shape \(5,\)"):
        e.step(np.zeros(6))
    with pytest.raises(ConfigError, match="NaN"):
        e.step(np.array([0.0, np.nan, 0.0, 0.0, 0.0]))
    e.close()


#: Batched against single worlds: the same C physics and the same float64 formulas run, so
#: the two agree bit for bit here; the bound leaves room for a BLAS or libm that differs.
BATCH_TOLERANCE = 1e-9


def _allclose(a, b, what: str) -> None:
    if isinstance(a, dict):
        for k in a:
            _allclose(a[k], b[k], f"{what}[{k}]")
        return
    np.testing.assert_allclose(
        np.asarray(b), np.asarray(a), rtol=0, atol=BATCH_TOLERANCE, err_msg=what
    )


def test_batched_cartesian_episodes_match_the_single_env() -> None:
    """Three batched worlds against SyncVectorEnv over single envs, same seeds and actions: the
    Cartesian expert with exploration noise (grasps, carries, the cube's contacts), a world
    whose physics diverges, and autoresets over two episodes each (150 steps)."""
    from rx150_env.envs.vector_env import RX150PickPlaceVectorEnv
    from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert

    n, steps = 3, 310
    sync = gym.make_vec(PICK, num_envs=n, vectorization_mode="sync", action_mode="cartesian")
    vec = gym.make_vec(
        PICK,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        nthread=2,
        action_mode="cartesian",
    )
    assert isinstance(vec, RX150PickPlaceVectorEnv)
    assert vec.single_action_space.shape == (5,)
    expert = CartesianPickPlaceExpert(sync.envs[0])
    obs_s, info_s = sync.reset(seed=21)
    obs_v, info_v = vec.reset(seed=21)
    _allclose(obs_s, obs_v, "reset obs")
    rng = np.random.default_rng(3)
    successes = ends = 0
    for t in range(steps):
        action, _ = expert.predict(obs_s)
        action = action + rng.normal(0.0, 0.3, action.shape) * (np.arange(n) == 2)[:, None]
        if t == 200:  # world 1's physics diverges; the others carry on
            sync.envs[1].unwrapped.data.qvel[:] = 1e30
            vec.robot.qvel[1] = 1e30
        obs_s, rew_s, term_s, trunc_s, info_s = sync.step(action)
        obs_v, rew_v, term_v, trunc_v, info_v = vec.step(action)
        _allclose(obs_s, obs_v, f"step {t} obs")
        _allclose(rew_s, rew_v, f"step {t} reward")
        assert np.array_equal(term_s, term_v) and np.array_equal(trunc_s, trunc_v), f"step {t}"
        assert np.array_equal(info_s["is_success"], info_v["is_success"]), f"step {t}"
        _allclose(info_s["distance"], info_v["distance"], f"step {t} distance")
        if t == 200:
            assert term_v[1] and "MuJoCo diverged" in info_v["physics_error"][1]
        ends += int((term_s | trunc_s).sum())
        successes += int(np.sum(info_v["is_success"] & trunc_v))
    assert ends >= 2 * n  # every world crossed an autoreset
    assert successes >= 2  # the expert placed cubes: grasps and carries were compared
    sync.close()
    vec.close()


@pytest.mark.parametrize("seed", range(4))
def test_batch_command_equals_the_single_command_row_by_row(seed: int) -> None:
    """``BatchCartesianCommand`` over 6 worlds against 6 ``CartesianCommand``: random starts,
    actions past the bounds and into unreachable corners, subsets of worlds per call."""
    from rx150_env.envs.cartesian import BatchCartesianCommand

    rng = np.random.default_rng(seed)
    n = 6
    q0 = rng.uniform(-0.6, 0.6, (n, 5)) + (0.0, 0.0, 0.0, 1.0, 0.0)
    singles = [CartesianCommand(0.03) for _ in range(n)]
    batch = BatchCartesianCommand(0.03, n)
    for w in range(n):
        singles[w].reset(q0[w])
    batch.reset(np.arange(n), q0)
    np.testing.assert_array_equal(batch.pose, np.stack([c.pose for c in singles]))
    for _ in range(60):
        ids = np.flatnonzero(rng.random(n) < 0.7)
        actions = rng.uniform(-1.0, 1.0, (len(ids), 5)) * (rng.random((len(ids), 1)) < 0.8)
        got = batch.joint_targets(actions, ids)
        want = (
            np.stack([singles[w].joint_targets(a) for w, a in zip(ids, actions, strict=True)])
            if len(ids)
            else got
        )
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(batch.pose, np.stack([c.pose for c in singles]))
        np.testing.assert_array_equal(batch.q, np.stack([c.q for c in singles]))


def test_batched_cartesian_refuses_bad_actions() -> None:
    from rx150_env.envs.vector_env import RX150PickPlaceVectorEnv

    vec = RX150PickPlaceVectorEnv(2, action_mode="cartesian")
    vec.reset(seed=0)
    with pytest.raises(ConfigError, match=r"\(2, 5\).*dx, dy, dz, dyaw, gripper"):
        vec.step(np.zeros((2, 6)))
    with pytest.raises(ConfigError, match="world.*1.*NaN"):
        vec.step(np.array([[0.0] * 5, [np.nan] + [0.0] * 4]))
    vec.close()


def test_deterministic() -> None:
    def run():
        e = gym.make(PICK, action_mode="cartesian")
        obs, _ = e.reset(seed=7)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(20):
            obs, *_ = e.step(rng.uniform(-1, 1, 5))
            out.append(obs["observation"])
        e.close()
        return np.array(out)

    np.testing.assert_array_equal(run(), run())
