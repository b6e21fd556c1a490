"""``rx150 run-script``: an unmodified Interbotix script against the simulated arm (or, with
``--hardware PORT``, the real one)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from rx150_env.errors import ConfigError


def _run_script_options(p: argparse.ArgumentParser) -> None:
    """The options of ``run-script`` (before the script: what follows it is the script's)."""
    _simulation_options(p)
    _hardware_options(p)
    p.add_argument(
        "--place",
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="with --scene table: report how far from (X, Y) the cube ended (placed: < 2 cm)",
    )


def _simulation_options(p: argparse.ArgumentParser) -> None:
    """How the simulated run goes: model, time, IK, servos, logs, parameters, scene."""
    p.add_argument("--as-model", choices=["rx150"], help="run another model's script as rx150")
    p.add_argument("--realtime", action="store_true", help="physics at wall-clock speed")
    p.add_argument("--log", metavar="DIR", help="write calls.jsonl and the joint log here")
    p.add_argument(
        "--video",
        action="store_true",
        help="also render video.mp4 (GIF without ffmpeg) into the --log folder",
    )
    p.add_argument(
        "--max-sim-time",
        type=float,
        default=3600.0,
        metavar="S",
        help="stop the script after this much simulated time (default 3600 s); in real time "
        "(--realtime, --hardware) wall-clock seconds from the start, whatever the script does",
    )
    p.add_argument(
        "--ik",
        choices=["modern_robotics", "closed_form"],
        default="modern_robotics",
        help="the arm's IK: the real API's Newton-Raphson (default) or our closed form",
    )
    p.add_argument(
        "--no-startup-quirks",
        action="store_true",
        help="write the constructor's moving/accel time at start-up on ROS 2 too",
    )
    p.add_argument(
        "--no-speed-limit",
        action="store_true",
        help="let the simulated servos follow any profile, steps included, however fast (by "
        "default they turn no faster than their motors can)",
    )
    p.add_argument("--force-sim", action="store_true", help="run even if real ROS is importable")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 6 when the arm touched the floor or the desk or a joint missed a goal "
        "(reported in the summary and the --log folder's checks.json either way)",
    )
    p.add_argument(
        "--params", metavar="P", help="identified parameters (rx150 sysid's params.yaml)"
    )
    p.add_argument(
        "--scene",
        choices=list(_RUN_SCRIPT_SCENES),
        default="floor",
        help="floor (default) or table: the base on a desk top (z = 0) with a 3 cm cube",
    )
    p.add_argument(
        "--cube",
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="with --scene table: the cube's centre on the desk (m; default 0.25 0)",
    )


def _hardware_options(p: argparse.ArgumentParser) -> None:
    """``--hardware PORT`` and what the real bus needs with it."""
    p.add_argument(
        "--hardware",
        metavar="PORT",
        help="run on the arm on this Dynamixel port (the real RX150, or rx150 hw simulate's): "
        "wall-clock time; at the end the arm does what --on-exit says",
    )
    p.add_argument(
        "--velocity-limit",
        type=float,
        default=3.141592653589793,
        metavar="RAD_S",
        help="with --hardware: refuse goals faster than this (default pi rad/s)",
    )
    p.add_argument(
        "--baudrate",
        type=int,
        default=1_000_000,
        metavar="BPS",
        help="with --hardware: the bus speed (default 1000000, the motor config's; servos found "
        "at another rate are all moved to it)",
    )
    p.add_argument(
        "--latency-ms",
        type=float,
        default=16.0,  # rx150_env.hardware.driver.DEFAULT_LATENCY_MS: the SDK's, a U2D2's
        metavar="MS",
        help="with --hardware: the port's latency the reply timeouts allow for (default 16: a "
        "U2D2; rx150 hw simulate's chain: 250)",
    )
    p.add_argument(
        "--on-exit",
        choices=["hold", "sleep", "torque-off"],  # rx150_env.hardware.driver.EXIT_POLICIES
        help="with --hardware: what the arm does when the run ends, however it ends (script "
        "end, exception, Ctrl-C, SIGTERM, SIGHUP, time limit, fault): hold (default, as "
        "Interbotix: torque on, the servos hold), sleep (to the sleep pose, then torque off) "
        "or torque-off (the arm falls where it is)",
    )


def _option_strings(flags_only: bool = False) -> frozenset[str]:
    p = argparse.ArgumentParser(add_help=False)
    _run_script_options(p)
    return frozenset(
        s for a in p._actions for s in a.option_strings if not flags_only or a.nargs == 0
    )


def _ours_after_script(argv: list[str]) -> list[str]:
    """The run-script options (with their values) among the script's arguments."""
    out: list[str] = []
    for i, arg in enumerate(argv):
        name = arg.split("=")[0]
        if name in _OPTION_STRINGS:
            out.append(arg)
            takes = name not in _FLAG_STRINGS and "=" not in arg
            if takes and i + 1 < len(argv) and not argv[i + 1].startswith("-"):
                out.append(argv[i + 1])
    return out


#: ``run-script --scene`` names -> shipped scenes (``rx150_env.sim.model.SCENES``).
_RUN_SCRIPT_SCENES = {"floor": "scene", "table": "scene_table"}


