"""The stand-in ``rospy`` a ROS 1 script imports under ``rx150 run-script``: rospy's own names,
on the simulation clock of the current session.

The runner installs a fresh module named ``rospy`` holding this module's public names
(``module()``). Node state lives in the session (``SimSession``: why the node was shut down,
its ``on_shutdown`` hooks, the parameter server), so each run starts a fresh node. What
would need a ROS graph does nothing or answers with defaults (``ros_standins``): publishers,
subscribers and service proxies are no-ops, and ``wait_for_message`` answers only a
``joint_states`` topic.
"""

from __future__ import annotations

import logging
import traceback
import types
from typing import Any

from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.clock import SimTimeLimit
from rx150_env.interbotix.sim.session import current_session

__all__ = ["module", "run_shutdown_hooks", "ROSPY_NAMES"]


class ROSException(Exception):
    """rospy's base exception."""


class ROSInterruptException(ROSException, KeyboardInterrupt):
    """Raised by the sleeps once the node shut down."""


def run_shutdown_hooks(session: Any) -> None:
    """Call rospy's ``on_shutdown`` hooks once each (at ``signal_shutdown`` or when the
    script ends, as the real node does at process exit)."""
    hooks, session.shutdown_hooks = session.shutdown_hooks, []
    for hook in hooks:
        try:
            hook()
        except SimTimeLimit:
            return
        except Exception:  # rospy logs a failing hook and goes on
            traceback.print_exc()


def init_node(*args: Any, **kwargs: Any) -> None:
    """Nothing to start: the simulated arm needs no node."""


def is_shutdown() -> bool:
    sim = current_session()
    return sim.clock.stopped or sim.ros_shutdown is not None


def _check_running() -> None:
    # rospy.sleep / Rate.sleep raise ROSInterruptException once the node shut down.
    if current_session().ros_shutdown is not None:
        raise ROSInterruptException("ROS shutdown request")


def sleep(duration: Any) -> None:
    _check_running()
    secs = duration.to_sec() if hasattr(duration, "to_sec") else duration
    current_session().clock.sleep(secs)


class Rate(ros.Rate):
    def sleep(self) -> None:
        _check_running()
        super().sleep()


Duration = ros.RospyDuration


class Time(ros.Time):
    _duration = ros.RospyDuration


def get_rostime() -> Time:
    return Time.now()


def get_time() -> float:
    return current_session().clock.now()


class TimerEvent:
    """What a ``rospy.Timer`` callback receives."""

    def __init__(self, last_expected: Any, last_real: Any, expected: Any, real: Any) -> None:
        self.last_expected, self.last_real = last_expected, last_real
        self.current_expected, self.current_real = expected, real
        self.last_duration = None


class Timer:
    """``rospy.Timer(period, callback, oneshot=False)`` on the simulation clock."""

    def __init__(self, period: Any, callback: Any, oneshot: bool = False, **k: Any) -> None:
        secs = period.to_sec() if hasattr(period, "to_sec") else float(period)
        self._last: Any = None

        def fire() -> None:
            now = Time.now()
            callback(TimerEvent(self._last, self._last, now, now))
            self._last = now

        self._timer = current_session().clock.add_timer(secs, fire, oneshot=bool(oneshot))

    def shutdown(self) -> None:
        self._timer.cancel()

    def is_alive(self) -> bool:
        return not self._timer.cancelled


def signal_shutdown(reason: str) -> None:
    sim = current_session()
    if sim.ros_shutdown is None:
        sim.ros_shutdown = str(reason)
        run_shutdown_hooks(sim)


def on_shutdown(hook: Any) -> None:
    current_session().shutdown_hooks.append(hook)


def spin() -> None:
    clock = current_session().clock
    while not is_shutdown():
        clock.sleep(0.1)


# ----- the parameter server (the session's) --------------------------------------------------
def _param(name: str) -> str:
    name = str(name)
    if name.startswith("~"):
        name = "rx150_sim/" + name[1:]
    return name.strip("/")


_UNSET = object()


def get_param(name: str, default: Any = _UNSET) -> Any:
    params = current_session().params
    key = _param(name)
    if key in params:
        return params[key]
    nested = {k[len(key) + 1 :]: v for k, v in params.items() if k.startswith(key + "/")}
    if nested:
        return nested
    if default is _UNSET:
        raise KeyError(name)  # rospy: a missing parameter without a default
    return default


