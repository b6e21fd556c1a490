"""The off-policy (TQC + HER) config: its defaults, its grammar and its validation.

``validate_offpolicy_config`` checks a config (``configs/tqc_her_pickplace.yaml``) completely
before anything trains, through the package's one config grammar (``rx150_env.errors``:
``fill_defaults``, then a rule per dotted key in ``OFFPOLICY_RULES``, then the fields that
depend on each other), every bad field named with its allowed range; ``load_offpolicy_config``
reads one from YAML. ``update_to_data_ratio`` is the gradient steps per env step it makes.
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
    Number,
    Sizes,
    check_fields,
    check_number,
    fail,
    fill_defaults,
)
from rx150_env.registration import ENV_SPECS
from rx150_env.yaml_io import load_yaml

__all__ = [
    "OFFPOLICY_DEFAULTS",
    "OFFPOLICY_RULES",
    "MAX_OFFPOLICY_CONFIG_BYTES",
    "MAX_UTD_RATIO",
    "validate_offpolicy_config",
    "load_offpolicy_config",
    "update_to_data_ratio",
]

#: Largest off-policy config file read (bytes).
MAX_OFFPOLICY_CONFIG_BYTES = 1 << 20

#: Every key of an off-policy config with its default (RL Zoo's FetchPickAndPlace TQC + HER
#: settings where they apply: gamma 0.95, tau 0.05, 4 'future' goals; sizes per throughput).
OFFPOLICY_DEFAULTS: dict[str, Any] = {
    "name": "tqc_her_pickplace",
    "algorithm": "tqc",
    "env_id": "RX150PickPlace-v0",
    "env_kwargs": {"action_mode": "cartesian"},
    "seed": 0,
    "total_timesteps": 100_000,
    "max_minutes": 60.0,
    "torch_threads": 1,
    "vec_env": "dummy",
    "n_envs": 1,
    "physics_threads": None,
    "utd_ratio": None,
    "tqc": {
        "learning_rate": 0.001,
        "buffer_size": 1_000_000,
        "batch_size": 256,
        "gamma": 0.95,
        "tau": 0.05,
        "learning_starts": 1000,
        "train_freq": 1,
        "gradient_steps": 1,
        "n_quantiles": 25,
        "top_quantiles_to_drop_per_net": 2,
        "n_critics": 2,
        "ent_coef": "auto",
    },
    "her": {"n_sampled_goal": 4, "goal_selection_strategy": "future"},
    "net_arch": [256, 256],
    "critic_layer_norm": True,
    "normalize_obs": True,
    "grasp_yaw_features": True,
    "demos": {"episodes": 100, "fraction": 0.5},
    "bc": {
        "epochs": 0,
        "dagger_rounds": 0,
        "dagger_episodes": 50,
        "batch_size": 256,
        "learning_rate": 0.001,
    },
    "actor_warmup": 0,
    "eval": {"freq": 5000, "n_episodes": 20},
    # The scripted Cartesian expert that demonstrates and labels (CartesianPickPlaceExpert).
    "expert": {"yaw_branch": "wrap"},
}

#: The grammar of the plain fields (dotted key -> rule), checked in this order after the
#: defaults are filled in; the fields that depend on others are checked after them.
OFFPOLICY_RULES: dict[str, Any] = {
    "algorithm": Choice(("tqc",)),
    "env_kwargs": Keywords(),
    "seed": Number(0, 2**31 - 1, integer=True),
    "total_timesteps": Number(1, 10**9, integer=True),
    "max_minutes": Number(0.1, 10_000),
    "torch_threads": Number(1, 64, integer=True),
    "n_envs": Number(1, 16384, integer=True),
    "tqc.learning_rate": Number(1e-6, 1.0),
    "tqc.buffer_size": Number(1000, 10**8, integer=True),
    "tqc.batch_size": Number(2, 65536, integer=True),
    "tqc.gamma": Number(0.0, 1.0),
    "tqc.tau": Number(0.0, 1.0),
    "tqc.learning_starts": Number(0, 10**7, integer=True),
    "tqc.train_freq": Number(1, 10**4, integer=True),
    "tqc.gradient_steps": Number(1, 10**4, integer=True),
    "tqc.n_quantiles": Number(1, 200, integer=True),
    "tqc.top_quantiles_to_drop_per_net": Number(0, 199, integer=True),
    "tqc.n_critics": Number(1, 10, integer=True),
    "her.n_sampled_goal": Number(1, 64, integer=True),
    "her.goal_selection_strategy": Choice(("future", "final", "episode")),
    "demos.episodes": Number(0, 10**4, integer=True),
    "demos.fraction": Number(0.0, 1.0),
    "bc.epochs": Number(0, 10**4, integer=True),
    "bc.dagger_rounds": Number(0, 100, integer=True),
    "bc.dagger_episodes": Number(1, 10**4, integer=True),
    "bc.batch_size": Number(1, 65536, integer=True),
    "bc.learning_rate": Number(1e-7, 1.0),
    "actor_warmup": Number(0, 10**8, integer=True),
    "eval.freq": Number(1, 10**8, integer=True),
    "eval.n_episodes": Number(1, 10**4, integer=True),
    "net_arch": Sizes(8, 4096),
    "critic_layer_norm": Flag(),
    "normalize_obs": Flag(),
    "grasp_yaw_features": Flag(),
    "vec_env": Choice(("dummy", "batch")),
    "expert.yaw_branch": Choice(("wrap", "nearest")),
}


def validate_offpolicy_config(config: Any) -> dict[str, Any]:
    """Fill defaults and check every field; returns the resolved config.

    Raises:
        ConfigError: naming the first bad field and its allowed values.
    """
    if not isinstance(config, dict):
        raise ConfigError(
            "an off-policy config must be a mapping of the keys in OFFPOLICY_DEFAULTS"
        )
    cfg = fill_defaults(config, OFFPOLICY_DEFAULTS, "an off-policy config", free=("env_kwargs",))
    if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in ENV_SPECS:
        fail("env_id", f"must be one of {sorted(ENV_SPECS)}; got {cfg['env_id']!r}")
    if not isinstance(cfg["name"], str) or not cfg["name"]:
        fail("name", f"must be a non-empty string; got {cfg['name']!r}")
    check_fields(cfg, OFFPOLICY_RULES)
    t = cfg["tqc"]
    if t["top_quantiles_to_drop_per_net"] >= t["n_quantiles"]:
        fail(
            "tqc.top_quantiles_to_drop_per_net",
            f"must be below tqc.n_quantiles = {t['n_quantiles']}",
        )
    t["ent_coef"] = _entropy_coefficient(t["ent_coef"])
    _check_collection(cfg, config)
    _check_demonstrations(cfg)
    try:
        gym.make(cfg["env_id"], **cfg["env_kwargs"]).close()
    except (TypeError, ValueError) as exc:
        fail("env_kwargs", str(exc))
    return cfg


def _entropy_coefficient(ent: Any) -> Any:
    """``tqc.ent_coef``: ``auto``, ``auto_X`` (X > 0: the initial value) or a number."""
    if not (isinstance(ent, str) and (ent == "auto" or ent.startswith("auto_"))):
        return check_number(ent, "config field 'tqc.ent_coef'", 0.0, 10.0)
    if ent != "auto":
        try:
            initial = float(ent[5:])
        except ValueError:
            fail("tqc.ent_coef", f"must be 'auto', 'auto_X' or a number; got {ent!r}")
        check_number(initial, "config field 'tqc.ent_coef' (auto_X)", 0.0, 10.0, low_open=True)
    return ent


def _check_demonstrations(cfg: dict[str, Any]) -> None:
    """The fields that need demonstrations, or the Cartesian action mode."""
    episodes = cfg["demos"]["episodes"]
    if cfg["demos"]["fraction"] > 0 and episodes == 0:
        fail("demos.fraction", "> 0 needs demos.episodes > 0")
    if cfg["grasp_yaw_features"] and not (
        cfg["normalize_obs"] and cfg["env_kwargs"].get("action_mode") == "cartesian"
    ):
        fail(
            "grasp_yaw_features",
            "needs normalize_obs: true and env_kwargs.action_mode: cartesian (it reads the "
            "commanded wrist yaw)",
        )
    if cfg["normalize_obs"] and episodes == 0:
        fail(
            "normalize_obs",
            "takes its statistics from the demonstrations: it needs demos.episodes > 0",
        )
    if cfg["bc"]["epochs"] > 0 and episodes == 0:
        fail("bc.epochs", "> 0 needs demos.episodes > 0")


#: Largest update-to-data ratio (gradient steps per env step) a config may ask for.
MAX_UTD_RATIO = 64.0


def _check_collection(cfg: dict[str, Any], raw: dict[str, Any]) -> None:
    """``vec_env``, ``n_envs``, ``physics_threads`` and ``utd_ratio``; with a ratio, set
    ``tqc.gradient_steps`` to ``utd_ratio * n_envs * tqc.train_freq`` (SB3 runs its gradient
    steps after every ``train_freq`` steps of all ``n_envs`` envs), refusing a given
    ``tqc.gradient_steps`` of another value."""
    if cfg["vec_env"] == "batch" and ENV_SPECS[cfg["env_id"]].vector_entry_point is None:
        batched = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
        raise ConfigError(f"config field 'vec_env': 'batch' needs an env_id in {batched}")
    if cfg["physics_threads"] is not None:
        if cfg["vec_env"] != "batch":
            raise ConfigError("config field 'physics_threads' is for vec_env: batch")
        cfg["physics_threads"] = check_number(
            cfg["physics_threads"], "config field 'physics_threads'", 1, 1024, integer=True
        )
    # HER samples ended episodes only: without demonstrations to sample meanwhile, the first
    # update must wait for an episode in every env (n_envs x the time limit env steps).
    first_end = cfg["n_envs"] * ENV_SPECS[cfg["env_id"]].max_episode_steps
    if cfg["demos"]["episodes"] == 0 and cfg["tqc"]["learning_starts"] < first_end:
        raise ConfigError(
            f"config field 'tqc.learning_starts' must be >= n_envs x the episode length = "
            f"{first_end} without demonstrations (HER samples ended episodes only); got "
            f"{cfg['tqc']['learning_starts']}"
        )
    utd = cfg["utd_ratio"]
    if utd is None:
        return
    utd = check_number(utd, "config field 'utd_ratio'", 0.0, MAX_UTD_RATIO, low_open=True)
    cfg["utd_ratio"] = utd
    per_round = cfg["n_envs"] * cfg["tqc"]["train_freq"]
    steps = utd * per_round
    if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ConfigError(
            f"config field 'utd_ratio': utd_ratio x n_envs x tqc.train_freq = {utd} x "
            f"{cfg['n_envs']} x {cfg['tqc']['train_freq']} = {steps:g} must be a whole number "
            "of gradient steps >= 1 (raise tqc.train_freq, or pick a multiple of "
            f"1/{per_round})"
        )
    given = raw.get("tqc", {}).get("gradient_steps") if isinstance(raw.get("tqc"), dict) else None
    # A resolved config holds both (its gradient_steps made from utd_ratio): it reads back.
    if given is not None and given != int(round(steps)):
        raise ConfigError(
            f"config field 'utd_ratio' sets tqc.gradient_steps = {int(round(steps))}, not "
            f"{given!r}: give one of the two, not both"
        )
    cfg["tqc"]["gradient_steps"] = int(round(steps))


def update_to_data_ratio(cfg: dict[str, Any]) -> float:
    """Gradient steps per env step of a validated config (``utd_ratio`` or what
    ``tqc.gradient_steps``, ``tqc.train_freq`` and ``n_envs`` make)."""
    t = cfg["tqc"]
    return t["gradient_steps"] / (t["train_freq"] * cfg["n_envs"])


def load_offpolicy_config(path: str | Path) -> dict[str, Any]:
    """Read (safe YAML, size-limited) and validate an off-policy config file."""
    data = load_yaml(path, "off-policy config", MAX_OFFPOLICY_CONFIG_BYTES)
    return validate_offpolicy_config({} if data is None else data)