#: Suffixes that mark a video file named where the script should be (``--video FILE``, the
#: form before ``--video`` became a flag as in ``baseline`` and ``evaluate``).
_VIDEO_SUFFIXES = (".mp4", ".gif")


def _cmd_run_script(args: argparse.Namespace) -> int:
    from pathlib import Path

    # Everything after the script is its own argv, untouched (one argparse.REMAINDER from the
    # script on, no prefix matching): "--max 10", "--log x" or "--" there are the script's.
    rest = list(args.script_args)
    if rest[:1] == ["--"]:  # "--" before the script ends run-script's options
        rest = rest[1:]
    if not rest:
        raise ConfigError("give the script to run: rx150 run-script [OPTIONS] SCRIPT [ARGS ...]")
    args.script, script_argv = rest[0], rest[1:]
    if Path(args.script).suffix.lower() in _VIDEO_SUFFIXES:
        raise ConfigError(
            f"--video is a flag (as in rx150 baseline and evaluate): it writes video.mp4 into "
            f"the --log folder; drop the file name {args.script!r} and give --log DIR"
        )
    if args.video and not args.log:
        raise ConfigError("--video writes video.mp4 into the log folder: give --log DIR too")
    ours = sorted({a.split("=")[0] for a in script_argv} & _OPTION_STRINGS)
    if ours:
        moved = " ".join(_ours_after_script(script_argv))
        print(
            f"rx150 run-script: warning: {', '.join(ours)} after the script go(es) to the "
            "script, not to run-script; run-script's own options go before the script, e.g. "
            f"rx150 run-script {moved} {args.script} ...",
            file=sys.stderr,
        )
    if args.video:
        import torch  # noqa: F401  (before any GL context: see README, "Pitfalls")
    from rx150_env.interbotix.sim.runner import check_place, run_script
    from rx150_env.interbotix.sim.session import SimOptions

    for flag in ("cube", "place"):
        if getattr(args, flag) is not None and args.scene != "table":
            raise ConfigError(
                f"--{flag} needs --scene table (the only scene with a cube); got --scene "
                f"{args.scene} (allowed: {', '.join(_RUN_SCRIPT_SCENES)})"
            )
    from rx150_env.sim.table_scene import check_cube_xy

    factory = _hardware_factory(args)
    options = SimOptions(
        driver_factory=factory,
        viewer=factory is None,
        realtime=args.realtime or factory is not None,
        scene=_RUN_SCRIPT_SCENES[args.scene],
        cube=None if args.cube is None else check_cube_xy(args.cube, "--cube"),
        as_model=args.as_model,
        ik=args.ik,
        startup_quirks=not args.no_startup_quirks,
        speed_limit=not args.no_speed_limit,
        max_sim_time=args.max_sim_time,
        params=args.params,
    )
    from rx150_env.interbotix.examples import resolve_script

    result = run_script(
        resolve_script(args.script),  # a shipped example by name where no such file is here
        script_argv,
        options=options,
        log_dir=args.log,
        video=True if args.video else None,
        force_sim=args.force_sim or factory is not None,
        place=None if args.place is None else check_place(args.place, "--place"),
        hard_exit=True,  # a script that will not stop ends with the process, logs kept
        strict=args.strict,
    )
    return result.exit_code


def _hardware_factory(args: argparse.Namespace) -> Any:
    """``--hardware PORT``'s driver factory (None: the simulator), its options checked."""
    if not args.hardware:
        if args.on_exit is not None:
            raise ConfigError("--on-exit is what the real arm does at the end: it needs --hardware")
        return None
    bad = [f for f, v in (("--video", args.video), ("--params", args.params),
                          ("--scene table", args.scene == "table")) if v]  # fmt: skip
    if bad:
        raise ConfigError(
            f"--hardware runs the real arm: {', '.join(bad)} need the simulator "
            "(allowed with --hardware: --log, --ik, --as-model, --max-sim-time, "
            "--velocity-limit, --baudrate, --latency-ms, --on-exit)"
        )
    from rx150_env.hardware.xs_driver import hardware_factory

    return hardware_factory(
        args.hardware, velocity_limit=args.velocity_limit, baudrate=args.baudrate,
        latency_ms=args.latency_ms,
        on_exit=args.on_exit or "hold",
    )  # fmt: skip


_OPTION_STRINGS = _option_strings()
_FLAG_STRINGS = _option_strings(flags_only=True)


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add this module's subcommands to ``sub`` and their handlers to ``handlers``."""
    p = sub.add_parser(
        "run-script",
        help="run an Interbotix arm Python script, unchanged, against the simulated RX150",
        allow_abbrev=False,  # "--max" is not "--max-sim-time"
    )
    _run_script_options(p)
    p.add_argument(
        "script_args",
        nargs=argparse.REMAINDER,
        metavar="SCRIPT [ARGS ...]",
        help="the script (written for the real arm's Python API; or a shipped example's name, "
        "e.g. pick_place_table), then its own arguments, passed untouched (run-script's "
        "options go before the script)",
    )
    handlers["run-script"] = _cmd_run_script
