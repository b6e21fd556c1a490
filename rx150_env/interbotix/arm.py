"""``InterbotixManipulatorXS`` and ``InterbotixArmXSInterface`` (``bot`` and ``bot.arm``).

Mirrors ``interbotix_xs_modules.(xs_robot.)arm``: the same names, argument order, defaults and
return values, with the real rules (API.md §3-§6): the 3-decimal limit check against the
*previous* ``moving_time``, nothing sent on failure, blocking = sleep ``moving_time`` (on the
simulation clock), registers written only when a time changes, IK by ``modern_robotics`` with the
three seeds and the wrap rule, the 5-DOF yaw override, the Cartesian trajectory as N IK
waypoints. Deliberate differences are listed in docs/interbotix.md ("Deviations").

The class here is the current (ROS 2 humble+) generation, and also accepts ROS 1's keywords;
``rx150_env.interbotix.ros1`` has the ROS 1 flavour (wrap rule, start-up registers, names).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from rx150_env.arm.pose_ik import IK_METHODS, closed_form_ik, fk, mr_ik, wrap_theta_list
from rx150_env.errors import ConfigError, check_choice
from rx150_env.interbotix import angle_manipulation as ang
from rx150_env.interbotix import mr_descriptions as mrd
from rx150_env.interbotix.core import InterbotixRobotXSCore, driver_of, generation_of
from rx150_env.interbotix.gripper import InterbotixGripperXSInterface
from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.session import api_call, note

__all__ = ["InterbotixManipulatorXS", "InterbotixArmXSInterface", "InterbotixGripperXSInterface"]

REV = 2 * np.pi
_MAX_PROFILE_S = 32.767  # Profile_Velocity / Profile_Acceleration hold at most 32767 ms


class InterbotixManipulatorXS:
    """Standalone arm + gripper: ``.core`` (alias ``.dxl``), ``.arm``, ``.gripper``.

    Positional order is the real one (ROS 2; ROS 1's is the same up to
    ``gripper_pressure_upper_limit``). ``ik`` (``"modern_robotics"`` or ``"closed_form"``) is our
    addition; None takes the session's default.
    """

    _generation = "ros2"
    _core_class: type = InterbotixRobotXSCore

    @api_call("InterbotixManipulatorXS", constructor=True)
    def __init__(
        self,
        robot_model: str,
        group_name: str = "arm",
        gripper_name: str | None = "gripper",
        robot_name: str | None = None,
        moving_time: float = 2.0,
        accel_time: float = 0.3,
        gripper_pressure: float = 0.5,
        gripper_pressure_lower_limit: int = 150,
        gripper_pressure_upper_limit: int = 350,
        topic_joint_states: str = "joint_states",
        logging_level: Any = ros.LoggingSeverity.INFO,
        node_name: str = "robot_manipulation",
        node: Any = None,
        iterative_update_fk: bool = True,
        args: Any = None,
        *,
        init_node: bool = True,
        start_on_init: bool = True,
        ik: str | None = None,
        _session: Any = None,
    ) -> None:
        self.core = self._core_class(
            robot_model=robot_model,
            robot_name=robot_name,
            topic_joint_states=topic_joint_states,
            logging_level=logging_level,
            node_name=node_name,
            node=node,
            args=args,
            init_node=init_node,
            _session=_session,
        )
        self._sim = self.core._sim
        self._robot_name = self.core.robot_name
        self.dxl = self.core
        self.arm = InterbotixArmXSInterface(
            core=self.core,
            robot_model=robot_model,
            group_name=group_name,
            moving_time=moving_time,
            accel_time=accel_time,
            iterative_update_fk=iterative_update_fk,
            ik=ik,
        )
        if gripper_name is not None:
            self.gripper = InterbotixGripperXSInterface(
                core=self.core,
                gripper_name=gripper_name,
                gripper_pressure=gripper_pressure,
                gripper_pressure_lower_limit=gripper_pressure_lower_limit,
                gripper_pressure_upper_limit=gripper_pressure_upper_limit,
            )
        self.robot_name = robot_name

    def get_node(self) -> Any:
        """The robot's node (ROS 2)."""
        return self.core.get_node()

    def start(self) -> None:
        """ROS 2 galactic: start spinning (nothing to spin in simulation)."""

    def run(self) -> None:
        """ROS 2 galactic: the spin thread's target (nothing to spin in simulation)."""

    def shutdown(self) -> None:
        """ROS 2 galactic: destroy the node."""
        self.core.get_node().destroy_node()


