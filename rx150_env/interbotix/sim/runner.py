"""Run an unmodified Interbotix arm script against the simulated RX150 (``rx150 run-script``).

The runner makes the real import paths importable for the duration of the run and points them at
``rx150_env.interbotix`` and ``rx150_env.interbotix.sim.ros_standins``:

* ROS 1: ``interbotix_xs_modules.arm`` / ``.gripper`` / ``.core`` / ``.mr_descriptions``,
  ``interbotix_common_modules.angle_manipulation`` (camelCase), ``rospy``, ``tf.transformations``;
* ROS 2: ``interbotix_xs_modules.xs_robot.arm`` / ``.gripper`` / ``.core`` / ``.mr_descriptions``,
  ``interbotix_common_modules.common_robot.robot`` (``robot_startup``, ``robot_shutdown``,
  ``create_interbotix_global_node``), ``interbotix_common_modules.angle_manipulation``
  (snake_case; also ``...angle_manipulation.angle_manipulation``), ``rclpy`` and friends,
  ``tf_transformations``;
* both: ``interbotix_xs_msgs.msg/.srv``, ``sensor_msgs.msg``, ``trajectory_msgs.msg``,
  ``geometry_msgs.msg``, ``builtin_interfaces.msg``, ``std_msgs.msg``.

It never shadows a real install: if any of those packages is importable already, it says so and
stops (unless ``force_sim``). In lockstep the script's ``time.sleep`` (however imported) runs the
simulation. The script's exit status and exceptions pass through; a script that runs past
``max_sim_time`` is stopped with a message. ``log_dir`` receives ``calls.jsonl`` and the joint
log (``joints.csv`` + ``commands.csv``, ``rx150_env.logs``, and ``timing.json``: every
goal's profile times, which a bag recorded of the same run lacks, ``rx150_env.logs.timing``;
one sub-folder per robot name when a script drives several arms). The folder is written
beside its target and renamed into place when complete (``rx150_env.yaml_io.staged_folder``):
a folder that holds an earlier run-script log is replaced whole, one that holds anything else
is refused before the script runs, so a log never mixes two runs.

**How a run ends** (docs/hardware.md has the table): the script's own end, an exception, its
``sys.exit``, ``max_sim_time`` (in real time, ``--realtime`` or ``--hardware``, it is
wall-clock seconds from the start and holds whatever the script does, a plain
``time.sleep`` loop included), SIGINT, SIGTERM and SIGHUP (each raises ``RunStopped`` in the
script, unless the process was started with it ignored, as ``nohup`` ignores SIGHUP), or a
driver's fault (a servo error, a lost port, a goal refused when it fell due: ``RunStopped``
is raised in the script at once, even inside a ``time.sleep``). The arms are halted where
they are on every stop (``halt()`` of drivers that have one: the real arm), then closed
(``close()``: its end-of-run policy), the logs written (with ``end.json``: how the run ended,
what the arm did) and the exit status names the path: ``EXIT_*`` below, 128 + n for
signal n.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import runpy
import shutil
import signal
import sys
import threading
import time
import traceback
import types
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError, LoadError, RX150Error, ServoError
from rx150_env.interbotix.sim import rclpy_standin, rospy_standin
from rx150_env.interbotix.sim import ros_standins as ros
from rx150_env.interbotix.sim.checks import EXIT_CHECKS, session_checks
from rx150_env.interbotix.sim.clock import SimClock, SimTimeLimit
from rx150_env.interbotix.sim.rospy_standin import run_shutdown_hooks
from rx150_env.interbotix.sim.session import (
    SimOptions,
    SimSession,
    close_session,
    current_session,
    open_session,
)
from rx150_env.logs import write_csv
from rx150_env.logs.timing import TIMING_FILE, write_timing
from rx150_env.sim.table_scene import TABLE_SCENE
from rx150_env.yaml_io import check_replaceable, staged_folder, write_json

__all__ = [
    "RunResult",
    "run_script",
    "object_report",
    "shim_modules",
    "REAL_PACKAGES",
    "EXIT_SIM_TIME",
    "EXIT_SERVO_FAULT",
    "EXIT_PORT_LOST",
    "EXIT_REFUSED",
    "RunStopped",
    "PLACE_TOLERANCE",
]

#: Packages whose presence means a real ROS / Interbotix install: never shadowed.
REAL_PACKAGES = (
    "rospy",
    "rclpy",
    "interbotix_xs_modules",
    "interbotix_common_modules",
    "interbotix_xs_msgs",
)
# Top-level names of ROS / Interbotix packages: a missing one gets a "not simulated" hint.
_ROS_FAMILY = {
    *REAL_PACKAGES,
    "interbotix_perception_modules",
    "interbotix_moveit_interface",
    "interbotix_sdk",
    "interbotix_descriptions",
    "moveit_commander",
    "actionlib",
    "tf2_ros",
    "cv_bridge",
}
#: Exit status when the script ran past ``max_sim_time`` (as ``timeout`` does).
EXIT_SIM_TIME = 124
#: Exit status when a servo failed: a hardware error (overload, overheating, voltage, ...),
#: no answer, replies that stay corrupt.
EXIT_SERVO_FAULT = 3
#: Exit status when the port failed (the adapter unplugged or unpowered).
EXIT_PORT_LOST = 4
#: Exit status when a goal was refused when it fell due (a trajectory point), by the driver's
#: checks or by the servo.
EXIT_REFUSED = 5
#: The signals that end a run (exit status 128 + n).
END_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Sent to the script's (main) thread to wake it from a sleep when a fault or the wall-clock
#: limit stops the run from another thread.
WAKE_SIGNAL = signal.SIGUSR1
#: The file in a log folder that says how the run ended.
END_FILE = "end.json"
_log = logging.getLogger("rx150_env.interbotix")


#: How close (m) an object must end to ``place`` to count as placed (the PickPlace task's 2 cm).
PLACE_TOLERANCE = 0.02


class RunStopped(BaseException):
    """Raised in the script when the run is stopped from outside it: a signal, a driver's
    fault, the wall-clock limit. A ``BaseException`` so that ``except Exception`` cannot
    swallow it (and a script that catches it anyway is ended ``STOP_GRACE_S`` later)."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class RunInterrupted(RunStopped, KeyboardInterrupt):
    """SIGINT (Ctrl-C): also a ``KeyboardInterrupt``, as scripts expect."""


