"""``rx150 baseline``: the scripted baseline (or the pick-and-place expert) and its report."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from rx150_env.cli.common import MAX_EPISODES, MAX_SEED, QUIET_HELP, progress, show_progress
from rx150_env.errors import check_number
from rx150_env.yaml_io import check_replaceable, staged_folder, to_json, write_json

#: What ``rx150 baseline`` writes (an output folder holding only these, scores.json included,
#: is an earlier baseline written before output markers existed).
_BASELINE_FILES = {"trajectory_3d.png", "tracking.png", "scores.json", "episode.mp4", "episode.gif"}
_OWNER = "rx150 baseline"


def _is_baseline_output(folder: Path) -> bool:
    names = {p.name for p in folder.iterdir()}
    return "scores.json" in names and names <= _BASELINE_FILES


def _staged(args: argparse.Namespace):
    return staged_folder(args.out, _OWNER, overwrite=args.overwrite, recognise=_is_baseline_output)


def _cmd_baseline(args: argparse.Namespace) -> int:
    if args.video:
        import torch  # noqa: F401  (before any GL context: see README, "Pitfalls")
    if args.env == "RX150PickPlace-v0":
        return _baseline_pick_place(args)
    import dataclasses

    import gymnasium as gym

    from rx150_env.policies import CONTROLLERS, ScriptedBaseline
    from rx150_env.rl.evaluation import run_episode, summarize
    from rx150_env.rl.report import plot_tracking, plot_trajectory_3d
    from rx150_env.sim.video import write_video

    config = CONTROLLERS[args.controller]
    if args.lookahead is not None:
        config = dataclasses.replace(config, lookahead=args.lookahead)
    check_number(args.episodes, "--episodes", 1, MAX_EPISODES, integer=True)
    check_number(args.seed, "--seed", 0, MAX_SEED - args.episodes + 1, integer=True)
    env = gym.make(
        "RX150Waypoints-v0",
        mission=args.mission,
        render_mode="rgb_array" if args.video else None,
        width=640,
        height=480,
    )
    policy = ScriptedBaseline(env, config)
    check_replaceable(
        args.out, _OWNER, flag="--out", overwrite=args.overwrite, recognise=_is_baseline_output
    )
    logs = []
    for i in progress(range(args.episodes), args.episodes, "episodes", show_progress(args)):
        render_every = 2 if (args.video and i == 0) else 0
        logs.append(run_episode(env, policy, args.seed + i, render_every, policy.reset))
    env.close()
    first = logs[0]
    label = f"{args.controller} baseline, lookahead {1e3 * config.lookahead:.0f} ms"
    out = Path(args.out)
    with _staged(args) as tmp:
        plot_trajectory_3d(
            first, tmp / "trajectory_3d.png", f"{label}: mission '{first.mission.name}'"
        )
        plot_tracking(first, tmp / "tracking.png", f"{label}: mission '{first.mission.name}'")
        files = ["trajectory_3d.png", "tracking.png"]
        if args.video:
            video = write_video(first.frames, tmp / "episode", fps=25)
            files.append(video.name)
        result = {
            "controller": args.controller,
            "config": dataclasses.asdict(config),
            "mission": args.mission,
            "seed": args.seed,
            "episodes": [{"seed": log.seed, **log.score.to_dict()} for log in logs],
            "mean": summarize(logs),
            "files": files + ["scores.json"],
        }
        write_json(tmp / "scores.json", result)
    if args.json:
        print(to_json(result))
        return 0
    print(f"{label}, mission {args.mission!r}, DH episode scores:")
    print(
        f"{'episode':>7} {'seed':>6} {'rms mm':>7} {'max mm':>7} {'worst wp mm':>11} "
        f"{'reached':>7} {'lag ms':>7} {'success':>7}"
    )
    for i, log in enumerate(logs):
        s = log.score
        print(
            f"{i:>7} {log.seed:>6} {1e3 * s.rms_error_m:>7.2f} {1e3 * s.max_error_m:>7.2f} "
            f"{1e3 * max(s.waypoint_errors_m):>11.2f} "
            f"{s.waypoints_reached:>3}/{s.num_waypoints:<3} "
            f"{1e3 * s.lag_s:>7.1f} {str(s.success):>7}"
        )
    m = result["mean"]
    print(
        f"{'mean':>7} {'':>6} {1e3 * m['rms_error_m']:>7.2f} {1e3 * m['max_error_m']:>7.2f} "
        f"{1e3 * m['worst_waypoint_error_m']:>11.2f} {m['waypoints_reached']:>7.2f} "
        f"{1e3 * m['lag_s']:>7.1f} {m['success_rate']:>7.0%}"
    )
    print(f"wrote {', '.join(str(out / f) for f in result['files'])}")
    return 0


def _baseline_pick_place(args: argparse.Namespace) -> int:
    """``rx150 baseline --env RX150PickPlace-v0``: the scripted expert, its plots and video."""
    import gymnasium as gym
    import numpy as np

    from rx150_env.policies import PickPlaceExpert
    from rx150_env.rl.report import plot_pick_place_3d, plot_pick_place_distance
    from rx150_env.rl.rollout import rollout
    from rx150_env.sim.video import write_video

    check_number(args.episodes, "--episodes", 1, MAX_EPISODES, integer=True)
    check_number(args.seed, "--seed", 0, MAX_SEED - args.episodes + 1, integer=True)
    env = gym.make(args.env, render_mode="rgb_array" if args.video else None, width=640, height=480)
    expert = PickPlaceExpert(env)
    check_replaceable(
        args.out, _OWNER, flag="--out", overwrite=args.overwrite, recognise=_is_baseline_output
    )
    layout = env.unwrapped.task.goal_layout
    out = Path(args.out)
    episodes, first = [], None
    for i in progress(range(args.episodes), args.episodes, "episodes", show_progress(args)):
        rows, frames, hit = [], [], None
        for step in rollout(env, expert, args.seed + i):
            rows.append(step.obs)
            if hit is None and step.index and step.info["is_success"]:
                hit = step.index * env.unwrapped.dt
            if args.video and i == 0 and step.index % 2 == 1:
                frames.append(env.render())
            info = step.info
        episodes.append(
            {
                "seed": args.seed + i,
                "success": bool(info["is_success"]),
                "final_distance_m": float(info["distance"]),
                "first_success_s": hit,
            }
        )
        if i == 0:
            first = (rows, frames)
    env.close()
    rows, frames = first
    flat = np.stack([r["observation"] for r in rows])
    cube = np.stack([r["achieved_goal"] for r in rows])
    target = rows[0]["desired_goal"]
    times = np.arange(len(rows)) * env.unwrapped.dt
    label = f"scripted expert, seed {args.seed}"
    rate = sum(e["success"] for e in episodes) / len(episodes)
    with _staged(args) as tmp:
        plot_pick_place_3d(
            flat[:, layout["ee_pos"]],
            cube,
            target,
            flat[0, layout["joint_pos"]],
            tmp / "trajectory_3d.png",
            f"{args.env}: {label}",
        )
        plot_pick_place_distance(
            times,
            np.linalg.norm(cube - target, axis=1),
            flat[:, layout["gripper_pos"]][:, 0],
            0.02,
            tmp / "tracking.png",
            f"{args.env}: {label}",
        )
        files = ["trajectory_3d.png", "tracking.png"]
        if args.video:
            files.append(write_video(frames, tmp / "episode", fps=25).name)
        result = {
            "env": args.env,
            "policy": "PickPlaceExpert",
            "seed": args.seed,
            "episodes": episodes,
            "success_rate": rate,
            "files": [*files, "scores.json"],
        }
        write_json(tmp / "scores.json", result)
    if args.json:
        print(to_json(result))
        return 0
    print(f"{args.env}, scripted expert: {rate:.0%} of {len(episodes)} episodes within 2 cm")
    for e in episodes:
        print(
            f"  seed {e['seed']:>6}  final {1e3 * e['final_distance_m']:6.2f} mm  "
            f"success {e['success']}"
        )
    print(f"wrote {', '.join(str(out / f) for f in result['files'])}")
    return 0


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add this module's subcommands to ``sub`` and their handlers to ``handlers``."""
    p = sub.add_parser("baseline", help="run the scripted baseline and write its report")
    p.add_argument(
        "--env",
        default="RX150Waypoints-v0",
        choices=["RX150Waypoints-v0", "RX150PickPlace-v0"],
        help="RX150Waypoints-v0 (default; the options below) or RX150PickPlace-v0 (the "
        "scripted expert: --episodes, --seed, --out, --video, --json)",
    )
    p.add_argument("--mission", default="seed", help="seed | random | FILE.yaml (default seed)")
    p.add_argument("--episodes", type=int, default=1, help="number of episodes (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument(
        "--controller",
        default="compensated",
        choices=["report", "naive", "compensated", "inverse-dynamics"],
        help="report = naive behind the report's 0.3 s command filter; naive = no lookahead "
        "or feed-forward; default compensated",
    )
    p.add_argument("--lookahead", type=float, help="override the controller's lookahead (s)")
    p.add_argument("--out", default="runs/baseline", help="output folder (default runs/baseline)")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the folder's earlier baseline output (never a folder baseline did not write)",
    )
    p.add_argument(
        "--video", action="store_true", help="also render episode.mp4 (or .gif) into --out"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    handlers["baseline"] = _cmd_baseline
