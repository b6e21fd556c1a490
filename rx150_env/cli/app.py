"""The ``rx150`` command line: one subcommand per task (``rx150 --help`` lists them).

``info``, ``baseline``, ``pose``, ``view``, ``train``, ``evaluate``, ``convert``, ``collect``;
for joint logs ``score``, ``replay``, ``sysid`` and ``excite``; for Interbotix scripts
``run-script``.

Each subcommand imports what it needs when it runs, so ``rx150 --version`` stays instant.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, NoReturn

import rx150_env
from rx150_env.errors import ConfigError, RX150Error, check_number

__all__ = ["main"]

#: Largest --episodes; seeds must fit numpy's 32-bit seed range.
MAX_EPISODES = 100_000
MAX_SEED = 2**32 - 1
TRUST_PICKLE_HELP = (
    "load a legacy vecnormalize.pkl: a pickle can run arbitrary code when loaded, so only "
    "for runs you made yourself (or convert them once with rx150 convert)"
)


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium
    import mujoco
    import numpy as np

    from rx150_env.arm.kinematics import ee_position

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


def _progress(iterable: Iterable[Any], total: int, desc: str, enabled: bool) -> Iterable[Any]:
    try:
        from tqdm import tqdm
    except ImportError:
        return iterable
    return tqdm(iterable, total=total, desc=desc, disable=not enabled, file=sys.stderr)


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
    out = _out_folder(args.out)
    env = gym.make(
        "RX150Waypoints-v0",
        mission=args.mission,
        render_mode="rgb_array" if args.video else None,
        width=640,
        height=480,
    )
    policy = ScriptedBaseline(env, config)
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


def _baseline_pick_place(args: argparse.Namespace) -> int:
    """``rx150 baseline --env RX150PickPlace-v0``: the scripted expert, its plots and video."""
    import gymnasium as gym
    import numpy as np

    from rx150_env.policies import PickPlaceExpert
    from rx150_env.rl.report import plot_pick_place_3d, plot_pick_place_distance
    from rx150_env.sim.video import write_video

    check_number(args.episodes, "--episodes", 1, MAX_EPISODES, integer=True)
    check_number(args.seed, "--seed", 0, MAX_SEED - args.episodes + 1, integer=True)
    env = gym.make(args.env, render_mode="rgb_array" if args.video else None, width=640, height=480)
    expert = PickPlaceExpert(env)
    layout = env.unwrapped.task.goal_layout
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    episodes, first = [], None
    for i in _progress(range(args.episodes), args.episodes, "episodes", not args.json):
        obs, _ = env.reset(seed=args.seed + i)
        expert.reset()
        rows, frames, done, hit = [obs], [], False, None
        while not done:
            action, _ = expert.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            rows.append(obs)
            if hit is None and info["is_success"]:
                hit = (len(rows) - 1) * env.unwrapped.dt
            if args.video and i == 0 and len(rows) % 2 == 0:
                frames.append(env.render())
            done = terminated or truncated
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
    plot_pick_place_3d(
        flat[:, layout["ee_pos"]],
        cube,
        target,
        flat[0, layout["joint_pos"]],
        out / "trajectory_3d.png",
        f"{args.env}: {label}",
    )
    plot_pick_place_distance(
        times,
        np.linalg.norm(cube - target, axis=1),
        flat[:, layout["gripper_pos"]][:, 0],
        0.02,
        out / "tracking.png",
        f"{args.env}: {label}",
    )
    files = ["trajectory_3d.png", "tracking.png"]
    if args.video:
        files.append(write_video(frames, out / "episode", fps=25).name)
    rate = sum(e["success"] for e in episodes) / len(episodes)
    result = {
        "env": args.env,
        "policy": "PickPlaceExpert",
        "seed": args.seed,
        "episodes": episodes,
        "success_rate": rate,
        "files": [*files, "scores.json"],
    }
    (out / "scores.json").write_text(json.dumps(result, indent=2))
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{args.env}, scripted expert: {rate:.0%} of {len(episodes)} episodes within 2 cm")
    for e in episodes:
        print(
            f"  seed {e['seed']:>6}  final {1e3 * e['final_distance_m']:6.2f} mm  "
            f"success {e['success']}"
        )
    print(f"wrote {', '.join(str(out / f) for f in result['files'])}")
    return 0


def _scripted_policy(env_id: str) -> Callable:
    """The scripted policy of a registered id, as ``env -> policy``."""
    from rx150_env import policies
    from rx150_env.registration import env_entry

    entry = env_entry(env_id)
    if entry.baseline_id != env_id:
        raise ConfigError(
            f"--policy scripted: {env_id} has no scripted policy of its own (its baseline runs "
            f"on {entry.baseline_id})"
        )
    return {
        "pick_place": policies.PickPlaceExpert,
        "reach": policies.ReachBaseline,
        "waypoints": policies.compensated_baseline,
    }[entry.task]


def _cmd_collect(args: argparse.Namespace) -> int:
    import time

    from rx150_env.rl.datasets import collect_dataset, load_collected

    check_number(args.episodes, "--episodes", 1, MAX_EPISODES, integer=True)
    check_number(args.seed, "--seed", 0, MAX_SEED - args.episodes + 1, integer=True)
    if args.policy == "scripted":
        make_policy, name = _scripted_policy(args.env), "scripted"
    else:
        from rx150_env.rl.evaluation import NormalizedPolicy
        from rx150_env.rl.training import load_run

        model, venv, cfg = load_run(args.policy, trust_pickle=args.trust_pickle)
        if cfg["env_id"] != args.env:
            raise ConfigError(
                f"--policy {args.policy} was trained on {cfg['env_id']}, not --env {args.env}"
            )
        norm = venv if hasattr(venv, "normalize_obs") else None
        make_policy, name = (lambda env: NormalizedPolicy(model, norm)), "trained"
    start = time.perf_counter()
    try:
        path = collect_dataset(
            args.env,
            make_policy,
            args.episodes,
            args.out,
            name=name,
            seed=args.seed,
            images=args.images,
            overwrite=args.overwrite,
        )
    except ConfigError as exc:  # name the command-line option, not the keyword
        raise ConfigError(str(exc).replace("pass overwrite=True", "pass --overwrite")) from exc
    wall = time.perf_counter() - start
    dataset = load_collected(path)
    metas = list(dataset.storage.get_episode_metadata(range(dataset.total_episodes)))
    summary = {
        "dataset_id": f"{path.parent.name}/{path.name}",
        "path": str(path),
        "episodes": int(dataset.total_episodes),
        "steps": int(dataset.total_steps),
        "success_rate": sum(bool(m["success"]) for m in metas) / len(metas),
        "wall_s": round(wall, 2),
        "load_with": f"MINARI_DATASETS_PATH={path.parent.parent} "
        f"minari.load_dataset('{path.parent.name}/{path.name}')",
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print("\n".join(f"{k}: {v}" for k, v in summary.items()))
    return 0


def _cmd_pose(args: argparse.Namespace) -> int:
    import numpy as np

    from rx150_env.arm.kinematics import (
        ARM_JOINT_LIMITS,
        ARM_JOINT_NAMES,
        FINGER_LIMITS,
        ee_position,
    )

    q = np.array(args.q, dtype=float)
    for name, value, (lo, hi) in zip(ARM_JOINT_NAMES, q, ARM_JOINT_LIMITS, strict=True):
        if not lo <= value <= hi:
            raise ConfigError(f"{name} = {value} rad is outside its range [{lo:.4f}, {hi:.4f}] rad")
    if not FINGER_LIMITS[0] <= args.gripper <= FINGER_LIMITS[1]:
        raise ConfigError(
            f"gripper = {args.gripper} m is outside its range "
            f"[{FINGER_LIMITS[0]}, {FINGER_LIMITS[1]}] m"
        )
    if args.out:
        model = rx150_env.load_model("scene")
        # The offscreen buffer of the model bounds the image (MuJoCo fails beyond it).
        check_number(args.width, "--width", 1, model.vis.global_.offwidth, integer=True)
        check_number(args.height, "--height", 1, model.vis.global_.offheight, integer=True)
        _out_file(args.out)
    p = ee_position(q)
    print(f"ee_gripper (DH FK): x {p[0]:.6f}  y {p[1]:.6f}  z {p[2]:.6f} m")
    if args.out:
        import mujoco

        from rx150_env.envs.env import DEFAULT_CAMERA_CONFIG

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
        raise RX150Error(
            "no display found (DISPLAY/WAYLAND_DISPLAY unset); the interactive viewer needs a "
            "screen. Use `rx150 pose --out FILE.png` for headless images."
        )
    import mujoco
    import mujoco.viewer

    model = rx150_env.load_model("scene")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(args.keyframe).id)
    # The viewer's Control panel has one slider per actuator: the report's joint dashboard.
    mujoco.viewer.launch(model, data)
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from rx150_env.rl import training

    if (args.config is None) == (args.resume is None):
        raise ConfigError("give exactly one of --config FILE (a new run) and --resume RUN_DIR")
    if args.resume is not None:
        given = [f for f in ("seed", "name", "timesteps") if getattr(args, f) is not None]
        if given or args.overwrite:
            flags = ", ".join(f"--{f}" for f in given + (["overwrite"] if args.overwrite else []))
            raise ConfigError(f"--resume continues the run with its own config; drop {flags}")
        run = training.resume(
            args.resume, progress_bar=not args.no_progress, trust_pickle=args.trust_pickle
        )
    else:
        if args.trust_pickle:
            raise ConfigError("--trust-pickle only applies to --resume of a legacy run")
        cfg = training.load_config(args.config)
        for key, value in (
            ("seed", args.seed),
            ("name", args.name),
            ("total_timesteps", args.timesteps),
        ):
            if value is not None:
                cfg[key] = value
        cfg = training.validate_config(cfg)
        run = training.train(
            cfg, args.out, progress_bar=not args.no_progress, overwrite=args.overwrite
        )
    print(f"run written to {run}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rx150_env.rl.comparison import evaluate_run

    result = evaluate_run(
        args.run_dir,
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        video=args.video,
        progress=not args.json,
        overwrite=args.overwrite,
        trust_pickle=args.trust_pickle,
    )
    if args.json:
        print(json.dumps(result))
    return 0


def _cmd_convert(args: argparse.Namespace) -> int:
    from rx150_env.rl.runs import convert_legacy_run

    written = convert_legacy_run(args.run_dir, trust_pickle=args.trust_pickle)
    print(f"converted {args.run_dir}: wrote {', '.join(str(p) for p in written)}")
    return 0


def _out_folder(path: str) -> Path:
    """An output folder: created if missing; an existing file is refused."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {path!r} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _out_file(path: str) -> Path:
    """An output file: its folder must exist, and it must not be a folder itself."""
    out = Path(path)
    if out.is_dir():
        raise ConfigError(f"--out {path!r} is a folder, not a file name")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {path!r}: the folder {str(out.parent)!r} does not exist")
    return out


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, ``rx150 <command>: message``, exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _read_logs(args: argparse.Namespace, paths: Sequence[str]) -> list:
    from rx150_env.logs import read_log

    return [
        read_log(
            p,
            args.robot_name,
            moving_time=args.moving_time,
            accel_time=args.accel_time,
            stamps=args.stamps,
        )
        for p in paths
    ]


