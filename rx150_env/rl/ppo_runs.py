"""A PPO run folder: starting one without losing the earlier run, its latest save, loading it.

``prepare_new_run`` refuses an existing run folder, or (``overwrite``) sets it aside until the
new run has saved a model; ``check_init_from`` refuses a run to fine-tune from that does not fit
the config; ``latest_save`` finds what ``resume`` continues from, checking that every file is of
the same run; ``load_run`` reloads a run for evaluation without executing anything from its
folder (see ``rx150_env.rl.runs`` for the files).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError, LoadError
from rx150_env.rl.ppo_config import TEST_SEED_BASE, read_run_config, validate_config
from rx150_env.rl.ppo_envs import make_vec_env
from rx150_env.rl.ppo_model import model_overrides
from rx150_env.rl.runs import (
    CONFIG_FILE,
    EVAL_FILE,
    LEGACY_STATS_FILE,
    MODEL_FILE,
    STATS_FILE,
    check_not_lerobot,
    check_same_run,
    load_legacy_normalization,
    load_normalization,
    load_ppo,
    model_run_id,
    new_run_id,
    read_model_data,
    read_normalization_meta,
)

__all__ = [
    "NOMINAL_DROPS",
    "check_out_dir",
    "prepare_new_run",
    "has_saved_model",
    "drop_aside",
    "check_init_from",
    "latest_save",
    "read_summary",
    "load_run",
]


def check_out_dir(out: Path) -> None:
    """Refuse an ``--out`` that is a file."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file, not a folder")


def prepare_new_run(run: Path, overwrite: bool) -> Path | None:
    """Refuse an existing run folder unless ``overwrite``; with it, set the earlier run aside.

    Nothing is deleted before its replacement exists: the earlier run is renamed to a hidden
    sibling (returned), which ``train`` deletes (``drop_aside``) once the new run has saved a
    model, and puts back if the new run fails before that.
    """
    if not run.exists():
        return None
    if not run.is_dir():
        raise ConfigError(f"run folder {str(run)!r} exists and is a file")
    contents = list(run.iterdir())
    if not contents:
        return None
    if not overwrite:
        raise ConfigError(
            f"run folder {str(run)!r} exists; pass --overwrite to replace it, --resume "
            f"{run} to continue it, or choose another --name"
        )
    if not (run / CONFIG_FILE).is_file():
        raise ConfigError(
            f"--overwrite: {str(run)!r} holds files but no {CONFIG_FILE}, so it is not a run "
            "folder; refusing to delete it"
        )
    aside = run.with_name(f".{run.name}.replaced-{new_run_id()[:8]}")
    run.rename(aside)
    return aside


def has_saved_model(run: Path) -> bool:
    """Whether a run folder holds a model to continue from (model.zip or a checkpoint)."""
    return (run / MODEL_FILE).is_file() or any((run / "checkpoints").glob("model_*_steps.zip"))


def drop_aside(aside: Path | None) -> None:
    """Delete the earlier run ``prepare_new_run`` set aside (None: nothing was)."""
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def check_init_from(init: Path, cfg: dict[str, Any]) -> None:
    """Refuse, before any folder is made, a run to fine-tune from that does not fit ``cfg``.

    Raises:
        LoadError: ``init`` is not a training run, or its env or network differs from ``cfg``'s
            (the message names the field and both values).
    """
    for f in (MODEL_FILE, STATS_FILE):
        if not (init / f).is_file():
            raise LoadError(f"--init-from {str(init)!r} is not a training run: {f} is missing")
    if not (init / CONFIG_FILE).is_file():
        return  # a run of an older version: the weights' shapes are still checked on loading
    theirs, _ = read_run_config(init)
    for field, mine, other in (
        ("env_id", cfg["env_id"], theirs["env_id"]),
        (
            "policy_kwargs.net_arch",
            list(cfg["policy_kwargs"]["net_arch"]),
            list(theirs["policy_kwargs"]["net_arch"]),
        ),
    ):
        if mine != other:
            raise LoadError(
                f"--init-from {str(init)!r}: its {field} is {other!r}, the config's {mine!r}; "
                f"fine-tuning keeps the network and the observations: set {field}: {other!r} "
                "in the config"
            )


def latest_save(run: Path) -> tuple[dict[str, Any], str | None, Path, Path]:
    """What resuming ``run`` continues from: ``(config, run_id, model.zip, statistics)``, the
    save (model.zip or a checkpoint) with the most steps whose statistics exist.

    Raises:
        LoadError: not a run, files of different runs, or nothing to resume from.
        ConfigError: the run is already complete.
    """
    if not (run / CONFIG_FILE).is_file():
        raise LoadError(f"{run} is not a training run: {CONFIG_FILE} is missing")
    cfg, run_id = read_run_config(run)
    summary = read_summary(run)  # {} when the run was killed before writing it
    if summary and summary.get("status", "complete") == "complete":
        raise ConfigError(
            f"{run} is complete ({summary.get('total_timesteps')} steps); nothing to resume "
            "(train a new run, or --overwrite this one)"
        )
    candidates = [(run / MODEL_FILE, run / STATS_FILE)] + [
        (z, z.with_name(z.name.replace("model_", "model_vecnormalize_")).with_suffix(".npz"))
        for z in (run / "checkpoints").glob("model_*_steps.zip")
    ]
    found = [
        (_saved_steps(m), m, st)
        for m, st in candidates
        if m.is_file() and (st.is_file() or st.with_suffix(".pkl").is_file())
    ]
    if not found:
        raise LoadError(f"{run}: no model.zip or checkpoint with its statistics to resume from")
    steps, model_path, stats_path = max(found, key=lambda f: f[0])
    if steps >= cfg["total_timesteps"]:
        raise ConfigError(f"{run} already has {steps} of its {cfg['total_timesteps']} steps")
    ids = {CONFIG_FILE: run_id, model_path.name: model_run_id(model_path)}
    if stats_path.is_file():
        ids[stats_path.name] = read_normalization_meta(stats_path).get("run_id")
    if summary:
        ids[EVAL_FILE] = summary.get("run_id")
    check_same_run(run, ids)
    return cfg, run_id, model_path, stats_path


