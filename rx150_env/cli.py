"""The ``rx150`` command line: ``info``, ``baseline``, ``pose``, ``view``, ``train``, ``evaluate``.

Each subcommand imports what it needs when it runs, so ``rx150 --version`` stays instant.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import rx150_env

__all__ = ["main"]


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium
    import mujoco
    import numpy as np

    from rx150_env.kinematics import ee_position

    model = rx150_env.load_model("scene")
    print(f"rx150-env {rx150_env.__version__}  model: {rx150_env.asset_path('scene')}")
    print(
        f"  bodies {model.nbody}  joints {model.njnt}  dofs {model.nv}  actuators {model.nu}  "
        f"mass {sum(model.body_mass):.4f} kg  timestep {model.opt.timestep} s"
    )
    print(
        f"  {'joint':<13} {'type':<6} {'lower':>9} {'upper':>9}  actuator      kp     kv     force"
    )
    for j in range(model.njnt):
        jnt = model.joint(j)
        kind = mujoco.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower()
        lo, hi = model.jnt_range[j]
        act = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == j]
        if act:
            a = act[0]
            fr = model.actuator_forcerange[a]
            extra = (
                f"  {model.actuator(a).name:<13} {model.actuator_gainprm[a, 0]:<6.0f} "
                f"{-model.actuator_biasprm[a, 2]:<6.2f} +-{fr[1]:g}"
            )
        else:
            extra = "  (coupled: right = -left)"
        print(f"  {jnt.name:<13} {kind:<6} {lo:>9.4f} {hi:>9.4f}{extra}")
    print("  keyframes: " + ", ".join(model.key(k).name for k in range(model.nkey)))
    print(f"  ee_gripper at q=0 (DH): {np.round(ee_position(np.zeros(5)), 6).tolist()} m")
    print(f"  {'env id':<27} {'task':<10} {'steps':>5} {'success':>8}  entry point")
    for env_id, entry in rx150_env.ENV_SPECS.items():
        print(
            f"  {env_id:<27} {entry.task:<10} {entry.max_episode_steps:>5} "
            f"{1e3 * entry.success_threshold_m:>5.1f} mm  {entry.entry_point}"
        )
    print(
        f"versions: python {sys.version.split()[0]}, mujoco {mujoco.__version__}, "
        f"gymnasium {gymnasium.__version__}, numpy {np.__version__}"
    )
    return 0


def _progress(iterable, total: int, desc: str, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:
        return iterable
    return tqdm(iterable, total=total, desc=desc, disable=not enabled, file=sys.stderr)


def _cmd_baseline(args: argparse.Namespace) -> int:
    if args.video:
        import torch  # noqa: F401  (before any GL context: see README, "Pitfalls")
    import dataclasses

    import gymnasium as gym

    from rx150_env.evaluation import run_episode, summarize
    from rx150_env.policies import CONTROLLERS, ScriptedBaseline
    from rx150_env.report import plot_tracking, plot_trajectory_3d, write_video

    config = CONTROLLERS[args.controller]
    if args.lookahead is not None:
        try:
            config = dataclasses.replace(config, lookahead=args.lookahead)
        except ValueError as exc:
            print(f"rx150 baseline: {exc}", file=sys.stderr)
            return 2
    if args.episodes < 1:
        print("rx150 baseline: --episodes must be >= 1", file=sys.stderr)
        return 2
    try:
        env = gym.make(
            "RX150Waypoints-v0",
            mission=args.mission,
            render_mode="rgb_array" if args.video else None,
            width=640,
            height=480,
        )
    except ValueError as exc:
        print(f"rx150 baseline: {exc}", file=sys.stderr)
        return 2
    policy = ScriptedBaseline(env, config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs = []
    for i in _progress(range(args.episodes), args.episodes, "episodes", not args.json):
        render_every = 2 if (args.video and i == 0) else 0
        logs.append(run_episode(env, policy, args.seed + i, render_every, policy.reset))
    env.close()
    first = logs[0]
    label = f"{args.controller} baseline, lookahead {1e3 * config.lookahead:.0f} ms"
    plot_trajectory_3d(first, out / "trajectory_3d.png", f"{label}: mission '{first.mission.name}'")
    plot_tracking(first, out / "tracking.png", f"{label}: mission '{first.mission.name}'")
    files = ["trajectory_3d.png", "tracking.png"]
    if args.video:
        video = write_video(first.frames, out / "episode", fps=25)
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
    (out / "scores.json").write_text(json.dumps(result, indent=2))
    if args.json:
        print(json.dumps(result))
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


def _cmd_pose(args: argparse.Namespace) -> int:
    import numpy as np

    from rx150_env.kinematics import ARM_JOINT_LIMITS, ARM_JOINT_NAMES, FINGER_LIMITS, ee_position

    q = np.array(args.q, dtype=float)
    for name, value, (lo, hi) in zip(ARM_JOINT_NAMES, q, ARM_JOINT_LIMITS, strict=True):
        if not lo <= value <= hi:
            print(
                f"rx150 pose: {name} = {value} rad is outside its range [{lo:.4f}, {hi:.4f}] rad",
                file=sys.stderr,
            )
            return 2
    if not FINGER_LIMITS[0] <= args.gripper <= FINGER_LIMITS[1]:
        print(
            f"rx150 pose: gripper = {args.gripper} m is outside its range "
            f"[{FINGER_LIMITS[0]}, {FINGER_LIMITS[1]}] m",
            file=sys.stderr,
        )
        return 2
    p = ee_position(q)
    print(f"ee_gripper (DH FK): x {p[0]:.6f}  y {p[1]:.6f}  z {p[2]:.6f} m")
    if args.out:
        import mujoco

        from rx150_env.envs.rx150_env import DEFAULT_CAMERA_CONFIG

        model = rx150_env.load_model("scene")
        data = mujoco.MjData(model)
        data.qpos[:5] = q
        data.qpos[5:7] = (args.gripper, -args.gripper)
        mujoco.mj_forward(model, data)
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, cam)
        for key, value in DEFAULT_CAMERA_CONFIG.items():
            setattr(cam, key, value)
        with mujoco.Renderer(model, args.height, args.width) as renderer:
            renderer.update_scene(data, cam)
            image = renderer.render()
        from matplotlib.image import imsave  # no pyplot: no GUI backend is touched

        imsave(args.out, image)
        print(f"wrote {args.out} ({args.width}x{args.height})")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    if not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ) and sys.platform.startswith("linux"):
        print(
            "rx150 view: no display found (DISPLAY/WAYLAND_DISPLAY unset); the interactive "
            "viewer needs a screen. Use `rx150 pose --out FILE.png` for headless images.",
            file=sys.stderr,
        )
        return 1
    import mujoco
    import mujoco.viewer

    model = rx150_env.load_model("scene")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(args.keyframe).id)
    # The viewer's Control panel has one slider per actuator: the report's joint dashboard.
    mujoco.viewer.launch(model, data)
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from rx150_env.training import load_config, train

    try:
        cfg = load_config(args.config)
        for key, value in (
            ("seed", args.seed),
            ("name", args.name),
            ("total_timesteps", args.timesteps),
        ):
            if value is not None:
                cfg[key] = value
        if args.seed is not None or args.timesteps is not None or args.name is not None:
            from rx150_env.training import validate_config

            cfg = validate_config(cfg)
    except ValueError as exc:
        print(f"rx150 train: {exc}", file=sys.stderr)
        return 2
    run = train(cfg, args.out, progress_bar=not args.no_progress)
    print(f"run written to {run}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rx150_env.comparison import evaluate_run

    try:
        result = evaluate_run(
            args.run_dir,
            episodes=args.episodes,
            seed=args.seed,
            out=args.out,
            video=args.video,
            progress=not args.json,
        )
    except ValueError as exc:
        print(f"rx150 evaluate: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    return 0


def _build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable]]:
    parser = argparse.ArgumentParser(prog="rx150", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rx150-env {rx150_env.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Callable] = {}
    sub.add_parser("info", help="model summary, joint table and versions")
    handlers["info"] = _cmd_info

    p = sub.add_parser("baseline", help="run the scripted baseline and write its report")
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
    p.add_argument("--video", action="store_true", help="also render episode.mp4 (or .gif)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    handlers["baseline"] = _cmd_baseline

    p = sub.add_parser("pose", help="show the arm at joint angles: DH position, optional image")
    p.add_argument(
        "--q",
        nargs=5,
        type=float,
        required=True,
        metavar=("WAIST", "SHOULDER", "ELBOW", "WRIST_ANGLE", "WRIST_ROTATE"),
        help="joint angles (rad)",
    )
    p.add_argument("--gripper", type=float, default=0.0195, help="finger position (m)")
    p.add_argument("--out", help="write a rendered PNG here (headless)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    handlers["pose"] = _cmd_pose

    p = sub.add_parser("view", help="interactive MuJoCo viewer with actuator sliders")
    p.add_argument("--keyframe", default="home", choices=["home", "sleep", "upright"])
    handlers["view"] = _cmd_view

    p = sub.add_parser("train", help="train PPO from a YAML config")
    p.add_argument("--config", required=True, help="YAML config, e.g. configs/ppo_reach.yaml")
    p.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    p.add_argument("--seed", type=int, help="override the config's seed")
    p.add_argument("--name", help="override the config's run name")
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument("--no-progress", action="store_true")
    handlers["train"] = _cmd_train

    p = sub.add_parser("evaluate", help="compare a trained run with the scripted baseline")
    p.add_argument("run_dir", help="a run folder (model.zip, vecnormalize.pkl, config.yaml)")
    p.add_argument("--episodes", type=int, help="held-out episodes (Reach 512, Waypoints 50)")
    p.add_argument("--seed", type=int, help="first held-out seed (default 2000000)")
    p.add_argument("--out", help="output folder (default: the run folder)")
    p.add_argument("--video", action="store_true")
    p.add_argument("--json", action="store_true")
    handlers["evaluate"] = _cmd_evaluate
    return parser, handlers


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rx150`` console script."""
    parser, handlers = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    return handlers[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
