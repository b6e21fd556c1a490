"""PPO training from a YAML config, with Stable-Baselines3's own building blocks.

``load_config`` validates a config completely (unknown keys, types, ranges, env id) before
anything is built; ``train`` then runs SB3 PPO with ``Monitor`` (``info_keywords``),
``VecNormalize``, an ``EvalCallback`` on a fixed held-out seed set, checkpoints, TensorBoard and
the progress bar, writing everything under ``runs/<name>/`` (see ``rx150_env.rl.runs`` for the
files). An existing run folder is refused unless ``overwrite=True``; Ctrl-C saves the latest
model and statistics (``TrainingInterrupted``) and ``resume`` continues from them.
``load_run`` reloads a run without executing anything from its folder.

Config schema (defaults in ``DEFAULTS``; YAML 1.2 numbers, so ``3e-4`` is a float)::

    name: ppo_reach                 # run folder name under out_dir (a plain name)
    env_id: RX150Reach-v0           # a registered rx150_env id
    env_kwargs: {}                  # constructor keywords of the env
    eval_env_kwargs: {}             # overrides of env_kwargs for evaluation (the EvalCallback,
                                    # load_run / rx150 evaluate): e.g. reference_init: 0
    curriculum: null                # Waypoints: {start, end, fraction}: termination_error
                                    # lowered geometrically from start to end (m) over the
                                    # first fraction of total_timesteps
    n_envs: 16                      # parallel envs, 1-256
    vec_env: dummy                  # dummy | subproc | batch (envs.vector_env, one process)
    total_timesteps: 3000000        # > 0
    seed: 0                         # 0-999; env i of the run is seeded seed * 1000 + i
    torch_threads: 1                # >= 1 (1 is fastest for small MLPs on CPU)
    normalize: {obs: true, reward: true, clip_obs: 10.0}
    ppo: {learning_rate: 3e-4, lr_schedule: linear, n_steps: 128, batch_size: 512,
          n_epochs: 10, gamma: 0.97, gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0,
          vf_coef: 0.5, max_grad_norm: 0.5, target_kl: null}
    policy_kwargs: {net_arch: [256, 256], activation_fn: tanh, log_std_init: -1.0,
                    ortho_init: true}
    eval: {freq: 50000, n_episodes: 64, n_envs: 4}  # freq in total env steps
    checkpoint_freq: 500000         # total env steps between checkpoints, 0 = none

A run's own ``config.yaml`` is this config resolved, plus its ``run_id``.
"""

from __future__ import annotations

import copy
import json
import shutil
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from rx150_env.errors import ConfigError, LoadError, RX150Error, check_choice, check_number
from rx150_env.registration import ENV_SPECS
from rx150_env.rl.runs import (
    CONFIG_FILE,
    EVAL_FILE,
    FINETUNE_FILE,
    LEGACY_STATS_FILE,
    MODEL_FILE,
    STATS_FILE,
    check_not_lerobot,
    check_run_name,
    check_same_run,
    load_legacy_normalization,
    load_normalization,
    load_ppo,
    model_run_id,
    new_run_id,
    read_model_data,
    read_normalization_meta,
    save_normalization,
)
from rx150_env.rl.seeds import TEST_SEED_BASE, VALIDATION_SEED_BASE
from rx150_env.yaml_io import load_yaml, write_atomic, write_json

__all__ = [
    "DEFAULTS",
    "EVAL_SEED_BASE",
    "TEST_SEED_BASE",
    "load_config",
    "validate_config",
    "make_env_fn",
    "train",
    "resume",
    "TrainingInterrupted",
    "read_run_config",
    "model_overrides",
    "embed_inputs",
    "load_run",
    "NOMINAL_DROPS",
    "monitor_keywords",
    "is_waypoints",
    "eval_kwargs",
    "curriculum_bound",
    "check_init_from",
]

#: Held-out seeds (``rx150_env.rl.seeds``): the EvalCallback during training (every choice)
#: uses the validation range, ``rx150 evaluate`` the test range; training envs seed * 1000 + i.
EVAL_SEED_BASE = VALIDATION_SEED_BASE

DEFAULTS: dict[str, Any] = {
    "name": "ppo_run",
    "env_id": "RX150Reach-v0",
    "env_kwargs": {},
    "eval_env_kwargs": {},
    "curriculum": None,
    "n_envs": 16,
    "vec_env": "dummy",
    "total_timesteps": 3_000_000,
    "seed": 0,
    "torch_threads": 1,
    "normalize": {"obs": True, "reward": True, "clip_obs": 10.0},
    "ppo": {
        "learning_rate": 3e-4,
        "lr_schedule": "linear",
        "n_steps": 128,
        "batch_size": 512,
        "n_epochs": 10,
        "gamma": 0.97,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
        "target_kl": None,
    },
    "policy_kwargs": {
        "net_arch": [256, 256],
        "activation_fn": "tanh",
        "log_std_init": -1.0,
        "ortho_init": True,
    },
    "eval": {"freq": 50_000, "n_episodes": 64, "n_envs": 4},
    "checkpoint_freq": 500_000,
}

