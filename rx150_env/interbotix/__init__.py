"""The Interbotix X-Series arm Python API, simulated: run RX150 scripts against MuJoCo.

A mirror of ``interbotix_xs_modules`` (Interbotix/interbotix_ros_toolboxes): the same class and
method names, argument order, defaults and return values, driving the simulated RX150 of the
current session (``rx150_env.interbotix.sim.session``) instead of the ``xs_sdk`` node::

    from rx150_env.interbotix import InterbotixManipulatorXS

    bot = InterbotixManipulatorXS("rx150", "arm", "gripper")
    bot.arm.set_ee_pose_components(x=0.25, z=0.2)   # (theta_list, True), 2 s of simulated time
    bot.gripper.grasp()

The classes here are the current generation (ROS 2 humble+, which also accept ROS 1's keywords);
``rx150_env.interbotix.ros1`` has the ROS 1 flavour. ``rx150 run-script`` makes the real import
paths (``interbotix_xs_modules.arm``, ``interbotix_xs_modules.xs_robot.arm``, ...) point here.
Where the simulation differs on purpose, docs/interbotix.md lists it.

What it runs on lives in ``interbotix.sim`` (driver, clock, session, ROS stand-ins, runner).
May import: ``rx150_env.arm``, ``rx150_env.logs``, ``rx150_env.sim``. Never Gymnasium, a task,
a policy or the RL layer.
"""

from rx150_env.interbotix.arm import InterbotixArmXSInterface, InterbotixManipulatorXS
from rx150_env.interbotix.common_robot import (
    create_interbotix_global_node,
    robot_shutdown,
    robot_startup,
)
from rx150_env.interbotix.core import InterbotixRobotXSCore
from rx150_env.interbotix.gripper import InterbotixGripperXS, InterbotixGripperXSInterface
from rx150_env.interbotix.sim.ros_standins import InterbotixException

__all__ = [
    "InterbotixManipulatorXS",
    "InterbotixArmXSInterface",
    "InterbotixGripperXSInterface",
    "InterbotixGripperXS",
    "InterbotixRobotXSCore",
    "InterbotixException",
    "create_interbotix_global_node",
    "robot_startup",
    "robot_shutdown",
]
