"""``rx150 train``, ``sweep``, ``evaluate``, ``convert``, ``collect``, ``convert-dataset``,
``teleop`` and ``compare-demos``: runs, sweeps, evaluations, datasets (Minari, or LeRobot in
``.venv-lerobot``) and a person's demonstrations."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rx150_env.cli.common import (
    MAX_EPISODES,
    MAX_SEED,
    QUIET_HELP,
    TRUST_PICKLE_HELP,
    progress,
    show_progress,
)
from rx150_env.errors import ConfigError, LoadError, check_number
from rx150_env.yaml_io import parse_yaml, to_json


def _cmd_train(args: argparse.Namespace) -> int:
    from rx150_env.rl import training

    if (args.config is None) == (args.resume is None):
        raise ConfigError("give exactly one of --config FILE (a new run) and --resume RUN_DIR")
    if args.resume is not None:
        given = [
            f for f in ("seed", "name", "timesteps", "init_from") if getattr(args, f) is not None
        ]
        if given or args.overwrite:
            flags = ", ".join(
                "--" + f.replace("_", "-")
                for f in given + (["overwrite"] if args.overwrite else [])
            )
            raise ConfigError(f"--resume continues the run with its own config; drop {flags}")
        run = training.train(
            resume=args.resume,
            progress_bar=not args.no_progress,
            trust_pickle=args.trust_pickle,
        )
    else:
        if args.trust_pickle:
            raise ConfigError("--trust-pickle only applies to --resume of a legacy run")
        cfg = training.load_training_config(args.config)  # PPO, TQC + HER or residual PPO
        for key, value in (
            ("seed", args.seed),
            ("name", args.name),
            ("total_timesteps", args.timesteps),
        ):
            if value is not None:
                cfg[key] = value
        run = training.train(
            cfg,
            args.out,
            progress_bar=not args.no_progress,
            overwrite=args.overwrite,
            init_from=args.init_from,
        )
    print(f"run written to {run}")
    print(_train_result(run))
    return 0


def _train_result(run: Any) -> str:
    """One line of what the run came to: its last evaluation, or why it had none."""
    import json

    from rx150_env.rl.offpolicy_training import PROGRESS_FILE
    from rx150_env.rl.runs import EVAL_FILE
    from rx150_env.rl.training import read_run_config

    if not (run / EVAL_FILE).is_file() and (run / PROGRESS_FILE).is_file():  # TQC + HER
        summary = json.loads((run / PROGRESS_FILE).read_text())
        if "best" in summary:  # a residual PPO (rl.residual)
            return (
                f"best validation success {100 * summary['best']['success_rate']:.1f} % in "
                f"{summary['wall_s']:.1f} s (residual.npz; rx150 evaluate {run})"
            )
        return (
            f"best held-out success {100 * summary['best_success_rate']:.1f} % in "
            f"{summary['wall_s']:.1f} s (policy.npz; rx150 evaluate {run})"
        )
    summary = json.loads((run / EVAL_FILE).read_text())
    head = (
        f"{summary.get('total_timesteps')} steps in {summary.get('wall_time_s')} s "
        f"({summary.get('fps')} steps/s)"
    )
    curve = summary.get("curve") or {}
    if curve.get("timesteps"):
        last = curve["timesteps"][-1]
        rate = (curve.get("success_rate") or [None])[-1]
        success = "" if rate is None else f", success {100 * rate:.1f} %"
        return (
            f"{head}; last evaluation at {last} steps: mean reward "
            f"{curve['mean_reward'][-1]:.3g}{success} (held-out: rx150 evaluate {run})"
        )
    freq = read_run_config(run)[0]["eval"]["freq"]
    return (
        f"{head}; no evaluation ran (eval.freq {freq} steps is more than the run's steps, so "
        f"best/ holds no model): rx150 evaluate {run} gives the figures"
    )


#: ``--env-kwargs`` values are YAML scalars (numbers, true/false, null, strings).
_SCALARS = (bool, int, float, str, type(None))


def parse_env_kwargs(items: list[str] | None) -> dict[str, Any]:
    """``KEY=VALUE`` strings -> keywords, each value parsed safely as a YAML scalar.

    Raises:
        ConfigError: no ``=``, a key that is not a Python identifier, a repeated key, or a
            value that is not a scalar (lists and mappings belong in a config file).
    """
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key.isidentifier():
            raise ConfigError(f"--env-kwargs takes KEY=VALUE with KEY a keyword name; got {item!r}")
        if key in out:
            raise ConfigError(f"--env-kwargs gives {key!r} twice")
        try:
            value = parse_yaml(text, f"--env-kwargs {key}")
        except LoadError as exc:
            raise ConfigError(str(exc)) from None
        if not isinstance(value, _SCALARS):
            raise ConfigError(
                f"--env-kwargs {key}: the value must be a number, true/false, null or a "
                f"string; got {type(value).__name__} {value!r}"
            )
        out[key] = value
    return out


def _cmd_sweep(args: argparse.Namespace) -> int:
    from rx150_env.rl import sweep, training

    grid: dict[str, list] = {}
    for item in args.set or []:
        key, values = sweep.parse_set(item)
        if key in grid:
            raise ConfigError(f"--set {key} given twice")
        grid[key] = values
    if args.timesteps is not None:
        check_number(args.timesteps, "--timesteps", 1, 1e10, integer=True)
    cfg = training.load_config(args.config)
    if args.timesteps is not None:
        cfg["total_timesteps"] = args.timesteps
    table = sweep.run_sweep(
        cfg,
        grid,
        sweep.parse_seeds(args.seeds),
        args.out,
        episodes=args.episodes,
        address=args.address,
        max_concurrent=args.max_concurrent,
        num_cpus=args.num_cpus,
        resume=args.resume,
        overwrite=args.overwrite,
    )
    if args.json:
        print(to_json(table))
    else:
        print(sweep.table_markdown(table), end="")
        print(f"sweep written to {args.out} (table.md, table.json)")
    if table["failed"]:
        import sys

        print(
            f"rx150 sweep: {len(table['failed'])} of {len(table['trials'])} trial(s) failed: "
            f"{', '.join(table['failed'])} (why: the note column of {args.out}/table.md)",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from rx150_env.rl.comparison import evaluate_run

    env_kwargs = parse_env_kwargs(args.env_kwargs)  # before any model is loaded
    result = evaluate_run(
        args.run_dir,
        env_kwargs=env_kwargs or None,
        nominal=args.nominal,
        episodes=args.episodes,
        seed=args.seed,
        out=args.out,
        video=args.video,
        progress=not args.json,
        progress_bar=show_progress(args),
        overwrite=args.overwrite,
        trust_pickle=args.trust_pickle,
    )
    if args.view:
        _view_evaluation(args, env_kwargs, result)
    if args.json:
        print(to_json(result))
    return 0


def _view_evaluation(args: argparse.Namespace, env_kwargs: dict, result: dict) -> None:
    """``rx150 evaluate --view``: the run's first held-out episode as a page in the output."""
    from rx150_env.cli.viewer import write_page
    from rx150_env.rl.comparison import default_out
    from rx150_env.viewer import ViewPage
    from rx150_env.viewer.sources import open_recording

    rec = open_recording(
        args.run_dir,
        seed=int(result["first_seed"]),
        trust_pickle=args.trust_pickle,
        env_kwargs=env_kwargs or None,
        nominal=args.nominal,
    )
    out = Path(args.out) if args.out else default_out(args.run_dir)
    path = write_page(ViewPage(rec), out / "view.html", not args.json, announce=not args.json)
    result.setdefault("files", []).append(str(path))


