"""Training a policy: one ``train()`` for every way a run starts.

``train`` is what ``rx150 train``, ``rx150 sweep`` and the scripts ``agents/train_ppo.py``,
``finetune_ppo.py`` and ``train_tqc_her.py`` call: a new PPO run from a config, a fine-tune of
an earlier run (``init_from``), or the continuation of an interrupted one (``resume``); an
off-policy config (``algorithm: tqc``) trains TQC + HER (``rx150_env.rl.offpolicy_training``).
Everything is written under ``out_dir/<name>/`` (see ``rx150_env.rl.runs`` for the files); an
existing run folder is refused unless ``overwrite=True``; Ctrl-C saves the latest model and
statistics (``TrainingInterrupted``) and ``train(resume=RUN)`` continues from them. A PPO run
writes ``model.zip``, ``vecnormalize.npz``, ``config.yaml`` (resolved), ``eval.json`` (the
evaluation curve and the final figures), ``evaluations.npz``, monitor CSVs, checkpoints and
TensorBoard events, every file stamped with one run id.

The pieces, one module each: the config and its schema (``ppo_config``), the envs
(``ppo_envs``), the callbacks (``ppo_callbacks``), the model (``ppo_model``), the run folder and
loading a run back (``ppo_runs``), and the learning loop (``ppo_learn``). Their public names are
importable from here too, as they were when this module held them all.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rx150_env.errors import ConfigError
from rx150_env.rl.ppo_callbacks import curriculum_bound
from rx150_env.rl.ppo_config import (
    DEFAULTS,
    EVAL_SEED_BASE,
    FILE_KWARGS,
    MAX_CONFIG_BYTES,
    MAX_LAYER_SIZE,
    MAX_LAYERS,
    MAX_ROLLOUT_STEPS,
    TEST_SEED_BASE,
    embed_inputs,
    eval_kwargs,
    load_config,
    read_run_config,
    validate_config,
)
from rx150_env.rl.ppo_envs import (
    EpisodeScoreInfo,
    is_waypoints,
    make_env_fn,
    make_vec_env,
    monitor_keywords,
)
from rx150_env.rl.ppo_learn import TrainingInterrupted, learn
from rx150_env.rl.ppo_model import model_overrides
from rx150_env.rl.ppo_runs import (
    NOMINAL_DROPS,
    check_init_from,
    check_out_dir,
    drop_aside,
    has_saved_model,
    latest_save,
    load_run,
    prepare_new_run,
)
from rx150_env.rl.runs import CONFIG_FILE, FINETUNE_FILE, new_run_id
from rx150_env.yaml_io import load_yaml, write_json, write_yaml

__all__ = [
    "DEFAULTS",
    "EVAL_SEED_BASE",
    "TEST_SEED_BASE",
    "MAX_CONFIG_BYTES",
    "MAX_ROLLOUT_STEPS",
    "MAX_LAYERS",
    "MAX_LAYER_SIZE",
    "FILE_KWARGS",
    "load_config",
    "load_training_config",
    "is_offpolicy",
    "is_residual",
    "validate_config",
    "make_env_fn",
    "make_vec_env",
    "train",
    "resume",
    "TrainingInterrupted",
    "read_run_config",
    "model_overrides",
    "embed_inputs",
    "load_run",
    "NOMINAL_DROPS",
    "EpisodeScoreInfo",
    "monitor_keywords",
    "is_waypoints",
    "eval_kwargs",
    "curriculum_bound",
    "check_init_from",
]


def train(
    cfg: dict[str, Any] | None = None,
    out_dir: str | Path = "runs",
    progress_bar: bool = True,
    verbose: int = 0,
    *,
    overwrite: bool = False,
    init_from: str | Path | None = None,
    resume: str | Path | None = None,
    trust_pickle: bool = False,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    """Train as configured; returns the run directory (``out_dir/<name>``, or ``resume``).

    Three ways in for PPO, one loop (``ppo_learn.learn``):

    * a new run: ``cfg`` (validated here) from scratch;
    * a fine-tune: ``cfg`` with ``init_from``, a run folder whose policy weights, optimiser
      state and normalisation statistics (loaded safely: ``ppo_model.new_model``) training
      starts from, with the config's schedule, env keywords and budget; both runs need the same
      observations and network; ``finetune.json`` records where it started;
    * a continuation: ``resume``, an interrupted run folder, continued from its latest save
      (model.zip or checkpoint) with the config it was started with, up to its
      ``total_timesteps`` (no ``cfg``, ``init_from`` or ``overwrite``);

    and two configs of their own loops, into the new folder ``out_dir/<name>``, with none of the
    PPO-only arguments (``progress_bar`` or ``verbose`` prints their progress): an off-policy
    ``cfg`` (``algorithm: tqc``): TQC + HER (``offpolicy_training.train_offpolicy``), and a
    residual one (``algorithm: residual_ppo``): PPO of a residual on a frozen base policy
    (``residual_training.train_residual``).

    Args:
        cfg: A config (validated here); None with ``resume``.
        out_dir: Parent folder of the run folder.
        progress_bar, verbose: SB3's progress bar and verbosity.
        overwrite: Replace an existing run folder of the same name (else it is refused).
        init_from, resume: A run folder to start from (fine-tuning), or to continue.
        trust_pickle: With ``resume``: read a legacy ``vecnormalize.pkl``.
        on_evaluation: Called after every evaluation with ``{"timesteps", "mean_reward",
            "success_rate"}`` (None without ``is_success``; an off-policy run: each stage's
            ``progress.json`` row, once written); ``rx150 sweep`` reports it.
        physics_threads: Threads of the batched physics (``vec_env: batch``; default: the
            usable cores; results do not depend on it).

    Raises:
        ConfigError: a bad config, ``out_dir`` a file, an existing run folder, a complete run
            to resume, ``resume`` given with ``cfg``, ``init_from`` or ``overwrite``, or a
            PPO-only argument with an off-policy config.
        LoadError: ``init_from`` or ``resume`` is not a run folder (or, resuming, its files
            are of different runs or nothing was saved).
        TrainingInterrupted: on Ctrl-C, after saving the latest model and statistics.
    """
    hooks = {"on_evaluation": on_evaluation, "physics_threads": physics_threads}
    if resume is not None:
        given = [name for name, v in (("cfg", cfg), ("init_from", init_from)) if v is not None]
        if given or overwrite:
            raise ConfigError(
                "resume continues the run with its own config; drop "
                + ", ".join(given + (["overwrite"] if overwrite else []))
            )
        cfg, run_id, *files = latest_save(Path(resume))
        saved = (*files, trust_pickle)
        return learn(Path(resume), cfg, run_id, saved, progress_bar, verbose, **hooks)
    if cfg is None:
        raise ConfigError("train needs a config (or resume=RUN_DIR to continue a run)")
    if is_offpolicy(cfg) or is_residual(cfg):
        ppo_only = {"init_from": init_from, "overwrite": overwrite, "trust_pickle": trust_pickle}
        return _new_folder_run(cfg, Path(out_dir), progress_bar or verbose > 0, ppo_only, hooks)
    if trust_pickle:
        raise ConfigError("trust_pickle only applies to resuming a legacy run")
    return _new_run(
        validate_config(cfg),
        Path(out_dir),
        progress_bar,
        verbose,
        overwrite=overwrite,
        init=None if init_from is None else Path(init_from),
        **hooks,
    )


def is_offpolicy(cfg: Any) -> bool:
    """Whether a config is an off-policy one (``algorithm: tqc``), not a PPO one."""
    return isinstance(cfg, dict) and cfg.get("algorithm") == "tqc"


def is_residual(cfg: Any) -> bool:
    """Whether a config is a residual one (``algorithm: residual_ppo``, ``rl.residual``)."""
    return isinstance(cfg, dict) and cfg.get("algorithm") == "residual_ppo"


def load_training_config(path: str | Path) -> dict[str, Any]:
    """Read a YAML config of any kind and validate it as its kind says: an off-policy one
    (``algorithm: tqc``, ``rx150_env.rl.offpolicy_config``), a residual one (``algorithm:
    residual_ppo``, ``rx150_env.rl.residual``) or a PPO one (``load_config``)."""
    from rx150_env.rl.offpolicy_config import (
        MAX_OFFPOLICY_CONFIG_BYTES,
        validate_offpolicy_config,
    )

    data = load_yaml(path, "config file", max(MAX_CONFIG_BYTES, MAX_OFFPOLICY_CONFIG_BYTES))
    if is_residual(data):
        from rx150_env.rl.residual import validate_residual_config

        return validate_residual_config({k: v for k, v in data.items() if k != "run_id"})
    # A PPO config is read again by its own loader: its size limit and messages as ever.
    return validate_offpolicy_config(data) if is_offpolicy(data) else load_config(path)


def _new_folder_run(
    cfg: dict[str, Any], out: Path, echo: bool, ppo_only: dict[str, Any], hooks: dict[str, Any]
) -> Path:
    """TQC + HER (``offpolicy_training.train_offpolicy``) or a residual PPO
    (``residual_training.train_residual``) into the new folder ``out/<name>``; ``ppo_only``
    and ``hooks``: ``train``'s arguments of those kinds, refused where given, but for the
    off-policy run's ``on_evaluation`` (its stage rows; the residual loop has no hook)."""
    from rx150_env.rl.offpolicy_config import validate_offpolicy_config
    from rx150_env.rl.offpolicy_training import train_offpolicy
    from rx150_env.rl.residual import validate_residual_config
    from rx150_env.rl.residual_training import train_residual

    on_evaluation = hooks["on_evaluation"] if is_offpolicy(cfg) else None
    taken = {"on_evaluation"} if is_offpolicy(cfg) else set()
    given = [
        k for k, v in {**ppo_only, **hooks}.items() if v not in (None, False) and k not in taken
    ]
    if given:
        kind = "an off-policy" if is_offpolicy(cfg) else "a residual"
        raise ConfigError(f"{kind} run (algorithm: {cfg['algorithm']}) takes no {', '.join(given)}")
    cfg = validate_residual_config(cfg) if is_residual(cfg) else validate_offpolicy_config(cfg)
    check_out_dir(out)
    run = out / cfg["name"]
    if run.exists() and (not run.is_dir() or any(run.iterdir())):
        raise ConfigError(f"run folder {str(run)!r} exists; choose another --name or --out")
    if run.exists():
        run.rmdir()  # empty: train_offpolicy makes it
    if is_residual(cfg):
        train_residual(cfg, run, progress=echo)
    else:
        train_offpolicy(
            cfg,
            run,
            echo=(lambda line: print(line, flush=True)) if echo else None,
            on_evaluation=on_evaluation,
        )
    return run


