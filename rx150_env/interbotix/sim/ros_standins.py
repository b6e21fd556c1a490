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
import functools
import logging
import sys
import types
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "module",
    "spin_forever",
    "NoOp",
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
    "Parameter",
    "ParameterNotDeclaredException",
    "ParameterAlreadyDeclaredException",
]

S_TO_NS = 1_000_000_000
_log = logging.getLogger("rx150_env.interbotix")


def _clock():
    from rx150_env.interbotix.sim.session import current_session

    return current_session().clock


def spin_forever() -> None:
    """``rospy.spin()`` / ``rclpy.spin()`` with nothing to wait for: wait (simulated time)
    until the run's ``max_sim_time``."""
    clock = _clock()
    while True:
        clock.sleep(0.1)


def module(name: str, doc: str = "", **attrs: Any) -> types.ModuleType:
    """A stand-in module ``name`` holding ``attrs``, importable as a package (its children
    are installed alongside it)."""
    mod = types.ModuleType(name, doc or f"rx150-env simulation stand-in for {name}")
    mod.__dict__.update(attrs)
    mod.__path__ = []
    return mod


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


@functools.total_ordering
class Duration:
    """``rclpy.duration.Duration(seconds=..., nanoseconds=...)`` (also the message form), with
    the arithmetic of the real one: ``+``/``-`` with durations, ``*`` by a number, ordering."""

    def __init__(self, seconds: float = 0, nanoseconds: int = 0, *, sec: int = 0, nanosec: int = 0):
        self.nanoseconds = int(seconds * S_TO_NS) + int(nanoseconds) + sec * S_TO_NS + nanosec
        self.sec, self.nanosec = divmod(self.nanoseconds, S_TO_NS)

    @classmethod
    def _ns(cls, ns: int) -> Duration:
        return cls(nanoseconds=ns)

    def to_msg(self) -> Duration:
        return self

    def to_sec(self) -> float:
        return self.nanoseconds / S_TO_NS

    def to_nsec(self) -> int:
        return self.nanoseconds

    def __add__(self, other: Any) -> Any:
        if isinstance(other, Time):  # duration + time = time
            return other + self
        if not isinstance(other, Duration):
            return NotImplemented
        return self._ns(self.nanoseconds + other.nanoseconds)

    def __sub__(self, other: Any) -> Duration:
        if not isinstance(other, Duration):
            return NotImplemented
        return self._ns(self.nanoseconds - other.nanoseconds)

    def __mul__(self, k: Any) -> Duration:
        if isinstance(k, bool) or not isinstance(k, (int, float)):
            return NotImplemented
        return self._ns(int(self.nanoseconds * k))

    __rmul__ = __mul__

    def __neg__(self) -> Duration:
        return self._ns(-self.nanoseconds)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Duration) and self.nanoseconds == other.nanoseconds

    def __lt__(self, other: Duration) -> bool:
        if not isinstance(other, Duration):
            return NotImplemented
        return self.nanoseconds < other.nanoseconds

    def __hash__(self) -> int:
        return hash(self.nanoseconds)

    def __repr__(self) -> str:
        return f"Duration(nanoseconds={self.nanoseconds})"


class RospyDuration(Duration):
    """``rospy.Duration(secs, nsecs)`` with ``from_sec`` / ``to_sec``."""

    def __init__(self, secs: float = 0, nsecs: int = 0) -> None:
        super().__init__(seconds=secs, nanoseconds=nsecs)
        self.secs, self.nsecs = self.sec, self.nanosec

    @classmethod
    def _ns(cls, ns: int) -> RospyDuration:
        return cls(0, ns)

    @classmethod
    def from_sec(cls, seconds: float) -> RospyDuration:
        return cls(seconds)


