"""``rx150 score``, ``replay``, ``sysid`` and ``excite``: joint logs of a real or simulated arm."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rx150_env.cli.common import QUIET_HELP, out_folder, show_progress
from rx150_env.errors import ConfigError, check_number
from rx150_env.logs.joint_log import MAX_GAP_S
from rx150_env.yaml_io import to_json, write_json

JSON_HELP = "print one JSON object instead of a table"


def _read_logs(args: argparse.Namespace, paths: Sequence[str]) -> list:
    import warnings

    from rx150_env.logs import read_log
    from rx150_env.logs.timing import ProfileWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ProfileWarning)
        logs = [
            read_log(
                p,
                args.robot_name,
                moving_time=args.moving_time,
                accel_time=args.accel_time,
                stamps=args.stamps,
                max_gap=args.max_gap,
                topic=args.topic,
                commands=args.commands,
                as_model=args.as_model,
            )
            for p in paths
        ]
    notes = [str(w.message) for w in caught if issubclass(w.category, ProfileWarning)]
    for w in caught:
        if not issubclass(w.category, ProfileWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    for note in notes[:_MAX_NOTES]:
        print(f"rx150 {args.command}: warning: {note}", file=sys.stderr)
    if len(notes) > _MAX_NOTES:
        print(
            f"rx150 {args.command}: warning: {len(notes) - _MAX_NOTES} more move(s) do not fit",
            file=sys.stderr,
        )
    return logs


_MAX_NOTES = 5


def _seconds(text: str, flag: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(
            f"{flag} must be a number of seconds, 'mission' or 'log'; got {text!r}"
        ) from None


def _cmd_score(args: argparse.Namespace) -> int:
    from rx150_env.arm.kinematics import RX150_DH, SEED_DH
    from rx150_env.missions.mission import load_mission
    from rx150_env.missions.scoring import score_episode, window_log
    from rx150_env.rl.evaluation import EpisodeLog

    # Arguments are checked before the log is read: a typo costs no parse of a large bag.
    check_number(args.start, "--start", 0.0, unit="s")
    end = args.end if args.end in ("mission", "log") else _seconds(args.end, "--end")
    mission = load_mission(args.mission)
    (log,) = _read_logs(args, [args.log])
    times, joints, hints = window_log(log.time, log.q, mission, args.start, end)
    for hint in hints:
        print(f"rx150 score: hint: {hint}", file=sys.stderr)
    score = score_episode(
        times=times,
        joints=joints,
        mission=mission,
        tolerance_m=args.tolerance,
        table=SEED_DH if args.table == "seed" else RX150_DH,
        # --end mission is the report's score (as the env's default score_window); any other
        # --end scores the whole window window_log cut (score_window="episode" in the env).
        window="mission" if end == "mission" else "episode",
    )
    result = {"log": str(args.log), "mission": args.mission, **score.to_dict()}
    if args.out:
        from rx150_env.rl.report import plot_tracking, plot_trajectory_3d

        out = out_folder(args.out)
        episode = EpisodeLog(seed=0, times=times, joints=joints, mission=mission, score=score)
        title = f"{Path(args.log).name}: mission '{mission.name}'"
        plot_trajectory_3d(episode, out / "trajectory_3d.png", title)
        plot_tracking(episode, out / "tracking.png", title)
        write_json(out / "score.json", result)
        result["files"] = [
            str(out / f) for f in ("trajectory_3d.png", "tracking.png", "score.json")
        ]
    if args.json:
        print(to_json(result))
        return 0
    print(
        f"{args.log}: mission {mission.name!r}: rms {1e3 * score.rms_error_m:.2f} mm, max "
        f"{1e3 * score.max_error_m:.2f} mm, waypoints {score.waypoints_reached}/"
        f"{score.num_waypoints} within {1e3 * score.tolerance_m:g} mm, lag "
        f"{1e3 * score.lag_s:.1f} ms"
    )
    print(
        "  per-waypoint error (mm): " + ", ".join(f"{1e3 * e:.2f}" for e in score.waypoint_errors_m)
    )
    for f in result.get("files", []):
        print(f"wrote {f}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from rx150_env.sim.params import load_params
    from rx150_env.twin.replay import replay

    (log,) = _read_logs(args, [args.log])
    params = load_params(args.params).params if args.params else None
    res = replay(
        log,
        params,
        moving_time=_or_default(args.moving_time, "moving"),
        accel_time=_or_default(args.accel_time, "accel"),
        setpoint=args.setpoint,
        speed_limit=not args.no_speed_limit,
    )
    result = {**res.to_dict(), "params": args.params}
    if args.out:
        out = out_folder(args.out)
        res.plot(out / "replay.png")
        write_json(out / "replay.json", result)
        result["files"] = [str(out / "replay.png"), str(out / "replay.json")]
    if args.view:
        from rx150_env.cli.viewer import DEFAULT_DIR, write_page
        from rx150_env.viewer import ViewPage
        from rx150_env.viewer.recording import from_replay

        out = out_folder(args.out) if args.out else out_folder(str(DEFAULT_DIR))
        name = "replay.html" if args.out else f"{Path(args.log).stem}-replay.html"
        rec = from_replay(res, log)
        page = write_page(ViewPage(rec), out / name, open_it=not args.json, announce=False)
        result.setdefault("files", []).append(str(page))
    if args.json:
        print(to_json(result))
        return 0
    print(f"replay of {args.log} ({res.time[-1]:.1f} s) with {args.params or 'the shipped model'}:")
    print(f"  {'joint':<13} {'rms deg':>8} {'max deg':>8}")
    for name, r, m in zip(result["joints"], result["rms_deg"], result["max_deg"], strict=True):
        print(f"  {name:<13} {r:>8.3f} {m:>8.3f}")
    print(f"  end effector rms {res.ee_rms_mm:.2f} mm, lag {1e3 * result['lag_s']:.1f} ms")
    if any(v is not None for v in result["effort_rms"]):
        parts = [
            f"{n} {v:.1f} {'mA' if u == 'mA' else '(load units)'}"
            for n, v, u in zip(
                result["joints"], result["effort_rms"], result["effort_units"], strict=True
            )
            if v is not None
        ]
        print(f"  effort rms (simulated - logged): {', '.join(parts)}")
    else:
        print("  effort: the log has none (no JointState.effort, no <joint>_effort columns)")
    for f in result.get("files", []):
        print(f"wrote {f}")
    return 0


def _or_default(value: float, which: str) -> float:
    import math

    from rx150_env.twin.replay import DEFAULT_ACCEL_TIME, DEFAULT_MOVING_TIME

    if not math.isnan(value):
        return value
    return DEFAULT_MOVING_TIME if which == "moving" else DEFAULT_ACCEL_TIME


def _cmd_sysid(args: argparse.Namespace) -> int:
    from rx150_env.sim.params import load_params, save_params
    from rx150_env.twin.sysid import check_outputs, identify, plot_report

    inputs = [*args.logs, *(p for p in (args.holdout, args.initial) if p)]
    # Refused before the fit, not after it.
    out, report = check_outputs(args.out, args.report, inputs, overwrite=args.overwrite)
    logs = _read_logs(args, args.logs)
    holdout = _read_logs(args, [args.holdout])[0] if args.holdout else None
    for path, log in zip([*args.logs, args.holdout], [*logs, holdout], strict=True):
        _warn_inferred_times(args, path, log, refuse=not args.fit_inferred_times)
    initial = load_params(args.initial).params if args.initial else None
    result = identify(
        logs,
        holdout=holdout,
        initial=initial,
        fit=args.fit,
        moving_time=_or_default(args.moving_time, "moving"),
        accel_time=_or_default(args.accel_time, "accel"),
        setpoint=args.setpoint,
        max_iter=args.max_iter,
        nthread=args.threads,
        verbose=args.verbose or show_progress(args),  # a line per iteration on stderr
        efforts=args.efforts,
        select=args.select,
        speed_limit=not args.no_speed_limit,
    )
    summary = result.to_dict()
    summary["logs"] = list(args.logs)
    summary["holdout"] = args.holdout
    out = save_params(
        out,
        result.params,
        bounds=result.bounds,
        fit={k: v for k, v in summary.items() if k != "parameters"}
        | {"fitted": list(result.fitted)},
    )
    plot_report(result, report)
    summary["files"] = [str(out), str(report)]
    if args.json:
        print(to_json(summary))
        return 0
    print(f"{'parameter':<26} {'initial':>10} {'identified':>10} {'1-sigma':>9}   bounds")
    for name, p in summary["parameters"].items():
        mark = "" if p["fitted"] else "  (held)"
        std = f"{p['std']:>9.3g}" if p["std"] is not None else f"{'-':>9}"
        print(
            f"{name:<26} {p['initial']:>10.5g} {p['value']:>10.5g} {std}   "
            f"[{p['low']:.4g}, {p['high']:.4g}]{mark}"
        )
    for group, e in result.errors.items():
        unit = "effort RMS (mA)" if "effort" in group else "RMS (deg)"
        print(
            f"{group.removesuffix('_effort')} {unit}, shipped model -> identified: "
            + ", ".join(f"{b:.3f} -> {a:.3f}" for b, a in zip(e["before"], e["after"], strict=True))
        )
    for why in result.not_identified.values():
        print(f"not identified: {why}")
    print(f"{result.iterations} iterations, {result.wall_s:.1f} s; wrote {out}, {report}")
    return 0


def _warn_inferred_times(
    args: argparse.Namespace, path: str | None, log: Any, refuse: bool = False
) -> None:
    """Warn where a fit log's profile times came from its motion, off the Interbotix default:
    times inferred from a moving arm absorb its own lag, and the fit then misreads it. With
    ``refuse`` (sysid without --fit-inferred-times) that is a ``ConfigError``: a fit on such
    times exits 0 with nonsense (issue 31: waist kp +170 %, friction 0, delay 0)."""
    import math

    import numpy as np

    from rx150_env.logs.bags import is_bag
    from rx150_env.logs.timing import DEFAULT_ACCEL_TIME, DEFAULT_MOVING_TIME, find_timing

    if log is None or log.commands is None or not len(log.commands):
        return
    if not (math.isnan(args.moving_time) and math.isnan(args.accel_time)):
        return  # the times were given
    if not is_bag(path) or find_timing(path) is not None:
        return  # CSV logs carry their times; a timing file gives them
    c = log.commands
    off = (c.moving_time != DEFAULT_MOVING_TIME) | (c.accel_time != DEFAULT_ACCEL_TIME)
    if not off.any():
        return
    what = (
        f"{path}: {int(off.sum())} of {len(c)} goals have profile "
        f"times inferred from the motion (median moving_time {np.median(c.moving_time[off]):.3g} "
        f"s, accel_time {np.median(c.accel_time[off]):.3g} s), not the Interbotix default: "
        "times fitted to a moving arm absorb its lag, and the fit then misreads its dynamics. "
        "Pass the script's times (--moving-time / --accel-time: an rx150 excite script's "
        "MOVING_TIME / ACCEL_TIME) or its run's timing.json"
    )
    if refuse:
        raise ConfigError(f"{what}; or fit them anyway with --fit-inferred-times")
    print(f"rx150 {args.command}: warning: {what}", file=sys.stderr)


def _cmd_excite(args: argparse.Namespace) -> int:
    from rx150_env.twin.excite import ExcitationConfig, write_script

    if Path(args.out).is_dir():
        raise ConfigError(f"--out {args.out!r} is a folder, not a file name")
    static = args.static
    config = ExcitationConfig(
        duration=args.duration,
        seed=args.seed,
        moving_time=(1.0 if static else 0.6) if args.moving_time is None else args.moving_time,
        accel_time=(0.3 if static else 0.2) if args.accel_time is None else args.accel_time,
        period=(1.0 if static else 0.75) if args.period is None else args.period,
        kind="static" if static else "dynamic",
    )
    try:
        path = write_script(
            args.out, config, robot_model=args.robot_model, robot_name=args.robot_name
        )
    except ConfigError as exc:  # name the command-line option
        raise ConfigError(str(exc).replace("robot_name", "--robot-name")) from None
    ns = (args.robot_name or args.robot_model).strip("/")
    print(
        f"wrote {path}: run it on the arm while recording /{ns}/joint_states and "
        f"/{ns}/commands/*, then\n  rx150 sysid BAG --moving-time "
        f"{config.moving_time} --accel-time {config.accel_time} --out params.yaml"
    )
    return 0


def _speed_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-speed-limit",
        action="store_true",
        help="feed profiles faster than a motor turns to the servos as they are (default: "
        "chased at the motor's no-load speed, as rx150 run-script does)",
    )


def _setpoint_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--setpoint",
        default="equilibrium",
        choices=["equilibrium", "logged"],
        help="servo setpoints start holding the logged pose against gravity (a real arm at "
        "rest; default) or at the logged pose (a simulation reset to a keyframe, as rx150 "
        "run-script starts)",
    )


def _log_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-name", default="rx150", help="bag topic namespace (default rx150)")
    p.add_argument(
        "--as-model",
        choices=["rx150"],
        help="take a log of another X-series arm (declared by a '# robot_model:' comment, or "
        "said by its joints or ranges) as an RX150's, as run-script --as-model does",
    )
    p.add_argument(
        "--moving-time",
        type=float,
        default=float("nan"),
        help="profile moving time (s) of goals the log does not time (bags; default: inferred "
        "from the motion, or a timing.json beside the log; 2.0 where neither)",
    )
    p.add_argument(
        "--accel-time",
        type=float,
        default=float("nan"),
        help="profile acceleration time (s) of goals the log does not time (default: as "
        "--moving-time; 0.3)",
    )
    p.add_argument(
        "--stamps",
        default="bag",
        choices=["bag", "header"],
        help="bag time stamps to use: receive time (default) or the joint states' header "
        "stamps (commands are mapped onto that clock)",
    )
    p.add_argument(
        "--max-gap",
        type=float,
        default=MAX_GAP_S,
        metavar="S",
        help=f"refuse a log with a gap between samples over S s (default {MAX_GAP_S:g}; "
        "'inf': any)",
    )
    p.add_argument(
        "--topic",
        help="bags: the joint-state topic (default /ROBOT_NAME/joint_states; e.g. /joint_states)",
    )
    p.add_argument(
        "--commands",
        metavar="NS",
        help="bags: the namespace of the command topics (default /ROBOT_NAME/commands)",
    )


def _add_score(sub: argparse._SubParsersAction) -> None:
    """``rx150 score``'s parser."""
    p = sub.add_parser("score", help="DH episode score of a joint log against a mission")
    p.add_argument("log", help="bag, joints.csv or log folder")
    p.add_argument("--mission", default="seed", help="seed | FILE.yaml (default seed)")
    p.add_argument("--start", type=float, default=0.0, help="mission start, s after the log's")
    p.add_argument(
        "--end",
        default="mission",
        help="score up to here: s after the log's start, 'mission' (default: --start + the "
        "mission's duration, the report's score, as the Waypoints env's default "
        "score_window='mission') or 'log' (every sample to the log's end, as "
        "score_window='episode'); the sample at the window's edges is interpolated",
    )
    p.add_argument("--tolerance", type=float, default=0.005, help="waypoint tolerance (m)")
    p.add_argument("--table", default="rx150", choices=["rx150", "seed"], help="DH table")
    p.add_argument("--out", help="write trajectory_3d.png, tracking.png, score.json here")
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    _log_options(p)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    """``rx150 replay``'s parser."""
    p = sub.add_parser("replay", help="replay a log's commands in the simulator and compare")
    p.add_argument("log", help="bag, joints.csv or log folder")
    p.add_argument("--params", help="params.yaml from rx150 sysid (default: shipped model)")
    p.add_argument("--out", help="write replay.png and replay.json here")
    p.add_argument(
        "--view",
        action="store_true",
        help="also write the log beside its twin as a browser page (--out/replay.html, "
        "default runs/view/<log>-replay.html)",
    )
    _setpoint_option(p)
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    _log_options(p)
    _speed_option(p)


