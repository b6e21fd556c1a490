"""Benchmark: wall clock and env steps to a task's target, today's recipe against a faster one.

Prints one JSON object (and writes it with ``--out``). The two trainings (``before``: today's
config, ``after``: the faster recipe) run **side by side**, at the same time, in two processes
with one torch thread and one physics thread each (``OMP_NUM_THREADS=1``), so both see the same
machine load; the ratios (``after_over_before``) are what travels between machines.

Each leg is an ordinary ``rx150_env.rl.training.train`` run of its config, with only the
evaluation settings made the same for both (``--eval-freq``, ``--eval-episodes``; the
EvalCallback's validation seeds, ``rx150_env.rl.seeds``); ``total_timesteps`` stays the
config's (the learning-rate schedule depends on it) and a leg that has not reached its target
stops at the first evaluation past ``--max-steps``. After every evaluation
(``train(on_evaluation=...)``) the leg checks the target and stops its training when it is
reached:

* ``reach``: success rate >= ``--target`` (default 0.99) on the validation episodes;
* ``waypoints``: the mean RMS tracking error of the validation missions <= ``--target``
  (default 0.001 m), whole missions from the start pose (the config's ``eval_env_kwargs``);
* ``pickplace``: the clone's success rate >= ``--target`` (default 0.9) on the validation
  seeds, for the off-policy pipeline (``rx150_env.rl.offpolicy_training``: expert
  demonstrations, BC, DAgger rounds, then TQC), evaluated after every stage
  (``--eval-episodes`` episodes; ``--eval-freq`` and ``--max-steps`` do not apply: the
  config's ``total_timesteps`` and ``max_minutes`` bound the leg). Its env steps are the
  episodes it collected (demonstrations, DAgger episodes, TQC steps), not the evaluations'.

Wall clock is counted from the ``train()`` call (env construction, PPO set-up, the rollouts,
the gradient epochs and the evaluations) to the evaluation that reached the target; importing
torch is timed apart (``import_s``: the same import for both legs). With ``--curves`` the
success curves of both legs (against env steps and against wall clock) go into one PNG.

Run: ``python benchmarks/bench_time_to_target.py --task reach [--before CFG] [--after CFG]
[--max-steps N] [--out JSON] [--curves PNG]``.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

#: Per task: today's config, the faster recipe, the figure the target is on, its default.
TASKS: dict[str, dict[str, Any]] = {
    "reach": {
        "before": REPO / "configs" / "ppo_reach.yaml",
        "after": REPO / "configs" / "ppo_reach_fast.yaml",
        "figure": "success_rate",
        "target": 0.99,
    },
    "waypoints": {
        "before": REPO / "configs" / "ppo_waypoints_joint.yaml",
        "after": REPO / "configs" / "ppo_waypoints_fast.yaml",
        "figure": "rms_error_m",
        "target": 0.001,
        "lower": True,
    },
    "pickplace": {
        "before": REPO / "configs" / "tqc_her_pickplace.yaml",
        "after": REPO / "configs" / "tqc_dagger_pickplace_nearest.yaml",
        "figure": "success_rate",
        "target": 0.9,
    },
}


def is_offpolicy(cfg: dict[str, Any]) -> bool:
    """Whether a config is the off-policy pipeline's (``algorithm: tqc``), not PPO's."""
    from rx150_env.rl.training import is_offpolicy as offpolicy

    return offpolicy(cfg)


class TargetReached(Exception):
    """Raised from the evaluation hook to end a leg's training at its target."""


class StepCapReached(Exception):
    """Raised from the evaluation hook to end a leg's training at its step cap."""


def leg_config(cfg: dict[str, Any], name: str, settings: dict[str, Any]) -> dict[str, Any]:
    """``cfg`` with the benchmark's common settings: one thread, the shared evaluation, no
    checkpoints; ``max_steps`` (the leg's cap) rides along and is taken off by ``run_leg``.
    An off-policy config keeps its stages and caps and only shares the evaluation size."""
    cfg = copy.deepcopy(cfg)
    cfg["name"] = name
    cfg["torch_threads"] = 1
    if is_offpolicy(cfg):
        cfg["eval"]["n_episodes"] = settings["eval_episodes"]
        return cfg
    # total_timesteps stays the config's (its learning-rate schedule depends on it); the leg
    # stops at the first evaluation at or past max_steps instead.
    cfg["max_steps"] = settings["max_steps"]
    cfg["checkpoint_freq"] = 0
    cfg["eval"] = {
        "freq": settings["eval_freq"],
        "n_episodes": settings["eval_episodes"],
        "n_envs": settings["eval_envs"],
    }
    return cfg