@functools.total_ordering
class Time:
    """A time stamp on the simulation clock: ``rclpy.time.Time(seconds=, nanoseconds=)`` and
    ``rospy.Time(secs, nsecs)`` (the same positional order), with the real arithmetic:
    ``time - time`` is a duration, ``time +/- duration`` a time, stamps compare."""

    _duration: type[Duration] = Duration

    def __init__(self, seconds: float = 0, nanoseconds: int = 0, **kwargs: Any) -> None:
        self.nanoseconds = int(seconds * S_TO_NS) + int(nanoseconds)  # clock_type= is ignored
        self.secs, self.nsecs = divmod(self.nanoseconds, S_TO_NS)
        self.sec, self.nanosec = self.secs, self.nsecs  # builtin_interfaces/Time fields

    def to_msg(self) -> Time:
        return self

    def to_sec(self) -> float:
        return self.nanoseconds / S_TO_NS

    def to_nsec(self) -> int:
        return self.nanoseconds

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return self.secs, self.nsecs

    def is_zero(self) -> bool:
        return self.nanoseconds == 0

    @classmethod
    def from_sec(cls, seconds: float) -> Time:
        return cls(0, int(round(seconds * S_TO_NS)))

    @classmethod
    def now(cls) -> Time:
        return cls(0, int(round(_clock().now() * S_TO_NS)))

    def __add__(self, other: Any) -> Time:
        if not isinstance(other, Duration):
            return NotImplemented
        return type(self)(0, self.nanoseconds + other.nanoseconds)

    def __sub__(self, other: Any) -> Any:
        if isinstance(other, Time):
            return self._duration._ns(self.nanoseconds - other.nanoseconds)
        if isinstance(other, Duration):
            return type(self)(0, self.nanoseconds - other.nanoseconds)
        return NotImplemented

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Time) and self.nanoseconds == other.nanoseconds

    def __lt__(self, other: Time) -> bool:
        if not isinstance(other, Time):
            return NotImplemented
        return self.nanoseconds < other.nanoseconds

    def __hash__(self) -> int:
        return hash(self.nanoseconds)

    def __repr__(self) -> str:
        return f"Time(nanoseconds={self.nanoseconds})"


class Logger:
    """``node.get_logger()``: ROS-style methods onto Python logging."""

    def __init__(self, name: str) -> None:
        self.name = name

    # rospy's log calls take printf-style arguments (``loginfo("%d goals", n)``); rclpy's
    # loggers take ``once=``, ``throttle_duration_sec=`` and ``skip_first=``, kept per call site
    # (file and line) as rclpy does, on simulated time.
    @staticmethod
    def _site(depth: int) -> tuple[str, int]:
        f = sys._getframe(depth)
        return f.f_code.co_filename, f.f_lineno

    def _allowed(
        self,
        site: tuple[Any, ...],
        once: bool = False,
        throttle: float | None = None,
        skip_first: bool = False,
    ) -> bool:
        """Whether a log call from ``site`` prints now (once / throttled / skip-first)."""
        if not (once or throttle or skip_first):
            return True
        clock = _clock()
        now = round(clock.now() * S_TO_NS)  # ROS stamps are integer ns: 10 x 0.1 s is 1 s
        sites = clock.__dict__.setdefault("log_sites", {})  # one session's call sites
        key = (self.name, *site)
        last = sites.get(key)
        sites[key] = now if last is None or throttle else last
        if last is None:
            return not skip_first
        if once:
            return False
        if throttle:
            if now - last >= round(throttle * S_TO_NS):
                return True
            sites[key] = last  # the period runs from the last line printed
            return False
        return True  # skip_first alone: every call after the first

    def _log_kw(self, level: int, msg: Any, a: tuple[Any, ...], k: dict[str, Any]) -> None:
        site = self._site(3)
        if self._allowed(
            site,
            once=bool(k.get("once", False)),
            throttle=k.get("throttle_duration_sec"),
            skip_first=bool(k.get("skip_first", False)),
        ):
            self._emit(level, msg, a)

    def _emit(self, level: int, msg: Any, a: tuple[Any, ...]) -> None:
        text = str(msg)
        if a:
            try:
                text = text % a
            except (TypeError, ValueError):  # as logging does, keep the message readable
                text = f"{text} {a!r}"
        _log.log(level, "[%s] %s", self.name, text)

    def debug(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.DEBUG, msg, a, k)

    def info(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.INFO, msg, a, k)

    def warning(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.WARNING, msg, a, k)

    def warn(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.WARNING, msg, a, k)

    def error(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.ERROR, msg, a, k)

    def fatal(self, msg: Any, *a: Any, **k: Any) -> None:
        self._log_kw(logging.CRITICAL, msg, a, k)

    def throttled(self, level: int, period: float, msg: Any, *a: Any) -> None:
        """rospy's ``log*_throttle(period, msg, *args)`` (called from its wrapper)."""
        if self._allowed(self._site(3), throttle=float(period)):
            self._emit(level, msg, a)

    def once(self, level: int, msg: Any, *a: Any) -> None:
        """rospy's ``log*_once(msg, *args)`` (called from its wrapper)."""
        if self._allowed(self._site(3), once=True):
            self._emit(level, msg, a)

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