#: Largest config file read (bytes).
MAX_CONFIG_BYTES = 64 * 1024
#: Most environment steps in one PPO rollout (``n_steps * n_envs``): the rollout buffer holds
#: them all (about 1 GB of observations and values at this size).
MAX_ROLLOUT_STEPS = 1_048_576
#: Policy and value network bounds.
MAX_LAYERS = 8
MAX_LAYER_SIZE = 4096

_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


def _fail(field: str, why: str) -> None:
    raise ConfigError(f"config field '{field}': {why}")


def _number(cfg: dict[str, Any], key: str, field: str, low: float, high: float, **kw: Any) -> None:
    """``cfg[key]`` through ``check_number``, replaced by the plain Python number it returns."""
    cfg[key] = check_number(cfg[key], f"config field '{field}'", low, high, **kw)


def _flag(cfg: dict[str, Any], key: str, field: str) -> None:
    value = cfg[key]
    if not isinstance(value, (bool, np.bool_)):
        _fail(field, f"must be true or false; got {value!r}")
    cfg[key] = bool(value)


def _merge(defaults: dict[str, Any], given: dict[str, Any], prefix: str) -> dict[str, Any]:
    out = copy.deepcopy(defaults)
    for key, value in given.items():
        name = f"{prefix}{key}"
        if key not in defaults:
            _fail(name, f"unknown key; allowed: {sorted(defaults)}")
        if isinstance(defaults[key], dict) and key not in ("env_kwargs", "eval_env_kwargs"):
            if not isinstance(value, dict):
                _fail(name, f"must be a mapping; got {value!r}")
            out[key] = _merge(defaults[key], value, f"{name}.")
        else:
            out[key] = copy.deepcopy(value)
    return out