def _cmd_convert(args: argparse.Namespace) -> int:
    from rx150_env.rl.runs import convert_legacy_run

    written = convert_legacy_run(args.run_dir, trust_pickle=args.trust_pickle)
    print(f"converted {args.run_dir}: wrote {', '.join(str(p) for p in written)}")
    return 0


def _cameras(args: argparse.Namespace) -> tuple[str, ...]:
    """``--cameras a,b`` (or every scene camera with ``--images``) for a LeRobot dataset."""
    if args.cameras:
        return tuple(c.strip() for c in args.cameras.split(",") if c.strip())
    return ("all",) if args.images else ()


def _print_lerobot(path: object, wall: float, as_json: bool) -> None:
    from rx150_env.demos.lerobot_dataset import load_lerobot, read_rx150_meta

    dataset = load_lerobot(path)
    episodes = read_rx150_meta(path)["episodes"]
    summary = {
        "repo_id": dataset.repo_id,
        "path": str(path),
        "episodes": int(dataset.num_episodes),
        "frames": int(dataset.num_frames),
        "fps": int(dataset.fps),
        "cameras": list(dataset.meta.video_keys),
        "success_rate": sum(bool(e["success"]) for e in episodes) / len(episodes),
        "wall_s": round(wall, 2),
        "load_with": f"LeRobotDataset('{dataset.repo_id}', root='{path}')",
    }
    if as_json:
        print(to_json(summary))
    else:
        print("\n".join(f"{k}: {v}" for k, v in summary.items()))


