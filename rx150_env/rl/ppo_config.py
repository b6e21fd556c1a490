"""The PPO training config: its schema, defaults, validation, and the run's resolved copy.

``validate_config`` checks a config completely (unknown keys, types, ranges, env id, a test
build of the env) before anything is built, through the package's one config grammar
(``rx150_env.errors``: ``fill_defaults`` then a rule per dotted key in ``RULES``), and returns
it resolved (plain Python types); ``load_config`` reads it from YAML and ``read_run_config``
reads a run's own ``config.yaml`` back the same way. ``embed_inputs`` puts the input files the
env keywords name into the config, so a run holds all it needs.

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

from pathlib import Path
from typing import Any

import gymnasium as gym

from rx150_env.errors import (
    Choice,
    ConfigError,
    Flag,
    Keywords,
    LoadError,
    Number,
    Sizes,
    check_fields,
    fail,
    fill_defaults,
)
from rx150_env.registration import ENV_SPECS
from rx150_env.rl.runs import CONFIG_FILE, check_run_name
from rx150_env.rl.seeds import TEST_SEED_BASE, VALIDATION_SEED_BASE
from rx150_env.yaml_io import load_yaml

__all__ = [
    "DEFAULTS",
    "RULES",
    "EVAL_SEED_BASE",
    "TEST_SEED_BASE",
    "MAX_CONFIG_BYTES",
    "MAX_ROLLOUT_STEPS",
    "MAX_LAYERS",
    "MAX_LAYER_SIZE",
    "ACTIVATIONS",
    "FILE_KWARGS",
    "validate_config",
    "load_config",
    "read_run_config",
    "eval_kwargs",
    "embed_inputs",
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

ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")

#: The grammar of the plain fields (dotted key -> rule), checked in this order after the
#: defaults are filled in; the fields that depend on others are checked in ``validate_config``.
RULES: dict[str, Any] = {
    "env_kwargs": Keywords(),
    "eval_env_kwargs": Keywords(),
    "n_envs": Number(1, 256, integer=True),
    "vec_env": Choice(("dummy", "subproc", "batch")),
    "total_timesteps": Number(0, 1e10, integer=True, low_open=True),
    "seed": Number(0, 999, integer=True),
    "torch_threads": Number(1, 64, integer=True),
    "normalize.obs": Flag(),
    "normalize.reward": Flag(),
    "normalize.clip_obs": Number(0, 1e6, low_open=True),
    "ppo.learning_rate": Number(0, 1, low_open=True),
    "ppo.lr_schedule": Choice(("constant", "linear")),
    "ppo.n_steps": Number(2, 1_000_000, integer=True),
    "ppo.batch_size": Number(2, MAX_ROLLOUT_STEPS, integer=True),
    "ppo.n_epochs": Number(1, 1000, integer=True),
    "ppo.gamma": Number(0, 1, low_open=True),
    "ppo.gae_lambda": Number(0, 1, low_open=True),
    "ppo.clip_range": Number(0, 10, low_open=True),
    "ppo.ent_coef": Number(0, 1e6),
    "ppo.vf_coef": Number(0, 1e6),
    "ppo.max_grad_norm": Number(0, 1e6),
    "ppo.target_kl": Number(0, 10, low_open=True, nullable=True),
    "policy_kwargs.net_arch": Sizes(MAX_LAYERS, MAX_LAYER_SIZE),
    "policy_kwargs.activation_fn": Choice(ACTIVATIONS),
    "policy_kwargs.log_std_init": Number(-10, 2),
    "policy_kwargs.ortho_init": Flag(),
    "eval.freq": Number(0, 1e10, integer=True),
    "eval.n_episodes": Number(1, 100_000, integer=True),
    "eval.n_envs": Number(1, 64, integer=True),
    "checkpoint_freq": Number(0, 1e10, integer=True),
}
#: The curriculum's fields, when it is given.
CURRICULUM_RULES: dict[str, Any] = {
    "curriculum.start": Number(0, 1, low_open=True),
    "curriculum.end": Number(0, 1, low_open=True),
    "curriculum.fraction": Number(0, 1, low_open=True),
}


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
    cfg = fill_defaults(
        config, DEFAULTS, "a training config", free=("env_kwargs", "eval_env_kwargs")
    )
    check_run_name(cfg["name"])
    if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in ENV_SPECS:
        # Only registered ids: gym.make("module:Class") would import any module it names.
        fail("env_id", f"must be one of {sorted(ENV_SPECS)}; got {cfg['env_id']!r}")
    _check_curriculum(cfg)
    check_fields(cfg, RULES)
    if cfg["vec_env"] == "batch" and ENV_SPECS[cfg["env_id"]].vector_entry_point is None:
        batched = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
        fail("vec_env", f"'batch' needs an env_id in {batched}")
    p = cfg["ppo"]
    rollout = p["n_steps"] * cfg["n_envs"]
    if rollout > MAX_ROLLOUT_STEPS:
        fail(
            "ppo.n_steps",
            f"n_steps * n_envs = {rollout} steps per rollout; the limit is "
            f"MAX_ROLLOUT_STEPS = {MAX_ROLLOUT_STEPS}",
        )
    if p["batch_size"] > rollout:
        fail("ppo.batch_size", f"must be <= n_steps * n_envs = {rollout}")
    # Building one env now turns bad env_kwargs into a clear error before any training.
    try:
        gym.make(cfg["env_id"], **cfg["env_kwargs"]).close()
    except (TypeError, ValueError) as exc:
        fail("env_kwargs", str(exc))
    if cfg["eval_env_kwargs"]:
        try:
            gym.make(cfg["env_id"], **eval_kwargs(cfg)).close()
        except (TypeError, ValueError) as exc:
            fail("eval_env_kwargs", str(exc))
    return cfg


def _check_curriculum(cfg: dict[str, Any]) -> None:
    cur = cfg["curriculum"]
    if cur is None:
        return
    if not isinstance(cur, dict) or set(cur) != {"start", "end", "fraction"}:
        fail("curriculum", f"must be null or a mapping {{start, end, fraction}}; got {cur!r}")
    if ENV_SPECS[cfg["env_id"]].task != "waypoints":
        fail("curriculum", "lowers the Waypoints termination_error: needs a Waypoints env_id")
    check_fields(cfg, CURRICULUM_RULES)
    if cur["end"] > cur["start"]:
        fail("curriculum.end", f"must be <= curriculum.start = {cur['start']}")


def eval_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """The env keywords evaluation runs with: ``env_kwargs`` updated by ``eval_env_kwargs``."""
    return {**cfg["env_kwargs"], **cfg.get("eval_env_kwargs", {})}


def load_config(path: str | Path) -> dict[str, Any]:
    """Read (``rx150_env.yaml_io``) and validate a YAML training config (module docstring)."""
    data = load_yaml(path, "config file", MAX_CONFIG_BYTES)
    # An empty file means all defaults; any other non-mapping is an error (validate_config).
    return validate_config({} if data is None else data)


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