def _saved_steps(model_zip: Path) -> int:
    steps = read_model_data(model_zip).get("num_timesteps")
    return steps if isinstance(steps, int) and not isinstance(steps, bool) else 0


def read_summary(run: Path) -> dict[str, Any]:
    """A run's ``eval.json`` ({} if it has none yet).

    Raises:
        LoadError: the file is not a JSON object.
    """
    path = run / EVAL_FILE
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise LoadError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise LoadError(f"{path}: not a JSON object")
    return data


#: What ``nominal=True`` (``rx150 evaluate --nominal``) removes from a run's env keywords: the
#: randomisation recipe and an identified arm, so the policy acts on the shipped nominal arm.
NOMINAL_DROPS = ("randomize", "model_params")


def load_run(
    run_dir: str | Path,
    n_envs: int = 1,
    seed: int = TEST_SEED_BASE,
    env_kwargs: dict[str, Any] | None = None,
    *,
    nominal: bool = False,
    trust_pickle: bool = False,
):
    """Reload a run: ``(model, vec_env, config)``, the env normalised with the saved statistics
    and frozen (``training=False``, raw rewards).

    Nothing from the folder is executed: the config is validated like a training config (only
    registered env ids), the statistics are read from ``vecnormalize.npz`` and the model with
    every pickled entry replaced (``rx150_env.rl.runs``). A legacy ``vecnormalize.pkl`` is read only
    with ``trust_pickle=True``.

    The env runs with the config's ``env_kwargs``, updated by its ``eval_env_kwargs`` and then
    by ``env_kwargs``; ``nominal=True`` first removes ``NOMINAL_DROPS`` (a randomised policy on
    the nominal arm). The result is validated as a training config is (the env's own checks).

    Raises:
        LoadError: a missing file (named), files of different runs, an invalid config or
            model, or a legacy pickle without ``trust_pickle``.
        ConfigError: ``env_kwargs`` names a keyword ``nominal`` removes.
    """
    run = Path(run_dir)
    check_not_lerobot(run)
    for f in (MODEL_FILE, CONFIG_FILE):
        if not (run / f).is_file():
            raise LoadError(f"{run} is not a training run: {f} is missing")
    if nominal and env_kwargs:
        clash = sorted(set(env_kwargs) & set(NOMINAL_DROPS))
        if clash:
            raise ConfigError(
                f"nominal evaluation removes {', '.join(clash)}: drop it from env_kwargs "
                "(or evaluate without --nominal)"
            )
    cfg, cfg_id = read_run_config(run)
    cfg = {**_evaluation_config(run, cfg, env_kwargs, nominal), "vec_env": "dummy"}
    stats, legacy = run / STATS_FILE, run / LEGACY_STATS_FILE
    _check_run_files(run, cfg, cfg_id)

    import torch

    # Inference on a small MLP: the run's thread count (1 by default) is several times faster
    # on CPU than torch's default of one thread per core.
    torch.set_num_threads(cfg["torch_threads"])
    venv = make_vec_env(cfg, n_envs, seed, None)
    try:
        if stats.is_file():
            venv = load_normalization(stats, venv)
        elif legacy.is_file():
            venv = load_legacy_normalization(legacy, venv, trust_pickle)
        model = load_ppo(run / MODEL_FILE, venv, model_overrides(cfg, venv))
    except BaseException:
        venv.close()
        raise
    # PPO.load reseeds the env with the training seed: put the held-out seeds back.
    venv.seed(seed)
    return model, venv, cfg


def _evaluation_config(
    run: Path, cfg: dict[str, Any], env_kwargs: dict[str, Any] | None, nominal: bool
) -> dict[str, Any]:
    """A run's config with the env keywords it is evaluated with (see ``load_run``)."""
    # Evaluation keywords first (a run trained with RSI or early termination is evaluated
    # without them), then the caller's.
    base = dict(cfg["env_kwargs"])
    overrides = {**cfg["eval_env_kwargs"], **(env_kwargs or {})}
    if nominal:
        for key in NOMINAL_DROPS:
            base.pop(key, None)
            overrides.pop(key, None)
    if not overrides and base == cfg["env_kwargs"]:
        return cfg
    try:
        return validate_config({**cfg, "env_kwargs": {**base, **overrides}, "eval_env_kwargs": {}})
    except ConfigError as exc:
        raise LoadError(f"env_kwargs for {run}: {exc}") from None


def _check_run_files(run: Path, cfg: dict[str, Any], cfg_id: str | None) -> None:
    """Refuse a run whose files are of different runs, or whose statistics are missing."""
    ids: dict[str, str | None] = {CONFIG_FILE: cfg_id, MODEL_FILE: model_run_id(run / MODEL_FILE)}
    stats, legacy = run / STATS_FILE, run / LEGACY_STATS_FILE
    if stats.is_file():
        ids[STATS_FILE] = read_normalization_meta(stats).get("run_id")
    elif not legacy.is_file() and cfg["normalize"]["obs"]:
        raise LoadError(
            f"{stats} is missing: the run was trained with normalize.obs: true, and its policy "
            "acts on normalised observations"
        )
    if (run / EVAL_FILE).is_file():
        ids[EVAL_FILE] = read_summary(run).get("run_id")
    # A legacy pickle carries no id (it predates them); it is read only with trust_pickle.
    check_same_run(run, ids)
