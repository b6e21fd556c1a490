"""``InterbotixGripperXSInterface`` (``bot.gripper``) and the standalone ``InterbotixGripperXS``.

Mirrors ``interbotix_xs_modules.(xs_robot.)gripper`` (API.md §7): effort = lower + pressure x
(upper - lower) PWM; ``release()`` / ROS 1 ``open()`` send +effort (open), ``grasp()`` / ROS 1
``close()`` send -effort (close), only when the left finger is not already at that limit, then
sleep ``delay``; a 50 Hz timer sends effort 0 once the finger reaches the limit it heads for.
On an object the limit is never reached, so the PWM stays on: that is the grip.
"""

from __future__ import annotations

from typing import Any

from rx150_env.interbotix.core import InterbotixRobotXSCore, generation_of
from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.session import api_call, note

__all__ = ["InterbotixGripperXSInterface", "InterbotixGripperXS"]


class InterbotixGripperXSInterface:
    """The gripper (PWM mode).

    Args:
        core: The robot's ``InterbotixRobotXSCore``.
        gripper_name: Gripper motor name (``"gripper"``).
        gripper_pressure: Fraction 0..1 between the two PWM limits (not clamped, as in the API).
        gripper_pressure_lower_limit: PWM at pressure 0.
        gripper_pressure_upper_limit: PWM at pressure 1.
    """

    def __init__(
        self,
        core: InterbotixRobotXSCore,
        gripper_name: str,
        gripper_pressure: float = 0.5,
        gripper_pressure_lower_limit: int = 150,
        gripper_pressure_upper_limit: int = 350,
    ) -> None:
        self.core = core
        self._sim = core._sim
        self._robot_name = core.robot_name
        self.gripper_name = gripper_name
        self.gripper_pressure = gripper_pressure
        self.gripper_moving = False
        # ROS 1 hard-codes the name "gripper"; ROS 2 uses gripper_name (the same here).
        self.gripper_command = ros.JointSingleCommand(name=gripper_name)
        self.gripper_pressure_lower_limit = gripper_pressure_lower_limit
        self.gripper_pressure_upper_limit = gripper_pressure_upper_limit
        self.gripper_value = gripper_pressure_lower_limit + gripper_pressure * (
            gripper_pressure_upper_limit - gripper_pressure_lower_limit
        )
        self.gripper_info = core.robot_get_robot_info("single", gripper_name)
        self.left_finger_index = core.js_index_map[self.gripper_info.joint_names[0]]
        self.left_finger_lower_limit = self.gripper_info.joint_lower_limits[0]
        self.left_finger_upper_limit = self.gripper_info.joint_upper_limits[0]
        if self.gripper_info.mode not in ("current", "pwm"):
            core.get_logger().error(
                "Please set the gripper's 'operating mode' to 'pwm' or 'current'."
            )
        self.tmr_gripper_state = core.get_node().create_timer(0.02, self.gripper_state)
        if generation_of(core) == "ros2":
            core.get_clock().sleep_for(ros.Duration(seconds=0.5))
        core.get_logger().info(
            f"\n\tGripper Name: {self.gripper_name}\n\tGripper Pressure: "
            f"{self.gripper_pressure * 100}%"
        )

    def _finger(self) -> float:
        with self.core.js_mutex:
            return self.core.joint_states.position[self.left_finger_index]

    def gripper_state(self) -> None:
        """50 Hz timer: stop the PWM once the finger reaches the limit it moves towards."""
        if self.gripper_moving:
            pos = self._finger()
            if (self.gripper_command.cmd > 0 and pos >= self.left_finger_upper_limit) or (
                self.gripper_command.cmd < 0 and pos <= self.left_finger_lower_limit
            ):
                self.gripper_command.cmd = 0.0
                self.core.pub_single.publish(self.gripper_command)
                self.gripper_moving = False

    def gripper_controller(self, effort: float, delay: float) -> None:
        """Send ``effort`` (PWM) unless the finger is already at that limit; then wait ``delay``."""
        self.gripper_command.cmd = effort
        pos = self._finger()
        if (effort > 0 and pos < self.left_finger_upper_limit) or (
            effort < 0 and pos > self.left_finger_lower_limit
        ):
            self.core.pub_single.publish(self.gripper_command)
            self.gripper_moving = True
            note(self, pwm=effort)
            self.core.get_clock().sleep_for(ros.Duration(seconds=delay))
        else:
            side = "open" if effort > 0 else "closed"
            note(
                self,
                pwm=None,
                why=f"finger already at its {side} limit ({pos:.4f} m): nothing sent",
            )

    @api_call("gripper.set_pressure")
    def set_pressure(self, pressure: float) -> None:
        """Effort for the next grasp/release: lower + pressure x (upper - lower)."""
        self.gripper_value = self.gripper_pressure_lower_limit + pressure * (
            self.gripper_pressure_upper_limit - self.gripper_pressure_lower_limit
        )

    @api_call("gripper.release")
    def release(self, delay: float = 1.0) -> None:
        """Open (+effort)."""
        self.gripper_controller(self.gripper_value, delay)

    @api_call("gripper.grasp")
    def grasp(self, delay: float = 1.0) -> None:
        """Close (-effort)."""
        self.gripper_controller(-self.gripper_value, delay)

    @api_call("gripper.open")
    def open(self, delay: float = 1.0) -> None:
        """ROS 1: open (+effort)."""
        self.gripper_controller(self.gripper_value, delay)

    @api_call("gripper.close")
    def close(self, delay: float = 1.0) -> None:
        """ROS 1: close (-effort)."""
        self.gripper_controller(-self.gripper_value, delay)

    def _state(self, field: str, joint: str) -> float:
        js = self.core.joint_states
        return getattr(js, field)[self.core.js_index_map[joint]]

    def get_gripper_position(self) -> float:
        """Gripper servo (horn) angle (rad)."""
        return self._state("position", self.gripper_name)

    def get_gripper_velocity(self) -> float:
        """Gripper servo velocity (rad/s)."""
        return self._state("velocity", self.gripper_name)

    def get_gripper_effort(self) -> float:
        """Gripper effort (simulation: finger actuator force, N)."""
        return self._state("effort", self.gripper_name)

    def get_finger_position(self) -> float:
        """Left finger position (m)."""
        return self._state("position", "left_finger")


