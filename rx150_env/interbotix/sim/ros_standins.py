"""Minimal stand-ins for the ROS pieces Interbotix scripts and the arm API touch (API.md §11).

Not ROS: just enough of ``rospy`` / ``rclpy`` (nodes, logging, durations, clocks that sleep on
the simulation clock, rates, timers, no-op publishers and subscribers) and of the message types
(``interbotix_xs_msgs``, ``sensor_msgs``, ``trajectory_msgs``, ``geometry_msgs``,
``builtin_interfaces``) for a script to run unchanged against ``rx150_env.interbotix``. Anything
that would need a ROS graph (topics between processes, services of other nodes, parameters)
does nothing or answers with defaults. ``rx150_env.interbotix.sim.runner`` installs them as modules.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "S_TO_NS",
    "Duration",
    "RospyDuration",
    "Time",
    "Logger",
    "Clock",
    "Rate",
    "Node",
    "LoggingSeverity",
    "InterbotixException",
    "JointGroupCommand",
    "JointSingleCommand",
    "JointTrajectoryCommand",
    "JointTrajectory",
    "JointTrajectoryPoint",
    "JointState",
    "Header",
    "Quaternion",
    "QuaternionStamped",
    "Point",
    "Pose",
]

S_TO_NS = 1_000_000_000
_log = logging.getLogger("rx150_env.interbotix")


def _clock():
    from rx150_env.interbotix.sim.session import current_session

    return current_session().clock


class InterbotixException(Exception):
    """Interbotix's own exception type (ROS 2 ``interbotix_common_modules.common_robot``)."""


class LoggingSeverity(enum.IntEnum):
    """``rclpy.logging.LoggingSeverity``."""

    UNSET = 0
    DEBUG = 10
    INFO = 20
    WARN = 30
    ERROR = 40
    FATAL = 50


class Duration:
    """``rclpy.duration.Duration(seconds=..., nanoseconds=...)`` (also the message form)."""

    def __init__(self, seconds: float = 0, nanoseconds: int = 0, *, sec: int = 0, nanosec: int = 0):
        self.nanoseconds = int(seconds * S_TO_NS) + int(nanoseconds) + sec * S_TO_NS + nanosec
        self.sec, self.nanosec = divmod(self.nanoseconds, S_TO_NS)

    def to_msg(self) -> Duration:
        return self

    def to_sec(self) -> float:
        return self.nanoseconds / S_TO_NS

    def __repr__(self) -> str:
        return f"Duration(nanoseconds={self.nanoseconds})"


class RospyDuration(Duration):
    """``rospy.Duration(secs, nsecs)`` with ``from_sec`` / ``to_sec``."""

    def __init__(self, secs: float = 0, nsecs: int = 0) -> None:
        super().__init__(seconds=secs, nanoseconds=nsecs)
        self.secs, self.nsecs = self.sec, self.nanosec

    @classmethod
    def from_sec(cls, seconds: float) -> RospyDuration:
        return cls(seconds)


@dataclass
class Time:
    """A time stamp on the simulation clock."""

    nanoseconds: int = 0

    def to_msg(self) -> Time:
        return self

    def to_sec(self) -> float:
        return self.nanoseconds / S_TO_NS

    @classmethod
    def now(cls) -> Time:
        return cls(int(_clock().now() * S_TO_NS))


class Logger:
    """``node.get_logger()``: ROS-style methods onto Python logging."""

    def __init__(self, name: str) -> None:
        self.name = name

    # rospy's log calls take printf-style arguments (``loginfo("%d goals", n)``); rclpy's
    # loggers take keywords only (``once=``, ``throttle_duration_sec=``), ignored here.
    def _emit(self, level: int, msg: Any, a: tuple[Any, ...]) -> None:
        text = str(msg)
        if a:
            try:
                text = text % a
            except (TypeError, ValueError):  # as logging does, keep the message readable
                text = f"{text} {a!r}"
        _log.log(level, "[%s] %s", self.name, text)

    def debug(self, msg: Any, *a: Any, **k: Any) -> None:
        self._emit(logging.DEBUG, msg, a)

    def info(self, msg: Any, *a: Any, **k: Any) -> None:
        self._emit(logging.INFO, msg, a)

    def warning(self, msg: Any, *a: Any, **k: Any) -> None:
        self._emit(logging.WARNING, msg, a)

    warn = warning

    def error(self, msg: Any, *a: Any, **k: Any) -> None:
        self._emit(logging.ERROR, msg, a)

    def fatal(self, msg: Any, *a: Any, **k: Any) -> None:
        self._emit(logging.CRITICAL, msg, a)

    def set_level(self, level: Any) -> None:
        pass


class Clock:
    """``node.get_clock()``: ``now()`` and ``sleep_for`` on the simulation clock."""

    def now(self) -> Time:
        return Time.now()

    def sleep_for(self, rel_time: Duration) -> bool:
        _clock().sleep(rel_time.nanoseconds / S_TO_NS)
        return True

    def sleep_until(self, until: Time) -> bool:
        c = _clock()
        c.sleep(max(0.0, until.nanoseconds / S_TO_NS - c.now()))
        return True


