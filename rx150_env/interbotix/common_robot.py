"""``interbotix_common_modules.common_robot.robot``: the ROS 2 (humble+) node lifecycle.

``create_interbotix_global_node()`` makes the one global node of a process (a second call raises
``InterbotixException``, as on the real stack); ``robot_startup()`` would spin it in a daemon
thread and ``robot_shutdown()`` destroy it. In simulation nothing needs spinning: timers run on
the simulation clock from construction on.
"""

from __future__ import annotations

from typing import Any

from rx150_env.interbotix.sim.ros_standins import InterbotixException, Node
from rx150_env.interbotix.sim.session import current_session

__all__ = [
    "InterbotixRobotNode",
    "create_interbotix_global_node",
    "get_interbotix_global_node",
    "robot_startup",
    "robot_shutdown",
]


class InterbotixRobotNode(Node):
    """Interbotix's node class (``logdebug``/``loginfo``/... shorthands, simulation clock)."""


def create_interbotix_global_node(
    name: str = "interbotix_robot_manipulation", *args: Any, _session: Any = None, **kwargs: Any
) -> InterbotixRobotNode:
    """Create the process's global Interbotix node (once)."""
    sim = _session if _session is not None else current_session()
    if sim.global_node is not None:
        raise InterbotixException(
            "Tried to create an Interbotix global node but one already exists."
        )
    sim.global_node = InterbotixRobotNode(name)
    return sim.global_node


def get_interbotix_global_node() -> InterbotixRobotNode:
    """The global node (``InterbotixException`` if none was created)."""
    node = current_session().global_node
    if node is None:
        raise InterbotixException("Tried to get the Interbotix global node but none exists.")
    return node


def robot_startup(node: Any = None) -> None:
    """Start the node (simulation: nothing to spin)."""
    if node is None and current_session().global_node is None:
        create_interbotix_global_node()


def robot_shutdown(node: Any = None) -> None:
    """Destroy the node (its timers stop)."""
    target = node if node is not None else current_session().global_node
    if target is not None:
        target.destroy_node()
