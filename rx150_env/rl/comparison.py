"""``rx150 evaluate``: a trained run against the scripted baseline on held-out episodes.

Both policies act on exactly the same episodes (reset seeds from ``TEST_SEED_BASE``, disjoint
from the training and EvalCallback seeds) and are scored the same way: Reach by the terminal
distance (success at 5 mm), Waypoints by the DH episode score on held-out random missions plus
the seed mission.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym

from rx150_env.errors import ConfigError, check_number
from rx150_env.policies import COMPENSATED, PickPlaceExpert, ReachBaseline, ScriptedBaseline
from rx150_env.policies.pick_place_cartesian import CartesianPickPlaceExpert
from rx150_env.registration import env_entry
from rx150_env.rl.evaluation import EpisodeLog, run_episode, summarize
from rx150_env.rl.pretrained import load_policy, resolve_run
from rx150_env.rl.seeds import TEST_SEED_BASE
from rx150_env.rl.training import is_waypoints
from rx150_env.yaml_io import write_json

__all__ = ["evaluate_run", "evaluate_policy", "default_out"]


def _run(
    env_id: str,
    env_kwargs: dict[str, Any],
    make_policy: Any,
    seeds: list[int],
    render_first: bool,
    progress: Any,
) -> list[EpisodeLog]:
    env = gym.make(env_id, **env_kwargs, **({"render_mode": "rgb_array"} if render_first else {}))
    policy = make_policy(env)
    logs = []
    if render_first:  # offscreen rendering costs tens of times the physics: say why it waits
        print(
            f"{env_id}: rendering the first episode for the video (offscreen, every 2nd step; "
            "on software GL many times slower than the episodes after it)",
            file=sys.stderr,
        )
    for i, seed in enumerate(progress(seeds)):
        logs.append(
            run_episode(
                env,
                policy,
                seed,
                2 if (render_first and i == 0) else 0,
                getattr(policy, "reset", None),
            )
        )
    env.close()
    return logs


def _baseline_for(
    task: str, env_kwargs: dict[str, Any], base_kwargs: dict[str, Any]
) -> tuple[dict[str, Any], Any]:
    """(env keywords, scripted policy) an id's learned policy is compared with. The baselines
    act in absolute mode, except pick and place in Cartesian mode: its own Cartesian expert."""
    if task == "pick_place":
        if env_kwargs.get("action_mode") == "cartesian":
            return {**base_kwargs, "action_mode": "cartesian"}, CartesianPickPlaceExpert
        return base_kwargs, PickPlaceExpert
    return base_kwargs, ReachBaseline


def default_out(run_dir: str | Path) -> Path:
    """Where ``rx150 evaluate RUN`` writes by default: ``runs/evaluate/<run name>``, never the
    run folder itself (whose committed ``evaluate.json`` a quick check would replace)."""
    return Path("runs") / "evaluate" / Path(run_dir).resolve().name


def _settings(result: dict[str, Any]) -> dict[str, Any]:
    keys = ("run_id", "env_id", "episodes", "first_seed", "env_overrides")
    return {k: result.get(k) for k in keys}


def _check_out(out_dir: Path, settings: dict[str, Any], overwrite: bool) -> None:
    """Before any episode: ``out_dir`` is (or can be made) a folder, and an ``evaluate.json``
    there was written with the same settings (or ``overwrite``)."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {str(out_dir)!r} is a file, not a folder")
    target = out_dir / "evaluate.json"
    if target.is_file() and not overwrite:
        try:
            old = _settings(json.loads(target.read_text()))
        except (OSError, ValueError):
            old = None
        if old != settings:
            raise ConfigError(
                f"{target} exists with other settings ({old}; now {settings}); pass "
                "--overwrite to replace it, or another --out"
            )
    out_dir.mkdir(parents=True, exist_ok=True)