def _cmd_score(args: argparse.Namespace) -> int:
    import numpy as np

    from rx150_env.arm.kinematics import RX150_DH, SEED_DH
    from rx150_env.missions.mission import load_mission
    from rx150_env.missions.scoring import score_episode
    from rx150_env.rl.evaluation import EpisodeLog

    check_number(args.start, "--start", 0.0, unit="s")
    (log,) = _read_logs(args, [args.log])
    mission = load_mission(args.mission)
    log = log.shifted(float(log.time[0]) + args.start)
    keep = log.time >= 0.0
    times, joints = log.time[keep], np.asarray(log.q)[keep]
    score = score_episode(
        times=times,
        joints=joints,
        mission=mission,
        tolerance_m=args.tolerance,
        table=SEED_DH if args.table == "seed" else RX150_DH,
    )
    result = {"log": str(args.log), "mission": args.mission, **score.to_dict()}
    if args.out:
        from rx150_env.rl.report import plot_tracking, plot_trajectory_3d

        out = _out_folder(args.out)
        episode = EpisodeLog(seed=0, times=times, joints=joints, mission=mission, score=score)
        title = f"{Path(args.log).name}: mission '{mission.name}'"
        plot_trajectory_3d(episode, out / "trajectory_3d.png", title)
        plot_tracking(episode, out / "tracking.png", title)
        (out / "score.json").write_text(json.dumps(result, indent=2))
        result["files"] = [
            str(out / f) for f in ("trajectory_3d.png", "tracking.png", "score.json")
        ]
    if args.json:
        print(json.dumps(result))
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
    )
    result = {**res.to_dict(), "params": args.params}
    if args.out:
        out = _out_folder(args.out)
        res.plot(out / "replay.png")
        (out / "replay.json").write_text(json.dumps(result, indent=2))
        result["files"] = [str(out / "replay.png"), str(out / "replay.json")]
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"replay of {args.log} ({res.time[-1]:.1f} s) with {args.params or 'the shipped model'}:")
    print(f"  {'joint':<13} {'rms deg':>8} {'max deg':>8}")
    for name, r, m in zip(result["joints"], result["rms_deg"], result["max_deg"], strict=True):
        print(f"  {name:<13} {r:>8.3f} {m:>8.3f}")
    print(f"  end effector rms {res.ee_rms_mm:.2f} mm, lag {1e3 * result['lag_s']:.1f} ms")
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
    from rx150_env.twin.sysid import identify, plot_report

    for flag, path in (("--out", args.out), ("--report", args.report)):
        if path and Path(path).is_dir():  # refused before the fit, not after it
            raise ConfigError(f"{flag} {path!r} is a folder, not a file name")
    logs = _read_logs(args, args.logs)
    holdout = _read_logs(args, [args.holdout])[0] if args.holdout else None
    initial = load_params(args.initial).params if args.initial else None
    result = identify(
        logs,
        holdout=holdout,
        initial=initial,
        fit=args.fit,
        moving_time=_or_default(args.moving_time, "moving"),
        accel_time=_or_default(args.accel_time, "accel"),
        max_iter=args.max_iter,
        nthread=args.threads,
        verbose=args.verbose,
    )
    summary = result.to_dict()
    summary["logs"] = list(args.logs)
    summary["holdout"] = args.holdout
    out = save_params(
        args.out,
        result.params,
        bounds=result.bounds,
        fit={k: v for k, v in summary.items() if k != "parameters"}
        | {"fitted": list(result.fitted)},
    )
    report = Path(args.report) if args.report else out.with_suffix(".png")
    plot_report(result, report)
    summary["files"] = [str(out), str(report)]
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{'parameter':<26} {'initial':>10} {'identified':>10}   bounds")
    for name, p in summary["parameters"].items():
        mark = "" if p["fitted"] else "  (held)"
        print(
            f"{name:<26} {p['initial']:>10.5g} {p['value']:>10.5g}   "
            f"[{p['low']:.4g}, {p['high']:.4g}]{mark}"
        )
    for group, e in result.errors.items():
        print(
            f"{group} RMS (deg), shipped model -> identified: "
            + ", ".join(f"{b:.3f} -> {a:.3f}" for b, a in zip(e["before"], e["after"], strict=True))
        )
    print(f"{result.iterations} iterations, {result.wall_s:.1f} s; wrote {out}, {report}")
    return 0