def _new_run(
    cfg: dict[str, Any],
    out: Path,
    progress_bar: bool,
    verbose: int,
    *,
    overwrite: bool,
    init: Path | None,
    on_evaluation: Callable[[dict[str, Any]], None] | None,
    physics_threads: int | None,
) -> Path:
    """A new run (from scratch or ``init``) of the validated ``cfg`` in ``out/<name>``: the
    earlier run of that name set aside until the new one has saved a model."""
    if init is not None:
        check_init_from(init, cfg)
    check_out_dir(out)
    run = out / cfg["name"]
    cfg = embed_inputs(cfg)  # reads the input files before anything is moved
    aside = prepare_new_run(run, overwrite)
    read_from = init
    if init is not None and aside is not None and init.resolve() == run.resolve():
        read_from = aside  # fine-tuning the run that --overwrite replaces: read it where it is
    try:
        run_id = new_run_id()
        run.mkdir(parents=True, exist_ok=True)
        write_yaml(run / CONFIG_FILE, {**cfg, "run_id": run_id})
        if init is not None:
            write_json(run / FINETUNE_FILE, {"init_from": str(init)})
        result = learn(
            run,
            cfg,
            run_id,
            None,
            progress_bar,
            verbose,
            init_from=read_from,
            on_evaluation=on_evaluation,
            physics_threads=physics_threads,
        )
    except TrainingInterrupted:  # saved, resumable: it replaces the earlier run
        drop_aside(aside)
        raise
    except BaseException:
        if has_saved_model(run):
            drop_aside(aside)  # a checkpoint exists: the new run can be resumed
        else:  # nothing of the new run to keep: leave the folder as it was
            shutil.rmtree(run, ignore_errors=True)
            if aside is not None:
                aside.rename(run)
        raise
    drop_aside(aside)
    return result


def resume(
    run_dir: str | Path,
    progress_bar: bool = True,
    verbose: int = 0,
    *,
    trust_pickle: bool = False,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    """``train(resume=run_dir, ...)``: continue an interrupted run (see ``train``)."""
    return train(
        None,
        progress_bar=progress_bar,
        verbose=verbose,
        resume=run_dir,
        trust_pickle=trust_pickle,
        on_evaluation=on_evaluation,
        physics_threads=physics_threads,
    )