class Rate:
    """``rospy.Rate(hz)`` / ``node.create_rate(hz)``: sleeps to the next period boundary."""

    def __init__(self, hz: float) -> None:
        if not hz > 0:
            raise ValueError(f"rate must be > 0 Hz; got {hz!r}")
        self.period = 1.0 / float(hz)
        self._last = _clock().now()

    def sleep(self) -> None:
        c = _clock()
        wait = self._last + self.period - c.now()
        c.sleep(max(0.0, wait))
        self._last = c.now()


class _NoOp:
    """A publisher / subscription / client / service: accepts everything, does nothing."""

    def __init__(self, *a: Any, **k: Any) -> None:
        pass

    def publish(self, *a: Any, **k: Any) -> None:
        pass

    def unregister(self) -> None:
        pass

    def destroy(self) -> None:
        pass

    def wait_for_service(self, *a: Any, **k: Any) -> bool:
        return True

    def service_is_ready(self) -> bool:
        return True


class Node:
    """``rclpy.node.Node`` (and Interbotix's ``InterbotixRobotNode``) on the simulation clock."""

    def __init__(self, node_name: str = "node", *args: Any, **kwargs: Any) -> None:
        self._name = node_name
        self._logger = Logger(node_name)
        self._clock = Clock()
        self._timers: list[Any] = []

    def get_name(self) -> str:
        return self._name

    def get_logger(self) -> Logger:
        return self._logger

    def get_clock(self) -> Clock:
        return self._clock

    def create_timer(self, timer_period_sec: float, callback: Any, *a: Any, **k: Any) -> Any:
        timer = _clock().add_timer(float(timer_period_sec), callback)
        self._timers.append(timer)
        return timer

    def create_rate(self, frequency: float, *a: Any, **k: Any) -> Rate:
        return Rate(frequency)

    def create_publisher(self, *a: Any, **k: Any) -> _NoOp:
        return _NoOp()

    def create_subscription(self, *a: Any, **k: Any) -> _NoOp:
        return _NoOp()

    def create_client(self, *a: Any, **k: Any) -> _NoOp:
        return _NoOp()

    def create_service(self, *a: Any, **k: Any) -> _NoOp:
        return _NoOp()

    def declare_parameter(self, name: str, value: Any = None, *a: Any, **k: Any) -> Any:
        return _Parameter(name, value)

    def get_parameter(self, name: str) -> Any:
        return _Parameter(name, None)

    def destroy_node(self) -> None:
        for t in self._timers:
            t.cancel()

    # InterbotixRobotNode's shorthands
    def logdebug(self, msg: Any, *a: Any) -> None:
        self._logger.debug(msg)

    def loginfo(self, msg: Any, *a: Any) -> None:
        self._logger.info(msg)

    def logwarn(self, msg: Any, *a: Any) -> None:
        self._logger.warning(msg)

    def logerror(self, msg: Any, *a: Any) -> None:
        self._logger.error(msg)

    def logfatal(self, msg: Any, *a: Any) -> None:
        self._logger.fatal(msg)

    def wait_until_future_complete(self, future: Any, timeout_sec: float | None = None) -> Any:
        return future


@dataclass
class _Parameter:
    name: str
    value: Any

    def get_parameter_value(self) -> Any:
        return self


# ----- messages ----------------------------------------------------------------------------
@dataclass
class Header:
    """``std_msgs/Header``."""

    stamp: Any = None
    frame_id: str = ""


@dataclass
class JointGroupCommand:
    """``interbotix_xs_msgs/JointGroupCommand``."""

    name: str = ""
    cmd: list = field(default_factory=list)


@dataclass
class JointSingleCommand:
    """``interbotix_xs_msgs/JointSingleCommand``."""

    name: str = ""
    cmd: float = 0.0


@dataclass
class JointTrajectoryPoint:
    """``trajectory_msgs/JointTrajectoryPoint``."""

    positions: Any = field(default_factory=list)
    velocities: Any = field(default_factory=list)
    accelerations: Any = field(default_factory=list)
    effort: Any = field(default_factory=list)
    time_from_start: Any = field(default_factory=Duration)


@dataclass
class JointTrajectory:
    """``trajectory_msgs/JointTrajectory``."""

    header: Header = field(default_factory=Header)
    joint_names: list = field(default_factory=list)
    points: list = field(default_factory=list)


@dataclass
class JointTrajectoryCommand:
    """``interbotix_xs_msgs/JointTrajectoryCommand``."""

    cmd_type: str = ""
    name: str = ""
    traj: JointTrajectory = field(default_factory=JointTrajectory)


@dataclass
class JointState:
    """``sensor_msgs/JointState``."""

    header: Header = field(default_factory=Header)
    name: list = field(default_factory=list)
    position: list = field(default_factory=list)
    velocity: list = field(default_factory=list)
    effort: list = field(default_factory=list)


@dataclass
class Quaternion:
    """``geometry_msgs/Quaternion``."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


@dataclass
class QuaternionStamped:
    """``geometry_msgs/QuaternionStamped``."""

    header: Header = field(default_factory=Header)
    quaternion: Quaternion = field(default_factory=Quaternion)


@dataclass
class Point:
    """``geometry_msgs/Point``."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Pose:
    """``geometry_msgs/Pose``."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)