def _cmd_excite(args: argparse.Namespace) -> int:
    from rx150_env.twin.excite import ExcitationConfig, write_script

    if Path(args.out).is_dir():
        raise ConfigError(f"--out {args.out!r} is a folder, not a file name")
    config = ExcitationConfig(
        duration=args.duration,
        seed=args.seed,
        moving_time=args.moving_time,
        accel_time=args.accel_time,
        period=args.period,
    )
    path = write_script(args.out, config, robot_model=args.robot_model)
    print(
        f"wrote {path}: run it on the arm while recording /{args.robot_model}/joint_states and "
        f"/{args.robot_model}/commands/*, then\n  rx150 sysid BAG --moving-time "
        f"{config.moving_time} --accel-time {config.accel_time} --out params.yaml"
    )
    return 0


def _log_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-name", default="rx150", help="bag topic namespace (default rx150)")
    p.add_argument(
        "--moving-time",
        type=float,
        default=float("nan"),
        help="profile moving time (s) of goals the log does not time (bags; default 2.0)",
    )
    p.add_argument(
        "--accel-time",
        type=float,
        default=float("nan"),
        help="profile acceleration time (s) of goals the log does not time (default 0.3)",
    )
    p.add_argument(
        "--stamps", default="bag", choices=["bag", "header"], help="bag time stamps to use"
    )