def evaluate_run(
    run_dir: str | Path,
    episodes: int | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    video: bool = False,
    progress: bool = True,
    *,
    overwrite: bool = False,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    nominal: bool = False,
    progress_bar: bool | None = None,
) -> dict[str, Any]:
    """Evaluate a run and the baseline on the same held-out episodes; print a table.

    Args:
        run_dir: The run folder, or a shipped policy's name (``rx150_env.rl.pretrained``:
            ``evaluate_run("ppo_reach_relative")``); loaded with ``pretrained.load_policy``.
        episodes: Held-out episodes (default: the registry's ``eval_episodes`` for the id).
        seed: First held-out seed (default ``TEST_SEED_BASE``).
        out: Folder of ``evaluate.json`` (default ``default_out(run_dir)``).
        video: Also write a video of the first episode.
        progress: Print the table (and, unless ``progress_bar`` says otherwise, a progress bar).
        overwrite: Replace an ``evaluate.json`` in ``out`` written with other settings.
        trust_pickle: Accept a legacy pickled ``vecnormalize.pkl``.
        env_kwargs: Env keywords that replace the run's (``rx150 evaluate --env-kwargs``);
            the policy and the baseline both run with them.
        nominal: Remove the run's ``randomize`` and ``model_params`` (``--nominal``): a
            randomised policy evaluated on the nominal arm.
        progress_bar: A tqdm bar of the episodes on stderr (None: as ``progress``).

    Returns the dict written to ``evaluate.json``.

    Raises:
        ConfigError: bad episodes/seed/out, checked before any episode runs.
        LoadError: the run cannot be loaded safely.
    """
    if episodes is not None:
        check_number(episodes, "episodes", 1, 100_000, integer=True)
    if seed is not None:
        check_number(seed, "seed", 0, 2**32 - 1 - (episodes or 0), integer=True)
    if video:
        import torch  # noqa: F401  (import before any GL context is created)
    run = resolve_run(run_dir)
    given = dict(env_kwargs or {})
    policy, cfg = load_policy(
        run, env_kwargs=given or None, nominal=nominal, trust_pickle=trust_pickle
    )
    # What replaced the run's env keywords; None when nothing did (older files hold no key).
    overrides = {"nominal": nominal, "env_kwargs": given} if nominal or given else None
    return evaluate_policy(
        policy,
        cfg["env_id"],
        dict(cfg["env_kwargs"]),
        run=run,
        run_id=getattr(policy.model, "run_id", None),
        episodes=episodes,
        seed=seed,
        out=out,
        video=video,
        progress=progress,
        overwrite=overwrite,
        overrides=overrides,
        progress_bar=progress_bar,
    )


def evaluate_policy(
    policy: Any,
    env_id: str,
    env_kwargs: dict[str, Any],
    *,
    run: str | Path,
    run_id: str | None,
    episodes: int | None = None,
    seed: int | None = None,
    out: str | Path | None = None,
    video: bool = False,
    progress: bool = True,
    overwrite: bool = False,
    overrides: dict[str, Any] | None = None,
    progress_bar: bool | None = None,
) -> dict[str, Any]:
    """``evaluate_run``'s held-out comparison for any policy with an SB3-style ``predict``
    (an RLlib module through ``rl.rllib_ppo``, say): the same seeds, suites, baseline, figures
    and ``evaluate.json`` (arguments as there; ``run`` names the policy's folder,
    ``overrides`` what replaced its env keywords, recorded as ``env_overrides``)."""
    if episodes is not None:
        check_number(episodes, "episodes", 1, 100_000, integer=True)
    if seed is not None:
        check_number(seed, "seed", 0, 2**32 - 1 - (episodes or 0), integer=True)
    run = Path(run)
    env_kwargs = dict(env_kwargs)
    entry = env_entry(env_id)
    waypoints = entry.task == "waypoints"
    n = episodes if episodes is not None else entry.eval_episodes
    first = TEST_SEED_BASE if seed is None else seed
    seeds = list(range(first, first + n))
    out_dir = Path(out) if out is not None else default_out(run)
    settings = {
        "run_id": run_id,
        "env_id": env_id,
        "episodes": n,
        "first_seed": first,
        "env_overrides": overrides,
    }
    _check_out(out_dir, settings, overwrite)

    def bar(items: list[int]) -> Any:
        if not (progress if progress_bar is None else progress_bar):
            return items
        from tqdm import tqdm

        # leave=True: the bar's last state (every episode) is drawn when it closes; with
        # leave=False it was drawn only if the last episode ended mininterval after the
        # previous draw (a race with the machine's speed). position 0, as cli.common.progress.
        return tqdm(items, desc="episodes", file=sys.stderr, position=0, leave=True)

    all_logs = _episode_logs(policy, env_id, env_kwargs, seeds, video, bar)
    rows: dict[str, dict[str, Any]] = {}
    for name, logs in all_logs.items():
        rows[name] = summarize(logs)

    result: dict[str, Any] = {
        "run": str(run),
        "run_id": run_id,
        "env_id": env_id,
        "episodes": n,
        "first_seed": first,
        **({"env_overrides": overrides} if overrides is not None else {}),
        "env_kwargs": env_kwargs,  # what the policy ran with (after the overrides)
        "results": rows,
        "mujoco": _mujoco_version(),  # the figures are this release's (docs/results.md)
    }
    if video:
        from rx150_env.sim.video import write_video

        key = "ppo/seed" if waypoints else "ppo"
        result["video"] = str(write_video(all_logs[key][0].frames, out_dir / "evaluate", fps=25))
    write_json(out_dir / "evaluate.json", result)
    if progress:
        _print_table(env_id, rows, n, first)
        written = [str(out_dir / "evaluate.json"), *([result["video"]] if video else [])]
        print(f"written: {', '.join(written)}", file=sys.stderr)  # stdout: the table only
    return result


