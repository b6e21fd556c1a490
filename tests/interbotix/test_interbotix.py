"""rx150_env.interbotix: the real API's rules, against hand-computed expectations (API.md §3-§7)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from rx150_env.arm.pose_ik import fk
from rx150_env.errors import ConfigError
from rx150_env.interbotix import InterbotixException, InterbotixManipulatorXS
from rx150_env.interbotix import angle_manipulation as ang
from rx150_env.interbotix.ros1 import InterbotixManipulatorXS as ManipulatorROS1
from rx150_env.interbotix.sim.driver import SimulatedXSDriver
from rx150_env.interbotix.sim.session import SimOptions, close_session, open_session
from rx150_env.sim.model import asset_path


@pytest.fixture
def session():
    sim = open_session(SimOptions(start_pose="home"))
    yield sim
    close_session()


@pytest.fixture
def bot(session):
    return InterbotixManipulatorXS("rx150", "arm", "gripper")


def _driver(sim):
    return sim.drivers["rx150"]


def _goals_sent(sim) -> int:
    return len(_driver(sim)._rec.cmd_time)


# ----- limit check -------------------------------------------------------------------------
def test_goals_are_truncated_to_3_decimals_towards_zero_at_a_limit(session, bot) -> None:
    # elbow upper limit 95 deg = 1.6580628 (float32): 1.6589 truncates to 1.658 (inside),
    # 1.6591 to 1.659 (outside). Lower limit -1.7802358: -1.7809 -> -1.780 inside.
    assert bot.arm.set_joint_positions([0, 0, 1.6589, 0, 0], moving_time=1.0) is True
    assert bot.arm.get_joint_commands()[2] == 1.6589  # the untruncated value is sent
    assert bot.arm.set_joint_positions([0, 0, 1.6591, 0, 0]) is False
    bot.arm.set_trajectory_time(moving_time=2.0)  # 3.44 rad in 1.0 s would break the speed limit
    assert bot.arm.set_single_joint_position("elbow", -1.7809) is True
    assert bot.arm.set_single_joint_position("elbow", -1.7811) is False
    why = [r["why"] for r in session.calls.records if r.get("why")]
    assert "position limit: joint 'elbow'" in why[0] and "1.659" in why[0]


def test_velocity_limit_uses_the_previous_moving_time_and_sends_nothing(session, bot) -> None:
    bot.arm.set_trajectory_time(moving_time=0.5)
    sent, t0 = _goals_sent(session), session.clock.now()
    # 2.0 rad / 0.5 s = 4 rad/s > pi: refused even though this call asks for 2.0 s.
    assert bot.arm.set_joint_positions([2.0, 0, 0, 0, 0], moving_time=2.0) is False
    assert _goals_sent(session) == sent and session.clock.now() == t0  # nothing sent, no wait
    assert bot.arm.moving_time == 0.5  # and the refused call's moving_time was not applied
    assert _driver(session).get_registers("group", "arm", "Profile_Velocity") == [500] * 5
    assert "velocity limit: joint 'waist'" in session.calls.records[-1]["why"]
    # Checked against 2.0 s (1 rad/s), executed in 0.5 s (4 rad/s): the check lets it through.
    bot.arm.set_trajectory_time(moving_time=2.0)
    assert bot.arm.set_joint_positions([2.0, 0, 0, 0, 0], moving_time=0.5) is True
    assert session.clock.now() == pytest.approx(t0 + 0.5)


def test_moving_time_persists_and_registers_are_written_only_on_change(session, bot) -> None:
    drv = _driver(session)
    writes = []
    original = drv.set_registers
    drv.set_registers = lambda *a: (writes.append(a), original(*a))[1]
    t0 = session.clock.now()
    assert bot.arm.set_joint_positions([0.3, 0, 0, 0, 0], moving_time=1.0, accel_time=0.25)
    assert session.clock.now() == pytest.approx(t0 + 1.0)
    assert writes == [
        ("group", "arm", "Profile_Velocity", 1000),
        ("group", "arm", "Profile_Acceleration", 250),
    ]
    assert bot.arm.set_single_joint_position("waist", 0.0)  # no times: the 1.0 s persists
    assert session.clock.now() == pytest.approx(t0 + 2.0)
    bot.arm.go_to_home_pose(moving_time=1.0)  # unchanged value: no register write
    assert len(writes) == 2 and drv.profile.moving_time[0] == 1.0


def test_home_and_sleep_poses_skip_the_checks(session, bot) -> None:
    bot.arm.set_trajectory_time(moving_time=0.2)
    # Home -> sleep is 1.8 rad on the shoulder in 0.2 s (9 rad/s): no check, it is sent.
    assert bot.arm.go_to_sleep_pose() is None
    assert bot.arm.get_joint_commands() == pytest.approx([0, -1.80, 1.55, 0.8, 0], abs=1e-6)


def test_wrong_number_of_joints_is_a_value_error_before_anything_moves(session, bot) -> None:
    sent = _goals_sent(session)
    with pytest.raises(ValueError, match=r"5 joints \('waist', 'shoulder'"):
        bot.arm.set_joint_positions([-1.0, 0.5, 0.5, 0, -0.5, 1.57])
    with pytest.raises(ValueError, match="joint 'elbow' must be a finite number"):
        bot.arm.set_joint_positions([0, 0, float("nan"), 0, 0])
    assert _goals_sent(session) == sent
    assert session.calls.records[-1]["exception"].startswith("ConfigError")


# ----- end effector ------------------------------------------------------------------------
def test_yaw_is_replaced_by_atan2_on_five_joints(session, bot) -> None:
    theta, ok = bot.arm.set_ee_pose_components(x=0.2, y=0.1, z=0.2, yaw=1.0, blocking=False)
    assert ok
    assert theta[0] == pytest.approx(math.atan2(0.1, 0.2), abs=1e-4)
    rpy = ang.rotation_matrix_to_euler_angles(bot.arm.get_ee_pose_command()[:3, :3])
    assert rpy[2] == pytest.approx(math.atan2(0.1, 0.2), abs=1e-12)  # T_sb is the target
    # The same pose as a matrix with the passed yaw is out of a 5-DOF arm's reach.
    t_sd = np.identity(4)
    t_sd[:3, :3] = ang.euler_angles_to_rotation_matrix([0.0, 0.0, 1.0])
    t_sd[:3, 3] = [0.2, 0.1, 0.2]
    theta, ok = bot.arm.set_ee_pose_matrix(t_sd, execute=False)
    assert ok is False and isinstance(theta, np.ndarray)


def test_ee_pose_matrix_sets_the_target_and_moves_there(session, bot) -> None:
    t_sd = fk([0.3, 0.2, 0.1, 0.4, 0.5])
    theta, ok = bot.arm.set_ee_pose_matrix(t_sd, moving_time=1.0)
    assert ok and np.allclose(fk(theta), t_sd, atol=2e-3)
    assert bot.arm.get_ee_pose_command() is not t_sd
    assert np.array_equal(bot.arm.get_ee_pose_command(), t_sd)
    # Measured pose: within the servo's gravity droop (kp 50 N m/rad, a few mm at this reach).
    assert np.linalg.norm(bot.arm.get_ee_pose()[:3, 3] - t_sd[:3, 3]) < 0.01


def test_cartesian_trajectory_refuses_y_and_yaw_on_five_joints(session, bot) -> None:
    t0, sent = session.clock.now(), _goals_sent(session)
    assert bot.arm.set_ee_cartesian_trajectory(y=0.05) is False
    assert bot.arm.set_ee_cartesian_trajectory(yaw=0.1) is False
    assert session.clock.now() == t0 and _goals_sent(session) == sent


def test_cartesian_trajectory_partial_plan_sends_nothing(session, bot) -> None:
    bot.arm.set_ee_pose_components(x=0.25, z=0.2, moving_time=1.0)
    t0, sent, cmds = session.clock.now(), _goals_sent(session), bot.arm.get_joint_commands()
    # 0.6 m further out is beyond the 0.45 m reach: planning stops part-way.
    assert bot.arm.set_ee_cartesian_trajectory(x=0.6) is False
    assert session.clock.now() == t0 and _goals_sent(session) == sent
    why = session.calls.records[-1]["why"]
    assert bot.arm.get_joint_commands() == cmds
    assert "% of the trajectory planned" in why and not why.startswith("0.00")


def test_cartesian_trajectory_executes_waypoints_and_keeps_its_moving_time(session, bot) -> None:
    bot.arm.set_ee_pose_components(x=0.25, z=0.2, moving_time=1.0)
    start = bot.arm.get_ee_pose_command()
    t0, sent = session.clock.now(), _goals_sent(session)
    assert bot.arm.set_ee_cartesian_trajectory(z=-0.1, moving_time=0.5) is True
    # N = int(0.5 / 0.05) = 10 waypoints + the start point, one goal per joint each; the wait is
    # moving_time + wp_moving_time.
    assert _goals_sent(session) - sent == 11 * 5
    assert session.clock.now() == pytest.approx(t0 + 0.7)
    assert bot.arm.moving_time == 0.5  # the passed moving_time became the default
    end = bot.arm.get_ee_pose_command()
    assert end[:3, 3] == pytest.approx(start[:3, 3] + [0, 0, -0.1], abs=1e-9)
    assert np.allclose(fk(bot.arm.get_joint_commands())[:3, 3], end[:3, 3], atol=1e-3)


# ----- start-up registers ------------------------------------------------------------------
def test_ros2_start_up_keeps_the_servo_registers_ros1_writes_them() -> None:
    for cls, quirks, expected in (
        (InterbotixManipulatorXS, True, 2000),  # ROS 2 bug: API sleeps 1.5 s, servos move 2.0 s
        (ManipulatorROS1, True, 1500),
        (InterbotixManipulatorXS, False, 1500),  # quirks off: written at start-up
    ):
        sim = open_session(SimOptions(startup_quirks=quirks))
        bot = cls("rx150", moving_time=1.5, accel_time=0.3)
        assert bot.arm.moving_time == 1.5
        assert _driver(sim).get_registers("group", "arm", "Profile_Velocity") == [expected] * 5
    close_session()


def test_ros2_second_robot_without_node_raises(session, bot) -> None:
    with pytest.raises(InterbotixException):
        InterbotixManipulatorXS("rx150")


# ----- gripper -----------------------------------------------------------------------------
@pytest.mark.parametrize(("pressure", "pwm"), [(0.0, 150.0), (0.5, 250.0), (1.0, 350.0)])
def test_gripper_pwm_for_pressure(session, pressure, pwm) -> None:
    bot = InterbotixManipulatorXS("rx150", gripper_pressure=pressure)
    bot.gripper.grasp(delay=0.5)
    rec = session.calls.records[-1]
    assert rec["name"] == "gripper.grasp" and rec["pwm"] == -pwm
    assert _driver(session)._goal[5] == -pwm or _driver(session)._goal[5] == 0.0


def test_gripper_set_pressure_and_the_at_limit_no_op(session, bot) -> None:
    bot.gripper.set_pressure(1.0)
    bot.gripper.release(delay=1.5)  # opens fully; the 50 Hz timer then sends 0
    assert bot.gripper.get_finger_position() >= 0.037
    assert _driver(session)._goal[5] == 0.0
    assert session.calls.records[-1]["pwm"] == 350.0
    t0 = session.clock.now()
    bot.gripper.release(delay=1.0)  # already open: nothing sent, no sleep
    assert session.clock.now() == t0 and session.calls.records[-1]["pwm"] is None
    bot.gripper.grasp(delay=1.5)
    assert bot.gripper.get_finger_position() <= 0.015


def test_gripper_holds_pwm_while_stalled_on_an_object(session) -> None:
    # A fixed 28 mm wide block between the pads at the home pose (pads' inner faces are 11 mm
    # inside each finger's position, so the left finger stops near 0.014 + 0.011 = 0.025 m).
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.3466, 0, 0.25457], size=[0.01, 0.014, 0.01],
        contype=1, conaffinity=2,
    )  # fmt: skip
    drv = SimulatedXSDriver(start_pose="home", model=spec.compile())
    session.drivers["rx150"] = drv
    session.clock.add_driver(drv)
    bot = InterbotixManipulatorXS("rx150")
    bot.gripper.release(delay=1.5)
    bot.gripper.grasp(delay=1.5)
    x = bot.gripper.get_finger_position()
    assert 0.021 < x < 0.026  # on the block (soft contact: a millimetre or two of squeeze)
    session.clock.sleep(0.5)
    assert bot.gripper.get_finger_position() == pytest.approx(x, abs=1e-4)  # stalled
    assert drv._goal[5] == -250.0  # the timer never sees the lower limit: PWM stays on
    stall = 250 / 885 * 1.5 / 0.01337  # N: the PWM-limited stall force at the fingers
    assert drv.data.actuator_force[drv._act[5]] == pytest.approx(-stall, rel=0.05)


# ----- modes -------------------------------------------------------------------------------
def test_operating_modes_simulated_or_refused_by_name(session, bot) -> None:
    with pytest.raises(ConfigError, match="'current' needs current sensing.*'wrist_angle'"):
        bot.core.robot_set_operating_modes("group", "arm", "current")
    with pytest.raises(ConfigError, match="'linear_position' is not simulated for motor 'waist'"):
        bot.core.robot_set_operating_modes("group", "arm", "linear_position")
    q0 = bot.arm.get_joint_positions()
    bot.core.robot_set_operating_modes(cmd_type="group", name="arm", mode="pwm")
    bot.core.robot_write_commands(group_name="arm", commands=[300, 0, 0, 0, 0])
    session.clock.sleep(0.5)
    q1 = bot.arm.get_joint_positions()
    assert q1[0] - q0[0] > 0.3  # the waist turns under PWM
    assert bot.core.robot_get_motor_registers("group", "arm", "Operating_Mode") == [16] * 5
    bot.core.robot_set_operating_modes("single", "shoulder", "current")
    bot.core.robot_set_operating_modes("group", "arm", "position", "time", 1000, 200)
    bot.arm.capture_joint_positions()
    assert bot.arm.go_to_home_pose() is None
    bot.core.robot_set_operating_modes("single", "waist", "velocity")
    bot.core.robot_write_joint_command("waist", 50)  # 50 x 0.229 rpm = 1.2 rad/s
    session.clock.sleep(0.3)
    # A velocity servo (gain 2 N m s/rad) against the joint's damping 0.1 and friction 0.1:
    # v = (2 x 1.2 - 0.1) / 2.1 = 1.095 rad/s.
    assert bot.core.robot_get_single_joint_state("waist")["velocity"] == pytest.approx(
        (2 * 50 * 0.229 * 2 * np.pi / 60 - 0.1) / 2.1, rel=0.03
    )


def test_torque_off_lets_gravity_act_and_capture_resyncs(session, bot) -> None:
    bot.arm.set_joint_positions([0, 0.5, 0, 0, 0], moving_time=1.0)
    bot.core.robot_torque_enable("group", "arm", False)
    session.clock.sleep(1.0)
    q = bot.arm.get_joint_positions()
    assert q[1] > 0.55  # the arm sags forward (onto the floor) with the torque off
    bot.core.robot_torque_enable("group", "arm", True)
    bot.arm.capture_joint_positions()
    assert bot.arm.get_joint_commands() == pytest.approx(q, abs=1e-9)


def test_unsupported_model_lists_the_simulated_ones(session) -> None:
    with pytest.raises(
        ConfigError, match=r"'wx250' is not simulated; simulated models: \('rx150',\)"
    ):
        InterbotixManipulatorXS("wx250")
    sim = open_session(SimOptions(as_model="rx150"))
    bot = InterbotixManipulatorXS("wx250")
    assert bot.arm.group_info.num_joints == 5 and sim.warnings


# ----- generations and helpers -------------------------------------------------------------
def test_ros1_flavour_names_and_return_types(session) -> None:
    bot = ManipulatorROS1("rx150", "arm", "gripper", None, 1.0, 0.3, 0.5, 150, 350, False)
    assert bot.dxl is bot.core
    assert (
        bot.dxl.robot_get_motor_registers("group", "arm", "Profile_Velocity").values == [1000] * 5
    )
    bot.dxl.robot_write_trajectory("group", "arm", "position", [{0.0: [0.0] * 5}, {0.5: [0.2] * 5}])
    session.clock.sleep(0.6)
    assert _driver(session).profile.goal == pytest.approx([0.2] * 5)
    bot.gripper.open(0.5)
    assert session.calls.records[-1]["pwm"] == 250.0
    bot.gripper.close(delay=0.5)
    assert session.calls.records[-1]["pwm"] == -250.0
    assert bot.arm.check_joint_limits([0, 0, 0, 0, 0]) is True  # ROS 1 public helper names
    assert bot.arm.set_relative_ee_position_wrt_to_base_frame(dz=-0.05, blocking=False)[1]


@pytest.mark.parametrize("rpy", [(0.3, -0.4, 2.0), (-2.5, 1.2, -0.7), (0.0, 0.0, 3.0)])
def test_euler_angles_are_static_xyz(rpy) -> None:
    def rot(axis: int, a: float) -> np.ndarray:
        c, s = math.cos(a), math.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.identity(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m

    r = ang.euler_angles_to_rotation_matrix(rpy)
    np.testing.assert_allclose(r, rot(2, rpy[2]) @ rot(1, rpy[1]) @ rot(0, rpy[0]), atol=1e-12)
    np.testing.assert_allclose(ang.rotation_matrix_to_euler_angles(r), rpy, atol=1e-12)
    assert ang.eulerAnglesToRotationMatrix is ang.euler_angles_to_rotation_matrix
    x, y, z, w = ang.quaternion_from_euler(*rpy)  # the same rotation as a unit quaternion
    assert w * w + x * x + y * y + z * z == pytest.approx(1.0)
    assert 2 * math.acos(min(1.0, abs(w))) == pytest.approx(
        math.acos(max(-1.0, (np.trace(r) - 1) / 2)), abs=1e-9
    )


def test_position_p_gain_scales_the_servo_stiffness(session, bot) -> None:
    bot.arm.set_joint_positions([0, 0.6, 0, 0, 0], moving_time=1.0)
    session.clock.sleep(1.0)
    droop = bot.arm.get_joint_positions()[1] - 0.6  # gravity pulls the shoulder forward
    bot.core.robot_set_motor_pid_gains("single", "shoulder", 400)  # half the factory 800
    session.clock.sleep(1.5)
    # Droop g/kp doubles, up to the friction dead band frictionloss/kp of each equilibrium.
    m = _driver(session).model
    friction = m.dof_frictionloss[m.jnt_dofadr[m.joint("shoulder").id]]
    band = friction / 25.0 + friction / 50.0
    assert abs(bot.arm.get_joint_positions()[1] - 0.6 - 2 * droop) <= band
    assert bot.arm.get_joint_positions()[1] - 0.6 > 1.25 * droop
    assert bot.core.robot_get_motor_registers("single", "shoulder", "Position_P_Gain") == [400]
    bot.core.robot_reboot_motors("single", "shoulder", True)  # torque off and on: holds here
    assert _driver(session).profile.goal[1] == pytest.approx(bot.arm.get_joint_positions()[1])


def test_gripper_only_robot(session) -> None:
    from rx150_env.interbotix import InterbotixGripperXS

    g = InterbotixGripperXS("rx150", "gripper", gripper_pressure=1.0)
    assert g.dxl is g.core and not hasattr(g, "arm")
    g.gripper.grasp(1.0)
    assert g.gripper.get_finger_position() <= 0.015
    assert g.gripper.get_gripper_position() == pytest.approx(-0.378, abs=0.02)  # horn angle