def _add_log_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    p = sub.add_parser("score", help="DH episode score of a joint log against a mission")
    p.add_argument("log", help="bag, joints.csv or log folder")
    p.add_argument("--mission", default="seed", help="seed | FILE.yaml (default seed)")
    p.add_argument("--start", type=float, default=0.0, help="mission start, s after the log's")
    p.add_argument("--tolerance", type=float, default=0.005, help="waypoint tolerance (m)")
    p.add_argument("--table", default="rx150", choices=["rx150", "seed"], help="DH table")
    p.add_argument("--out", help="write trajectory_3d.png, tracking.png, score.json here")
    p.add_argument("--json", action="store_true")
    _log_options(p)
    handlers["score"] = _cmd_score

    p = sub.add_parser("replay", help="replay a log's commands in the simulator and compare")
    p.add_argument("log", help="bag, joints.csv or log folder")
    p.add_argument("--params", help="params.yaml from rx150 sysid (default: shipped model)")
    p.add_argument("--out", help="write replay.png and replay.json here")
    p.add_argument(
        "--setpoint",
        default="equilibrium",
        choices=["equilibrium", "logged"],
        help="servo setpoints start holding the logged pose against gravity (a real arm at "
        "rest; default) or at the logged pose (a simulation reset to a keyframe)",
    )
    p.add_argument("--json", action="store_true")
    _log_options(p)
    handlers["replay"] = _cmd_replay

    p = sub.add_parser("sysid", help="identify servo/joint parameters from logs")
    p.add_argument("logs", nargs="+", help="fit logs (bags, CSV logs)")
    p.add_argument("--holdout", help="a log kept out of the fit, to report the error on")
    p.add_argument("--out", required=True, help="params.yaml to write")
    p.add_argument("--report", help="PNG report (default: next to --out)")
    p.add_argument("--initial", help="params.yaml to start from (default: shipped model)")
    p.add_argument(
        "--fit",
        nargs="+",
        default=["kp", "kv", "damping", "frictionloss", "armature", "delay"],
        choices=["kp", "kv", "damping", "frictionloss", "armature", "delay"],
        help="parameter groups to fit (default all)",
    )
    p.add_argument("--max-iter", type=int, default=30)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--verbose", action="store_true", help="optimiser progress on stderr")
    p.add_argument("--json", action="store_true")
    _log_options(p)
    handlers["sysid"] = _cmd_sysid

    p = sub.add_parser("excite", help="write an excitation script for the real arm")
    p.add_argument("--out", required=True, help="script to write (e.g. excite.py)")
    p.add_argument("--duration", type=float, default=60.0, help="excitation length (s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--moving-time", type=float, default=0.6)
    p.add_argument("--accel-time", type=float, default=0.2)
    p.add_argument("--period", type=float, default=0.75, help="time between goals (s)")
    p.add_argument("--robot-model", default="rx150")
    handlers["excite"] = _cmd_excite