def validate_config(config: dict[str, Any]) -> dict[str, Any]:
    """Fill defaults and check every field; returns the resolved config (plain Python types).

    Every number goes through ``rx150_env.errors.check_number`` (no bools, NaN, inf; NumPy
    scalars become Python numbers); sizes that multiply (``n_steps * n_envs``, the network)
    are bounded so that a huge value fails here, not as a ``MemoryError`` inside SB3.

    Raises:
        ConfigError: naming the first bad field and its allowed values.
    """
    if not isinstance(config, dict):
        raise ConfigError("a training config must be a mapping of the keys in DEFAULTS")
    cfg = _merge(DEFAULTS, config, "")
    check_run_name(cfg["name"])
    if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in ENV_SPECS:
        # Only registered ids: gym.make("module:Class") would import any module it names.
        _fail("env_id", f"must be one of {sorted(ENV_SPECS)}; got {cfg['env_id']!r}")
    if not isinstance(cfg["env_kwargs"], dict) or not all(
        isinstance(k, str) for k in cfg["env_kwargs"]
    ):
        _fail("env_kwargs", "must be a mapping of constructor keywords")
    if not isinstance(cfg["eval_env_kwargs"], dict) or not all(
        isinstance(k, str) for k in cfg["eval_env_kwargs"]
    ):
        _fail("eval_env_kwargs", "must be a mapping of constructor keywords")
    cur = cfg["curriculum"]
    if cur is not None:
        if not isinstance(cur, dict) or set(cur) != {"start", "end", "fraction"}:
            _fail("curriculum", f"must be null or a mapping {{start, end, fraction}}; got {cur!r}")
        if ENV_SPECS[cfg["env_id"]].task != "waypoints":
            _fail("curriculum", "lowers the Waypoints termination_error: needs a Waypoints env_id")
        for key in ("start", "end"):
            _number(cur, key, f"curriculum.{key}", 0, 1, low_open=True)
        _number(cur, "fraction", "curriculum.fraction", 0, 1, low_open=True)
        if cur["end"] > cur["start"]:
            _fail("curriculum.end", f"must be <= curriculum.start = {cur['start']}")
    _number(cfg, "n_envs", "n_envs", 1, 256, integer=True)
    check_choice(cfg["vec_env"], "config field 'vec_env'", ("dummy", "subproc", "batch"))
    if cfg["vec_env"] == "batch" and ENV_SPECS[cfg["env_id"]].vector_entry_point is None:
        batched = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
        _fail("vec_env", f"'batch' needs an env_id in {batched}")
    _number(cfg, "total_timesteps", "total_timesteps", 0, 1e10, integer=True, low_open=True)
    _number(cfg, "seed", "seed", 0, 999, integer=True)
    _number(cfg, "torch_threads", "torch_threads", 1, 64, integer=True)
    norm = cfg["normalize"]
    for key in ("obs", "reward"):
        _flag(norm, key, f"normalize.{key}")
    _number(norm, "clip_obs", "normalize.clip_obs", 0, 1e6, low_open=True)
    p = cfg["ppo"]
    _number(p, "learning_rate", "ppo.learning_rate", 0, 1, low_open=True)
    check_choice(p["lr_schedule"], "config field 'ppo.lr_schedule'", ("constant", "linear"))
    _number(p, "n_steps", "ppo.n_steps", 2, 1_000_000, integer=True)
    rollout = p["n_steps"] * cfg["n_envs"]
    if rollout > MAX_ROLLOUT_STEPS:
        _fail(
            "ppo.n_steps",
            f"n_steps * n_envs = {rollout} steps per rollout; the limit is "
            f"MAX_ROLLOUT_STEPS = {MAX_ROLLOUT_STEPS}",
        )
    _number(p, "batch_size", "ppo.batch_size", 2, MAX_ROLLOUT_STEPS, integer=True)
    if p["batch_size"] > rollout:
        _fail("ppo.batch_size", f"must be <= n_steps * n_envs = {rollout}")
    _number(p, "n_epochs", "ppo.n_epochs", 1, 1000, integer=True)
    for key in ("gamma", "gae_lambda"):
        _number(p, key, f"ppo.{key}", 0, 1, low_open=True)
    _number(p, "clip_range", "ppo.clip_range", 0, 10, low_open=True)
    for key in ("ent_coef", "vf_coef", "max_grad_norm"):
        _number(p, key, f"ppo.{key}", 0, 1e6)
    if p["target_kl"] is not None:
        _number(p, "target_kl", "ppo.target_kl", 0, 10, low_open=True)
    pk = cfg["policy_kwargs"]
    arch = pk["net_arch"]
    if not (isinstance(arch, list) and 1 <= len(arch) <= MAX_LAYERS):
        _fail("policy_kwargs.net_arch", f"must be a list of 1-{MAX_LAYERS} sizes; got {arch!r}")
    pk["net_arch"] = [
        check_number(
            n, f"config field 'policy_kwargs.net_arch[{i}]'", 1, MAX_LAYER_SIZE, integer=True
        )
        for i, n in enumerate(arch)
    ]
    check_choice(pk["activation_fn"], "config field 'policy_kwargs.activation_fn'", _ACTIVATIONS)
    _number(pk, "log_std_init", "policy_kwargs.log_std_init", -10, 2)
    _flag(pk, "ortho_init", "policy_kwargs.ortho_init")
    ev = cfg["eval"]
    _number(ev, "freq", "eval.freq", 0, 1e10, integer=True)
    _number(ev, "n_episodes", "eval.n_episodes", 1, 100_000, integer=True)
    _number(ev, "n_envs", "eval.n_envs", 1, 64, integer=True)
    _number(cfg, "checkpoint_freq", "checkpoint_freq", 0, 1e10, integer=True)
    # Building one env now turns bad env_kwargs into a clear error before any training.
    try:
        gym.make(cfg["env_id"], **cfg["env_kwargs"]).close()
    except (TypeError, ValueError) as exc:
        _fail("env_kwargs", str(exc))
    if cfg["eval_env_kwargs"]:
        try:
            gym.make(cfg["env_id"], **eval_kwargs(cfg)).close()
        except (TypeError, ValueError) as exc:
            _fail("eval_env_kwargs", str(exc))
    return cfg


def eval_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """The env keywords evaluation runs with: ``env_kwargs`` updated by ``eval_env_kwargs``."""
    return {**cfg["env_kwargs"], **cfg.get("eval_env_kwargs", {})}


def _waypoint_tasks(venv: Any) -> list[Any]:
    """The Waypoints task objects behind an SB3 vec env (batched: the one shared task)."""
    while hasattr(venv, "venv") and not hasattr(venv, "single_env"):
        venv = venv.venv  # VecNormalize and other wrappers
    if hasattr(venv, "single_env"):  # BatchVecEnv: its RX150VectorEnv
        return [venv.single_env.task]
    inner = getattr(venv, "venv", None)
    if inner is not None and hasattr(inner, "single_env"):
        return [inner.single_env.task]
    return [env.unwrapped.task for env in venv.envs]


def curriculum_bound(cur: dict[str, Any], steps: int, total: int) -> float:
    """The termination bound after ``steps`` of ``total``: geometric from start to end."""
    progress = min(steps / max(cur["fraction"] * total, 1.0), 1.0)
    return float(cur["start"] * (cur["end"] / cur["start"]) ** progress)