def fault_exit_code(exc: BaseException) -> int:
    """The exit status a fault ends a run with (``EXIT_SERVO_FAULT``, ``EXIT_PORT_LOST``,
    ``EXIT_REFUSED``; 1 for anything else)."""
    if isinstance(exc, ServoError):
        return {"port": EXIT_PORT_LOST, "refused": EXIT_REFUSED}.get(exc.kind, EXIT_SERVO_FAULT)
    if isinstance(exc, ConfigError):
        return EXIT_REFUSED
    return 1


@dataclass
class _Stop:
    """Why the run was stopped from outside the script (the first cause wins)."""

    cause: str | None = None  # "signal SIGTERM", "fault", "port lost", "time limit", ...
    code: int | None = None
    message: str = ""
    time: float | None = None
    fault: BaseException | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def set(self, cause: str, code: int, message: str, t: float, fault: Any = None) -> bool:
        with self.lock:
            if self.cause is not None:
                return False
            self.cause, self.code, self.message, self.time, self.fault = (
                cause, code, message, t, fault
            )  # fmt: skip
            return True


class _SealedRecords(list):
    """A call log's records once the run is being ended: later calls are not kept."""

    def append(self, item: Any) -> None:
        pass


def _say(line: str) -> None:
    # A closed terminal (SIGHUP) must not keep the logs from being written.
    with contextlib.suppress(OSError, ValueError):
        print(line, file=sys.stderr, flush=True)


@dataclass
class RunResult:
    """What a run left: its exit status, the session (clock, drivers, call log) and where the
    scene's objects ended (``objects``: by robot name, then object body name: ``position``,
    ``max_z`` and, given ``place``, ``place_error`` (m, horizontal) and ``placed``)."""

    exit_code: int
    session: SimSession
    log_dir: Path | None = None
    objects: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    #: Names of threads the script started that were still running when it ended.
    lingering: list[str] = field(default_factory=list)


def object_report(
    session: SimSession, place: tuple[float, float] | None = None
) -> dict[str, dict[str, dict[str, Any]]]:
    """Where each free object of each simulated arm's scene is now and the highest it went.

    Args:
        session: The session after the run.
        place: Where the script was to put the object (x, y) (m): adds ``place_error``, the
            horizontal distance from it, and ``placed`` (within ``PLACE_TOLERANCE`` and
            resting on the desk: centre within 5 mm of half its edge above the top).
    """
    from rx150_env.sim.table_scene import CUBE_SIZE, TABLE_TOP_Z

    report: dict[str, dict[str, dict[str, Any]]] = {}
    for robot, drv in session.drivers.items():
        objs = drv.objects()
        for state in objs.values():
            if place is not None:
                x, y, z = state["position"]
                err = math.hypot(x - place[0], y - place[1])
                resting = abs(z - (TABLE_TOP_Z + 0.5 * CUBE_SIZE)) < 0.005
                state["place_error"] = err
                state["placed"] = bool(err <= PLACE_TOLERANCE and resting)
        if objs:
            report[robot] = objs
    return report


def _print_objects(report: dict[str, dict[str, dict[str, Any]]]) -> None:
    for robot, objs in report.items():
        for name, st in objs.items():
            x, y, z = st["position"]
            line = (
                f"rx150 run-script: [{robot}] {name} ended at ({x:.4f}, {y:.4f}, {z:.4f}) m, "
                f"highest centre z {st['max_z']:.4f} m"
            )
            if "place_error" in st:
                verdict = "placed" if st["placed"] else "NOT placed"
                line += (
                    f"; {1000 * st['place_error']:.1f} mm from --place ({verdict}: within "
                    f"{1000 * PLACE_TOLERANCE:.0f} mm and resting on the desk)"
                )
            print(line, file=sys.stderr)


# ----- the shim modules --------------------------------------------------------------------
class _ServiceStub:
    """A ``*.srv`` type: ``Srv.Request(...)`` / ``Srv.Response`` build attribute bags."""

    def __init__(self, name: str) -> None:
        self.__name__ = name

        class _Bag(types.SimpleNamespace):
            pass

        self.Request = _Bag
        self.Response = _Bag


