"""The arm's IK is the real API's: ``modern_robotics.IKinSpace``, its seeds, the wrap rule and the
limit check, reconstructed here from API.md §5; and where our closed form does better."""

from __future__ import annotations

import logging
import math
import os

import modern_robotics as mr
import numpy as np
import pytest

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS
from rx150_env.arm.pose_ik import RX150_M, RX150_SLIST, fk, wrap_theta_list
from rx150_env.interbotix import InterbotixManipulatorXS
from rx150_env.interbotix.sim.session import SimOptions, close_session, open_session

SEEDS = [[0.0] * 5, [math.radians(-120), 0, 0, 0, 0], [math.radians(120), 0, 0, 0, 0]]
# 1,000 poses cost ~20 s of modern_robotics (pure Python, 2.5 ms per Newton step): the default
# run takes 100 of them; RX150_IK_POSES=1000 runs the full count (the same code).
N_POSES = int(os.environ.get("RX150_IK_POSES", "100"))


def _poses(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(11)
    q = rng.uniform(ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1], (n, 5))
    return [fk(x) for x in q]


def _expected(results, lower, upper, commands, moving_time) -> tuple[np.ndarray, bool]:
    """The API's choice among the IKinSpace results of its seeds (API.md §3, §5)."""
    theta = None
    for th, ok in results:
        theta = np.array(th, dtype=float)
        if not ok:
            continue
        theta = (theta + np.pi) % (2 * np.pi) - np.pi  # ROS 2: [-pi, pi)
        for i in range(5):
            if round(theta[i], 3) < round(lower[i], 3):
                theta[i] += 2 * np.pi
            elif round(theta[i], 3) > round(upper[i], 3):
                theta[i] -= 2 * np.pi
        trunc = [int(v * 1000) / 1000.0 for v in theta]
        if all(
            lower[i] <= trunc[i] <= upper[i] and abs(trunc[i] - commands[i]) / moving_time <= np.pi
            for i in range(5)
        ):
            return theta, True
    return theta, False


@pytest.fixture(scope="module")
def run():
    """The arm's IK on every pose, with each IKinSpace call it made recorded (a spy)."""
    open_session(SimOptions(start_pose="home"))
    logger = logging.getLogger("rx150_env.interbotix")
    logger.setLevel(logging.ERROR)
    bot = InterbotixManipulatorXS("rx150")
    calls: list = []
    real = mr.IKinSpace

    def spy(Slist, M, T, thetalist0, eomg, ev):  # noqa: N803
        out = real(Slist, M, T, thetalist0, eomg, ev)
        calls.append((Slist, M, list(thetalist0), eomg, ev, (out[0].copy(), out[1])))
        return out

    mr.IKinSpace = spy
    rows = []
    try:
        for t_sd in _poses(N_POSES):
            calls.clear()
            theta, ok = bot.arm.set_ee_pose_matrix(t_sd, execute=False)
            rows.append((t_sd, list(calls), theta, ok))
    finally:
        mr.IKinSpace = real
    yield bot, rows
    logger.setLevel(logging.NOTSET)
    close_session()


def test_newton_raphson_path_is_ikinspace_with_the_api_seeds(run) -> None:
    bot, rows = run
    info = bot.arm.group_info
    for _, calls, theta, ok in rows:
        # The seeds in order, stopping at the first that passes; the API's tolerances and model.
        assert [c[2] for c in calls] == SEEDS[: len(calls)]
        assert all(c[3] == 0.001 and c[4] == 0.001 for c in calls)
        assert all(
            np.array_equal(c[0], RX150_SLIST) and np.array_equal(c[1], RX150_M) for c in calls
        )
        exp_theta, exp_ok = _expected(
            [c[5] for c in calls],
            info.joint_lower_limits,
            info.joint_upper_limits,
            bot.arm.joint_commands,
            bot.arm.moving_time,
        )
        assert ok is exp_ok
        assert len(calls) == 3 or ok  # only a success stops early
        np.testing.assert_allclose(theta, exp_theta, rtol=0, atol=1e-9)
    solved = sum(r[3] for r in rows)
    assert 0.7 * len(rows) < solved < len(rows)  # the real API's IK misses reachable poses


def test_closed_form_solves_every_pose_the_real_ik_solves_and_more(run) -> None:
    bot, rows = run
    bot.arm.ik = "closed_form"
    try:
        for t_sd, _, _, _ in rows:
            theta, ok = bot.arm.set_ee_pose_matrix(t_sd, execute=False)
            assert ok  # every pose came from joints within the limits
            # The same success test as IKinSpace: FK within 0.001 rad / 0.001 m.
            assert np.linalg.norm(fk(theta)[:3, 3] - t_sd[:3, 3]) < 1e-3
    finally:
        bot.arm.ik = "modern_robotics"
    assert sum(not r[3] for r in rows) >= 0.05 * len(rows)  # where Newton-Raphson misses


def test_wrap_rules_of_both_generations() -> None:
    lo, hi = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
    th = np.array([7.0, -7.0, 0.5, 2.0 * np.pi + 0.1, -3.2])
    ros2 = wrap_theta_list(th, lo, hi, "ros2")
    np.testing.assert_allclose(
        ros2, [7.0 - 2 * np.pi, -7.0 + 2 * np.pi, 0.5, 0.1, -3.2 + 2 * np.pi]
    )
    ros1 = wrap_theta_list(th, lo, hi, "ros1")
    # ROS 1: Python's % keeps the divisor's sign: 7 % 2pi, -7 % -2pi; -3.2 < -pi gets + 2 pi.
    np.testing.assert_allclose(
        ros1, [7.0 % (2 * np.pi), -7.0 % (-2 * np.pi), 0.5, 0.1, -3.2 + 2 * np.pi]
    )