class InterbotixGripperXS:
    """Gripper-only robot: ``.core`` (alias ``.dxl``) and ``.gripper``."""

    _core_class: type = InterbotixRobotXSCore

    @api_call("InterbotixGripperXS", constructor=True)
    def __init__(
        self,
        robot_model: str,
        gripper_name: str,
        robot_name: str | None = None,
        gripper_pressure: float = 0.5,
        gripper_pressure_lower_limit: int = 150,
        gripper_pressure_upper_limit: int = 350,
        topic_joint_states: str = "joint_states",
        logging_level: Any = ros.LoggingSeverity.INFO,
        node_name: str = "robot_manipulation",
        start_on_init: bool = True,
        *,
        init_node: bool = True,
        _session: Any = None,
    ) -> None:
        self.core = self._core_class(
            robot_model=robot_model,
            robot_name=robot_name,
            topic_joint_states=topic_joint_states,
            logging_level=logging_level,
            node_name=node_name,
            init_node=init_node,
            _session=_session,
        )
        self._sim = self.core._sim
        self._robot_name = self.core.robot_name
        self.dxl = self.core
        self.gripper = InterbotixGripperXSInterface(
            self.core,
            gripper_name,
            gripper_pressure,
            gripper_pressure_lower_limit,
            gripper_pressure_upper_limit,
        )

    def start(self) -> None:
        """ROS 2 galactic: nothing to spin in simulation."""

    def run(self) -> None:
        """ROS 2 galactic: nothing to spin in simulation."""

    def shutdown(self) -> None:
        """ROS 2 galactic: destroy the node."""
        self.core.get_node().destroy_node()