def _add_sysid(sub: argparse._SubParsersAction) -> None:
    """``rx150 sysid``'s parser."""
    p = sub.add_parser("sysid", help="identify servo/joint parameters from logs")
    p.add_argument("logs", nargs="+", help="fit logs (bags, CSV logs)")
    p.add_argument("--holdout", help="a log kept out of the fit, to report the error on")
    p.add_argument("--out", required=True, help="params.yaml to write")
    p.add_argument(
        "--fit-inferred-times",
        action="store_true",
        help="fit a bag whose profile times were inferred from its motion, off the Interbotix "
        "default (refused without it: such times absorb the arm's lag; give --moving-time / "
        "--accel-time or a timing.json instead)",
    )
    p.add_argument("--report", help="PNG report (default: next to --out)")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an --out that is not a params file written by sysid (never an input)",
    )
    p.add_argument("--initial", help="params.yaml to start from (default: shipped model)")
    _setpoint_option(p)
    p.add_argument(
        "--fit",
        nargs="+",
        default=["kp", "kv", "damping", "frictionloss", "armature", "delay", "gravity", "payload"],
        choices=[
            "kp",
            "kv",
            "damping",
            "frictionloss",
            "armature",
            "delay",
            "gravity",
            "payload",
            "torque_scale",
        ],
        help="parameter groups to fit (default all but torque_scale, which trades against "
        "gravity unless a known mass is in the logs)",
    )
    p.add_argument(
        "--no-efforts",
        dest="efforts",
        action="store_false",
        help="fit the joint angles only, even where the logs have efforts",
    )
    p.add_argument(
        "--fit-all",
        dest="select",
        action="store_false",
        help="fit every --fit group even where the logs do not identify it (default: hold "
        "those at the prior and name them)",
    )
    p.add_argument(
        "--max-iter", type=int, default=30, help="most optimiser iterations (default 30)"
    )
    p.add_argument(
        "--threads", type=int, default=2, help="threads that replay the logs (default 2)"
    )
    p.add_argument(
        "--verbose",
        action="store_true",
        help="optimiser progress on stderr even when it is not a terminal",
    )
    p.add_argument("--json", action="store_true", help=JSON_HELP)
    p.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    _log_options(p)
    _speed_option(p)