def _curriculum_callback(cur: dict[str, Any], total: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class TerminationCurriculum(BaseCallback):
        """Lowers the Waypoints ``termination_error`` of the training envs every rollout."""

        def _apply(self) -> None:
            bound = curriculum_bound(cur, int(self.model.num_timesteps), total)
            for task in _waypoint_tasks(self.training_env):
                task.set_termination_error(bound)
            self.logger.record("curriculum/termination_error", bound)

        def _on_training_start(self) -> None:
            self._apply()

        def _on_rollout_start(self) -> None:
            self._apply()

        def _on_step(self) -> bool:
            return True

    return TerminationCurriculum()


def load_config(path: str | Path) -> dict[str, Any]:
    """Read (``rx150_env.yaml_io``) and validate a YAML training config (module docstring)."""
    data = load_yaml(path, "config file", MAX_CONFIG_BYTES)
    # An empty file means all defaults; any other non-mapping is an error (validate_config).
    return validate_config({} if data is None else data)


class EpisodeScoreInfo(gym.Wrapper):
    """Copies the Waypoints env's ``info["episode_score"]`` fields to top-level ``score_*`` keys
    on the final step, so SB3's ``Monitor(info_keywords=...)`` can log them."""

    FIELDS = ("rms_error_m", "max_error_m", "waypoints_reached", "lag_s")

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        score = info.get("episode_score")
        if score is not None:
            info.update({f"score_{k}": score[k] for k in self.FIELDS})
        elif terminated or truncated:
            info.update({f"score_{k}": float("nan") for k in self.FIELDS})
            info.setdefault("is_success", False)
        return obs, reward, terminated, truncated, info


def is_waypoints(env_id: str) -> bool:
    """True for the waypoint-tracking ids (plain and residual): the registry's task."""
    return ENV_SPECS[env_id].task == "waypoints"


def monitor_keywords(env_id: str) -> tuple[str, ...]:
    """The info keys ``Monitor`` records at the end of each episode for this env id."""
    if is_waypoints(env_id):
        return ("is_success", *(f"score_{k}" for k in EpisodeScoreInfo.FIELDS))
    return ("is_success", "distance")


def make_env_fn(
    env_id: str,
    env_kwargs: dict[str, Any],
    monitor_file: str | None = None,
    append: bool = False,
):
    """A picklable factory for SB3 vec envs: the env, score flattening, and ``Monitor``
    (``append``: continue an existing monitor file, as a resumed run does)."""

    def _make() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = gym.make(env_id, **env_kwargs)
        if is_waypoints(env_id):
            env = EpisodeScoreInfo(env)
        return Monitor(
            env,
            monitor_file,
            info_keywords=monitor_keywords(env_id),
            override_existing=not append,
        )

    return _make


def make_vec_env(
    cfg: dict[str, Any],
    n: int,
    seed: int,
    monitor_dir: Path | None,
    append: bool = False,
    nthread: int | None = None,
):
    """The SB3 vec env of a validated config: ``n`` envs (or one batched env of ``n`` worlds
    with ``vec_env: batch``) seeded from ``seed``, with monitors in ``monitor_dir``."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    if cfg["vec_env"] == "batch":  # all worlds in one batched env (rx150_env.rl.sb3_vec)
        from rx150_env.rl.sb3_vec import make_batch_vec_env

        return make_batch_vec_env(
            cfg["env_id"],
            cfg["env_kwargs"],
            n,
            seed,
            info_keywords=monitor_keywords(cfg["env_id"]),
            flatten_score=is_waypoints(cfg["env_id"]),
            monitor_file=None if monitor_dir is None else str(monitor_dir / "batch"),
            append=append,
            nthread=nthread,
        )
    fns = [
        make_env_fn(
            cfg["env_id"],
            cfg["env_kwargs"],
            None if monitor_dir is None else str(monitor_dir / f"env{i}"),
            append,
        )
        for i in range(n)
    ]
    if cfg["vec_env"] == "subproc" and n > 1:
        venv = _subproc_ignoring_ctrl_c(fns)
    else:
        venv = DummyVecEnv(fns)
    venv.seed(seed)
    return venv


def _subproc_ignoring_ctrl_c(fns: list[Any]) -> Any:
    """A ``SubprocVecEnv`` whose workers ignore SIGINT (they inherit the ignored disposition):
    Ctrl-C then stops only the main process, which saves the run and closes the workers,
    instead of every worker dying with its own traceback."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if threading.current_thread() is not threading.main_thread():
        return SubprocVecEnv(fns, start_method="spawn")
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return SubprocVecEnv(fns, start_method="spawn")
    finally:
        signal.signal(signal.SIGINT, previous)


def _seeded_eval_callback(eval_seed: int, **kwargs: Any):
    from stable_baselines3.common.callbacks import EvalCallback

    class SeededEvalCallback(EvalCallback):
        """EvalCallback that reseeds its envs before every evaluation, so every evaluation
        runs the same held-out episodes and the curve compares like with like."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(eval_seed)
            return super()._on_step()

    return SeededEvalCallback(**kwargs)


def _after_eval(on_evaluation: Callable[[dict[str, Any]], None]):
    """An SB3 callback for ``EvalCallback(callback_after_eval=...)`` that hands the figures of
    the evaluation just done to ``on_evaluation``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class AfterEval(BaseCallback):
        def _on_step(self) -> bool:
            ev = self.parent  # the EvalCallback
            successes = ev.evaluations_successes[-1] if ev.evaluations_successes else None
            on_evaluation(
                {
                    "timesteps": int(self.num_timesteps),
                    "mean_reward": float(ev.last_mean_reward),
                    "success_rate": float(np.mean(successes)) if successes else None,
                }
            )
            return True

    return AfterEval()


def _checkpoint_callback(freq: int, folder: Path, run_id: str):
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        """SB3's CheckpointCallback, with the statistics in the safe ``.npz`` format."""

        def _on_step(self) -> bool:
            if self.n_calls % freq == 0:
                _save_model_and_stats(
                    self.model,
                    folder / f"model_{self.num_timesteps}_steps.zip",
                    folder / f"model_vecnormalize_{self.num_timesteps}_steps.npz",
                    run_id,
                )
            return True

    return Checkpoint()


class TrainingInterrupted(RX150Error):
    """Training stopped on Ctrl-C; the latest model and statistics were saved.

    Attributes:
        run: The run folder.
        timesteps: Environment steps done.
    """

    def __init__(self, run: Path, timesteps: int) -> None:
        self.run, self.timesteps = run, timesteps
        super().__init__(
            f"interrupted after {timesteps} steps; saved {run / MODEL_FILE} and "
            f"{run / STATS_FILE}; continue with: rx150 train --resume {run}"
        )


def _save_model_and_stats(model: Any, model_path: Path, stats_path: Path, run_id: str) -> None:
    model.run_id = run_id  # stored in model.zip's data, so the files of a run can be matched
    model_path.parent.mkdir(parents=True, exist_ok=True)
    model.save(model_path)
    save_normalization(model.get_vec_normalize_env(), stats_path, run_id)


def _learning_rate(p: dict[str, Any]):
    lr0 = p["learning_rate"]
    return (lambda f: lr0 * f) if p["lr_schedule"] == "linear" else lr0


def _policy_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    import torch

    pk = dict(cfg["policy_kwargs"])
    pk["net_arch"] = list(pk["net_arch"])
    pk["activation_fn"] = {
        "tanh": torch.nn.Tanh,
        "relu": torch.nn.ReLU,
        "elu": torch.nn.ELU,
        "leaky_relu": torch.nn.LeakyReLU,
    }[pk["activation_fn"]]
    return pk


def model_overrides(cfg: dict[str, Any], venv: Any) -> dict[str, Any]:
    """A replacement, rebuilt from the validated config and the env, for every entry of an SB3
    PPO ``model.zip`` that SB3 stores as a cloudpickle (``runs.load_ppo`` refuses any other).

    The buffers of a rollout in progress (``_last_obs`` and friends) become ``None``: SB3
    resets the env before it trains again.
    """
    from stable_baselines3.common.policies import ActorCriticPolicy, MultiInputActorCriticPolicy

    lr = _learning_rate(cfg["ppo"])
    dict_obs = isinstance(venv.observation_space, gym.spaces.Dict)
    return {
        "policy_class": MultiInputActorCriticPolicy if dict_obs else ActorCriticPolicy,
        "policy_kwargs": _policy_kwargs(cfg),
        "learning_rate": lr,
        # SB3 rebuilds lr_schedule from learning_rate on load; any callable will do here.
        "lr_schedule": lr if callable(lr) else (lambda _: lr),
        "clip_range": cfg["ppo"]["clip_range"],
        "clip_range_vf": None,
        "observation_space": venv.observation_space,
        "action_space": venv.action_space,
        "rollout_buffer_class": None,
        "rollout_buffer_kwargs": {},
        "action_noise": None,
        "_last_obs": None,
        "_last_episode_starts": None,
        "_last_original_obs": None,
        "ep_info_buffer": None,
        "ep_success_buffer": None,
    }


def _check_out_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file, not a folder")


def _prepare_new_run(run: Path, overwrite: bool) -> Path | None:
    """Refuse an existing run folder unless ``overwrite``; with it, set the earlier run aside.

    Nothing is deleted before its replacement exists: the earlier run is renamed to a hidden
    sibling (returned), which ``train`` deletes once the new run has saved a model, and puts
    back if the new run fails before that.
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


def _has_saved_model(run: Path) -> bool:
    """Whether a run folder holds a model to continue from (model.zip or a checkpoint)."""
    return (run / MODEL_FILE).is_file() or any((run / "checkpoints").glob("model_*_steps.zip"))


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


#: env_kwargs that may name a file: the run's config.yaml embeds the file's content instead.
FILE_KWARGS = ("randomize", "model_params")


def embed_inputs(cfg: dict[str, Any]) -> dict[str, Any]:
    """``cfg`` with every input file its ``env_kwargs`` name embedded (a run holds all it needs).

    ``randomize: FILE.yaml`` becomes the recipe mapping the file holds (``"default"`` and
    mappings stay as they are), ``model_params: params.yaml`` the file's ``params`` mapping.
    A run's ``config.yaml`` so evaluates the same from any folder, whatever later happens to
    the files.
    """
    from rx150_env.sim.params import load_params
    from rx150_env.sim.randomization import MAX_RECIPE_BYTES

    kwargs = dict(cfg["env_kwargs"])
    recipe = kwargs.get("randomize")
    if isinstance(recipe, (str, Path)) and recipe != "default":
        data = load_yaml(recipe, "randomize recipe", MAX_RECIPE_BYTES)
        kwargs["randomize"] = dict(data) if isinstance(data, dict) else {}
    params = kwargs.get("model_params")
    if isinstance(params, (str, Path)):
        kwargs["model_params"] = load_params(params).params.to_dict()
    return {**cfg, "env_kwargs": kwargs}


def train(
    cfg: dict[str, Any],
    out_dir: str | Path = "runs",
    progress_bar: bool = True,
    verbose: int = 0,
    *,
    overwrite: bool = False,
    init_from: str | Path | None = None,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    """Train PPO as configured; returns the run directory ``out_dir/<name>``.

    With ``init_from`` (a run folder) training starts from that run's policy weights,
    optimiser state and normalisation statistics instead of from scratch (fine-tuning); the
    config's schedule, env keywords and budget apply. Loading is safe: the statistics from
    ``vecnormalize.npz``, the weights through SB3's ``set_parameters`` (tensors only). Both runs
    need the same observation layout and network; ``finetune.json`` records where it started.

    Writes ``model.zip``, ``vecnormalize.npz``, ``config.yaml`` (resolved), ``eval.json``
    (the evaluation curve and the final figures), ``evaluations.npz``, monitor CSVs,
    checkpoints and TensorBoard events, every file stamped with one new run id.

    Args:
        cfg: A config (validated here).
        out_dir: Parent folder of the run folder.
        progress_bar: SB3's progress bar.
        verbose: SB3 verbosity.
        overwrite: Replace an existing run folder of the same name (else it is refused).
        init_from: A run folder to start from (fine-tuning), or None (from scratch).
        on_evaluation: Called after every evaluation during training with
            ``{"timesteps", "mean_reward", "success_rate"}`` (``rx150 sweep`` reports it to
            Ray Tune); the success rate is None for an env without ``is_success``.
        physics_threads: Threads of the batched physics (``vec_env: batch``; default: the
            usable cores). Results do not depend on it; ``rx150 sweep`` gives each trial
            ``torch_threads``, so concurrent trials do not oversubscribe the cores.

    Raises:
        ConfigError: a bad config, ``out_dir`` a file, or an existing run folder.
        LoadError: ``init_from`` is not a run folder.
        TrainingInterrupted: on Ctrl-C, after saving the latest model and statistics.
    """
    cfg = validate_config(cfg)
    init = None if init_from is None else Path(init_from)
    if init is not None:
        check_init_from(init, cfg)
    out = Path(out_dir)
    _check_out_dir(out)
    run = out / cfg["name"]
    cfg = embed_inputs(cfg)  # reads the input files before anything is moved
    aside = _prepare_new_run(run, overwrite)
    read_from = init
    if init is not None and aside is not None and init.resolve() == run.resolve():
        read_from = aside  # fine-tuning the run that --overwrite replaces: read it where it is
    try:
        run_id = new_run_id()
        run.mkdir(parents=True, exist_ok=True)
        write_atomic(run / CONFIG_FILE, yaml.safe_dump({**cfg, "run_id": run_id}, sort_keys=False))
        if init is not None:
            write_json(run / FINETUNE_FILE, {"init_from": str(init)})
        result = _learn(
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
        _drop(aside)
        raise
    except BaseException:
        if _has_saved_model(run):
            _drop(aside)  # a checkpoint exists: the new run can be resumed
        else:  # nothing of the new run to keep: leave the folder as it was
            shutil.rmtree(run, ignore_errors=True)
            if aside is not None:
                aside.rename(run)
        raise
    _drop(aside)
    return result


def _drop(aside: Path | None) -> None:
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def resume(
    run_dir: str | Path,
    progress_bar: bool = True,
    verbose: int = 0,
    *,
    trust_pickle: bool = False,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    """Continue an interrupted run from its latest save (model.zip or checkpoint), with the
    config it was started with, up to its ``total_timesteps`` (``on_evaluation`` and
    ``physics_threads`` as in ``train``).

    Raises:
        LoadError: not a run, files of different runs, or nothing to resume from.
        ConfigError: the run is already complete.
        TrainingInterrupted: on Ctrl-C again.
    """
    run = Path(run_dir)
    if not (run / CONFIG_FILE).is_file():
        raise LoadError(f"{run} is not a training run: {CONFIG_FILE} is missing")
    cfg, run_id = read_run_config(run)
    summary = _read_summary(run)  # {} when the run was killed before writing it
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
    return _learn(
        run,
        cfg,
        run_id,
        (model_path, stats_path, trust_pickle),
        progress_bar,
        verbose,
        on_evaluation=on_evaluation,
        physics_threads=physics_threads,
    )


def _saved_steps(model_zip: Path) -> int:
    steps = read_model_data(model_zip).get("num_timesteps")
    return steps if isinstance(steps, int) and not isinstance(steps, bool) else 0


def _read_summary(run: Path) -> dict[str, Any]:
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


def _learn(
    run: Path,
    cfg: dict[str, Any],
    run_id: str | None,
    resume_from: tuple[Path, Path, bool] | None,
    progress_bar: bool,
    verbose: int,
    init_from: Path | None = None,
    on_evaluation: Callable[[dict[str, Any]], None] | None = None,
    physics_threads: int | None = None,
) -> Path:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(cfg["torch_threads"])
    seed = cfg["seed"]
    n_envs = cfg["n_envs"]
    norm = cfg["normalize"]
    p = dict(cfg["ppo"])
    run_id = run_id or new_run_id()

    (run / "monitor").mkdir(exist_ok=True)
    base = make_vec_env(
        cfg,
        n_envs,
        seed * 1000,
        run / "monitor",
        append=resume_from is not None,
        nthread=physics_threads,
    )
    eval_cfg = {**cfg, "env_kwargs": eval_kwargs(cfg)}
    eval_env = VecNormalize(
        make_vec_env(
            eval_cfg, cfg["eval"]["n_envs"], EVAL_SEED_BASE, None, nthread=physics_threads
        ),
        training=False,
        norm_obs=norm["obs"],
        norm_reward=False,
        clip_obs=norm["clip_obs"],
    )
    try:
        if resume_from is None:
            if init_from is None:
                venv = VecNormalize(
                    base,
                    norm_obs=norm["obs"],
                    norm_reward=norm["reward"],
                    clip_obs=norm["clip_obs"],
                    gamma=p["gamma"],
                )
            else:  # the statistics carry on from the initial run (and keep adapting)
                venv = load_normalization(init_from / STATS_FILE, base)
                venv.training, venv.norm_reward = True, norm["reward"]
            p.pop("learning_rate")
            p.pop("lr_schedule")
            policy = (
                "MultiInputPolicy"
                if isinstance(venv.observation_space, gym.spaces.Dict)
                else "MlpPolicy"
            )
            model = PPO(
                policy,
                venv,
                learning_rate=_learning_rate(cfg["ppo"]),
                policy_kwargs=_policy_kwargs(cfg),
                seed=seed,
                tensorboard_log=str(run / "tb"),
                verbose=verbose,
                device="cpu",
                **p,
            )
            if init_from is not None:
                try:
                    model.set_parameters(
                        str(init_from / MODEL_FILE), exact_match=True, device="cpu"
                    )
                except (RuntimeError, ValueError, KeyError) as exc:
                    line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
                    raise LoadError(
                        f"--init-from {str(init_from)!r}: its weights do not fit the config's "
                        f"network ({line})"
                    ) from None
        else:
            model_path, stats_path, trust_pickle = resume_from
            if stats_path.is_file():
                venv = load_normalization(stats_path, base)
            else:
                venv = load_legacy_normalization(stats_path.with_suffix(".pkl"), base, trust_pickle)
            venv.training = True
            venv.norm_reward = norm["reward"]
            model = load_ppo(model_path, venv, model_overrides(cfg, venv))
            model.tensorboard_log = str(run / "tb")
        model.run_id = run_id
        # PPO(seed=...) reseeds the env with seed + i; restore the documented seed * 1000 + i so
        # that runs with neighbouring seeds never share reset seeds (applied at the next reset).
        venv.seed(seed * 1000)
        per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731  SB3 counts calls
        callbacks = []
        if cfg["eval"]["freq"] > 0:
            eval_cb = _seeded_eval_callback(
                EVAL_SEED_BASE,
                eval_env=eval_env,
                n_eval_episodes=cfg["eval"]["n_episodes"],
                eval_freq=per_env(cfg["eval"]["freq"]),
                log_path=str(run),
                best_model_save_path=str(run / "best"),
                deterministic=True,
                verbose=0,
                callback_after_eval=None if on_evaluation is None else _after_eval(on_evaluation),
            )
            if resume_from is not None:
                _continue_curve(eval_cb, run / "evaluations.npz")
            callbacks.append(eval_cb)
        if cfg["curriculum"] is not None:
            callbacks.append(_curriculum_callback(cfg["curriculum"], cfg["total_timesteps"]))
        if cfg["checkpoint_freq"] > 0:
            callbacks.append(
                _checkpoint_callback(per_env(cfg["checkpoint_freq"]), run / "checkpoints", run_id)
            )
        done_before = model.num_timesteps
        start = time.perf_counter()
        elapsed = lambda: time.perf_counter() - start  # noqa: E731
        try:
            model.learn(
                cfg["total_timesteps"] - done_before,
                callback=CallbackList(callbacks),
                progress_bar=progress_bar,
                tb_log_name="ppo",
                reset_num_timesteps=resume_from is None,
            )
        except (KeyboardInterrupt, EOFError, BrokenPipeError, ConnectionResetError):
            # Ctrl-C reaches the subprocess workers too; the main process may see them exit
            # (EOFError) before its own KeyboardInterrupt. Either way: save, then say where.
            _finish(run, cfg, model, run_id, elapsed(), done_before, "interrupted")
            raise TrainingInterrupted(run, int(model.num_timesteps)) from None
        _finish(run, cfg, model, run_id, elapsed(), done_before, "complete")
    except BaseException:
        for env in (base, eval_env):
            _close_env(env, force=True)
        raise
    for env in (base, eval_env):
        _close_env(env, force=False)
    return run


def _close_env(env: Any, force: bool) -> None:
    """Close a vec env. ``force`` (after Ctrl-C): terminate subprocess workers instead, since
    an interrupted ``step_wait`` leaves some replies read and others not, and SB3's graceful
    close would then wait forever for replies that never come."""
    inner = getattr(env, "venv", env)  # VecNormalize wraps the vec env
    processes = getattr(inner, "processes", None)
    if force and processes:
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(timeout=10)
        inner.closed = True
        return
    try:
        env.close()
    except (EOFError, OSError):  # workers already gone
        pass


def _continue_curve(eval_cb: Any, npz: Path) -> None:
    """Start a resumed EvalCallback from the curve saved so far (it would overwrite it)."""
    if not npz.is_file():
        return
    with np.load(npz, allow_pickle=False) as data:
        eval_cb.evaluations_timesteps = data["timesteps"].tolist()
        eval_cb.evaluations_results = data["results"].tolist()
        eval_cb.evaluations_length = data["ep_lengths"].tolist()
        if "successes" in data:
            eval_cb.evaluations_successes = data["successes"].tolist()


def _finish(
    run: Path,
    cfg: dict[str, Any],
    model: Any,
    run_id: str,
    wall: float,
    done_before: int,
    status: str,
) -> None:
    """Save model.zip, the statistics and eval.json (with ``status``)."""
    _save_model_and_stats(model, run / MODEL_FILE, run / STATS_FILE, run_id)
    steps = int(model.num_timesteps) - done_before
    summary: dict[str, Any] = {
        "run_id": run_id,
        "status": status,
        "env_id": cfg["env_id"],
        "seed": cfg["seed"],
        "total_timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "fps": round(steps / wall, 1) if wall > 0 else 0.0,
        "eval_seed_base": EVAL_SEED_BASE,
    }
    npz = run / "evaluations.npz"
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as data:
            summary["curve"] = {
                "timesteps": data["timesteps"].tolist(),
                "mean_reward": data["results"].mean(axis=1).tolist(),
                "success_rate": data["successes"].mean(axis=1).tolist()
                if "successes" in data and data["successes"].size
                else [],
            }
    write_json(run / EVAL_FILE, summary)
    best = run / "best"
    if best.is_dir() and not any(best.iterdir()):  # no evaluation ran: no best model either
        best.rmdir()


def read_run_config(run_dir: str | Path) -> tuple[dict[str, Any], str | None]:
    """A run folder's ``config.yaml``, validated like a training config: ``(config, run_id)``.

    Raises:
        LoadError: unreadable, unsafe, or invalid (the message names the file and the field).
    """
    path = Path(run_dir) / CONFIG_FILE
    data = load_yaml(path, "run config", MAX_CONFIG_BYTES)
    if not isinstance(data, dict):
        raise LoadError(f"{path}: a run config must be a mapping of the keys in DEFAULTS")
    data = dict(data)
    run_id = data.pop("run_id", None)
    if run_id is not None and not isinstance(run_id, str):
        raise LoadError(f"{path}: run_id must be a string; got {run_id!r}")
    try:
        return validate_config(data), run_id
    except ConfigError as exc:
        raise LoadError(f"{path}: {exc}") from None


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
    # Evaluation keywords first (a run trained with RSI or early termination is evaluated
    # without them), then the caller's.
    base = dict(cfg["env_kwargs"])
    overrides = {**cfg["eval_env_kwargs"], **(env_kwargs or {})}
    if nominal:
        for key in NOMINAL_DROPS:
            base.pop(key, None)
            overrides.pop(key, None)
    if overrides or base != cfg["env_kwargs"]:
        try:
            cfg = validate_config(
                {**cfg, "env_kwargs": {**base, **overrides}, "eval_env_kwargs": {}}
            )
        except ConfigError as exc:
            raise LoadError(f"env_kwargs for {run}: {exc}") from None
    cfg = {**cfg, "vec_env": "dummy"}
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
        ids[EVAL_FILE] = _read_summary(run).get("run_id")
    # A legacy pickle carries no id (it predates them); it is read only with trust_pickle.
    check_same_run(run, ids)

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
