"""``InterbotixRobotXSCore``: the API's link to the driver (``bot.core``, ROS 1 ``bot.dxl``).

Mirrors ``interbotix_xs_modules.(xs_robot.)core``: the ``robot_*`` service and topic calls with
the real signatures, ``joint_states`` / ``js_index_map`` / ``js_mutex``, and ``pub_group`` /
``pub_single`` / ``pub_traj`` publishers, all answered by the simulated driver of this robot
name (``rx150_env.interbotix.sim.driver``) instead of the ``xs_sdk`` node.
"""

from __future__ import annotations

import copy
import threading
from types import SimpleNamespace
from typing import Any

from rx150_env.errors import ConfigError
from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.session import api_call, current_session, note

__all__ = ["InterbotixRobotXSCore", "driver_of", "generation_of"]


class _Publisher:
    """``pub_group`` / ``pub_single`` / ``pub_traj``: messages go straight to the driver."""

    def __init__(self, core: InterbotixRobotXSCore, kind: str) -> None:
        self._core, self._kind = core, kind

    def publish(self, msg: Any) -> None:
        drv = self._core._driver
        if self._kind == "group":
            drv.write_commands(msg.name, list(msg.cmd))
        elif self._kind == "single":
            drv.write_joint_command(msg.name, msg.cmd)
        else:
            traj = msg.traj
            points = [(_seconds(p.time_from_start), list(p.positions)) for p in traj.points]
            drv.write_trajectory(msg.cmd_type, msg.name, "position", points)


def _seconds(d: Any) -> float:
    if isinstance(d, (int, float)):
        return float(d)
    return d.nanoseconds / ros.S_TO_NS