def _public(mod: types.ModuleType) -> dict[str, Any]:
    return {k: v for k, v in vars(mod).items() if not k.startswith("_")}


def _interbotix_modules() -> dict[str, types.ModuleType]:
    """Both generations' Interbotix import paths, pointing at ``rx150_env.interbotix``."""
    from rx150_env.interbotix import angle_manipulation, arm, common_robot, core, gripper, ros1
    from rx150_env.interbotix import mr_descriptions as mrd

    public, module = _public, ros.module
    am = module("interbotix_common_modules.angle_manipulation", **public(angle_manipulation))
    am.angle_manipulation = am
    ros1_arm = {
        "InterbotixManipulatorXS": ros1.InterbotixManipulatorXS,
        "InterbotixArmXSInterface": ros1.InterbotixArmXSInterface,
        "InterbotixGripperXSInterface": ros1.InterbotixGripperXSInterface,
        "InterbotixRobotXSCore": ros1.InterbotixRobotXSCore,
        "mrd": mrd,
        "ang": am,
    }
    return {
        "interbotix_xs_modules": module("interbotix_xs_modules"),
        "interbotix_xs_modules.arm": module("interbotix_xs_modules.arm", **ros1_arm),
        "interbotix_xs_modules.gripper": module(
            "interbotix_xs_modules.gripper",
            InterbotixGripperXS=ros1.InterbotixGripperXS,
            InterbotixGripperXSInterface=ros1.InterbotixGripperXSInterface,
            InterbotixRobotXSCore=ros1.InterbotixRobotXSCore,
        ),
        "interbotix_xs_modules.core": module(
            "interbotix_xs_modules.core", InterbotixRobotXSCore=ros1.InterbotixRobotXSCore
        ),
        "interbotix_xs_modules.mr_descriptions": module(
            "interbotix_xs_modules.mr_descriptions", **public(mrd)
        ),
        "interbotix_xs_modules.xs_robot": module("interbotix_xs_modules.xs_robot"),
        "interbotix_xs_modules.xs_robot.arm": module(
            "interbotix_xs_modules.xs_robot.arm", **{**public(arm), "mrd": mrd, "ang": am}
        ),
        "interbotix_xs_modules.xs_robot.gripper": module(
            "interbotix_xs_modules.xs_robot.gripper", **public(gripper)
        ),
        "interbotix_xs_modules.xs_robot.core": module(
            "interbotix_xs_modules.xs_robot.core", **public(core)
        ),
        "interbotix_xs_modules.xs_robot.mr_descriptions": module(
            "interbotix_xs_modules.xs_robot.mr_descriptions", **public(mrd)
        ),
        "interbotix_common_modules": module("interbotix_common_modules"),
        "interbotix_common_modules.angle_manipulation": am,
        "interbotix_common_modules.angle_manipulation.angle_manipulation": am,
        "interbotix_common_modules.common_robot": module("interbotix_common_modules.common_robot"),
        "interbotix_common_modules.common_robot.robot": module(
            "interbotix_common_modules.common_robot.robot", **public(common_robot)
        ),
        "interbotix_common_modules.common_robot.exceptions": module(
            "interbotix_common_modules.common_robot.exceptions",
            InterbotixException=ros.InterbotixException,
        ),
    }


def _message_modules() -> dict[str, types.ModuleType]:
    """The message, service and transform packages a script imports (``ros_standins``)."""
    from rx150_env.interbotix import angle_manipulation

    module = ros.module
    tf_funcs = {
        "euler_matrix": angle_manipulation.euler_matrix,
        "euler_from_matrix": angle_manipulation.euler_from_matrix,
        "quaternion_from_euler": angle_manipulation.quaternion_from_euler,
    }
    msgs = {
        "JointGroupCommand": ros.JointGroupCommand,
        "JointSingleCommand": ros.JointSingleCommand,
        "JointTrajectoryCommand": ros.JointTrajectoryCommand,
        "ArmJoy": types.SimpleNamespace,
    }
    srvs = {
        n: _ServiceStub(n)
        for n in ("OperatingModes", "MotorGains", "RegisterValues", "RobotInfo", "TorqueEnable",
                  "Reboot")
    }  # fmt: skip
    return {
        "interbotix_xs_msgs": module("interbotix_xs_msgs"),
        "interbotix_xs_msgs.msg": module("interbotix_xs_msgs.msg", **msgs),
        "interbotix_xs_msgs.srv": module("interbotix_xs_msgs.srv", **srvs),
        "sensor_msgs": module("sensor_msgs"),
        "sensor_msgs.msg": module("sensor_msgs.msg", JointState=ros.JointState),
        "trajectory_msgs": module("trajectory_msgs"),
        "trajectory_msgs.msg": module(
            "trajectory_msgs.msg",
            JointTrajectory=ros.JointTrajectory,
            JointTrajectoryPoint=ros.JointTrajectoryPoint,
        ),
        "geometry_msgs": module("geometry_msgs"),
        "geometry_msgs.msg": module(
            "geometry_msgs.msg",
            Quaternion=ros.Quaternion,
            QuaternionStamped=ros.QuaternionStamped,
            Point=ros.Point,
            Pose=ros.Pose,
        ),
        "builtin_interfaces": module("builtin_interfaces"),
        "builtin_interfaces.msg": module("builtin_interfaces.msg", Duration=ros.Duration),
        "std_msgs": module("std_msgs"),
        "std_msgs.msg": module("std_msgs.msg", Header=ros.Header),
        "tf": module("tf"),
        "tf.transformations": module("tf.transformations", **tf_funcs),
        "tf_transformations": module("tf_transformations", **tf_funcs),
    }