class InterbotixArmXSInterface:
    """The arm group (``bot.arm``).

    Args:
        core: The robot's ``InterbotixRobotXSCore``.
        robot_model: Model string (resolved to the simulated model).
        group_name: Joint group (``"arm"``).
        moving_time: Default move time (s).
        accel_time: Default ramp time (s).
        iterative_update_fk: Refresh ``T_sb`` after each move (ROS 2).
        ik: ``"modern_robotics"`` (the real API's) or ``"closed_form"`` (ours); None: the
            session's default.
    """

    def __init__(
        self,
        core: InterbotixRobotXSCore,
        robot_model: str,
        group_name: str,
        moving_time: float = 2.0,
        accel_time: float = 0.3,
        iterative_update_fk: bool = True,
        *,
        ik: str | None = None,
    ) -> None:
        self.core = core
        self._sim = core._sim
        self._robot_name = core.robot_name
        self._generation = generation_of(core)
        self.robot_model = robot_model
        self.group_name = group_name
        self.iterative_update_fk = iterative_update_fk
        self.ik = check_choice(self._sim.options.ik if ik is None else ik, "ik", IK_METHODS)
        self.robot_des = getattr(mrd, self._sim.resolve_model(robot_model))
        self.group_info = core.robot_get_robot_info("group", group_name)
        logger = core.get_logger()
        if self.group_info.profile_type != "time":
            logger.warning(f"Group '{group_name}' profile_type not set to 'time'.")
        if self.group_info.mode != "position":
            logger.warning(f"Group '{group_name}' operating mode not set to 'position'.")
        n = self.group_info.num_joints
        self.initial_guesses = [[0.0] * n for _ in range(3)]
        self.initial_guesses[1][0] = np.deg2rad(-120)
        self.initial_guesses[2][0] = np.deg2rad(120)
        js = core.joint_states
        self.joint_commands = [
            js.position[core.js_index_map[j]] for j in self.group_info.joint_names
        ]
        self.T_sb = fk(self.joint_commands, self.robot_des.Slist, self.robot_des.M)
        self.info_index_map = dict(zip(self.group_info.joint_names, range(n), strict=True))
        # API.md §4: ROS 1 starts with an empty cache, so its first set_trajectory_time writes
        # the registers; ROS 2 caches the constructor's values first and never writes them.
        if self._generation == "ros1" or not self._sim.options.startup_quirks:
            self.moving_time, self.accel_time = None, None
        else:
            self.moving_time, self.accel_time = moving_time, accel_time
        self.set_trajectory_time(moving_time, accel_time)
        if self._generation == "ros2" and self._sim.options.startup_quirks:
            self._warn_unapplied_times(moving_time, accel_time)
        logger.info(
            f"\n\tArm Group Name: {self.group_name}"
            f"\n\tMoving Time: {self.moving_time:.2f} seconds"
            f"\n\tAcceleration Time: {self.accel_time:.2f} seconds"
            "\n\tDrive Mode: Time-Based-Profile"
        )

    def _warn_unapplied_times(self, moving_time: float, accel_time: float) -> None:
        """Warn once when the ROS 2 constructor's times differ from what the servos hold
        (API.md §4: the real constructor caches them, so they are never written)."""
        drv = driver_of(self.core)
        held = [
            drv.get_registers("group", self.group_name, reg)[0] / 1000.0
            for reg in ("Profile_Velocity", "Profile_Acceleration")
        ]
        given = (moving_time, accel_time)
        names = ("moving_time", "accel_time")
        off = [k for k in range(2) if int(given[k] * 1000) != int(held[k] * 1000)]
        if not off:
            return
        asked = " and ".join(f"{names[k]}={given[k]:g} s" for k in off)
        kept = " and ".join(f"{held[k]:g} s" for k in off)
        msg = (
            f"{asked} given to the ROS 2 InterbotixManipulatorXS constructor do(es) not reach "
            f"the servos (a quirk of the real ROS 2 API, reproduced): they keep {kept} from "
            f"the motor config while the API waits and checks speeds with {asked}, until a "
            f"call passes another time. Apply them with bot.arm.set_trajectory_time("
            f"{held[0]:g}, {held[1]:g}) then bot.arm.set_trajectory_time({given[0]:g}, "
            f"{given[1]:g}) (it writes only values that differ from the ones it holds)"
        )
        if msg not in self._sim.warnings:
            self.core.get_logger().warning(msg)
            self._sim.warn(msg, log=False)

    # ----- helpers of the real API --------------------------------------------------------
    def _joint_names(self) -> tuple[str, ...]:
        return tuple(self.group_info.joint_names)

    def _check_count(self, positions: Any, what: str) -> list[float]:
        """Deviation: a wrong number of values is a ValueError before anything moves."""
        try:
            values = list(positions)
        except TypeError:
            raise ConfigError(
                f"{what} must be a sequence of {self.group_info.num_joints} joint values "
                f"{self._joint_names()}; got {positions!r}"
            ) from None
        if len(values) != self.group_info.num_joints:
            raise ConfigError(
                f"{what} has {len(values)} values; group '{self.group_name}' has "
                f"{self.group_info.num_joints} joints {self._joint_names()}"
            )
        for name, v in zip(self._joint_names(), values, strict=True):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise ConfigError(f"{what}: joint {name!r} must be a finite number; got {v!r}")
        return values

    def _check_moving_time(self) -> None:
        if not self.moving_time:
            raise ConfigError(
                "moving_time is 0, and the velocity check divides by it (the real API raises "
                "ZeroDivisionError here); use a moving_time > 0"
            )

    def _publish_commands(
        self,
        positions: list[float],
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> None:
        self.set_trajectory_time(moving_time, accel_time)
        self.joint_commands = list(positions)
        self.core.pub_group.publish(ros.JointGroupCommand(self.group_name, self.joint_commands))
        if blocking:
            self.core.get_clock().sleep_for(
                ros.Duration(nanoseconds=int(self.moving_time * ros.S_TO_NS))
            )
        if self.iterative_update_fk:
            self._update_Tsb()

    publish_positions = _publish_commands  # ROS 1 name

    def _check_joint_limits(self, positions: list[float]) -> bool:
        self._check_moving_time()
        info = self.group_info
        theta_list = [int(elem * 1000) / 1000.0 for elem in positions]
        speed_list = [
            abs(goal - current) / float(self.moving_time)
            for goal, current in zip(theta_list, self.joint_commands, strict=False)
        ]
        for x in range(info.num_joints):
            name = info.joint_names[x]
            lo, hi = info.joint_lower_limits[x], info.joint_upper_limits[x]
            if not (lo <= theta_list[x] <= hi):
                self._refuse("position", name, theta_list[x], f"[{lo:.6g}, {hi:.6g}] rad")
                return False
            if speed_list[x] > info.joint_velocity_limits[x]:
                self._refuse_speed(name, theta_list[x], x, speed_list[x])
                return False
        return True

    check_joint_limits = _check_joint_limits  # ROS 1 name

    def _check_single_joint_limit(self, joint_name: str, position: float) -> bool:
        self._check_moving_time()
        if joint_name not in self.info_index_map:
            raise ConfigError(
                f"joint_name must be one of {self._joint_names()}; got {joint_name!r}"
            )
        if isinstance(position, bool) or not isinstance(position, numbers.Real):
            raise ConfigError(f"position of {joint_name!r} must be a number; got {position!r}")
        if not math.isfinite(position):
            raise ConfigError(f"position of {joint_name!r} must be finite; got {position!r}")
        x = self.info_index_map[joint_name]
        theta = int(position * 1000) / 1000.0
        speed = abs(theta - self.joint_commands[x]) / float(self.moving_time)
        lo = self.group_info.joint_lower_limits[x]
        hi = self.group_info.joint_upper_limits[x]
        if not (lo <= theta <= hi):
            self._refuse("position", joint_name, theta, f"[{lo:.6g}, {hi:.6g}] rad")
            return False
        if speed > self.group_info.joint_velocity_limits[x]:
            self._refuse_speed(joint_name, theta, x, speed)
            return False
        return True

    check_single_joint_limit = _check_single_joint_limit  # ROS 1 name

    def _refuse(self, kind: str, name: str, value: float, allowed: str) -> None:
        why = f"{kind} limit: joint {name!r} goal {value:g} (3 decimals) not in {allowed}"
        self._last_refusal = why
        note(self, why=why)
        if self._generation == "ros1":
            self.core.get_logger().warning(f"Would exceed {kind} limits on joint {name}.")

    def _refuse_speed(self, name: str, theta: float, x: int, speed: float) -> None:
        limit = self.group_info.joint_velocity_limits[x]
        why = (
            f"velocity limit: joint {name!r} from {self.joint_commands[x]:g} to {theta:g} in "
            f"moving_time {self.moving_time:g} s (the previous one) = {speed:.4g} rad/s > "
            f"{limit:.4g} rad/s"
        )
        self._last_refusal = why
        note(self, why=why)
        if self._generation == "ros1":
            self.core.get_logger().warning(f"Would exceed velocity limits on joint {name}.")

    def _update_Tsb(self) -> None:  # noqa: N802  (the real name)
        self.T_sb = fk(self.joint_commands, self.robot_des.Slist, self.robot_des.M)

    def _wrap_theta_list(self, theta_list: Any) -> np.ndarray:
        return wrap_theta_list(
            theta_list,
            self.group_info.joint_lower_limits,
            self.group_info.joint_upper_limits,
            self._generation,
        )

    # ----- timing ------------------------------------------------------------------------
    @api_call("arm.set_trajectory_time")
    def set_trajectory_time(
        self, moving_time: float | None = None, accel_time: float | None = None
    ) -> None:
        """Write Profile_Velocity / Profile_Acceleration (ms) when a time differs from the cache."""
        for name, v in (("moving_time", moving_time), ("accel_time", accel_time)):
            if v is not None and (
                isinstance(v, bool)
                or not isinstance(v, numbers.Real)
                or not 0 <= v <= _MAX_PROFILE_S
            ):
                raise ConfigError(
                    f"{name} must be in [0, {_MAX_PROFILE_S}] s (the servo register holds "
                    f"0..32767 ms); got {v!r}"
                )
        if moving_time is not None and moving_time != self.moving_time:
            self.moving_time = moving_time
            driver_of(self.core).set_registers(
                "group", self.group_name, "Profile_Velocity", int(moving_time * 1000)
            )
        if accel_time is not None and accel_time != self.accel_time:
            self.accel_time = accel_time
            driver_of(self.core).set_registers(
                "group", self.group_name, "Profile_Acceleration", int(accel_time * 1000)
            )

    # ----- joint moves -------------------------------------------------------------------
    @api_call("arm.set_joint_positions")
    def set_joint_positions(
        self,
        joint_positions: list[float],
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> bool:
        """Command all arm joints; False (nothing sent) if a limit check fails."""
        values = self._check_count(joint_positions, "joint_positions")
        if self._check_joint_limits(values):
            self._publish_commands(joint_positions, moving_time, accel_time, blocking)
            return True
        return False

    @api_call("arm.go_to_home_pose")
    def go_to_home_pose(
        self,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> None:
        """All joints to 0, without any limit or velocity check."""
        self._publish_commands([0] * self.group_info.num_joints, moving_time, accel_time, blocking)

    @api_call("arm.go_to_sleep_pose")
    def go_to_sleep_pose(
        self,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> None:
        """To the driver's sleep positions, without any check."""
        self._publish_commands(
            self.group_info.joint_sleep_positions, moving_time, accel_time, blocking
        )

    @api_call("arm.set_single_joint_position")
    def set_single_joint_position(
        self,
        joint_name: str,
        position: float,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> bool:
        """One joint; the times passed apply to the whole group. False if the check fails."""
        if not self._check_single_joint_limit(joint_name, position):
            return False
        self.set_trajectory_time(moving_time, accel_time)
        self.joint_commands[self.core.js_index_map[joint_name]] = position
        self.core.pub_single.publish(ros.JointSingleCommand(joint_name, position))
        if blocking:
            self.core.get_clock().sleep_for(
                ros.Duration(nanoseconds=int(self.moving_time * ros.S_TO_NS))
            )
        if self.iterative_update_fk:
            self._update_Tsb()
        return True

    # ----- end-effector moves ------------------------------------------------------------
    @api_call("arm.set_ee_pose_matrix")
    def set_ee_pose_matrix(
        self,
        T_sd: np.ndarray,  # noqa: N803
        custom_guess: list[float] | None = None,
        execute: bool = True,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> tuple[Any, bool]:
        """IK for ``T_sd`` (seeds, wrap, limit check); moves if ``execute``.

        Returns:
            ``(theta_list, True)`` on the first seed that passes; ``(theta_list, False)`` with
            the last attempt otherwise (nothing sent).
        """
        t_sd = np.asarray(T_sd, dtype=np.float64)
        if t_sd.shape != (4, 4) or not np.isfinite(t_sd).all():
            raise ConfigError(f"T_sd must be a finite 4x4 matrix; got shape {t_sd.shape}")
        guesses = self.initial_guesses if custom_guess is None else [custom_guess]
        solve = mr_ik if self.ik == "modern_robotics" else closed_form_ik
        theta_list: Any = None
        self._last_refusal = None
        for guess in guesses:
            theta_list, success = solve(t_sd, guess, self.robot_des.Slist, self.robot_des.M)
            if success:
                theta_list = self._wrap_theta_list(theta_list)
                solution_found = self._check_joint_limits(theta_list)
            else:
                solution_found = False
            if solution_found:
                if execute:
                    self._publish_commands(theta_list, moving_time, accel_time, blocking)
                    self.T_sb = T_sd
                note(self, why=None)
                return theta_list, True
        why = f"no valid pose: {self.ik} IK found no solution in limits ({len(guesses)} seeds)"
        if self._last_refusal:
            why += f"; last limit check: {self._last_refusal}"
        note(self, why=why)
        msg = (
            "No valid pose could be found. Returned theta_list variable may be nonsense."
            if self._generation == "ros1"
            else "No valid pose could be found. Will not execute"
        )
        self.core.get_logger().warning(msg)
        return theta_list, False

    @api_call("arm.set_ee_pose_components")
    def set_ee_pose_components(
        self,
        x: float = 0,
        y: float = 0,
        z: float = 0,
        roll: float = 0,
        pitch: float = 0,
        yaw: float | None = None,
        custom_guess: list[float] | None = None,
        execute: bool = True,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> tuple[Any, bool]:
        """Pose from components; on fewer than 6 joints yaw is always ``atan2(y, x)``."""
        if self.group_info.num_joints < 6 or (self.group_info.num_joints >= 6 and yaw is None):
            yaw = math.atan2(y, x)
        T_sd = np.identity(4)  # noqa: N806
        T_sd[:3, :3] = ang.euler_angles_to_rotation_matrix([roll, pitch, yaw])
        T_sd[:3, 3] = [x, y, z]
        return self.set_ee_pose_matrix(
            T_sd, custom_guess, execute, moving_time, accel_time, blocking
        )

    @api_call("arm.set_ee_cartesian_trajectory")
    def set_ee_cartesian_trajectory(
        self,
        x: float = 0,
        y: float = 0,
        z: float = 0,
        roll: float = 0,
        pitch: float = 0,
        yaw: float = 0,
        moving_time: float | None = None,
        wp_moving_time: float = 0.2,
        wp_accel_time: float = 0.1,
        wp_period: float = 0.05,
    ) -> bool:
        """A straight line in the frame ``T_sy`` (base frame turned to the gripper's yaw).

        Returns:
            True after executing; False (nothing sent) if y/yaw are set on a 5-joint arm or any
            waypoint's IK fails.
        """
        if self.group_info.num_joints < 6 and (y != 0 or yaw != 0):
            why = "y and yaw must be 0 on arms with fewer than 6 joints"
            note(self, why=why)
            self.core.get_logger().warning(
                "Please leave the 'y' and 'yaw' fields at '0' when working with arms that have"
                " fewer than 6dof."
            )
            return False
        rpy = ang.rotation_matrix_to_euler_angles(self.T_sb[:3, :3])
        T_sy = np.identity(4)  # noqa: N806
        T_sy[:3, :3] = ang.euler_angles_to_rotation_matrix([0.0, 0.0, rpy[2]])
        T_yb = ang.trans_inv(T_sy) @ self.T_sb  # noqa: N806
        rpy[2] = 0.0
        if moving_time is None:
            moving_time = self.moving_time
        accel_time = self.accel_time
        N = int(moving_time / wp_period) if wp_period > 0 else 0  # noqa: N806
        if N < 1:
            raise ConfigError(
                f"moving_time / wp_period must be >= 1 waypoint; got {moving_time!r} / "
                f"{wp_period!r} (the real API divides by zero here)"
            )
        inc = 1.0 / float(N)
        times: list[float] = []
        points: list[list[float]] = []
        joint_positions = [float(cmd) for cmd in self.joint_commands]
        success = True
        T_sd = self.T_sb  # noqa: N806
        for i in range(N + 1):
            times.append(i * wp_period)
            points.append(list(joint_positions))
            if i == N:
                break
            T_yb[:3, 3] += [inc * x, inc * y, inc * z]
            rpy[0] += inc * roll
            rpy[1] += inc * pitch
            rpy[2] += inc * yaw
            T_yb[:3, :3] = ang.euler_angles_to_rotation_matrix(rpy)
            T_sd = T_sy @ T_yb  # noqa: N806
            theta_list, success = self.set_ee_pose_matrix(
                T_sd, joint_positions, False, blocking=False
            )
            if success:
                joint_positions = theta_list
            else:
                pct = i / float(N) * 100
                note(self, why=f"{pct:.2f}% of the trajectory planned (waypoint {i + 1} of {N})")
                self.core.get_logger().warning(
                    f"{pct:.2f}% of trajectory successfully planned. Trajectory will not be "
                    "executed."
                )
                break
        if success:
            note(self, why=None)
            self.set_trajectory_time(wp_moving_time, wp_accel_time)
            js = self.core.joint_states
            points[0] = [js.position[self.core.js_index_map[j]] for j in self._joint_names()]
            traj = ros.JointTrajectory(
                joint_names=list(self._joint_names()),
                points=[
                    ros.JointTrajectoryPoint(
                        positions=tuple(p), time_from_start=ros.Duration(nanoseconds=int(t * 1e9))
                    )
                    for t, p in zip(times, points, strict=True)
                ],
            )
            self.core.pub_traj.publish(ros.JointTrajectoryCommand("group", self.group_name, traj))
            self.core.get_clock().sleep_for(
                ros.Duration(nanoseconds=int((moving_time + wp_moving_time) * ros.S_TO_NS))
            )
            self.T_sb = T_sd
            self.joint_commands = joint_positions
            self.set_trajectory_time(moving_time, accel_time)
        return success

    # ----- getters -----------------------------------------------------------------------
    @api_call("arm.get_joint_commands")
    def get_joint_commands(self) -> list[float]:
        """The last commanded positions (the API's memory, not measured)."""
        return list(self.joint_commands)

    @api_call("arm.get_single_joint_command")
    def get_single_joint_command(self, joint_name: str) -> float:
        """One commanded position."""
        if joint_name not in self.info_index_map:
            raise ConfigError(
                f"joint_name must be one of {self._joint_names()}; got {joint_name!r}"
            )
        return self.joint_commands[self.info_index_map[joint_name]]

    @api_call("arm.get_ee_pose_command")
    def get_ee_pose_command(self) -> np.ndarray:
        """``T_sb``: FK of the commands, or the last IK target."""
        return np.array(self.T_sb)

    @api_call("arm.get_ee_pose")
    def get_ee_pose(self) -> np.ndarray:
        """FK of the measured joint positions."""
        return fk(self.get_joint_positions(), self.robot_des.Slist, self.robot_des.M)

    @api_call("arm.capture_joint_positions")
    def capture_joint_positions(self) -> None:
        """Commands := measured positions (after torque off/on); refresh ``T_sb``."""
        self.joint_commands = self.get_joint_positions()
        self._update_Tsb()

    def _measured(self, field: str) -> list[float]:
        js = self.core.joint_states
        values = getattr(js, field)
        return [values[self.core.js_index_map[j]] for j in self._joint_names()]

    def get_joint_positions(self) -> list[float]:
        """Measured arm positions (rad), group order (ROS 2)."""
        return self._measured("position")

    def get_joint_velocities(self) -> list[float]:
        """Measured arm velocities (rad/s) (ROS 2)."""
        return self._measured("velocity")

    def get_joint_efforts(self) -> list[float]:
        """Measured arm efforts (simulation: actuator torque, N m) (ROS 2)."""
        return self._measured("effort")

    def get_number_of_joints(self) -> int:
        """``group_info.num_joints`` (ROS 2)."""
        return self.group_info.num_joints

    @api_call("arm.set_relative_ee_position_wrt_to_base_frame")
    def set_relative_ee_position_wrt_to_base_frame(
        self,
        dx: float = 0,
        dy: float = 0,
        dz: float = 0,
        custom_guess: list[float] | None = None,
        execute: bool = True,
        moving_time: float | None = None,
        accel_time: float | None = None,
        blocking: bool = True,
    ) -> tuple[Any, bool]:
        """ROS 1: ``set_ee_pose_components`` at ``T_sb``'s position + (dx, dy, dz), roll=pitch=0."""
        return self.set_ee_pose_components(
            x=self.T_sb[0, 3] + dx,
            y=self.T_sb[1, 3] + dy,
            z=self.T_sb[2, 3] + dz,
            custom_guess=custom_guess,
            execute=execute,
            moving_time=moving_time,
            accel_time=accel_time,
            blocking=blocking,
        )