def _cmd_collect(args: argparse.Namespace) -> int:
    import time

    from rx150_env.demos.minari_datasets import collect_dataset, dataset_policy, load_collected

    check_number(args.episodes, "--episodes", 1, MAX_EPISODES, integer=True)
    check_number(args.seed, "--seed", 0, MAX_SEED - args.episodes + 1, integer=True)
    if args.format == "minari" and (args.cameras or args.image_size is not None):
        raise ConfigError("--cameras and --image-size apply to --format lerobot only")
    if args.format == "lerobot":
        from rx150_env.demos.lerobot_dataset import require_lerobot

        require_lerobot("--format lerobot")  # before the policy is loaded: say where it is
    if args.policy.startswith("lerobot:"):
        from rx150_env.demos.lerobot_policy import collect_policy

        make_policy, name, env_kwargs = collect_policy(args.env, args.policy)
    else:
        make_policy, name, env_kwargs = dataset_policy(
            args.env, args.policy, trust_pickle=args.trust_pickle
        )
    start = time.perf_counter()
    if args.format == "lerobot":
        from rx150_env.demos.lerobot_dataset import collect_lerobot

        try:
            path = collect_lerobot(
                args.env,
                make_policy,
                args.episodes,
                args.out or "datasets/lerobot",
                name=name,
                seed=args.seed,
                cameras=_cameras(args),
                image_size=96 if args.image_size is None else args.image_size,
                env_kwargs=env_kwargs,
                overwrite=args.overwrite,
                env_state=args.env_state,
            )
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("pass overwrite=True", "pass --overwrite")) from exc
        _print_lerobot(path, time.perf_counter() - start, args.json)
        return 0
    if args.env_state != "pose":
        raise ConfigError("--env-state applies to --format lerobot only")
    args.out = args.out or "datasets"
    try:
        path = collect_dataset(
            args.env,
            make_policy,
            args.episodes,
            args.out,
            name=name,
            seed=args.seed,
            images=args.images,
            env_kwargs=env_kwargs,
            overwrite=args.overwrite,
            progress=lambda items: progress(items, args.episodes, "episodes", show_progress(args)),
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
        print(to_json(summary))
    else:
        print("\n".join(f"{k}: {v}" for k, v in summary.items()))
    return 0


def _cmd_convert_dataset(args: argparse.Namespace) -> int:
    import time

    from rx150_env.demos.lerobot_dataset import convert_minari, require_lerobot

    require_lerobot("convert-dataset")
    start = time.perf_counter()
    try:
        path = convert_minari(
            args.minari_dir,
            args.out,
            name=args.name,
            cameras=tuple(c.strip() for c in (args.cameras or "").split(",") if c.strip()),
            image_size=args.image_size,
            overwrite=args.overwrite,
        )
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("pass overwrite=True", "pass --overwrite")) from exc
    _print_lerobot(path, time.perf_counter() - start, args.json)
    return 0


def _cmd_compare_demos(args: argparse.Namespace) -> int:
    from rx150_env.demos.comparison import compare_demos
    from rx150_env.demos.lerobot_dataset import require_lerobot

    require_lerobot("compare-demos")
    result = compare_demos(args.datasets, out=args.out)
    if args.json:
        print(
            to_json(
                {
                    **result,
                    "table": [
                        {k: v for k, v in t.items() if k != "per_episode"} for t in result["table"]
                    ],
                }
            )
        )
        return 0
    cols = (
        "success_rate",
        "median_time_to_place_s",
        "mean_path_length_m",
        "mean_jerk_rms",
        "min_ee_height_m",
    )
    print(f"{len(result['seeds'])} common seeds")
    print(" | ".join(("dataset", *cols)))
    for t in result["table"]:
        cells = ["-" if t[c] is None else f"{t[c]:.4g}" for c in cols]
        print(" | ".join((t["dataset"], *cells)))
    if args.out:
        print(f"written: {args.out}/compare_demos.json, {args.out}/compare_demos.png")
    return 0