def shim_modules() -> dict[str, types.ModuleType]:
    """Every module the runner installs, by import name: the Interbotix packages, the
    messages, ``rospy`` (``rospy_standin``) and ``rclpy`` (``rclpy_standin``), fresh for
    each run."""
    mods = {**_interbotix_modules(), **_message_modules(), "rospy": rospy_standin.module()}
    mods.update(rclpy_standin.modules())
    # Parents expose their children as attributes (``import a.b`` then ``a.b.c``).
    for name, mod in mods.items():
        parent, _, child = name.rpartition(".")
        if parent in mods and not hasattr(mods[parent], child):
            setattr(mods[parent], child, mod)
    mods["interbotix_xs_modules.xs_robot"].arm = mods["interbotix_xs_modules.xs_robot.arm"]
    return mods


def real_installs() -> list[str]:
    """The ROS / Interbotix packages importable without the shims (found, not imported)."""
    found = []
    for name in REAL_PACKAGES:
        if name in sys.modules:
            found.append(name)
            continue
        try:
            if importlib.util.find_spec(name) is not None:
                found.append(name)
        except (ImportError, ValueError):
            continue
    return found


@contextlib.contextmanager
def _installed(mods: dict[str, types.ModuleType]) -> Iterator[None]:
    saved = {name: sys.modules.get(name) for name in mods}
    sys.modules.update(mods)
    try:
        yield
    finally:
        for name, old in saved.items():
            if old is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = old


@contextlib.contextmanager
def _script_context(script: Path, argv: list[str]) -> Iterator[None]:
    old_argv, old_path = sys.argv[:], sys.path[:]
    sys.argv = [str(script), *argv]
    sys.path.insert(0, str(script.parent))
    try:
        yield
    finally:
        sys.argv[:] = old_argv
        sys.path[:] = old_path


