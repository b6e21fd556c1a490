"""The ROS 1 (Noetic, branch ``main``) flavour of the mirrored classes.

Same behaviour as the package's classes except where ROS 1 differs (API.md §1-§5): the
constructor's positional order (``init_node`` and ``joint_state_topic`` where ROS 2 has its node
keywords), the start-up register write (ROS 1 writes the constructor's moving/accel time), the
IK wrap (``%`` instead of ``[-pi, pi)``), ``robot_get_motor_registers`` returning the response
object, ``robot_write_trajectory``'s ``type`` parameter, and the "Would exceed ... limits" logs.
"""

from __future__ import annotations

from typing import Any

from rx150_env.interbotix import arm as _arm
from rx150_env.interbotix import core as _core
from rx150_env.interbotix import gripper as _gripper
from rx150_env.interbotix.sim.session import api_call

__all__ = [
    "InterbotixManipulatorXS",
    "InterbotixArmXSInterface",
    "InterbotixGripperXSInterface",
    "InterbotixGripperXS",
    "InterbotixRobotXSCore",
]

InterbotixArmXSInterface = _arm.InterbotixArmXSInterface
InterbotixGripperXSInterface = _gripper.InterbotixGripperXSInterface


class _Proxy:
    """A ``rospy.ServiceProxy`` of the core: calling it calls the core method it stands for."""

    def __init__(self, method: Any) -> None:
        self._method = method

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self._method(*args, **kwargs)

    def wait_for_service(self, timeout: Any = None) -> None:
        """The simulated service is always there."""


class InterbotixRobotXSCore(_core.InterbotixRobotXSCore):
    """ROS 1 core: ``(robot_model, robot_name=None, init_node=True, joint_state_topic=...)``."""

    _generation = "ros1"

    def __init__(
        self,
        robot_model: str,
        robot_name: str | None = None,
        init_node: bool = True,
        joint_state_topic: str = "joint_states",
        **kwargs: Any,
    ) -> None:
        super().__init__(
            robot_model,
            robot_name,
            init_node=init_node,
            joint_state_topic=joint_state_topic,
            **kwargs,
        )
        # The ROS 1 core's public service proxies (scripts call them directly): each takes
        # the request's fields, positionally or by name, as ``rospy.ServiceProxy`` does.
        self.srv_set_op_modes = _Proxy(self.robot_set_operating_modes)
        self.srv_set_pids = _Proxy(self.robot_set_motor_pid_gains)
        self.srv_set_reg = _Proxy(self.robot_set_motor_registers)
        self.srv_get_reg = _Proxy(self.robot_get_motor_registers)
        self.srv_get_info = _Proxy(self.robot_get_robot_info)
        self.srv_torque = _Proxy(self.robot_torque_enable)
        self.srv_reboot = _Proxy(self.robot_reboot_motors)

    @api_call("core.robot_write_trajectory")
    def robot_write_trajectory(  # type: ignore[override]
        self,
        cmd_type: str,
        name: str,
        type: str,
        raw_traj: list,  # noqa: A002 (ROS 1 name)
    ) -> None:
        """ROS 1 spelling: the third parameter is ``type``."""
        super().robot_write_trajectory(cmd_type, name, type, raw_traj)


class InterbotixManipulatorXS(_arm.InterbotixManipulatorXS):
    """ROS 1 manipulator: positional ``init_node`` after the gripper pressure limits."""

    _generation = "ros1"
    _core_class = InterbotixRobotXSCore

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
        init_node: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            robot_model,
            group_name,
            gripper_name,
            robot_name,
            moving_time,
            accel_time,
            gripper_pressure,
            gripper_pressure_lower_limit,
            gripper_pressure_upper_limit,
            init_node=init_node,
            **kwargs,
        )


class InterbotixGripperXS(_gripper.InterbotixGripperXS):
    """ROS 1 gripper-only robot: positional ``init_node`` last."""

    _core_class = InterbotixRobotXSCore

    def __init__(
        self,
        robot_model: str,
        gripper_name: str,
        robot_name: str | None = None,
        gripper_pressure: float = 0.5,
        gripper_pressure_lower_limit: int = 150,
        gripper_pressure_upper_limit: int = 350,
        init_node: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            robot_model,
            gripper_name,
            robot_name,
            gripper_pressure,
            gripper_pressure_lower_limit,
            gripper_pressure_upper_limit,
            init_node=init_node,
            **kwargs,
        )