def _cmd_teleop(args: argparse.Namespace) -> int:
    from rx150_env.demos.lerobot_dataset import require_lerobot
    from rx150_env.demos.teleop import GamepadKeys, TerminalKeys, read_key_script, record_teleop

    require_lerobot("teleop")
    if args.keys and args.gamepad:
        raise ConfigError("--keys and --gamepad are two key sources: pass one")
    if args.keys:
        keys = read_key_script(args.keys)
    elif args.gamepad:
        keys = GamepadKeys.connect()
        print(
            "gamepad: left stick x/y, right stick z, LeRobot's gripper buttons close/open, "
            "success saves, failure / rerecord discards"
        )
    else:
        keys = TerminalKeys()
    if not args.keys and not args.gamepad:
        print(
            "keys: w/s x, a/d y, r/f z, q/e yaw, c/o close/open, Enter save, Backspace discard, "
            "Esc stop"
        )
    try:
        result = record_teleop(
            args.env,
            keys,
            args.out,
            seed=args.seed,
            episodes=args.episodes,
            seconds=args.seconds,
            realtime=not args.keys,  # a person at the keyboard or the gamepad
            cameras=_cameras(args),
            overwrite=args.overwrite,
        )
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("pass overwrite=True", "pass --overwrite")) from exc
    finally:
        if hasattr(keys, "close"):
            keys.close()
    summary = {
        "path": None if result.path is None else str(result.path),
        "saved": result.saved,
        "discarded": result.discarded,
        "success": result.success,
    }
    if args.json:
        print(to_json(summary))
    else:
        print("\n".join(f"{k}: {v}" for k, v in summary.items()))
    return 0


def add_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """Add this module's subcommands to ``sub`` and their handlers to ``handlers``: ``train``
    and ``sweep`` here, then evaluation, datasets and demonstrations in their own functions."""
    p = sub.add_parser("train", help="train PPO (or TQC + HER) from a YAML config, or resume a run")
    p.add_argument(
        "--config",
        help="YAML config, e.g. configs/ppo_reach.yaml (algorithm: tqc, as in "
        "configs/tqc_her_pickplace.yaml: TQC + HER)",
    )
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run")
    p.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    p.add_argument("--seed", type=int, help="override the config's seed")
    p.add_argument("--name", help="override the config's run name")
    p.add_argument("--timesteps", type=int, help="override total_timesteps")
    p.add_argument("--overwrite", action="store_true", help="replace an existing run folder")
    p.add_argument(
        "--init-from",
        metavar="RUN_DIR",
        help="start from this run's weights and statistics (fine-tuning) instead of scratch",
    )
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    handlers["train"] = _cmd_train

    p = sub.add_parser(
        "sweep",
        help="a grid of training runs over config fields and seeds, on Ray Tune",
        description="Each trial is a normal rx150 train run plus rx150 evaluate's held-out "
        "evaluation; trials run on a local Ray (token-authenticated) or a cluster (--address). "
        "Writes "
        "OUT/runs/<trial>/, OUT/table.md and OUT/table.json (needs the ray extra).",
    )
    p.add_argument("config", help="base YAML training config, e.g. configs/ppo_reach_batch.yaml")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=V1,V2",
        help="a config field (dotted, e.g. ppo.learning_rate) and its values; repeat for a grid",
    )
    p.add_argument("--seeds", default="0,1,2", help="training seeds per setting (default 0,1,2)")
    p.add_argument("--timesteps", type=int, help="override total_timesteps of every trial")
    p.add_argument(
        "--episodes", type=int, default=64, help="held-out episodes per trial (default 64)"
    )
    p.add_argument("--out", default="runs/sweep", help="sweep folder (default runs/sweep)")
    p.add_argument("--address", help="a running Ray cluster HOST:PORT (default: start a local Ray)")
    p.add_argument("--max-concurrent", type=int, help="most trials at once (default: CPUs)")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray (default: all)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in --out")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier sweep in --out")
    p.add_argument("--json", action="store_true", help="print table.json instead of the table")
    handlers["sweep"] = _cmd_sweep

    _add_evaluation_parsers(sub, handlers)
    _add_dataset_parsers(sub, handlers)
    _add_demo_parsers(sub, handlers)