def _add_excite(sub: argparse._SubParsersAction) -> None:
    """``rx150 excite``'s parser."""
    p = sub.add_parser("excite", help="write an excitation script for the real arm")
    p.add_argument("--out", required=True, help="script to write (e.g. excite.py)")
    p.add_argument("--duration", type=float, default=60.0, help="excitation length (s)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random goals (default 0)")
    p.add_argument(
        "--static",
        action="store_true",
        help="the static sweep: poses approached slowly from both directions and held, for "
        "gravity, payload and static friction from the efforts (record JointState.effort)",
    )
    p.add_argument(
        "--moving-time",
        type=float,
        default=None,
        help="profile moving time (s, default 0.6; --static 1.0)",
    )
    p.add_argument(
        "--accel-time",
        type=float,
        default=None,
        help="profile acceleration time (s, default 0.2; --static 0.3)",
    )
    p.add_argument(
        "--period",
        type=float,
        default=None,
        help="time between goals (s, default 0.75; --static 1.0)",
    )
    p.add_argument(
        "--robot-model",
        default="rx150",
        choices=["rx150"],
        help="the arm the excitation is written for (its goals are the RX150's limits)",
    )
    p.add_argument(
        "--robot-name",
        help="the arm's namespace, a ROS name such as arm_1 (default: the robot model)",
    )


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add the joint-log subcommands to ``sub`` and their handlers to ``handlers``."""
    _add_score(sub)
    handlers["score"] = _cmd_score
    _add_replay(sub)
    handlers["replay"] = _cmd_replay
    _add_sysid(sub)
    handlers["sysid"] = _cmd_sysid
    _add_excite(sub)
    handlers["excite"] = _cmd_excite