def _episode_logs(
    policy: Any,
    env_id: str,
    env_kwargs: dict[str, Any],
    seeds: list[int],
    video: bool,
    bar: Any,
) -> dict[str, list[EpisodeLog]]:
    """The episodes of the policy (``ppo...``) and of the scripted baseline on the same seeds:
    for Waypoints the random-mission suite and the seed mission (its first seed only)."""
    entry = env_entry(env_id)
    all_logs: dict[str, list[EpisodeLog]] = {}
    # The scripted baselines act in absolute mode on the plain observation.
    policy_keys = (
        "residual_scale",
        "action_mode",
        "max_delta",
        "joint_reference",
        "target_joint",
    )
    base_kwargs = {k: v for k, v in env_kwargs.items() if k not in policy_keys}
    if entry.task == "waypoints":
        suites = {
            "random": {**env_kwargs, "mission": "random"},
            "seed": {**env_kwargs, "mission": "seed"},
        }
        for suite, kwargs in suites.items():
            suite_seeds = seeds if suite == "random" else seeds[:1]
            all_logs[f"ppo/{suite}"] = _run(
                env_id, kwargs, lambda e: policy, suite_seeds, video and suite == "seed", bar
            )
            bkw = {**base_kwargs, "mission": kwargs["mission"]}
            all_logs[f"baseline/{suite}"] = _run(
                entry.baseline_id,
                bkw,
                lambda e: ScriptedBaseline(e, COMPENSATED),
                suite_seeds,
                False,
                bar,
            )
    else:
        all_logs["ppo"] = _run(env_id, env_kwargs, lambda e: policy, seeds, video, bar)
        all_logs["baseline"] = _run(
            entry.baseline_id,
            *_baseline_for(entry.task, env_kwargs, base_kwargs),
            seeds,
            False,
            bar,
        )
    return all_logs


def _mujoco_version() -> str:
    import mujoco

    return mujoco.__version__


def _print_table(env_id: str, rows: dict[str, dict[str, Any]], n: int, first: int) -> None:
    print(f"{env_id}: held-out seeds {first}..{first + n - 1}")
    if is_waypoints(env_id):
        print(
            f"{'policy/missions':<18} {'episodes':>8} {'rms mm':>7} {'max mm':>7} "
            f"{'wp reached':>10} {'lag ms':>7} {'success':>7}"
        )
        for name, r in rows.items():
            print(
                f"{name:<18} {r['episodes']:>8} {1e3 * r['rms_error_m']:>7.2f} "
                f"{1e3 * r['max_error_m']:>7.2f} {r['waypoints_reached_fraction']:>10.1%} "
                f"{1e3 * r['lag_s']:>7.1f} {r['success_rate']:>7.1%}"
            )
    else:
        print(
            f"{'policy':<10} {'episodes':>8} {'success':>11} {'within 10mm':>12} "
            f"{'mean mm':>8} {'median mm':>9}"
        )
        for name, r in rows.items():
            print(
                f"{name:<10} {r['episodes']:>8} {r['success_rate']:>11.1%} "
                f"{r['within_10mm_rate']:>12.1%} {1e3 * r['mean_final_distance_m']:>8.2f} "
                f"{1e3 * r['median_final_distance_m']:>9.2f}"
            )


def load_run_policy(
    run_dir: str | Path,
    *,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    nominal: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """A run's policy as ``evaluate_run`` loads it (on-policy or off-policy), with its config:
    ``(policy, cfg)``; ``cfg["env_id"]``/``cfg["env_kwargs"]`` build the env it runs on.
    ``run_dir`` may be a shipped policy's name (``rx150_env.rl.pretrained.load_policy``)."""
    return load_policy(run_dir, env_kwargs=env_kwargs, nominal=nominal, trust_pickle=trust_pickle)
