"""One simulation session: the clock, the simulated drivers by robot name, and the call log.

The mirrored Interbotix classes (``rx150_env.interbotix``) find their simulator here, the way the
real ones find the ``xs_sdk`` node under ``/<robot_name>/``: the first core constructed for a
robot name starts a ``SimulatedXSDriver`` for it, later ones attach to the same arm. Without an
explicit ``open_session`` a default one (lockstep, no log) is created on first use, so
``InterbotixManipulatorXS("rx150")`` works in a plain Python session too.

``CallLog`` records every outermost API call (name, arguments, return value or exception,
simulated time at start and end, the PWM value a gripper command sent, and why a call returned
``False``); ``rx150 run-script --log`` writes it as ``calls.jsonl``.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from rx150_env.arm.pose_ik import IK_METHODS
from rx150_env.errors import ConfigError, check_choice, check_name
from rx150_env.interbotix.sim.clock import SimClock
from rx150_env.interbotix.sim.driver import SimulatedXSDriver
from rx150_env.sim.model import SCENES, as_params, load_model
from rx150_env.sim.table_scene import (
    DEFAULT_CUBE_XY,
    TABLE_SCENE,
    check_cube_xy,
    compile_table_scene,
)
from rx150_env.yaml_io import to_json

__all__ = [
    "SIMULATED_MODELS",
    "SimOptions",
    "SimSession",
    "CallLog",
    "api_call",
    "note",
    "current_session",
    "open_session",
    "close_session",
]

#: Interbotix robot models this package simulates.
SIMULATED_MODELS = ("rx150",)
_log = logging.getLogger("rx150_env.interbotix")
F = TypeVar("F", bound=Callable[..., Any])


@dataclass(frozen=True)
class SimOptions:
    """How a session simulates.

    Attributes:
        realtime: Physics at wall-clock speed in a background thread (default: lockstep).
        as_model: Run any other Interbotix model string as this simulated one (``"rx150"``),
            with a warning; None refuses other models.
        ik: Default IK of the arm: ``"modern_robotics"`` (the real API's) or ``"closed_form"``.
        startup_quirks: Reproduce each generation's start-up register behaviour (API.md §4:
            ROS 2 never writes the constructor's moving/accel time to the servos). False writes
            them, as ROS 1 does.
        max_sim_time: Simulated seconds after which a sleep raises ``SimTimeLimit``.
        scene: Shipped MJCF scene (``rx150_env.sim.model.SCENES``): ``"scene"`` (the floor) or
            ``"scene_table"`` (the arm's base on a desk top at z = 0, with a 3 cm cube).
        cube: On ``"scene_table"``: the cube's centre (x, y) on the desk (m); None: the
            documented default ``rx150_env.sim.table_scene.DEFAULT_CUBE_XY`` (0.25, 0).
        start_pose: Where each simulated arm starts (``"sleep"`` or ``"home"``).
        viewer: In real time, open a passive MuJoCo viewer when a display exists.
        params: Identified parameters of a real arm (``rx150 sysid``'s ``params.yaml`` path or
            a ``ModelParams``) the simulated arms run with; None: the shipped model.
        speed_limit: The simulated servos follow a position profile no faster than their
            motors can turn (``SimulatedXSDriver(speed_limit=)``); a capped run is warned
            about in the summary. False feeds every profile (steps included) as it is.
        driver_factory: Builds the driver of each robot name instead of a simulated one (the
            real arm: ``rx150_env.hardware.xs_driver.hardware_factory(port)``); it needs
            ``realtime`` (the arm keeps wall-clock time), the floor scene and no ``params``.
    """

    realtime: bool = False
    as_model: str | None = None
    ik: str = "modern_robotics"
    startup_quirks: bool = True
    max_sim_time: float = 3600.0
    scene: str = "scene"
    start_pose: str = "sleep"
    viewer: bool = True
    params: Any = None
    cube: tuple[float, float] | None = None
    driver_factory: Callable[[str], Any] | None = None
    speed_limit: bool = True

    def __post_init__(self) -> None:
        if self.driver_factory is not None and (
            not self.realtime or self.scene != "scene" or self.params is not None
        ):
            raise ConfigError(
                "driver_factory (a real arm) needs realtime=True, scene 'scene' and no params; "
                f"got realtime={self.realtime}, scene={self.scene!r}, params={self.params!r}"
            )
        check_choice(self.ik, "ik", IK_METHODS)
        check_choice(self.scene, "scene", SCENES)
        if self.cube is not None:
            if self.scene != TABLE_SCENE:
                raise ConfigError(
                    f"cube needs scene {TABLE_SCENE!r} (the only scene with a cube); "
                    f"got scene {self.scene!r}"
                )
            object.__setattr__(self, "cube", check_cube_xy(self.cube))
        if self.params is not None:  # load and validate a params.yaml before any arm starts
            object.__setattr__(self, "params", as_params(self.params))
        if self.as_model is not None:
            check_choice(self.as_model, "as_model", SIMULATED_MODELS)


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.generic):
        return _jsonable(v.item())
    if isinstance(v, float):
        return v if math.isfinite(v) else None  # strict JSON: NaN/inf are null
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if v is None or isinstance(v, (bool, int, str)):
        return v
    return repr(v)


@dataclass
class CallLog:
    """Every outermost API call of a session, in order."""

    records: list[dict[str, Any]] = field(default_factory=list)
    _local: threading.local = field(default_factory=threading.local, repr=False)

    def depth(self) -> int:
        """How deeply API calls are nested on this thread (0: outside any call)."""
        return getattr(self._local, "depth", 0)

    def write_jsonl(self, path: str | Path) -> Path:
        """One JSON object per line."""
        p = Path(path)
        with p.open("w") as fh:
            for r in self.records:
                fh.write(to_json(_jsonable(r), sort_keys=True) + "\n")
        return p

    def summary(self) -> str:
        """A table of the calls: how many, how many returned False, did nothing or raised, why."""
        stats: dict[str, list[int]] = {}
        for r in self.records:
            ret = r.get("return")
            false = ret is False or (isinstance(ret, list) and len(ret) == 2 and ret[1] is False)
            s = stats.setdefault(r["name"], [0, 0, 0, 0])
            s[0] += 1
            s[1] += false
            s[2] += bool(r.get("why")) and not false and r.get("exception") is None
            s[3] += r.get("exception") is not None
        lines = [f"{'call':<44} {'calls':>6} {'False':>6} {'no-op':>6} {'raised':>6}"]
        for name, (n, false, noop, raised) in stats.items():
            lines.append(f"{name:<44} {n:>6} {false:>6} {noop:>6} {raised:>6}")
        bad = [r for r in self.records if r.get("why") or r.get("exception")]
        many = len({r.get("robot") for r in self.records}) > 1
        if bad:
            lines.append("calls that returned False, did nothing or raised:")
            for r in bad:
                robot = f" [{r['robot']}]" if many else ""
                why = r.get("why") or r["exception"]
                lines.append(f"  t={r['t_start']:8.3f} s  {r['name']}{robot}: {why}")
        return "\n".join(lines)


def note(obj: Any, **fields: Any) -> None:
    """Attach fields (``why=``, ``pwm=``) to the API call now being recorded for ``obj``."""
    sim = getattr(obj, "_sim", None)
    rec = getattr(sim.calls._local, "current", None) if sim is not None else None
    if rec is not None:
        rec.update(fields)
    if "why" in fields:
        _log.debug("%s", fields["why"])


def api_call(name: str, constructor: bool = False) -> Callable[[F], F]:
    """Record calls of a mirrored method in its session's ``CallLog`` (outermost calls only).

    ``constructor``: the method is an ``__init__`` (its object has no session yet: the one
    passed as ``_session=`` or the current one is used).
    """

    def deco(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
            sim = getattr(self, "_sim", None)
            if sim is None and constructor:
                sim = kwargs.get("_session") or current_session()
            if sim is None:
                return fn(self, *args, **kwargs)
            calls = sim.calls
            local = calls._local
            depth = getattr(local, "depth", 0)
            if depth:
                local.depth = depth + 1
                try:
                    return fn(self, *args, **kwargs)
                finally:
                    local.depth = depth
            rec: dict[str, Any] = {
                "name": name,
                "robot": getattr(self, "_robot_name", None),
                "args": list(args),
                "kwargs": {k: v for k, v in kwargs.items() if not k.startswith("_")},
                "t_start": sim.clock.now(),
            }
            local.depth, local.current = 1, rec
            try:
                result = fn(self, *args, **kwargs)
                if constructor:
                    rec["robot"] = getattr(self, "_robot_name", None)
            except BaseException as exc:
                rec["exception"] = f"{type(exc).__name__}: {exc}"
                raise
            else:
                rec["return"] = result
                rec["exception"] = None
                return result
            finally:
                local.depth, local.current = 0, None
                rec["t_end"] = sim.clock.now()
                calls.records.append(_jsonable(rec))

        return wrapper  # type: ignore[return-value]

    return deco


class SimSession:
    """The clock, the simulated arms by robot name, and the call log of one run.

    Args:
        options: ``SimOptions``.
    """

    def __init__(self, options: SimOptions | None = None) -> None:
        self.options = options or SimOptions()
        self.clock = SimClock(
            realtime=self.options.realtime, max_sim_time=self.options.max_sim_time
        )
        self.drivers: dict[str, Any] = {}  # SimulatedXSDriver, or the driver_factory's
        self.calls = CallLog()
        self.warnings: list[str] = []
        self.global_node: Any = None  # ROS 2 create_interbotix_global_node()
        # rospy's node state: why it was shut down (signal_shutdown), its on_shutdown hooks,
        # and the parameter server (get_param / set_param; nothing else serves parameters).
        self.ros_shutdown: str | None = None
        self.shutdown_hooks: list[Callable[..., Any]] = []
        self.params: dict[str, Any] = {}
        # rclpy's state: running from the start (init / shutdown set it; rclpy.ok() reads it).
        self.rclpy_ok = True

    def warn(self, msg: str, log: bool = True) -> None:
        """Keep ``msg`` (once) for the run summary, and log it as a warning unless ``log`` is
        False (the caller logged it its own way)."""
        if msg not in self.warnings:
            self.warnings.append(msg)
            if log:
                _log.warning("%s", msg)

    def summary_warnings(self) -> list[str]:
        """What the run summary warns about: the session's warnings, then each simulated
        arm's capped moves (``SimulatedXSDriver.speed_cap_report``)."""
        lines = list(self.warnings)
        for drv in self.drivers.values():
            report = getattr(drv, "speed_cap_report", None)
            line = report() if report is not None else None
            if line:
                lines.append(line)
        return lines

    def resolve_model(self, robot_model: str) -> str:
        """The simulated model that runs ``robot_model`` (or a ``ConfigError`` listing them)."""
        if robot_model in SIMULATED_MODELS:
            return robot_model
        if self.options.as_model is not None:
            msg = (
                f"robot_model {robot_model!r} runs as the simulated {self.options.as_model!r} "
                "(--as-model): joint counts, limits and reach are the RX150's"
            )
            self.warn(msg)
            return self.options.as_model
        raise ConfigError(
            f"robot_model {robot_model!r} is not simulated; simulated models: {SIMULATED_MODELS}. "
            "To run a script written for another arm on the RX150, pass --as-model rx150 "
            "before the script (rx150 run-script --as-model rx150 SCRIPT [ARGS ...]: what "
            "follows the script is the script's own), or SimOptions(as_model='rx150')."
        )

    def driver(self, robot_model: str, robot_name: str | None = None) -> Any:
        """The simulated arm of ``robot_name`` (default ``robot_model``), started on first use."""
        self.resolve_model(robot_model)
        name = robot_model if robot_name is None else robot_name
        # A ROS name: it becomes a topic namespace and a log sub-folder ("..": outside --log).
        check_name(name, "robot_name")
        drv = self.drivers.get(name)
        if drv is None and self.options.driver_factory is not None:
            drv = self.options.driver_factory(name)
            self.clock.add_driver(drv)
            self.drivers[name] = drv
            self.clock.start()  # wall-clock time, no viewer: there is no simulated scene
        if drv is None:
            opts = self.options
            if opts.scene == TABLE_SCENE:  # the cube's pose is set on the spec
                model = compile_table_scene(opts.cube or DEFAULT_CUBE_XY, params=opts.params)
            elif opts.params is not None:
                model = load_model(opts.scene, params=opts.params)
            else:
                model = None
            drv = SimulatedXSDriver(
                robot_name=name,
                scene=self.options.scene,
                start_pose=self.options.start_pose,
                model=model,
                speed_limit=self.options.speed_limit,
                torque_scale=(
                    (1.0, 1.0) if opts.params is None else as_params(opts.params).torque_scale
                ),
            )
            self.clock.add_driver(drv)
            self.drivers[name] = drv
            if self.options.realtime:
                self._start_realtime(drv)
        return drv

    def _start_realtime(self, drv: SimulatedXSDriver) -> None:
        if self.options.viewer and self.clock.viewer is None and _has_display():
            try:
                import mujoco.viewer

                self.clock.viewer = mujoco.viewer.launch_passive(drv.model, drv.data)
            except Exception as exc:  # no GL, no viewer: physics still runs
                _log.warning("no viewer: %s", exc)
        self.clock.start()

    def close(self) -> None:
        """Stop the real-time thread (if any), then close drivers that own a device (the real
        arm's torque goes off)."""
        self.clock.close()
        for drv in self.drivers.values():
            close = getattr(drv, "close", None)
            if close is not None:
                close()


def _has_display() -> bool:
    import os
    import sys

    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


_current: SimSession | None = None
_current_lock = threading.Lock()


def current_session() -> SimSession:
    """The session now in force; a default (lockstep) one is opened on first use."""
    global _current
    with _current_lock:
        if _current is None:
            _current = SimSession()
        return _current


def open_session(options: SimOptions | None = None) -> SimSession:
    """Close the current session (if any) and open a new one: fresh arms at t = 0."""
    global _current
    close_session()
    with _current_lock:
        _current = SimSession(options)
        return _current


def close_session() -> None:
    """Close the current session; the next ``current_session()`` starts a fresh one."""
    global _current
    with _current_lock:
        if _current is not None:
            _current.close()
        _current = None