def _run_script_options(p: argparse.ArgumentParser) -> None:
    """The options of ``run-script`` (accepted before the script or among its arguments)."""
    p.add_argument("--as-model", choices=["rx150"], help="run another model's script as rx150")
    p.add_argument("--realtime", action="store_true", help="physics at wall-clock speed")
    p.add_argument("--log", metavar="DIR", help="write calls.jsonl and the joint log here")
    p.add_argument("--video", metavar="FILE", help="render an mp4 (GIF without ffmpeg)")
    p.add_argument(
        "--max-sim-time",
        type=float,
        default=3600.0,
        metavar="S",
        help="stop the script after this much simulated time (default 3600 s)",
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
    p.add_argument("--force-sim", action="store_true", help="run even if real ROS is importable")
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
    p.add_argument(
        "--place",
        nargs=2,
        type=float,
        metavar=("X", "Y"),
        help="with --scene table: report how far from (X, Y) the cube ended (placed: < 2 cm)",
    )


#: ``run-script --scene`` names -> shipped scenes (``rx150_env.sim.model.SCENES``).
_RUN_SCRIPT_SCENES = {"floor": "scene", "table": "scene_table"}


def _cmd_run_script(args: argparse.Namespace) -> int:
    # Our options may also follow the script among its arguments; after "--" all are the
    # script's own.
    rest, tail = list(args.script_args), []
    if "--" in rest:
        i = rest.index("--")
        rest, tail = rest[:i], rest[i + 1 :]
    extra = argparse.ArgumentParser(add_help=False)
    _run_script_options(extra)
    defaults = vars(extra.parse_args([]))
    ours, script_argv = extra.parse_known_args(rest)
    for key, value in vars(ours).items():
        if value != defaults[key]:
            setattr(args, key, value)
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

    options = SimOptions(
        realtime=args.realtime,
        scene=_RUN_SCRIPT_SCENES[args.scene],
        cube=None if args.cube is None else check_cube_xy(args.cube, "--cube"),
        as_model=args.as_model,
        ik=args.ik,
        startup_quirks=not args.no_startup_quirks,
        max_sim_time=args.max_sim_time,
        params=args.params,
    )
    result = run_script(
        args.script,
        script_argv + tail,
        options=options,
        log_dir=args.log,
        video=args.video,
        force_sim=args.force_sim,
        place=None if args.place is None else check_place(args.place, "--place"),
    )
    return result.exit_code


def _build_parser() -> tuple[argparse.ArgumentParser, dict[str, Callable]]:
    parser = _Parser(prog="rx150", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rx150-env {rx150_env.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Callable] = {}
    sub.add_parser("info", help="model summary, joint table and versions")
    handlers["info"] = _cmd_info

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

    p = sub.add_parser("train", help="train PPO from a YAML config, or resume a run")
    p.add_argument("--config", help="YAML config, e.g. configs/ppo_reach.yaml")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run")
    p.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    p.add_argument("--seed", type=int, help="override the config's seed")
    p.add_argument("--name", help="override the config's run name")
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument("--overwrite", action="store_true", help="replace an existing run folder")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument("--no-progress", action="store_true")
    handlers["train"] = _cmd_train

    p = sub.add_parser("evaluate", help="compare a trained run with the scripted baseline")
    p.add_argument("run_dir", help="a run folder (model.zip, vecnormalize.npz, config.yaml)")
    p.add_argument("--episodes", type=int, help="held-out episodes (Reach 512, Waypoints 50)")
    p.add_argument("--seed", type=int, help="first held-out seed (default 2000000)")
    p.add_argument(
        "--out", help="output folder (default runs/evaluate/<run name>; never the run folder)"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an evaluate.json written with other settings",
    )
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument("--video", action="store_true")
    p.add_argument("--json", action="store_true")
    handlers["evaluate"] = _cmd_evaluate

    p = sub.add_parser("convert", help="rewrite a run saved with pickles in the safe format")
    p.add_argument("run_dir", help="a run folder with a legacy vecnormalize.pkl")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    handlers["convert"] = _cmd_convert
    _add_log_parsers(sub, handlers)
    p = sub.add_parser(
        "run-script",
        help="run an Interbotix arm Python script, unchanged, against the simulated RX150",
    )
    _run_script_options(p)
    p.add_argument("script", help="the script (written for the real arm's Python API)")
    p.add_argument("script_args", nargs=argparse.REMAINDER, help="the script's own arguments")
    handlers["run-script"] = _cmd_run_script

    p = sub.add_parser("collect", help="record a policy's episodes as a Minari dataset")
    p.add_argument("--env", required=True, help="a registered id, e.g. RX150PickPlace-v0")
    p.add_argument("--policy", default="scripted", help="scripted (default) or a run folder")
    p.add_argument("--episodes", type=int, default=100, help="number of episodes (default 100)")
    p.add_argument("--out", default="datasets", help="Minari datasets root (default datasets/)")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--images", action="store_true", help="also store 96x96 camera frames")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    handlers["collect"] = _cmd_collect
    return parser, handlers


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rx150`` console script.

    Every error a user can cause ends as one line, ``rx150 <command>: message``, and exit code
    2; Ctrl-C as one line and 130 (training saves its latest state first).
    """
    parser, handlers = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    prog = f"rx150 {args.command}"
    try:
        return handlers[args.command](args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except RX150Error as exc:
        from rx150_env.rl.training import TrainingInterrupted

        print(f"{prog}: {_one_line(exc)}", file=sys.stderr)
        return 130 if isinstance(exc, TrainingInterrupted) else 2
    except MemoryError:
        print(f"{prog}: out of memory (an input larger than the limits allow?)", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"{prog}: {_one_line(exc)}", file=sys.stderr)
        return 2


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