class NoOp:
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
        self._params: dict[str, Parameter] = {}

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

    def create_publisher(self, *a: Any, **k: Any) -> NoOp:
        return NoOp()

    def create_subscription(self, *a: Any, **k: Any) -> NoOp:
        return NoOp()

    def create_client(self, *a: Any, **k: Any) -> NoOp:
        return NoOp()

    def create_service(self, *a: Any, **k: Any) -> NoOp:
        return NoOp()

    def get_namespace(self) -> str:
        return "/"

    def declare_parameter(self, name: str, value: Any = None, *a: Any, **k: Any) -> Any:
        """Declare ``name`` with its default (no launch file overrides it here)."""
        if name in self._params:
            raise ParameterAlreadyDeclaredException(f"parameter {name!r} is already declared")
        self._params[name] = Parameter(name, value)
        return self._params[name]

    def declare_parameters(self, namespace: str, parameters: list, *a: Any, **k: Any) -> list:
        out = []
        for p in parameters:
            name, value = (
                (p[0], p[1] if len(p) > 1 else None) if isinstance(p, tuple) else (p, None)
            )
            out.append(self.declare_parameter(f"{namespace}.{name}" if namespace else name, value))
        return out

    def has_parameter(self, name: str) -> bool:
        return name in self._params

    def get_parameter(self, name: str) -> Any:
        if name not in self._params:
            raise ParameterNotDeclaredException(f"parameter {name!r} is not declared")
        return self._params[name]

    def get_parameter_or(self, name: str, alternative_value: Any = None) -> Any:
        if name in self._params:
            return self._params[name]
        return alternative_value if alternative_value is not None else Parameter(name, None)

    def get_parameters(self, names: list[str]) -> list:
        return [self.get_parameter(n) for n in names]

    def destroy_timer(self, timer: Any) -> bool:
        timer.cancel()
        return True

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


class ParameterNotDeclaredException(Exception):
    """``rclpy.exceptions.ParameterNotDeclaredException``."""


class ParameterAlreadyDeclaredException(Exception):
    """``rclpy.exceptions.ParameterAlreadyDeclaredException``."""


@dataclass
class Parameter:
    """``rclpy.parameter.Parameter``: ``.value``, ``.name`` and ``get_parameter_value()``
    (a ``ParameterValue`` whose ``bool_value`` / ``integer_value`` / ``double_value`` /
    ``string_value`` / ``*_array_value`` field holds the value)."""

    name: str
    value: Any

    def get_parameter_value(self) -> Any:
        v = self.value
        fields = {
            "bool_value": False,
            "integer_value": 0,
            "double_value": 0.0,
            "string_value": "",
            "bool_array_value": [],
            "integer_array_value": [],
            "double_array_value": [],
            "string_array_value": [],
        }
        if isinstance(v, bool):
            fields["bool_value"] = v
        elif isinstance(v, int):
            fields["integer_value"] = v
        elif isinstance(v, float):
            fields["double_value"] = v
        elif isinstance(v, str):
            fields["string_value"] = v
        elif isinstance(v, (list, tuple)) and v:
            kind = {bool: "bool", int: "integer", float: "double", str: "string"}.get(type(v[0]))
            if kind:
                fields[f"{kind}_array_value"] = list(v)
        return _ParameterValue(**fields)


@dataclass
class _ParameterValue:
    bool_value: bool
    integer_value: int
    double_value: float
    string_value: str
    bool_array_value: list
    integer_array_value: list
    double_array_value: list
    string_array_value: list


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
