"""Robustness: the same policies on the same held-out episodes, nominal and randomised.

Each policy runs twice on identical reset seeds, once on the nominal env and once with a
randomisation recipe (``randomize="default"``): the tasks draw their targets and missions before
the randomisation draws, so both conditions fly the same missions and reach the same targets.
Every cell is a mean over episodes with its spread: the standard deviation of a per-episode
figure, or the standard error of a rate (``sqrt(p (1 - p) / n)``).

Suites (``SUITES``): the scripted Waypoints baseline on the seed mission (one episode per seed:
the start-pose noise and the randomisation vary) and on random missions; the Reach baseline;
and any trained Reach runs given.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.errors import ConfigError
from rx150_env.policies import COMPENSATED, ReachBaseline, ScriptedBaseline
from rx150_env.rl.evaluation import EpisodeLog, NormalizedPolicy, run_episode
from rx150_env.rl.seeds import TEST_SEED_BASE
from rx150_env.rl.training import load_run
from rx150_env.sim.randomization import RandomizationRecipe, load_recipe
from rx150_env.yaml_io import write_json

__all__ = [
    "evaluate_robustness",
    "ablate_recipe",
    "episode_figures",
    "cell",
    "markdown_table",
    "CONDITIONS",
]

#: The two conditions every policy is run under.
CONDITIONS = ("nominal", "randomized")


def episode_figures(log: EpisodeLog) -> dict[str, float]:
    """Per-episode figures: Waypoints DH score, Reach terminal distance (mm, success 0/1)."""
    if log.score is not None:
        s = log.score
        return {
            "rms_mm": 1e3 * s.rms_error_m,
            "max_mm": 1e3 * s.max_error_m,
            "waypoints_reached": s.waypoints_reached / s.num_waypoints,
            "success": float(s.success),
        }
    if log.final_distance is not None:
        return {
            "final_mm": 1e3 * log.final_distance,
            "success": float(log.final_distance < 0.005),
        }
    return {"success": 0.0}  # a physics error ended the episode unscored: a failure


def cell(values: list[float], rate: bool = False) -> dict[str, float]:
    """Mean and spread: std of the values, or for a 0/1 rate its standard error."""
    a = np.asarray(values, dtype=np.float64)
    mean = float(a.mean())
    spread = (
        math.sqrt(mean * (1.0 - mean) / a.size)
        if rate
        else float(a.std(ddof=1) if a.size > 1 else 0.0)
    )
    return {"mean": mean, "spread": spread, "n": int(a.size)}


def _summary(logs: list[EpisodeLog]) -> dict[str, Any]:
    figs = [episode_figures(log) for log in logs]
    keys = sorted({k for f in figs for k in f})
    out = {}
    for k in keys:
        vals = [f[k] for f in figs if k in f]
        out[k] = cell(vals, rate=k in ("success", "waypoints_reached"))
    return out


def _run(
    env_id: str,
    env_kwargs: dict[str, Any],
    make_policy: Callable[[gym.Env], Any],
    seeds: list[int],
) -> list[EpisodeLog]:
    env = gym.make(env_id, **env_kwargs)
    policy = make_policy(env)
    logs = [run_episode(env, policy, s, 0, getattr(policy, "reset", None)) for s in seeds]
    env.close()
    return logs


def _ppo_policy(run_dir: Path) -> tuple[NormalizedPolicy, dict[str, Any]]:
    from stable_baselines3.common.vec_env import VecNormalize

    model, venv, cfg = load_run(run_dir, n_envs=1)
    vecnorm = venv if isinstance(venv, VecNormalize) else None
    venv.close()
    return NormalizedPolicy(model, vecnorm), cfg


def evaluate_robustness(
    ppo_runs: dict[str, str | Path] | None = None,
    *,
    baselines: bool = True,
    randomize: Any = "default",
    reach_episodes: int = 200,
    waypoint_missions: int = 20,
    seed_mission_episodes: int = 20,
    first_seed: int = TEST_SEED_BASE,
    out: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run every suite under both conditions; returns (and writes to ``out``) the results.

    Args:
        ppo_runs: Name -> run directory of trained Reach policies to include.
        baselines: Include the scripted suites (Waypoints seed and random missions, Reach).
        randomize: The recipe of the randomised condition.
        reach_episodes: Held-out Reach targets per policy and condition.
        waypoint_missions: Held-out random missions for the Waypoints baseline.
        seed_mission_episodes: Seeds the seed mission is flown with.
        first_seed: First reset seed (held out from training and its evaluation callback).
        out: JSON file to write.
        progress: Called with a line of text after each suite.
    """
    reach_seeds = list(range(first_seed, first_seed + reach_episodes))
    suites: list[tuple[str, str, dict[str, Any], Callable[[gym.Env], Any], list[int]]] = []
    baseline_suites: list[tuple[str, str, dict[str, Any], Callable[[gym.Env], Any], list[int]]] = [
        (
            "waypoints_baseline/seed_mission",
            "RX150Waypoints-v0",
            {"mission": "seed"},
            lambda e: ScriptedBaseline(e, COMPENSATED),
            list(range(first_seed, first_seed + seed_mission_episodes)),
        ),
        (
            "waypoints_baseline/random_missions",
            "RX150Waypoints-v0",
            {"mission": "random"},
            lambda e: ScriptedBaseline(e, COMPENSATED),
            list(range(first_seed, first_seed + waypoint_missions)),
        ),
        ("reach_baseline", "RX150Reach-v0", {}, ReachBaseline, reach_seeds),
    ]
    if baselines:
        suites += baseline_suites
    for name, run_dir in (ppo_runs or {}).items():
        policy, cfg = _ppo_policy(Path(run_dir))
        kwargs = {k: v for k, v in cfg["env_kwargs"].items() if k != "randomize"}
        suites.append((name, cfg["env_id"], kwargs, lambda e, p=policy: p, reach_seeds))
    results: dict[str, Any] = {}
    for name, env_id, kwargs, make_policy, seeds in suites:
        results[name] = {"env_id": env_id, "env_kwargs": kwargs, "first_seed": seeds[0]}
        for condition in CONDITIONS:
            kw = {**kwargs, "randomize": randomize} if condition == "randomized" else kwargs
            results[name][condition] = _summary(_run(env_id, kw, make_policy, seeds))
        if progress is not None:
            nom, ran = results[name]["nominal"], results[name]["randomized"]
            progress(
                f"{name}: success {nom['success']['mean']:.3f} -> {ran['success']['mean']:.3f}"
            )
    result = {
        "randomize": randomize if isinstance(randomize, (str, dict)) else str(randomize),
        "first_seed": first_seed,
        "results": results,
    }
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        write_json(out, result)
    return result


