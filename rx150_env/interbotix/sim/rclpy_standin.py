"""The stand-in ``rclpy`` a ROS 2 script imports under ``rx150 run-script``: rclpy's own names
and submodules, on the simulation clock of the current session.

``modules()`` gives a fresh ``rclpy`` and its submodules (``rclpy.node``, ``rclpy.executors``,
...) for each run. Whether rclpy is running (``init``/``shutdown``/``ok``) is the session's
(``SimSession.rclpy_ok``), so each run starts initialised; the spins wait on the simulation
clock until a timer is due, a future is done or ``shutdown()`` is called.
"""

from __future__ import annotations

import math
import sys
import types
from typing import Any

from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.session import current_session

__all__ = ["modules", "Future", "Executor"]


class Future:
    def __init__(self) -> None:
        self._result: Any = None
        self._done = False

    def done(self) -> bool:
        return self._done

    def result(self) -> Any:
        return self._result

    def set_result(self, result: Any) -> None:
        self._result, self._done = result, True


def init(*args: Any, **kwargs: Any) -> None:
    current_session().rclpy_ok = True


def shutdown(*args: Any, **kwargs: Any) -> None:
    current_session().rclpy_ok = False


def ok(*args: Any, **kwargs: Any) -> bool:
    sim = current_session()
    return sim.rclpy_ok and not sim.clock.stopped


def _spin() -> None:
    # rclpy.spin returns once rclpy.shutdown() is called (from a timer, say).
    sim = current_session()
    while sim.rclpy_ok:
        sim.clock.sleep(0.1)


def _spin_once(timeout_sec: float | None) -> None:
    """Wait (simulated) for the next timer, at most ``timeout_sec``; the timer fires."""
    clock = current_session().clock
    wait = clock.next_timer_due() - clock.now()
    if timeout_sec is not None and timeout_sec >= 0:
        wait = min(wait, float(timeout_sec))
    if wait == math.inf:
        ros.spin_forever()  # nothing will ever happen: as rclpy, block (until the limit)
    clock.sleep(max(0.0, wait))


def _spin_until(future: Any, timeout_sec: float | None) -> None:
    clock = current_session().clock
    end = math.inf if timeout_sec is None or timeout_sec < 0 else clock.now() + timeout_sec
    while not future.done() and clock.now() < end:
        _spin_once(end - clock.now() if end < math.inf else None)


def spin(*args: Any, **kwargs: Any) -> None:
    _spin()


def spin_once(node: Any = None, *args: Any, timeout_sec: float | None = None, **k: Any) -> None:
    _spin_once(timeout_sec)


def spin_until_future_complete(
    node: Any, future: Any, *args: Any, timeout_sec: float | None = None, **k: Any
) -> None:
    _spin_until(future, timeout_sec)


def create_node(name: str, *args: Any, **kwargs: Any) -> ros.Node:
    return ros.Node(name)


class Executor:
    """``MultiThreadedExecutor`` / ``SingleThreadedExecutor``: spins on the simulation clock."""

    def __init__(self, *a: Any, **k: Any) -> None:
        self.nodes: list[Any] = []

    def add_node(self, node: Any) -> None:
        self.nodes.append(node)

    def spin(self) -> None:
        _spin()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        _spin_once(timeout_sec)

    def spin_until_future_complete(self, future: Any, timeout_sec: float | None = None) -> None:
        _spin_until(future, timeout_sec)

    def shutdown(self, *a: Any, **k: Any) -> None:
        pass


def _remove_ros_args(args: Any = None) -> list[str]:
    return list(args or sys.argv)


def modules() -> dict[str, types.ModuleType]:
    """A fresh ``rclpy`` and its submodules, by import name (each child also an attribute of
    ``rclpy``)."""
    module = ros.module
    logging_mod = module(
        "rclpy.logging",
        LoggingSeverity=ros.LoggingSeverity,
        set_logger_level=lambda *a, **k: None,
        get_logger=ros.Logger,
    )
    mods = {
        "rclpy": module(
            "rclpy",
            init=init,
            ok=ok,
            shutdown=shutdown,
            try_shutdown=shutdown,
            spin=spin,
            spin_once=spin_once,
            spin_until_future_complete=spin_until_future_complete,
            create_node=create_node,
            logging=logging_mod,
        ),
        "rclpy.node": module("rclpy.node", Node=ros.Node),
        "rclpy.duration": module("rclpy.duration", Duration=ros.Duration),
        "rclpy.time": module("rclpy.time", Time=ros.Time),
        "rclpy.constants": module("rclpy.constants", S_TO_NS=ros.S_TO_NS),
        "rclpy.logging": logging_mod,
        "rclpy.callback_groups": module(
            "rclpy.callback_groups",
            ReentrantCallbackGroup=ros.NoOp,
            MutuallyExclusiveCallbackGroup=ros.NoOp,
        ),
        "rclpy.executors": module(
            "rclpy.executors", MultiThreadedExecutor=Executor, SingleThreadedExecutor=Executor
        ),
        "rclpy.task": module("rclpy.task", Future=Future),
        "rclpy.utilities": module("rclpy.utilities", remove_ros_args=_remove_ros_args),
        "rclpy.qos": module("rclpy.qos", QoSProfile=ros.NoOp),
        "rclpy.exceptions": module(
            "rclpy.exceptions",
            ParameterNotDeclaredException=ros.ParameterNotDeclaredException,
            ParameterAlreadyDeclaredException=ros.ParameterAlreadyDeclaredException,
        ),
        "rclpy.parameter": module("rclpy.parameter", Parameter=ros.Parameter),
    }
    for name, mod in mods.items():
        if name != "rclpy":
            setattr(mods["rclpy"], name.split(".")[1], mod)
    return mods