def _add_evaluation_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """``rx150 evaluate`` and ``rx150 convert``."""
    from rx150_env.rl.pretrained import shipped_policies

    p = sub.add_parser("evaluate", help="compare a trained run with the scripted baseline")
    p.add_argument(
        "run_dir",
        help="a run folder (model.zip, vecnormalize.npz, config.yaml), or the name of a shipped "
        f"policy: {', '.join(shipped_policies())}",
    )
    p.add_argument("--episodes", type=int, help="held-out episodes (Reach 512, Waypoints 50)")
    p.add_argument(
        "--seed",
        type=int,
        help="first held-out seed (default 6000000, the test range; rx150_env.rl.seeds)",
    )
    p.add_argument(
        "--out", help="output folder (default runs/evaluate/<run name>; never the run folder)"
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an evaluate.json written with other settings",
    )
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument(
        "--nominal",
        action="store_true",
        help="drop the run's randomize and model_params: evaluate on the nominal arm",
    )
    p.add_argument(
        "--env-kwargs",
        nargs="+",
        action="extend",
        metavar="KEY=VALUE",
        help="replace env keywords of the run (values are YAML scalars), e.g. randomize=default; "
        "repeating the flag adds keywords (a keyword given twice is refused)",
    )
    p.add_argument(
        "--video", action="store_true", help="also render evaluate.mp4 (or .gif) into --out"
    )
    p.add_argument(
        "--view", action="store_true", help="also write view.html (first episode) into --out"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    handlers["evaluate"] = _cmd_evaluate

    p = sub.add_parser("convert", help="rewrite a run saved with pickles in the safe format")
    p.add_argument("run_dir", help="a run folder with a legacy vecnormalize.pkl")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    handlers["convert"] = _cmd_convert


def _add_dataset_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """The dataset subcommands: ``collect`` and ``convert-dataset``."""
    p = sub.add_parser("collect", help="record a policy's episodes as a Minari dataset")
    p.add_argument("--env", required=True, help="a registered id, e.g. RX150PickPlace-v0")
    p.add_argument(
        "--policy",
        default="scripted",
        help="scripted (default), a run folder, or lerobot:CHECKPOINT (a LeRobot policy)",
    )
    p.add_argument("--episodes", type=int, default=100, help="number of episodes (default 100)")
    p.add_argument(
        "--format",
        choices=("minari", "lerobot"),
        default="minari",
        help="minari (default) or lerobot (a LeRobotDataset; needs .venv-lerobot)",
    )
    p.add_argument(
        "--out",
        help="Minari datasets root (default datasets/) or LeRobot parent (datasets/lerobot/)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument(
        "--images",
        action="store_true",
        help="also store camera frames (minari: 96x96 render; lerobot: front and side videos)",
    )
    p.add_argument("--cameras", help="lerobot: scene cameras to record, comma-separated")
    p.add_argument("--image-size", type=int, help="lerobot: square frame size (default 96)")
    p.add_argument(
        "--env-state",
        choices=("pose", "plan"),
        default="pose",
        help="lerobot: environment_state = the cube pose and target (pose, default), or also "
        "the time and the joint-space grasp and hold goals (plan, PickPlace)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    handlers["collect"] = _cmd_collect

    p = sub.add_parser(
        "convert-dataset", help="turn a Minari dataset of rx150 collect into a LeRobot one"
    )
    p.add_argument(
        "minari_dir", help="the Minari dataset folder, e.g. datasets/rx150/pickplace-scripted-v0"
    )
    p.add_argument(
        "--out", default="datasets/lerobot", help="LeRobot parent (default datasets/lerobot/)"
    )
    p.add_argument("--name", help="repo id part (default: the Minari dataset's, e.g. scripted)")
    p.add_argument("--cameras", help="scene cameras to render by replaying each episode")
    p.add_argument("--image-size", type=int, default=96, help="square frame size (default 96)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    handlers["convert-dataset"] = _cmd_convert_dataset


def _add_demo_parsers(sub: argparse._SubParsersAction, handlers: dict[str, Callable]) -> None:
    """The demonstration subcommands: ``teleop`` and ``compare-demos``."""
    p = sub.add_parser("teleop", help="drive the arm from the keyboard, record a LeRobot dataset")
    p.add_argument("--env", default="RX150PickPlace-v0", help="a registered id")
    p.add_argument(
        "--out", default="datasets/lerobot", help="LeRobot parent (default datasets/lerobot/)"
    )
    p.add_argument("--episodes", type=int, default=10, help="stop after this many saved episodes")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument(
        "--seconds", type=float, default=60.0, help="time limit per episode (default 60)"
    )
    p.add_argument(
        "--keys", help="a key script (one line of keys per control step) instead of the keyboard"
    )
    p.add_argument(
        "--gamepad",
        action="store_true",
        help="drive from the first gamepad (LeRobot's gamepad teleoperator) instead of keys",
    )
    p.add_argument("--images", action="store_true", help="also record the front and side cameras")
    p.add_argument("--cameras", help="scene cameras to record, comma-separated")
    p.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    handlers["teleop"] = _cmd_teleop

    p = sub.add_parser(
        "compare-demos", help="a person's episodes against the expert's and a policy's"
    )
    p.add_argument("datasets", nargs="+", help="LeRobot dataset folders written by rx150")
    p.add_argument("--out", help="folder for compare_demos.json and compare_demos.png")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    handlers["compare-demos"] = _cmd_compare_demos