def reached(value: float | None, target: float, lower: bool) -> bool:
    """Whether an evaluation's figure meets the target: at or below it when ``lower`` (an
    error), else at or above it (a rate)."""
    if value is None:
        return False
    return value <= target if lower else value >= target


def run_leg(
    cfg: dict[str, Any], figure: str, target: float, out_dir: str | Path, lower: bool = False
) -> dict[str, Any]:
    """Train ``cfg`` through ``train()`` until ``figure`` meets ``target`` at an evaluation
    (``reached``; or its step cap); returns the curve and, if reached, the env steps and wall
    clock to the target, with and without the evaluations' own time.

    An off-policy config is evaluated after each stage (BC, each DAgger round, each TQC
    chunk): its points carry the ``stage`` and, as env steps, the episodes it collected
    (``collected_steps``); it has no step cap (its config's budget bounds it)."""
    cfg = dict(cfg)
    max_steps = cfg.pop("max_steps", None)
    offpolicy = is_offpolicy(cfg)
    t0 = time.perf_counter()
    import torch

    from rx150_env.rl.training import train

    # The evaluations are the instrument, not the recipe: time them so they can be taken out
    # (PPO's EvalCallback calls the name it imported from stable_baselines3.common.evaluation;
    # the off-policy run calls its module's evaluate_actor).
    if offpolicy:
        import rx150_env.rl.offpolicy_training as evaluator

        name = "evaluate_actor"
    else:
        import stable_baselines3.common.callbacks as evaluator

        name = "evaluate_policy"
    torch.set_num_threads(1)
    import_s = time.perf_counter() - t0
    curve: list[dict[str, Any]] = []
    eval_time = [0.0]
    evaluate = getattr(evaluator, name)

    def timed_evaluate(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        try:
            return evaluate(*args, **kwargs)
        finally:
            eval_time[0] += time.perf_counter() - t

    setattr(evaluator, name, timed_evaluate)
    start = time.perf_counter()

    def on_evaluation(ev: dict[str, Any]) -> None:
        value = ev.get(figure)
        wall = time.perf_counter() - start
        if offpolicy:
            point = {
                "timesteps": collected_steps(cfg, ev["stage"], ev["steps"]),
                "stage": ev["stage"],
            }
        else:
            point = {"timesteps": ev["timesteps"]}
        point.update(wall_s=round(wall, 2), train_s=round(wall - eval_time[0], 2))
        point[figure] = value
        curve.append(point)
        if reached(value, target, lower):
            raise TargetReached
        if max_steps is not None and point["timesteps"] >= max_steps:
            raise StepCapReached

    hit = False
    threads = {} if offpolicy else {"physics_threads": 1}  # an off-policy run takes none
    try:
        train(cfg, out_dir, progress_bar=False, on_evaluation=on_evaluation, **threads)
    except TargetReached:
        hit = True
    except StepCapReached:
        pass
    finally:
        setattr(evaluator, name, evaluate)
    wall = time.perf_counter() - start
    last = curve[-1] if hit else None
    values = [c[figure] for c in curve if c[figure] is not None]
    result = {
        "seed": cfg["seed"],
        "reached": hit,
        "timesteps_to_target": last["timesteps"] if last else None,
        "wall_to_target_s": last["wall_s"] if last else None,
        "train_to_target_s": last["train_s"] if last else None,
        "wall_s": round(wall, 2),
        "eval_s": round(eval_time[0], 2),
        "import_s": round(import_s, 2),
        "best": (min if lower else max)(values, default=None),
        "curve": curve,
    }
    if offpolicy:
        result["stage_at_target"] = last["stage"] if last else None
    return result


def collected_steps(cfg: dict[str, Any], stage: str, steps: int) -> int:
    """Env steps an off-policy run has collected at the end of ``stage``: its demonstrations,
    its DAgger episodes so far (every PickPlace episode runs ``max_episode_steps``) and its
    RL steps (``steps``)."""
    import gymnasium as gym

    length = int(gym.spec(cfg["env_id"]).max_episode_steps)
    rounds = int(stage[len("dagger") :]) if stage.startswith("dagger") else 0
    if stage == "tqc":
        rounds = cfg["bc"]["dagger_rounds"] if cfg["bc"]["epochs"] else 0
    episodes = cfg["demos"]["episodes"] + rounds * cfg["bc"]["dagger_episodes"]
    return episodes * length + steps


def _leg_main(spec_path: str) -> None:
    """One leg in its own process: the spec file names the config, the target and where the
    result goes (written by ``compare``)."""
    spec = json.loads(Path(spec_path).read_text())
    result = run_leg(
        spec["config"], spec["figure"], spec["target"], spec["out_dir"], spec.get("lower", False)
    )
    Path(spec["result"]).write_text(json.dumps(result))


def recipe(cfg: dict[str, Any]) -> dict[str, Any]:
    """What differs between recipes, for the table."""
    if is_offpolicy(cfg):
        return {
            "demos": cfg["demos"]["episodes"],
            "bc_epochs": cfg["bc"]["epochs"],
            "dagger_rounds": cfg["bc"]["dagger_rounds"],
            "dagger_episodes": cfg["bc"]["dagger_episodes"],
            "expert_yaw_branch": cfg["expert"]["yaw_branch"],
            "net_arch": cfg["net_arch"],
            "total_timesteps": cfg["total_timesteps"],
            "max_minutes": cfg["max_minutes"],
        }
    p = cfg["ppo"]
    return {
        "net_arch": cfg["policy_kwargs"]["net_arch"],
        "n_envs": cfg["n_envs"],
        "n_steps": p["n_steps"],
        "batch_size": p["batch_size"],
        "n_epochs": p["n_epochs"],
        "learning_rate": p["learning_rate"],
        "log_std_init": cfg["policy_kwargs"]["log_std_init"],
        "total_timesteps": cfg["total_timesteps"],
        "gradient_steps_per_rollout": p["n_epochs"]
        * max(1, (cfg["n_envs"] * p["n_steps"]) // p["batch_size"]),
    }


def _median(values: list[float]) -> float:
    values = sorted(values)
    n = len(values)
    return values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])