def ablate_recipe(
    recipe: Any = "default",
    *,
    episodes: int = 10,
    first_seed: int = TEST_SEED_BASE,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """The scripted Waypoints baseline on the seed mission with one recipe key at a time.

    Each key of ``recipe`` that varies is applied alone (everything else nominal), on the same
    seeds; returns ``{key: summary}`` (the summary as in ``evaluate_robustness``), plus
    ``"none"`` (nominal) and ``"all"`` (the whole recipe).
    """
    full = load_recipe(recipe)
    if full is None:
        raise ConfigError("ablate_recipe needs a recipe, not None")
    nominal = RandomizationRecipe()
    seeds = list(range(first_seed, first_seed + episodes))
    variants: dict[str, Any] = {"none": None}
    for key, value in full.to_dict().items():
        if value != nominal.to_dict()[key]:
            variants[key] = {key: value}
    variants["all"] = full
    out: dict[str, Any] = {}
    for name, spec in variants.items():
        logs = _run(
            "RX150Waypoints-v0",
            {"mission": "seed", "randomize": spec},
            lambda e: ScriptedBaseline(e, COMPENSATED),
            seeds,
        )
        out[name] = _summary(logs)
        out[name]["worst_waypoint_mm"] = cell(
            [1e3 * max(log.score.waypoint_errors_m) for log in logs if log.score is not None]
        )
        if progress is not None:
            progress(f"{name}: success {out[name]['success']['mean']:.2f}")
    return out


def _fmt(c: dict[str, float] | None, scale: float = 1.0, unit: str = "", pct: bool = False) -> str:
    if c is None:
        return "-"
    if pct:
        return f"{100 * c['mean']:.1f} ± {100 * c['spread']:.1f} %"
    return f"{scale * c['mean']:.2f} ± {scale * c['spread']:.2f}{unit}"


def markdown_table(result: dict[str, Any]) -> str:
    """The README table: one row per policy and suite, nominal and randomised side by side."""
    lines = [
        "| policy / episodes | n | success nominal | success randomised "
        "| error nominal | error randomised | waypoints reached nominal / randomised |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in result["results"].items():
        nom, ran = r["nominal"], r["randomized"]
        err = "rms_mm" if "rms_mm" in nom else "final_mm"
        label = "RMS" if err == "rms_mm" else "final"
        reached = (
            f"{_fmt(nom['waypoints_reached'], pct=True)} / "
            f"{_fmt(ran['waypoints_reached'], pct=True)}"
            if "waypoints_reached" in nom
            else "-"
        )
        lines.append(
            f"| `{name}` | {nom['success']['n']} | {_fmt(nom['success'], pct=True)} | "
            f"{_fmt(ran['success'], pct=True)} | {label} {_fmt(nom.get(err), unit=' mm')} | "
            f"{label} {_fmt(ran.get(err), unit=' mm')} | {reached} |"
        )
    return "\n".join(lines)