class _VideoRecorder:
    """Frames of the first arm at ``fps`` simulated frames per second (offscreen), each handed
    to the encoder as it is rendered (``rx150_env.sim.video.VideoWriter``): nothing piles up."""

    def __init__(
        self, session: SimSession, path: Path, fps: int = 15, size: tuple[int, int] = (480, 360)
    ) -> None:
        from rx150_env.sim.video import VideoWriter

        self.session, self.fps, self.size = session, fps, size
        self.writer = VideoWriter(path, fps)
        self._renderer: Any = None
        session.clock.add_timer(1.0 / fps, self.capture)

    def capture(self) -> None:
        if not self.session.drivers or self.writer is None:
            return
        import mujoco

        drv = next(iter(self.session.drivers.values()))
        if self._renderer is None:
            self._renderer = mujoco.Renderer(drv.model, self.size[1], self.size[0])
        with drv.lock:
            self._renderer.update_scene(drv.data, camera="front")
            frame = self._renderer.render()
        self.writer.append(frame)

    def close(self) -> Path | None:
        """Finish the file (None: no frame was rendered)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        writer, self.writer = self.writer, None
        return writer.close() if writer is not None else None


#: Wall-clock seconds a script gets, once simulated time has stopped (``max_sim_time``) or
#: its threads stopped advancing it, to end by itself before the runner ends it.
STOP_GRACE_S = 2.0
#: The file name of ``run_script(video=True)``'s video inside ``log_dir``.
VIDEO_NAME = "video"


def _hard_exit(code: int) -> None:  # pragma: no cover - ends the process
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


def _script_threads(before: set[threading.Thread]) -> list[threading.Thread]:
    """Non-daemon threads started since ``before`` that still run (they would block exit)."""
    return [
        t for t in threading.enumerate()
        if t not in before and t.is_alive() and not t.daemon and t is not threading.current_thread()
    ]  # fmt: skip


def _join_threads(threads: list[threading.Thread], clock: SimClock) -> list[threading.Thread]:
    """Wait for ``threads`` while they advance simulated time; stop the clock once they stall
    for ``STOP_GRACE_S`` of wall time (or it stopped), then give them ``STOP_GRACE_S`` more.
    Returns those still running."""
    last, stalled = clock.now(), time.monotonic()
    while threads and not clock.stopped:
        threads[0].join(0.05)
        threads = [t for t in threads if t.is_alive()]
        if clock.now() != last:
            last, stalled = clock.now(), time.monotonic()
        elif time.monotonic() - stalled > STOP_GRACE_S:
            clock.stop("the script's main part ended and its threads stopped advancing time")
    deadline = time.monotonic() + STOP_GRACE_S
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    return [t for t in threads if t.is_alive()]


def run_script(
    script: str | Path,
    argv: list[str] | None = None,
    *,
    options: SimOptions | None = None,
    log_dir: str | Path | None = None,
    video: str | Path | bool | None = None,
    force_sim: bool = False,
    summary: bool = True,
    place: tuple[float, float] | None = None,
    hard_exit: bool = False,
    strict: bool = False,
) -> RunResult:
    """Run ``script`` (unchanged) against a fresh simulation session.

    Once simulated time reaches ``max_sim_time`` it stops for good: ``rospy.is_shutdown()``
    is True, ``rclpy.ok()`` False, every sleep (the API's blocking moves included) raises
    ``SimTimeLimit`` without advancing, so the logs never pass the limit whatever the script
    catches. A script that still runs ``STOP_GRACE_S`` wall seconds later (it catches
    everything in a ``while True``), or threads it started that outlive it, are ended with
    the process when ``hard_exit`` (``rx150 run-script``): the logs and the summary are
    written first. Without ``hard_exit`` lingering threads are only reported
    (``RunResult.lingering``).

    Args:
        script: Path of the Python script.
        argv: The script's own arguments (``sys.argv[1:]`` inside it), passed untouched.
        options: ``SimOptions`` (real time, ``as_model``, IK, start-up quirks, max sim time).
        log_dir: Write ``calls.jsonl`` and the joint log here.
        video: Write an mp4 (GIF without ffmpeg) of the run: a file path, or True for
            ``video.mp4`` inside ``log_dir``. Frames are streamed to the encoder.
        force_sim: Run even where a real ROS / Interbotix install is importable.
        summary: Print the table of calls (and where the scene's objects ended) to stderr.
        place: Where the script puts the object (x, y) (m): the report says how far from it
            the object ended and whether it counts as placed (``object_report``).
        hard_exit: End the process (``os._exit``, after writing the logs) when the script
            will not stop (see above). For command-line use.
        strict: Exit ``checks.EXIT_CHECKS`` when the script exited 0 but the arm touched the
            floor or the desk, or a joint did not reach a goal (``checks.session_checks``:
            reported in the summary and ``checks.json`` either way).

    Returns:
        ``RunResult``: the script's exit status (0, its ``sys.exit`` code, 1 for an uncaught
        exception, ``EXIT_SIM_TIME`` when it reached ``max_sim_time``, 2 when it could not
        start, 128 + n for signal n, ``EXIT_SERVO_FAULT``, ``EXIT_PORT_LOST`` or
        ``EXIT_REFUSED`` for a driver's fault).

    Raises:
        ConfigError: the script does not exist, ``log_dir`` is a file, or ``video`` cannot be
            written (all checked before the script runs).
    """
    path, place, video_path = _check_run(script, options, log_dir, video, place)
    found = real_installs()
    if found and not force_sim:
        print(
            f"rx150 run-script: a real ROS / Interbotix install is importable ({', '.join(found)});"
            " the simulator will not shadow it. Run the script with your real stack, or pass "
            "--force-sim to run it against the simulator anyway.",
            file=sys.stderr,
        )
        return RunResult(2, SimSession(options))
    run = _Run(
        open_session(options),
        path,
        log_dir=None if log_dir is None else Path(log_dir),
        video_path=video_path,
        video_into_log=video is True,
        place=place,
        summary=summary,
        strict=strict,
        hard_exit=hard_exit,
    )
    return run.execute(list(argv or []))


def _check_run(
    script: str | Path,
    options: SimOptions | None,
    log_dir: str | Path | None,
    video: str | Path | bool | None,
    place: tuple[float, float] | None,
) -> tuple[Path, tuple[float, float] | None, Path | None]:
    """``run_script``'s inputs, checked before the script runs: the script's path, the
    place and where the video streams (None: no video)."""
    from rx150_env.sim.video import check_video_path

    path = Path(script)
    if place is not None:
        place = check_place(place)
        scene = (options or SimOptions()).scene
        if scene != TABLE_SCENE:
            raise ConfigError(
                f"place needs scene {TABLE_SCENE!r} (the only scene with an object); got "
                f"scene {scene!r}"
            )
    if not path.is_file():
        raise ConfigError(f"script {str(path)!r} does not exist")
    if log_dir is not None:  # a file, or a folder of other files, is refused before the run
        check_replaceable(
            log_dir, LOG_OWNER, flag="log_dir", overwrite=True, recognise=is_run_script_log
        )
    if video is True:
        if log_dir is None:
            raise ConfigError("video=True writes video.mp4 into log_dir: give log_dir")
        # Streamed beside the log folder, moved into it with the logs.
        video_path = Path(log_dir).parent / f".{Path(log_dir).name}-{os.getpid()}-{VIDEO_NAME}"
    elif video:
        video_path = Path(video)
    else:
        video_path = None
    if video_path is not None:
        check_video_path(video_path, "video")
    return path, place, video_path


class _Run:
    """One run of a script in ``session`` (``run_script``'s body): the script in the main
    thread, a watchdog beside it, and ``finish``, which writes the logs, the video and the
    summary once, from whichever thread ends the run."""

    def __init__(
        self,
        session: SimSession,
        path: Path,
        *,
        log_dir: Path | None,
        video_path: Path | None,
        video_into_log: bool,
        place: tuple[float, float] | None,
        summary: bool,
        strict: bool,
        hard_exit: bool,
    ) -> None:
        self.session, self.path, self.log_dir = session, path, log_dir
        self.video_into_log, self.place = video_into_log, place
        self.summary, self.strict, self.hard_exit = summary, strict, hard_exit
        self.recorder = _VideoRecorder(session, video_path) if video_path is not None else None
        self.finished: list[RunResult] = []
        self.finish_lock = threading.Lock()
        self.stop = _Stop()
        self.t_start = time.monotonic()
        self.done = threading.Event()
        self.main = threading.current_thread() is threading.main_thread()

    def finish(self, code: int, lingering: list[str]) -> RunResult:
        """Write the logs, the video and the summary once (main thread or watchdog)."""
        session, stop = self.session, self.stop
        with self.finish_lock:
            if self.finished:
                return self.finished[0]
            if session.clock.limit_reached and code != EXIT_SIM_TIME and stop.cause is None:
                _say(f"rx150 run-script: stopped: {session.clock.stop_reason}")
                code = EXIT_SIM_TIME  # the script caught it
            if stop.code is not None:  # stopped from outside the script: that path's status
                code = stop.code
            check_warnings, checks = session_checks(session.drivers)
            if self.strict and check_warnings and code == 0:
                code = EXIT_CHECKS
            end = _end_record(code, stop, session)
            objects = object_report(session, self.place)
            written = self.recorder.close() if self.recorder is not None else None
            if self.log_dir is not None:
                written = self._write_log_folder(end, objects, checks, written)
            if written is not None:
                _say(f"rx150 run-script: video {written}")
            if self.summary:
                self._say_summary(code, objects, check_warnings)
            if end["ended_by"] != "end of script" or end["arms"]:
                arms = "; ".join(f"[{k}] {v}" for k, v in end["arms"].items())
                why = f": {end['message']}" if end["message"] else ""
                _say(f"rx150 run-script: ended by {end['ended_by']} (exit status {code}){why}"
                     + (f"; the arm: {arms}" if arms else ""))  # fmt: skip
            self.finished.append(RunResult(code, session, self.log_dir, objects, lingering))
            return self.finished[0]

    def _write_log_folder(
        self, end: dict[str, Any], objects: Any, checks: Any, written: Path | None
    ) -> Path | None:
        """The log folder, staged beside ``log_dir`` and renamed into place; returns where
        the video is now (moved into the folder with ``video=True``)."""
        out = self.log_dir
        assert out is not None
        with staged_folder(
            out, LOG_OWNER, flag="log_dir", overwrite=True, recognise=is_run_script_log
        ) as tmp:
            _write_logs(self.session, tmp, self.path)
            write_json(tmp / END_FILE, end, indent=1, sort_keys=True)
            if objects:
                write_json(tmp / "objects.json", objects, indent=1, sort_keys=True)
            write_json(tmp / "checks.json", checks, indent=1)
            if self.video_into_log and written is not None:
                written = Path(shutil.move(written, tmp / f"{VIDEO_NAME}{written.suffix}"))
                written = out / written.name
        return written

    def _say_summary(self, code: int, objects: Any, check_warnings: list[str]) -> None:
        """The table of calls, the warnings, where the objects ended and where the logs are."""
        session = self.session
        _say(session.calls.summary())
        for line in session.summary_warnings() + check_warnings:
            _say(f"rx150 run-script: warning: {line}")
        if self.strict and code == EXIT_CHECKS:
            _say(f"rx150 run-script: --strict: exit {EXIT_CHECKS} (the warnings above)")
        _print_objects(objects)
        if self.log_dir is not None:
            _say(f"rx150 run-script: logs in {self.log_dir}")

    def wake(self) -> None:
        """Raise ``RunStopped`` in the script's thread, even inside a sleep."""
        if self.main and not self.done.is_set():  # never once the handler may be gone
            with contextlib.suppress(Exception):
                signal.pthread_kill(threading.main_thread().ident, WAKE_SIGNAL)

    def on_fault(self, exc: BaseException) -> None:
        """A driver's fault, from the clock's thread: the script's thread says it
        (``RunStopped``); ``end.json`` keeps it."""
        code = fault_exit_code(exc)
        met = [t for d in self.session.drivers.values() if (t := getattr(d, "fault_time", None))]
        t = min(met) if met else self.session.clock.now()  # when it was met, not reported
        if self.stop.set(_fault_cause(code), code, f"{type(exc).__name__}: {exc}", t, exc):
            self.wake()

    def watchdog(self) -> None:
        """Every 50 ms of wall time: the real-time limit, halting the arms once the clock
        stopped, and (``hard_exit``) ending a script that will not stop."""
        clock = self.session.clock
        halted = False
        while not self.done.wait(0.05):
            if (
                clock.realtime
                and not clock.stopped
                and time.monotonic() - self.t_start >= clock.max_sim_time
            ):
                msg = (
                    f"wall-clock time reached max_sim_time = {clock.max_sim_time:g} s (real "
                    "time: --realtime, --hardware; raise it with --max-sim-time)"
                )
                clock.limit_reached = True
                clock.stop(msg)
                if self.stop.set("time limit", EXIT_SIM_TIME, msg, clock.now()):
                    self.wake()
            if clock.stopped and not halted:
                halted = True
                _halt_arms(self.session)  # the arm stops where it is, whatever the script does
            since = clock.stopped_at
            if self.hard_exit and since is not None and time.monotonic() - since > STOP_GRACE_S:
                self._end_stuck_script()

    def _end_stuck_script(self) -> None:
        """End the process (``hard_exit``): the logs and the summary written first."""
        _say(
            f"rx150 run-script: the script is still running {STOP_GRACE_S:g} s after "
            "simulated time stopped (it catches the stop): it is ended here, its logs kept"
        )
        session = self.session
        # The call log ends here: a script looping on failing calls would grow it while it is
        # written.
        session.calls.records = _SealedRecords(session.calls.records)
        with contextlib.suppress(Exception):
            session.close()  # the end-of-run policy before the process ends
        result = self.finish(1, [])
        _hard_exit(result.exit_code)

    def execute(self, argv: list[str]) -> RunResult:
        """Run the script to its end (or its stop) and finish: the result."""
        session, stop = self.session, self.stop
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("[%(levelname)s] %(message)s"))
        _log.addHandler(handler)
        old_level = _log.level
        _log.setLevel(logging.INFO)
        session.clock.on_error = self.on_fault
        dog = threading.Thread(target=self.watchdog, name="rx150-run-script-watchdog", daemon=True)
        dog.start()
        old_signals = _install_signals(stop, session) if self.main else {}
        before = set(threading.enumerate())
        code = 0
        lingering: list[str] = []
        try:
            with _installed(shim_modules()), _script_context(self.path, argv):
                with session.clock.patch_time():
                    code = _run_main(self.path, stop, session.clock)
                    run_shutdown_hooks(session)  # as at process exit
                    threads = _script_threads(before)
                    if threads:  # still under the simulated clock while they finish
                        lingering = [t.name for t in _join_threads(threads, session.clock)]
        except RunStopped as exc:  # a signal or fault after the script's main part
            code = exc.exit_code
        finally:
            _defer_signals(old_signals, stop, session)
            self.done.set()
            dog.join(timeout=1.0)  # no wake signal after this
            if stop.cause is not None or session.clock.stopped:
                _halt_arms(session)
            # The result keeps the session; later code in this process starts from a fresh one.
            if current_session() is session:
                close_session()
            session.close()
            _log.removeHandler(handler)
            _log.setLevel(old_level)
            if not self.finished and self.recorder is not None and sys.exc_info()[0] is not None:
                self.recorder.close()
        return self._end(code, lingering, old_signals)

    def _end(self, code: int, lingering: list[str], old_signals: Any) -> RunResult:
        try:
            if lingering:
                _say(
                    f"rx150 run-script: thread(s) the script started are still running after "
                    f"its main part ended ({', '.join(lingering)}); "
                    + (
                        "the process ends here, its logs kept"
                        if self.hard_exit
                        else "they are left running"
                    )
                )
            result = self.finish(code, lingering)
        finally:
            _restore_signals(old_signals)
        if lingering and self.hard_exit:
            _hard_exit(result.exit_code)
        return result


def _end_record(code: int, stop: _Stop, session: SimSession) -> dict[str, Any]:
    """``end.json``: how the run ended and what each arm's end-of-run policy did."""
    arms = {}
    for name, drv in session.drivers.items():
        report = getattr(drv, "end_report", None)
        if report:
            arms[name] = report
    fault = stop.fault
    record: dict[str, Any] = {
        "exit_code": code,
        "ended_by": _ended_by(code, stop, session.clock),
        "message": stop.message or (session.clock.stop_reason or ""),
        "time": stop.time,
        "arms": arms,
    }
    if isinstance(fault, ServoError):
        record["fault"] = {"servo_id": fault.servo_id, "joint": fault.joint, "kind": fault.kind,
                           "bits": fault.bits, "names": list(fault.names)}  # fmt: skip
    return record


def _run_main(path: Path, stop: _Stop | None = None, clock: SimClock | None = None) -> int:
    """Run the script as ``__main__``; its exit status (exceptions printed, as Python does;
    a servo fault as its one line, recorded in ``stop``)."""
    try:
        runpy.run_path(str(path), run_name="__main__")
    except RunStopped as exc:
        _say(f"rx150 run-script: stopped: {exc}")
        return exc.exit_code
    except ServoError as exc:  # a fault met by the script's own call
        code = fault_exit_code(exc)
        _say(f"rx150 run-script: stopped by a fault: {exc}")
        if stop is not None:
            t = clock.now() if clock is not None else None
            stop.set(_fault_cause(code), code, str(exc), t, exc)
        return code
    except SystemExit as exc:
        if not isinstance(exc.code, (int, type(None))):
            print(exc.code, file=sys.stderr)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except SimTimeLimit as exc:
        print(f"rx150 run-script: stopped: {exc}", file=sys.stderr)
        return EXIT_SIM_TIME
    except KeyboardInterrupt:
        return 130
    except ModuleNotFoundError as exc:
        traceback.print_exc()
        if exc.name and exc.name.split(".")[0] in _ROS_FAMILY:
            print(
                f"rx150 run-script: {exc.name!r} is not simulated (the simulated "
                "modules are listed in docs/interbotix.md)",
                file=sys.stderr,
            )
        return 1
    except RX150Error as exc:  # a goal or option refused by the mirror: where, and why
        _say(f"rx150 run-script: {_script_line(exc, path)}refused: {exc}")
        return 1
    except BaseException:
        traceback.print_exc()
        return 1
    return 0


def _script_line(exc: BaseException, path: Path) -> str:
    """``"SCRIPT:LINE: "`` of the script's last frame in ``exc``'s traceback ("" if none): a
    refusal names the script's own call, not the mirror's frames below it."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename) == path]
    return f"{path.name}:{frames[-1].lineno}: " if frames else ""


def _fault_cause(code: int) -> str:
    return {EXIT_PORT_LOST: "port lost", EXIT_REFUSED: "goal refused"}.get(code, "servo fault")


def _ended_by(code: int, stop: _Stop, clock: SimClock) -> str:
    if stop.cause is not None:
        return stop.cause
    if clock.limit_reached or code == EXIT_SIM_TIME:
        return "time limit"
    return {0: "end of script", 1: "exception"}.get(code, f"exit status {code}")


def _install_signals(stop: _Stop, session: SimSession) -> dict[int, Any]:
    """Handlers for ``END_SIGNALS`` (each not ignored) and ``WAKE_SIGNAL`` in the main
    thread; the old ones, to restore."""
    old: dict[int, Any] = {}

    def on_signal(signum: int, frame: Any) -> None:
        name = signal.Signals(signum).name
        message = f"{name} received"
        stop.set(f"signal {name}", 128 + signum, message, session.clock.now())
        session.clock.stop(message)  # the watchdog halts the arm; nothing runs on
        cls = RunInterrupted if signum == signal.SIGINT else RunStopped
        raise cls(message, 128 + signum)

    def on_wake(signum: int, frame: Any) -> None:
        if stop.cause is not None:
            raise RunStopped(stop.message, stop.code or 1)

    for sig in END_SIGNALS:
        if signal.getsignal(sig) is not signal.SIG_IGN:  # nohup's SIGHUP stays ignored
            old[sig] = signal.signal(sig, on_signal)
    old[WAKE_SIGNAL] = signal.signal(WAKE_SIGNAL, on_wake)
    return old


def _defer_signals(old: dict[int, Any], stop: _Stop, session: SimSession) -> None:
    """After the script: a signal is recorded (exit status), the arm halted, and the logs and
    the end-of-run policy still done."""

    def record(signum: int, frame: Any) -> None:
        name = signal.Signals(signum).name
        stop.set(f"signal {name}", 128 + signum, f"{name} received", session.clock.now())

    for sig in old:
        signal.signal(sig, record if sig != WAKE_SIGNAL else signal.SIG_IGN)


def _restore_signals(old: dict[int, Any]) -> None:
    for sig, handler in old.items():
        signal.signal(sig, handler)


def _halt_arms(session: SimSession) -> None:
    """Stop every arm that can be stopped where it is (the real arm's ``halt``)."""
    for drv in list(session.drivers.values()):
        halt = getattr(drv, "halt", None)
        if halt is not None:
            try:
                halt()
            except Exception as exc:  # the arm's own fault; its close still runs
                _log.warning("halting %s failed: %s", getattr(drv, "robot_name", "?"), exc)


def check_place(place: Any, name: str = "place") -> tuple[float, float]:
    """A place point (x, y) in m: two finite numbers (``name`` is the field in messages)."""
    from rx150_env.errors import check_number

    try:
        values = tuple(place)
    except TypeError:
        values = ()
    if len(values) != 2:
        raise ConfigError(f"{name} must be two numbers (x, y) in m; got {place!r}")
    return (
        float(check_number(values[0], f"{name} x", unit="m")),
        float(check_number(values[1], f"{name} y", unit="m")),
    )


#: The owner recorded in a run-script log folder's marker (``rx150_env.yaml_io.OUTPUT_MARKER``).
LOG_OWNER = "rx150 run-script"
_JOINT_LOG_FILES = {"joints.csv", "commands.csv", TIMING_FILE}
_LOG_FILES = {"calls.jsonl", "objects.json", END_FILE, "video.mp4", "video.gif",
              *_JOINT_LOG_FILES}  # fmt: skip


def is_run_script_log(folder: Path) -> bool:
    """A log folder of ``run_script`` written before output markers existed: ``calls.jsonl``
    and only the files (and per-robot sub-folders of joint logs) it writes."""
    entries = list(folder.iterdir())
    if not (folder / "calls.jsonl").is_file():
        return False
    for e in entries:
        if e.is_dir():
            if not {c.name for c in e.iterdir()} <= _JOINT_LOG_FILES:
                return False
        elif e.name not in _LOG_FILES:
            return False
    return True


def _write_logs(session: SimSession, out: Path, script: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    session.calls.write_jsonl(out / "calls.jsonl")
    many = len(session.drivers) > 1
    for name, drv in session.drivers.items():
        # Robot names are ROS names (checked when the arm starts): no "." or "..", so the
        # sub-folder stays inside ``out``.
        target = out / name.strip("/").replace("/", "_") if many else out
        try:
            log = drv.joint_log(source=f"rx150 run-script {script.name} ({name})")
        except LoadError:  # fewer than 2 samples: the script let no simulated time pass
            print(f"rx150 run-script: no joint log for {name!r}: no time passed", file=sys.stderr)
            continue
        write_csv(log, target)
        if log.commands is not None:  # each goal's profile times, for a bag of the same run
            write_timing(log.commands, target / TIMING_FILE)
    return out
