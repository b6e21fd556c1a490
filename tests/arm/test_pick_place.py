"""Pick-and-place geometry (rx150_env.arm.grasp): grasp poses and object/target sampling.

Pure math, checked against the DH kinematics (no simulator); the MuJoCo side of the same
conventions (the pads really are parallel to the cube's faces) is in test_scene_table.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from rx150_env.arm.grasp import (
    FINGERTIP_BEYOND_EE,
    GRASP_HEIGHT,
    OBJECT_REGION,
    TOP_DOWN_PITCH,
    grasp_ee_height,
    grasp_joints,
    gripper_rotation,
    hold_ee_position,
    plan_joints,
    reachable_holding,
    sample_object_pose,
    sample_target,
    top_down_roll,
)
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, ee_pose, ee_position_single
from rx150_env.errors import ConfigError

angles = st.floats(-10.0, 10.0, allow_nan=False)
HALF = 0.015


def _wrap_quarter(a: float) -> float:
    return (a + math.pi / 4) % (math.pi / 2) - math.pi / 4


@given(angles, angles)
def test_top_down_roll_lines_the_fingers_up_with_the_faces(waist: float, yaw: float) -> None:
    roll = top_down_roll(waist, yaw)
    assert -math.pi / 4 - 1e-12 <= roll < math.pi / 4 + 1e-12
    closing = gripper_rotation(waist, TOP_DOWN_PITCH, roll)[:, 1]
    assert abs(closing[2]) < 1e-12  # horizontal
    assert abs(_wrap_quarter(math.atan2(closing[1], closing[0]) - yaw)) < 1e-9


@settings(max_examples=50)
@given(st.lists(st.floats(-1.5, 1.5), min_size=5, max_size=5))
def test_gripper_rotation_is_the_dh_end_effector_orientation(q: list[float]) -> None:
    q = np.clip(q, ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1])
    expected = ee_pose(q)[:3, :3]
    np.testing.assert_allclose(gripper_rotation(q[0], q[1:4].sum(), q[4]), expected, atol=1e-12)


def test_grasp_height_keeps_the_fingertips_off_the_table() -> None:
    assert grasp_ee_height(0.015) == pytest.approx(0.015 + GRASP_HEIGHT)
    for half in (0.01, 0.0125, 0.015, 0.02):
        ee_z = grasp_ee_height(half)
        assert ee_z - FINGERTIP_BEYOND_EE >= 0.003 - 1e-12  # tips above the table
        assert ee_z - FINGERTIP_BEYOND_EE < half  # and below the centre: pads span it


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_grasp_joints_top_down_everywhere_in_the_object_region(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos, yaw = sample_object_pose(rng, HALF)
    ee = pos.copy()
    ee[2] = grasp_ee_height(pos[2])
    res = grasp_joints(ee, yaw)
    assert res.success and res.pitch == pytest.approx(TOP_DOWN_PITCH)
    np.testing.assert_allclose(ee_position_single(res.q), ee, atol=1e-9)
    closing = ee_pose(res.q)[:3, 1]
    assert abs(_wrap_quarter(math.atan2(closing[1], closing[0]) - yaw)) < 1e-9


def test_grasp_joints_falls_back_to_the_steepest_feasible_pitch() -> None:
    far = np.array([0.38, 0.0, 0.02])  # beyond the top-down radius (0.30 m)
    res = grasp_joints(far, 0.0)
    assert res.success and 0.3 < res.pitch < TOP_DOWN_PITCH
    with pytest.raises(ConfigError, match="position"):
        grasp_joints([0.2, 0.0], 0.0)
    with pytest.raises(ConfigError, match="yaw"):
        grasp_joints([0.2, 0.0, 0.02], float("nan"))


@given(
    st.floats(0.1, 0.3),
    st.floats(-1.5, 1.5),
    st.floats(0.0, 0.2),
    st.floats(0.5, 1.6),
    st.floats(-0.8, 0.8),
    st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3),
)
def test_hold_position_puts_the_held_point_on_the_target(r, az, z, pitch, roll, offset) -> None:
    target = np.array([r * math.cos(az), r * math.sin(az), z])
    ee = hold_ee_position(target, offset, pitch, roll)
    held = ee + gripper_rotation(math.atan2(ee[1], ee[0]), pitch, roll) @ np.array(offset)
    np.testing.assert_allclose(held, target, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
@example(126)  # the nearest pitch past vertical, the waist turned by pi: 2.8 mm off before
def test_nominal_plan_grasps_the_cube_and_holds_it_on_the_target(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos, yaw = sample_object_pose(rng, HALF)
    target = sample_target(rng, pos, HALF)
    grasp, hold = plan_joints(pos, yaw, target)
    ee_grasp = np.array([pos[0], pos[1], grasp_ee_height(pos[2])])
    np.testing.assert_allclose(ee_position_single(grasp), ee_grasp, atol=1e-9)
    assert float(grasp[1:4].sum()) == pytest.approx(TOP_DOWN_PITCH)
    # The cube, carried where a centred grasp holds it, lands on the target.
    R = gripper_rotation(grasp[0], float(grasp[1:4].sum()), grasp[4])
    in_gripper = R.T @ (pos - ee_grasp)
    ee_hold = ee_position_single(hold)
    carried = ee_hold + gripper_rotation(hold[0], float(hold[1:4].sum()), hold[4]) @ in_gripper
    np.testing.assert_allclose(carried, target, atol=1e-6)  # the hold's fixed point converges
    assert np.all(hold >= ARM_JOINT_LIMITS[:, 0] - 1e-9)
    assert np.all(hold <= ARM_JOINT_LIMITS[:, 1] + 1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.floats(-0.008, 0.008), min_size=3, max_size=3))
def test_plan_holds_a_slipped_cube_where_the_gripper_holds_it(seed: int, slip) -> None:
    rng = np.random.default_rng(seed)
    pos, yaw = sample_object_pose(rng, HALF)
    target = sample_target(rng, pos, HALF)
    grasp, nominal_hold = plan_joints(pos, yaw, target)
    held = pos + np.array(slip)  # the cube slipped in the closed gripper
    R = gripper_rotation(grasp[0], float(grasp[1:4].sum()), grasp[4])
    in_gripper = R.T @ (held - ee_position_single(grasp))
    _, hold = plan_joints(held, yaw, target, q=grasp)
    carried = (
        ee_position_single(hold)
        + gripper_rotation(hold[0], float(hold[1:4].sum()), hold[4]) @ in_gripper
    )
    np.testing.assert_allclose(carried, target, atol=1e-6)  # the hold's fixed point converges
    # A cube far from the gripper is not held: the centred grasp's offset.
    far = pos + np.array([0.05, 0.0, 0.0])
    np.testing.assert_array_equal(
        plan_joints(far, yaw, target, q=grasp)[1], plan_joints(far, yaw, target)[1]
    )


def test_object_poses_lie_in_the_region_on_the_table_and_are_seeded() -> None:
    rng = np.random.default_rng(0)
    poses = [sample_object_pose(rng, HALF) for _ in range(2000)]
    pos = np.array([p for p, _ in poses])
    yaws = np.array([y for _, y in poses])
    assert OBJECT_REGION.contains(pos[:, :2]).all() and np.all(pos[:, 2] == HALF)
    assert yaws.min() >= -math.pi and yaws.max() < math.pi
    r = np.hypot(pos[:, 0], pos[:, 1])
    assert r.min() < 0.14 and r.max() > 0.27  # the whole annulus is used
    again = sample_object_pose(np.random.default_rng(0), HALF)
    np.testing.assert_array_equal(again[0], poses[0][0])
    assert again[1] == poses[0][1]


def test_targets_half_in_the_air_reachable_and_away_from_the_object() -> None:
    rng = np.random.default_rng(1)
    obj = np.array([0.2, 0.0, HALF])
    targets = np.array([sample_target(rng, obj, HALF) for _ in range(2000)])
    in_air = targets[:, 2] > HALF
    # Binomial(2000, 0.5): 4.5 sigma is +-100.
    assert abs(in_air.sum() - 1000) < 100
    assert targets[:, 2].max() <= HALF + 0.15 and targets[:, 2].min() == HALF
    assert (np.linalg.norm(targets - obj, axis=1) >= 0.05).all()
    assert OBJECT_REGION.contains(targets[:, :2]).all()
    assert reachable_holding(targets).all()
    table_only = [sample_target(rng, obj, HALF, air_probability=0.0) for _ in range(50)]
    assert all(t[2] == HALF for t in table_only)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"air_probability": 1.5}, "air_probability"),
        ({"air_probability": float("nan")}, "air_probability"),
        ({"max_height": -0.1}, "max_height"),
        ({"max_height": 1.0}, "max_height"),
        ({"min_distance": True}, "min_distance"),
    ],
)
def test_sample_target_refuses_bad_keywords(kwargs: dict, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        sample_target(np.random.default_rng(0), [0.2, 0, HALF], HALF, **kwargs)