class InterbotixRobotXSCore:
    """The robot's driver interface (both generations' constructor keywords).

    Args:
        robot_model: Interbotix model string (``"rx150"``; others need ``as_model``).
        robot_name: Namespace; defaults to ``robot_model``.
        topic_joint_states, logging_level, node_name, node, args: ROS 2 keywords (accepted).
        init_node, joint_state_topic: ROS 1 keywords (accepted).
    """

    _generation = "ros2"

    def __init__(
        self,
        robot_model: str,
        robot_name: str | None = None,
        topic_joint_states: str = "joint_states",
        logging_level: Any = ros.LoggingSeverity.INFO,
        node_name: str = "interbotix_robot_manipulation",
        node: Any = None,
        args: Any = None,
        *,
        init_node: bool = True,
        joint_state_topic: str = "joint_states",
        _session: Any = None,
    ) -> None:
        self._sim = _session if _session is not None else current_session()
        self.robot_model = robot_model
        self.robot_name = robot_model if robot_name is None else robot_name
        self._robot_name = self.robot_name
        self._driver = self._sim.driver(robot_model, self.robot_name)
        if self._generation == "ros2":
            if node is None:
                from rx150_env.interbotix.common_robot import create_interbotix_global_node

                node = create_interbotix_global_node(node_name, _session=self._sim)
            self.robot_node = node
        else:
            self.robot_node = ros.Node(self.robot_name + "_robot_manipulation")
        self.node = self.robot_node
        self.js_mutex = threading.Lock()
        names, *_ = self._driver.joint_states()
        self.js_index_map = {name: i for i, name in enumerate(names)}
        self.pub_group = _Publisher(self, "group")
        self.pub_single = _Publisher(self, "single")
        self.pub_traj = _Publisher(self, "traj")
        self.topic_joint_states = topic_joint_states

    # ----- ROS 2 node access --------------------------------------------------------------
    def get_node(self) -> Any:
        """The node this core runs on (ROS 2)."""
        return self.robot_node

    def get_logger(self) -> ros.Logger:
        """The robot node's logger."""
        return self.robot_node.get_logger()

    def get_clock(self) -> ros.Clock:
        """The robot node's clock (simulated time)."""
        return self.robot_node.get_clock()

    @property
    def joint_states(self) -> ros.JointState:
        """The latest joint states (order: motors, then fingers; index with ``js_index_map``)."""
        names, pos, vel, eff = self._driver.joint_states()
        stamp = ros.Time(nanoseconds=int(self._sim.clock.now() * ros.S_TO_NS))
        return ros.JointState(ros.Header(stamp), list(names), pos, vel, eff)

    # ----- services ----------------------------------------------------------------------
    @api_call("core.robot_set_operating_modes")
    def robot_set_operating_modes(
        self,
        cmd_type: str,
        name: str,
        mode: str,
        profile_type: str = "velocity",
        profile_velocity: int = 0,
        profile_acceleration: int = 0,
    ) -> None:
        """Set the operating mode (and profile registers) of a group or single motor."""
        self._driver.set_operating_modes(
            cmd_type, name, mode, profile_type, profile_velocity, profile_acceleration
        )

    @api_call("core.robot_set_motor_pid_gains")
    def robot_set_motor_pid_gains(
        self,
        cmd_type: str,
        name: str,
        kp_pos: int,
        ki_pos: int = 0,
        kd_pos: int = 0,
        k1: int = 0,
        k2: int = 0,
        kp_vel: int = 100,
        ki_vel: int = 1920,
    ) -> None:
        """Write the position/velocity PID gains (``kp_pos`` scales the simulated stiffness)."""
        self._driver.set_pid_gains(
            cmd_type, name, kp_pos, ki_pos=ki_pos, kd_pos=kd_pos, k1=k1, k2=k2,
            kp_vel=kp_vel, ki_vel=ki_vel,
        )  # fmt: skip

    @api_call("core.robot_set_motor_registers")
    def robot_set_motor_registers(self, cmd_type: str, name: str, reg: str, value: int) -> None:
        """Write one register of a group or single motor."""
        self._driver.set_registers(cmd_type, name, reg, value)

    @api_call("core.robot_get_motor_registers")
    def robot_get_motor_registers(self, cmd_type: str, name: str, reg: str) -> Any:
        """Read one register: ROS 2 returns the ``values`` list, ROS 1 the response object."""
        values = self._driver.get_registers(cmd_type, name, reg)
        if self._generation == "ros1":
            return SimpleNamespace(values=values)
        return values

    @api_call("core.robot_get_robot_info")
    def robot_get_robot_info(self, cmd_type: str, name: str) -> Any:
        """The RobotInfo response (attributes ``joint_names``, ``joint_lower_limits``, ...)."""
        return SimpleNamespace(**self._driver.robot_info(cmd_type, name))

    @api_call("core.robot_torque_enable")
    def robot_torque_enable(self, cmd_type: str, name: str, enable: bool) -> None:
        """Torque a group or motor on or off (torque on holds the present position)."""
        self._driver.torque_enable(cmd_type, name, enable)

    @api_call("core.robot_reboot_motors")
    def robot_reboot_motors(
        self, cmd_type: str, name: str, enable: bool, smart_reboot: bool = False
    ) -> None:
        """Reboot motors (torque off, then on if ``enable``)."""
        self._driver.reboot(cmd_type, name, enable, smart_reboot)

    # ----- topics ------------------------------------------------------------------------
    @api_call("core.robot_write_commands")
    def robot_write_commands(self, group_name: str, commands: list[float]) -> None:
        """Command a group in its operating mode's units (rad, PWM, mA, velocity units)."""
        self.pub_group.publish(ros.JointGroupCommand(group_name, list(commands)))

    @api_call("core.robot_write_joint_command")
    def robot_write_joint_command(self, joint_name: str, command: float) -> None:
        """Command one motor in its operating mode's units."""
        if joint_name == "gripper" and self._driver.modes[5] == "pwm":
            note(self, pwm=command)
        self.pub_single.publish(ros.JointSingleCommand(joint_name, command))

    @api_call("core.robot_write_trajectory")
    def robot_write_trajectory(
        self,
        cmd_type: str,
        name: str,
        traj_type: str | None = None,
        raw_traj: list[dict[float, list[float]]] | None = None,
        **kwargs: Any,
    ) -> None:
        """Send a trajectory: ``raw_traj`` is a list of ``{time_from_start_s: [values]}``.

        The third parameter is ``traj_type`` (ROS 2) or ``type`` (ROS 1); both are accepted.
        """
        if "type" in kwargs:
            traj_type = kwargs.pop("type")
        if kwargs:
            raise TypeError(f"unexpected keyword arguments {sorted(kwargs)}")
        if traj_type is None or raw_traj is None:
            raise TypeError("robot_write_trajectory needs traj_type (ROS 1: type) and raw_traj")
        if traj_type != "position":
            raise ConfigError(f"traj_type {traj_type!r} is not simulated; only 'position' is")
        points = []
        for k, entry in enumerate(raw_traj):
            if not isinstance(entry, dict) or len(entry) != 1:
                raise ConfigError(
                    f"raw_traj[{k}] must be a one-item dict {{time_s: [values]}}; got {entry!r}"
                )
            ((t, values),) = entry.items()
            points.append((float(t), list(values)))
        self._driver.write_trajectory(cmd_type, name, traj_type, points)

    @api_call("core.robot_get_joint_states")
    def robot_get_joint_states(self) -> ros.JointState:
        """A deep copy of the latest joint states."""
        return copy.deepcopy(self.joint_states)

    @api_call("core.robot_get_single_joint_state")
    def robot_get_single_joint_state(self, name: str) -> dict[str, float]:
        """``{"position", "velocity", "effort"}`` of one joint."""
        if name not in self.js_index_map:
            raise ConfigError(f"name must be one of {tuple(self.js_index_map)}; got {name!r}")
        js = self.joint_states
        i = self.js_index_map[name]
        return {"position": js.position[i], "velocity": js.velocity[i], "effort": js.effort[i]}


def driver_of(core: InterbotixRobotXSCore) -> Any:
    """The ``xs_sdk`` driver behind ``core`` (simulated, or the real bus), for the mirror's own
    arm and gripper classes: the real core keeps it private, so the mirrored class keeps no
    public name for it either."""
    return core._driver


def generation_of(core: InterbotixRobotXSCore) -> str:
    """Which generation's API ``core`` mirrors: ``"ros1"`` or ``"ros2"``."""
    return core._generation
