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

What it runs on lives in ``interbotix.sim`` (driver, clock, session, ROS stand-ins, runner);
``interbotix.xs_sdk`` is the driver contract (names, modes, service answers) that the simulated
driver and the real bus driver (``rx150_env.hardware.xs_driver``) share. The classes load on
first use, so importing the contract does not import the mirror, modern_robotics or MuJoCo.
May import: ``rx150_env.arm``, ``rx150_env.logs``, ``rx150_env.sim``. Never Gymnasium, a task,
a policy or the RL layer.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module that defines it, imported on first use (PEP 562), so that
#: ``rx150_env.interbotix.xs_sdk`` (the contract the real bus driver imports) loads without the
#: mirror's classes, modern_robotics and MuJoCo.
_LAZY = {
    "InterbotixManipulatorXS": "rx150_env.interbotix.arm",
    "InterbotixArmXSInterface": "rx150_env.interbotix.arm",
    "InterbotixGripperXSInterface": "rx150_env.interbotix.gripper",
    "InterbotixGripperXS": "rx150_env.interbotix.gripper",
    "InterbotixRobotXSCore": "rx150_env.interbotix.core",
    "InterbotixException": "rx150_env.interbotix.sim.ros_standins",
    "create_interbotix_global_node": "rx150_env.interbotix.common_robot",
    "robot_startup": "rx150_env.interbotix.common_robot",
    "robot_shutdown": "rx150_env.interbotix.common_robot",
}
__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rx150_env.interbotix' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # resolved once: later lookups skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