def set_param(name: str, value: Any) -> None:
    current_session().params[_param(name)] = value


def has_param(name: str) -> bool:
    try:
        get_param(name)
    except KeyError:
        return False
    return True


def delete_param(name: str) -> None:
    params = current_session().params
    key = _param(name)
    found = [k for k in params if k == key or k.startswith(key + "/")]
    if not found:
        raise KeyError(name)
    for k in found:
        del params[k]


def search_param(name: str) -> str | None:
    return "/" + _param(name) if has_param(name) else None


def get_param_names() -> list[str]:
    return ["/" + k for k in current_session().params]


def get_name() -> str:
    return "/rx150_sim"


def get_namespace() -> str:
    return "/"


# ----- topics and services: no graph --------------------------------------------------------
Publisher = ros.NoOp
Subscriber = ros.NoOp
ServiceProxy = ros.NoOp


def wait_for_service(*args: Any, **kwargs: Any) -> None:
    """Every service of the simulated arm is there."""


def wait_for_message(topic: str, topic_type: Any, timeout: float | None = None) -> Any:
    """A ``joint_states`` topic answers with the simulated arm's state; any other topic has
    no publisher here: wait out ``timeout`` (simulated) and raise, as rospy does."""
    sim = current_session()
    parts = [p for p in str(topic).split("/") if p]
    if parts and parts[-1] == "joint_states" and sim.drivers:
        name = parts[0] if len(parts) > 1 else next(iter(sim.drivers))
        drv = sim.drivers.get(name)
        if drv is not None:
            names, pos, vel, eff = drv.joint_states()
            return ros.JointState(
                header=ros.Header(stamp=Time.now()),
                name=list(names),
                position=list(pos),
                velocity=list(vel),
                effort=list(eff),
            )
    if timeout is None:
        ros.spin_forever()
    secs = timeout.to_sec() if hasattr(timeout, "to_sec") else float(timeout)
    sim.clock.sleep(secs)
    raise ROSException(f"timeout exceeded while waiting for message on topic {topic}")


# ----- logging -------------------------------------------------------------------------------
_LOG = ros.Logger("rospy")
loginfo, logwarn, logerr, logdebug, logfatal = (
    _LOG.info,
    _LOG.warning,
    _LOG.error,
    _LOG.debug,
    _LOG.fatal,
)
_LEVELS = {
    "debug": logging.DEBUG,
    "info": logging.INFO,
    "warn": logging.WARNING,
    "err": logging.ERROR,
    "fatal": logging.CRITICAL,
}


def _throttled(level: int) -> Any:
    def log(period: Any, msg: Any, *args: Any) -> None:
        _LOG.throttled(level, period, msg, *args)

    return log


def _once(level: int) -> Any:
    def log(msg: Any, *args: Any) -> None:
        _LOG.once(level, msg, *args)

    return log


#: ``logdebug_throttle`` ... ``logfatal_once``: rospy's throttled and once-only loggers.
_LEVEL_LOGS = {
    **{f"log{name}_throttle": _throttled(level) for name, level in _LEVELS.items()},
    **{f"log{name}_once": _once(level) for name, level in _LEVELS.items()},
}


#: The names of ``rospy`` this stand-in answers (with the level loggers above).
ROSPY_NAMES = (
    "init_node", "is_shutdown", "on_shutdown", "signal_shutdown", "spin", "sleep", "Rate",
    "Duration", "Time", "Timer", "TimerEvent", "get_rostime", "get_time",
    "loginfo", "logwarn", "logerr", "logdebug", "logfatal",
    "get_param", "set_param", "has_param", "delete_param", "search_param", "get_param_names",
    "get_name", "get_namespace",
    "Publisher", "Subscriber", "ServiceProxy", "wait_for_service", "wait_for_message",
    "ROSException", "ROSInterruptException",
)  # fmt: skip


def module() -> types.ModuleType:
    """A fresh ``rospy`` module (and its ``rospy.exceptions``) of ``ROSPY_NAMES``."""
    names = globals()
    exceptions = ros.module(
        "rospy.exceptions",
        ROSException=ROSException,
        ROSInterruptException=ROSInterruptException,
    )
    return ros.module(
        "rospy", **{k: names[k] for k in ROSPY_NAMES}, **_LEVEL_LOGS, exceptions=exceptions
    )
