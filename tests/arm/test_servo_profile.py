"""rx150_env.arm.servo_profile: the Dynamixel time-based profile, against hand-computed numbers."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.arm.servo_profile import ServoProfile, effective_accel_time, time_based_profile
from rx150_env.arm.trajectory import trapezoidal_profile
from rx150_env.errors import ConfigError


def test_default_move_matches_the_hand_computed_trapezoid() -> None:
    # API.md: T = 2, ta = 0.3, d = 1 -> 0.08824 at ta, 0.91176 at T - ta, v_max = 1/1.7.
    p = ServoProfile(np.zeros(5))
    p.set_goal(0.0, [0], [1.0])
    assert p.position(0.3)[0] == pytest.approx(0.09 / (2 * 0.3 * 1.7), abs=1e-12)
    assert p.position(0.3)[0] == pytest.approx(0.08824, abs=1e-5)
    assert p.position(1.0)[0] == pytest.approx((1.0 - 0.15) / 1.7, abs=1e-12)
    assert p.position(1.7)[0] == pytest.approx(0.91176, abs=1e-5)
    assert p.position(2.0)[0] == 1.0 and p.position(5.0)[0] == 1.0
    assert p.velocity(1.0)[0] == pytest.approx(1 / 1.7)
    assert np.all(p.position(1.0)[1:] == 0.0)  # other joints untouched
    assert p.moving(1.99) and not p.moving(2.0)


def test_accel_time_is_capped_at_half_the_move() -> None:
    p = ServoProfile([0.0], moving_time=1.0, accel_time=0.9)
    p.set_goal(0.0, None, [1.0])
    # Capped to 0.5 s: a triangle, exactly half way at the middle, peak velocity 2 rad/s.
    assert p.position(0.5)[0] == pytest.approx(0.5)
    assert p.velocity(0.5)[0] == pytest.approx(2.0)
    assert p.position(0.25)[0] == pytest.approx(0.25**2 / (2 * 0.5 * 0.5))
    assert effective_accel_time(1.0, 0.9) == 0.5


def test_register_zero_cases() -> None:
    step = ServoProfile([0.0], moving_time=0.0, accel_time=0.3)
    step.set_goal(1.0, 0, 2.0)
    assert step.position(1.0)[0] == 2.0  # Profile_Velocity 0: the goal at once
    linear = ServoProfile([0.0], moving_time=2.0, accel_time=0.0)
    linear.set_goal(0.0, 0, 1.0)
    assert linear.position(0.5)[0] == pytest.approx(0.25)
    assert linear.velocity(1.9)[0] == pytest.approx(0.5)


def test_new_goal_restarts_from_the_profile_position_and_registers_latch() -> None:
    p = ServoProfile([0.0, 0.0])
    p.set_goal(0.0, None, [1.0, -1.0])
    mid = p.position(1.0)
    p.set_times(None, 1.0, 0.2)  # written mid-move: the running move keeps 2.0 / 0.3
    assert np.allclose(p.position(1.0), mid)
    p.set_goal(1.0, [0], [0.0])  # joint 0 turns back, joint 1 goes on
    assert np.allclose(p.position(1.0), mid)  # continuous position
    assert p.position(2.0)[0] == 0.0  # 1.0 s move under the new registers
    assert p.position(2.0)[1] == -1.0
    assert p.end_time == pytest.approx(2.0)


def test_hold_puts_joints_at_rest() -> None:
    p = ServoProfile([0.0, 0.0])
    p.set_goal(0.0, None, [1.0, 1.0])
    p.hold(0.5, [1], 0.3)
    assert p.position(0.6)[1] == 0.3 and p.goal[1] == 0.3


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0.05, 5.0),
    st.floats(0.01, 1.0),
    st.floats(-0.5, 6.0),
)
def test_agrees_with_trajectory_trapezoid(q0, q1, T, frac, t) -> None:
    ta = frac * T / 2
    ref_q, ref_qd, _ = trapezoidal_profile(q0, q1, t, T, ta)
    q, qd = time_based_profile(q0, q1, t, T, ta)
    assert q == pytest.approx(float(ref_q), abs=1e-9)
    assert qd == pytest.approx(float(ref_qd), abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"position": [[0.0]]}, "position"),
        ({"position": [0.0], "moving_time": -1.0}, "moving_time"),
        ({"position": [0.0, 0.0], "accel_time": [0.1, 0.2, 0.3]}, "accel_time"),
    ],
)
def test_bad_input_names_the_field(kwargs, field) -> None:
    with pytest.raises(ConfigError, match=field):
        ServoProfile(**kwargs)
    p = ServoProfile([0.0])
    with pytest.raises(ConfigError, match="joints"):
        p.set_goal(0.0, [3], [1.0])
    with pytest.raises(ConfigError, match="goal"):
        p.set_goal(0.0, [0], [np.nan])


def test_pure_math_module() -> None:
    path = Path(__file__).resolve().parents[2] / "rx150_env" / "arm" / "servo_profile.py"
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    assert "numpy" in names and not names & {"mujoco", "gymnasium", "scipy"}


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0.0, 1.0),  # time after the previous goal
            st.lists(st.floats(-2, 2), min_size=3, max_size=3),  # goals
            st.floats(0.0, 2.0),  # moving time
            st.floats(0.0, 1.5),  # accel time
            st.booleans(),  # all joints, or only joint 1
        ),
        min_size=1,
        max_size=4,
    ),
    st.floats(0.0, 3.0),
)
def test_per_step_path_matches_the_vectorised_formula(moves, dt_after) -> None:
    p = ServoProfile(np.zeros(3))
    t = 0.0
    for dt, goal, T, ta, all_joints in moves:
        t += dt
        joints = None if all_joints else [1]
        p.set_times(joints, T, ta)
        p.set_goal(t, joints, goal if all_joints else goal[1])
    t_eval = t + dt_after
    # Reference: each joint's last move, evaluated by the pure function.
    ref = [
        time_based_profile(p._q0[j], p._q1[j], t_eval - p._t0[j], p._T[j], p._ta[j])[0]
        for j in range(3)
    ]
    np.testing.assert_allclose(p.position(t_eval), ref, atol=1e-12)
    np.testing.assert_allclose(p.position_list(t_eval), ref, atol=1e-12)
    # The block evaluation replay uses, at times before, during and after the last goals.
    grid = np.linspace(0.0, t_eval, 7)
    np.testing.assert_allclose(p.positions(grid), [p.position(x) for x in grid], atol=1e-12)