def compare(
    before: dict[str, Any],
    after: dict[str, Any],
    figure: str,
    target: float,
    settings: dict[str, Any],
    seeds: list[int],
    lower: bool = False,
) -> dict[str, Any]:
    """For each training seed, run both legs side by side (two processes, one torch and one
    physics thread each, ``OMP_NUM_THREADS=1``);
    the benchmark's JSON body: every leg, per-seed ratios and their medians."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    legs: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    recipes = {"before": recipe(before), "after": recipe(after)}
    ratios = []
    for seed in seeds:
        cfgs = {
            key: leg_config({**cfg, "seed": seed}, f"ttt_{key}_seed{seed}", settings)
            for key, cfg in (("before", before), ("after", after))
        }
        with tempfile.TemporaryDirectory(prefix="ttt_") as tmp:
            procs = {}
            for key, cfg in cfgs.items():
                spec = {
                    "config": cfg,
                    "figure": figure,
                    "target": target,
                    "lower": lower,
                    "out_dir": str(Path(tmp) / key),
                    "result": str(Path(tmp) / f"{key}.json"),
                }
                spec_path = Path(tmp) / f"{key}_spec.json"
                spec_path.write_text(json.dumps(spec))
                cmd = [sys.executable, str(Path(__file__).resolve()), "--leg", str(spec_path)]
                procs[key] = (subprocess.Popen(cmd, env=env), Path(spec["result"]))
            for key, (proc, result) in procs.items():
                code = proc.wait()
                if code != 0 or not result.is_file():
                    raise RuntimeError(f"leg {key!r}, seed {seed} failed (exit code {code})")
                legs[key].append(json.loads(result.read_text()))
        b, a = legs["before"][-1], legs["after"][-1]
        if b["reached"] and a["reached"]:
            ratios.append(
                {
                    "seed": seed,
                    "wall": round(a["wall_to_target_s"] / b["wall_to_target_s"], 3),
                    "train": round(a["train_to_target_s"] / b["train_to_target_s"], 3),
                    "timesteps": round(a["timesteps_to_target"] / b["timesteps_to_target"], 3),
                }
            )
    summary = {
        key: {
            "reached": sum(leg["reached"] for leg in legs[key]),
            **{
                f"median_{k}": _median([leg[k] for leg in legs[key] if leg["reached"]])
                if any(leg["reached"] for leg in legs[key])
                else None
                for k in ("timesteps_to_target", "wall_to_target_s", "train_to_target_s")
            },
        }
        for key in legs
    }
    medians = {
        k: _median([r[k] for r in ratios]) if ratios else None
        for k in ("wall", "train", "timesteps")
    }
    return {
        "recipes": recipes,
        "summary": summary,
        "after_over_before": {"median": medians, "per_seed": ratios},
        "legs": legs,
    }


def plot_curves(result: dict[str, Any], path: str | Path) -> None:
    """Both legs' curves against env steps and against wall clock, the target dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, target = result["figure"], result["target"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    colours = {"before": "tab:red", "after": "tab:blue"}
    for key, runs in result["legs"].items():
        for i, leg in enumerate(runs):
            xs = [c["timesteps"] for c in leg["curve"]]
            ws = [c["train_s"] for c in leg["curve"]]
            ys = [c[figure] for c in leg["curve"]]
            label = f"{key}: {result['configs'][key]}" if i == 0 else None
            style = {"color": colours[key], "marker": "o", "markersize": 3, "alpha": 0.8}
            axes[0].plot(xs, ys, label=label, **style)
            axes[1].plot(ws, ys, **style)
    for ax, xlabel in zip(
        axes,
        ("env steps", "training wall clock (s, side by side, evaluations excluded)"),
        strict=True,
    ):
        ax.axhline(target, color="grey", linestyle="--", linewidth=1)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{figure} (validation seeds)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    sign = "<=" if result.get("lower") else ">="
    fig.suptitle(f"Time to target: {result['task']}, {figure} {sign} {target}")
    fig.tight_layout()
    tmp = Path(path).with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=sorted(TASKS), default="reach")
    parser.add_argument("--before", help="today's config (default: the task's shipped config)")
    parser.add_argument("--after", help="the faster recipe (default: the task's fast config)")
    parser.add_argument(
        "--target",
        type=float,
        help="the target figure (reach: 0.99; waypoints: 0.001 m; pickplace: 0.9)",
    )
    parser.add_argument("--seeds", default="0,1,2", help="training seeds, one pair each")
    parser.add_argument("--max-steps", type=int, default=300_000, help="cap per leg")
    parser.add_argument("--eval-freq", type=int, default=4096, help="env steps per evaluation")
    parser.add_argument("--eval-episodes", type=int, default=128)
    parser.add_argument("--eval-envs", type=int, default=16)
    parser.add_argument("--out", help="also write the JSON here")
    parser.add_argument("--curves", help="write the curves PNG here")
    parser.add_argument("--leg", help=argparse.SUPPRESS)  # internal: one leg's process
    args = parser.parse_args(argv)
    if args.leg:
        _leg_main(args.leg)
        return {}
    from rx150_env.rl.training import load_training_config

    task = TASKS[args.task]
    paths = {"before": args.before or task["before"], "after": args.after or task["after"]}
    target = task["target"] if args.target is None else args.target
    settings = {
        "max_steps": args.max_steps,
        "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes,
        "eval_envs": args.eval_envs,
    }
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    t0 = time.perf_counter()
    body = compare(
        load_training_config(paths["before"]),
        load_training_config(paths["after"]),
        task["figure"],
        target,
        settings,
        [int(x) for x in args.seeds.split(",")],
        lower=task.get("lower", False),
    )
    shown = {k: os.path.relpath(Path(v).resolve(), REPO) for k, v in paths.items()}
    result = {
        "benchmark": "time_to_target",
        "task": args.task,
        "figure": task["figure"],
        "target": target,
        "lower": task.get("lower", False),
        "configs": shown,
        "settings": settings,
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "load_1min_at_start": load,
        },
        "seeds": [int(x) for x in args.seeds.split(",")],
        "total_wall_s": round(time.perf_counter() - t0, 1),
        **body,
    }
    text = json.dumps(result, indent=2)
    print(text, flush=True)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(args.out).with_suffix(".tmp")
        tmp.write_text(text + "\n")
        os.replace(tmp, args.out)
    if args.curves:
        Path(args.curves).parent.mkdir(parents=True, exist_ok=True)
        plot_curves(result, args.curves)
    return result


if __name__ == "__main__":
    main()
