"""PPO training from a YAML config, with Stable-Baselines3's own building blocks.

``load_config`` validates a config completely (unknown keys, types, ranges, env id) before
anything is built; ``train`` then runs SB3 PPO with ``Monitor`` (``info_keywords``),
``VecNormalize``, an ``EvalCallback`` on a fixed held-out seed set, ``CheckpointCallback``,
TensorBoard and the progress bar, writing everything under ``runs/<name>/``.

Config schema (defaults in ``DEFAULTS``)::

    name: ppo_reach                 # run folder name under out_dir
    env_id: RX150Reach-v0           # a registered rx150_env id
    env_kwargs: {}                  # constructor keywords of the env
    n_envs: 16                      # parallel envs, >= 1
    vec_env: dummy                  # dummy | subproc | batch (rx150_env.vector, one process)
    total_timesteps: 3000000        # > 0
    seed: 0                         # >= 0; env i of the run is seeded seed * 1000 + i
    torch_threads: 1                # >= 1 (1 is fastest for small MLPs on CPU)
    normalize: {obs: true, reward: true, clip_obs: 10.0}
    ppo: {learning_rate: 3e-4, lr_schedule: linear, n_steps: 128, batch_size: 512,
          n_epochs: 10, gamma: 0.97, gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0,
          vf_coef: 0.5, max_grad_norm: 0.5, target_kl: null}
    policy_kwargs: {net_arch: [256, 256], activation_fn: tanh, log_std_init: -1.0,
                    ortho_init: true}
    eval: {freq: 50000, n_episodes: 64, n_envs: 4}  # freq in total env steps
    checkpoint_freq: 500000         # total env steps between checkpoints, 0 = none
"""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.registration import ENV_SPECS

__all__ = [
    "DEFAULTS",
    "EVAL_SEED_BASE",
    "TEST_SEED_BASE",
    "load_config",
    "validate_config",
    "make_env_fn",
    "train",
    "load_run",
    "monitor_keywords",
    "is_waypoints",
]

#: Held-out seeds: EvalCallback during training uses EVAL_SEED_BASE.., the final evaluation
#: (``rx150 evaluate``) TEST_SEED_BASE..; training envs use seed * 1000 + i (< 1e6).
EVAL_SEED_BASE = 1_000_000
TEST_SEED_BASE = 2_000_000

DEFAULTS: dict[str, Any] = {
    "name": "ppo_run",
    "env_id": "RX150Reach-v0",
    "env_kwargs": {},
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

_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


def _fail(field: str, why: str) -> None:
    raise ValueError(f"config field '{field}': {why}")


def _check_number(
    field: str, v: Any, lo: float, hi: float, *, integer: bool = False, lo_open: bool = False
) -> None:
    ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok_type:
        _fail(field, f"must be {'an integer' if integer else 'a number'}; got {v!r}")
    if not np.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
        _fail(field, f"must be in {'(' if lo_open else '['}{lo}, {hi}]; got {v!r}")


def _merge(defaults: dict[str, Any], given: dict[str, Any], prefix: str) -> dict[str, Any]:
    out = copy.deepcopy(defaults)
    for key, value in given.items():
        name = f"{prefix}{key}"
        if key not in defaults:
            _fail(name, f"unknown key; allowed: {sorted(defaults)}")
        if isinstance(defaults[key], dict) and key not in ("env_kwargs",):
            if not isinstance(value, dict):
                _fail(name, f"must be a mapping; got {value!r}")
            out[key] = _merge(defaults[key], value, f"{name}.")
        else:
            out[key] = value
    return out


def validate_config(config: dict[str, Any]) -> dict[str, Any]:
    """Fill defaults and check every field; returns the resolved config.

    Raises:
        ValueError: naming the first bad field and its allowed values.
    """
    if not isinstance(config, dict):
        raise ValueError("a training config must be a mapping of the keys in DEFAULTS")
    cfg = _merge(DEFAULTS, config, "")
    if not isinstance(cfg["name"], str) or not cfg["name"] or "/" in cfg["name"]:
        _fail("name", f"must be a non-empty string without '/'; got {cfg['name']!r}")
    if cfg["env_id"] not in ENV_SPECS:
        _fail("env_id", f"must be one of {sorted(ENV_SPECS)}; got {cfg['env_id']!r}")
    if not isinstance(cfg["env_kwargs"], dict):
        _fail("env_kwargs", "must be a mapping of constructor keywords")
    _check_number("n_envs", cfg["n_envs"], 1, 256, integer=True)
    if cfg["vec_env"] not in ("dummy", "subproc", "batch"):
        _fail("vec_env", f"must be 'dummy', 'subproc' or 'batch'; got {cfg['vec_env']!r}")
    if cfg["vec_env"] == "batch" and ENV_SPECS[cfg["env_id"]].vector_entry_point is None:
        batched = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
        _fail("vec_env", f"'batch' needs an env_id in {batched}")
    _check_number("total_timesteps", cfg["total_timesteps"], 0, 1e10, integer=True, lo_open=True)
    _check_number("seed", cfg["seed"], 0, 999, integer=True)
    _check_number("torch_threads", cfg["torch_threads"], 1, 64, integer=True)
    norm = cfg["normalize"]
    for key in ("obs", "reward"):
        if not isinstance(norm[key], bool):
            _fail(f"normalize.{key}", f"must be true or false; got {norm[key]!r}")
    _check_number("normalize.clip_obs", norm["clip_obs"], 0, 1e6, lo_open=True)
    p = cfg["ppo"]
    _check_number("ppo.learning_rate", p["learning_rate"], 0, 1, lo_open=True)
    if p["lr_schedule"] not in ("constant", "linear"):
        _fail("ppo.lr_schedule", f"must be 'constant' or 'linear'; got {p['lr_schedule']!r}")
    _check_number("ppo.n_steps", p["n_steps"], 2, 1_000_000, integer=True)
    _check_number("ppo.batch_size", p["batch_size"], 2, 10_000_000, integer=True)
    if p["batch_size"] > p["n_steps"] * cfg["n_envs"]:
        _fail("ppo.batch_size", f"must be <= n_steps * n_envs = {p['n_steps'] * cfg['n_envs']}")
    _check_number("ppo.n_epochs", p["n_epochs"], 1, 1000, integer=True)
    for key in ("gamma", "gae_lambda"):
        _check_number(f"ppo.{key}", p[key], 0, 1, lo_open=True)
    _check_number("ppo.clip_range", p["clip_range"], 0, 10, lo_open=True)
    for key in ("ent_coef", "vf_coef", "max_grad_norm"):
        _check_number(f"ppo.{key}", p[key], 0, 1e6)
    if p["target_kl"] is not None:
        _check_number("ppo.target_kl", p["target_kl"], 0, 10, lo_open=True)
    pk = cfg["policy_kwargs"]
    arch = pk["net_arch"]
    if not (isinstance(arch, list) and arch and all(isinstance(n, int) and n > 0 for n in arch)):
        _fail("policy_kwargs.net_arch", f"must be a list of positive layer sizes; got {arch!r}")
    if pk["activation_fn"] not in _ACTIVATIONS:
        _fail("policy_kwargs.activation_fn", f"must be one of {_ACTIVATIONS}")
    _check_number("policy_kwargs.log_std_init", pk["log_std_init"], -10, 2)
    if not isinstance(pk["ortho_init"], bool):
        _fail("policy_kwargs.ortho_init", "must be true or false")
    ev = cfg["eval"]
    _check_number("eval.freq", ev["freq"], 0, 1e10, integer=True)
    _check_number("eval.n_episodes", ev["n_episodes"], 1, 100_000, integer=True)
    _check_number("eval.n_envs", ev["n_envs"], 1, 64, integer=True)
    _check_number("checkpoint_freq", cfg["checkpoint_freq"], 0, 1e10, integer=True)
    # Building one env now turns bad env_kwargs into a clear error before any training.
    try:
        gym.make(cfg["env_id"], **cfg["env_kwargs"]).close()
    except (TypeError, ValueError) as exc:
        _fail("env_kwargs", str(exc))
    return cfg


def load_config(path: str | Path) -> dict[str, Any]:
    """Read and validate a YAML training config (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML: {exc}") from exc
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


def make_env_fn(env_id: str, env_kwargs: dict[str, Any], monitor_file: str | None = None):
    """A picklable factory for SB3 vec envs: the env, score flattening, and ``Monitor``."""

    def _make() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env = gym.make(env_id, **env_kwargs)
        if is_waypoints(env_id):
            env = EpisodeScoreInfo(env)
        return Monitor(env, monitor_file, info_keywords=monitor_keywords(env_id))

    return _make


def _vec_env(cfg: dict[str, Any], n: int, seed: int, monitor_dir: Path | None):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if cfg["vec_env"] == "batch":  # all worlds in one batched env (rx150_env.vector.sb3)
        from rx150_env.vector.sb3 import make_batch_vec_env

        return make_batch_vec_env(
            cfg["env_id"],
            cfg["env_kwargs"],
            n,
            seed,
            info_keywords=monitor_keywords(cfg["env_id"]),
            flatten_score=is_waypoints(cfg["env_id"]),
            monitor_file=None if monitor_dir is None else str(monitor_dir / "batch"),
        )

    fns = [
        make_env_fn(
            cfg["env_id"],
            cfg["env_kwargs"],
            None if monitor_dir is None else str(monitor_dir / f"env{i}"),
        )
        for i in range(n)
    ]
    cls = SubprocVecEnv if cfg["vec_env"] == "subproc" and n > 1 else DummyVecEnv
    kwargs = {"start_method": "spawn"} if cls is SubprocVecEnv else {}
    venv = cls(fns, **kwargs)
    venv.seed(seed)
    return venv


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


def train(
    cfg: dict[str, Any], out_dir: str | Path = "runs", progress_bar: bool = True, verbose: int = 0
) -> Path:
    """Train PPO as configured; returns the run directory.

    Writes ``model.zip``, ``vecnormalize.pkl``, ``config.yaml`` (resolved), ``eval.json``
    (the evaluation curve and the final figures), ``evaluations.npz``, monitor CSVs,
    checkpoints and TensorBoard events under ``out_dir/<name>/``.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = validate_config(cfg)
    run = Path(out_dir) / cfg["name"]
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    torch.set_num_threads(cfg["torch_threads"])
    seed = cfg["seed"]
    n_envs = cfg["n_envs"]
    norm = cfg["normalize"]
    p = dict(cfg["ppo"])

    (run / "monitor").mkdir(exist_ok=True)
    venv = VecNormalize(
        _vec_env(cfg, n_envs, seed * 1000, run / "monitor"),
        norm_obs=norm["obs"],
        norm_reward=norm["reward"],
        clip_obs=norm["clip_obs"],
        gamma=p["gamma"],
    )
    eval_env = VecNormalize(
        _vec_env(cfg, cfg["eval"]["n_envs"], EVAL_SEED_BASE, None),
        training=False,
        norm_obs=norm["obs"],
        norm_reward=False,
        clip_obs=norm["clip_obs"],
    )
    lr0 = p.pop("learning_rate")
    schedule = p.pop("lr_schedule")
    learning_rate = (lambda f: lr0 * f) if schedule == "linear" else lr0
    pk = dict(cfg["policy_kwargs"])
    pk["activation_fn"] = {
        "tanh": torch.nn.Tanh,
        "relu": torch.nn.ReLU,
        "elu": torch.nn.ELU,
        "leaky_relu": torch.nn.LeakyReLU,
    }[pk["activation_fn"]]
    policy = (
        "MultiInputPolicy" if isinstance(venv.observation_space, gym.spaces.Dict) else "MlpPolicy"
    )
    model = PPO(
        policy,
        venv,
        learning_rate=learning_rate,
        policy_kwargs=pk,
        seed=seed,
        tensorboard_log=str(run / "tb"),
        verbose=verbose,
        device="cpu",
        **p,
    )
    # PPO(seed=...) reseeds the env with seed + i; restore the documented seed * 1000 + i so that
    # runs with neighbouring seeds never share reset seeds (applied at learn()'s first reset).
    venv.seed(seed * 1000)
    per_env = lambda steps: max(steps // n_envs, 1)  # noqa: E731  SB3 counts calls, not steps
    callbacks = []
    if cfg["eval"]["freq"] > 0:
        callbacks.append(
            _seeded_eval_callback(
                EVAL_SEED_BASE,
                eval_env=eval_env,
                n_eval_episodes=cfg["eval"]["n_episodes"],
                eval_freq=per_env(cfg["eval"]["freq"]),
                log_path=str(run),
                best_model_save_path=str(run / "best"),
                deterministic=True,
                verbose=0,
            )
        )
    if cfg["checkpoint_freq"] > 0:
        callbacks.append(
            CheckpointCallback(
                per_env(cfg["checkpoint_freq"]),
                str(run / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=True,
            )
        )
    start = time.perf_counter()
    model.learn(
        cfg["total_timesteps"],
        callback=CallbackList(callbacks),
        progress_bar=progress_bar,
        tb_log_name="ppo",
    )
    wall = time.perf_counter() - start
    model.save(run / "model.zip")
    venv.save(str(run / "vecnormalize.pkl"))
    summary: dict[str, Any] = {
        "env_id": cfg["env_id"],
        "seed": seed,
        "total_timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 1),
        "fps": round(model.num_timesteps / wall, 1),
        "eval_seed_base": EVAL_SEED_BASE,
    }
    npz = run / "evaluations.npz"
    if npz.is_file():
        data = np.load(npz)
        summary["curve"] = {
            "timesteps": data["timesteps"].tolist(),
            "mean_reward": data["results"].mean(axis=1).tolist(),
            "success_rate": data["successes"].mean(axis=1).tolist()
            if "successes" in data and data["successes"].size
            else [],
        }
    (run / "eval.json").write_text(json.dumps(summary, indent=2))
    venv.close()
    eval_env.close()
    return run


def load_run(
    run_dir: str | Path,
    n_envs: int = 1,
    seed: int = TEST_SEED_BASE,
    env_kwargs: dict[str, Any] | None = None,
):
    """Reload a run: ``(model, vec_env, config)``, the env normalised with the saved statistics
    and frozen (``training=False``, raw rewards)."""
    run = Path(run_dir)
    for f in ("model.zip", "config.yaml"):
        if not (run / f).is_file():
            raise ValueError(f"{run} is not a training run: {f} is missing")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg = {**cfg, "vec_env": "dummy"}
    if env_kwargs:
        cfg["env_kwargs"] = {**cfg["env_kwargs"], **env_kwargs}
    venv = _vec_env(cfg, n_envs, seed, None)
    if (run / "vecnormalize.pkl").is_file():
        venv = VecNormalize.load(str(run / "vecnormalize.pkl"), venv)
        venv.training = False
        venv.norm_reward = False
    model = PPO.load(run / "model.zip", env=venv, device="cpu")
    # PPO.load reseeds the env with the training seed: put the held-out seeds back.
    venv.seed(seed)
    return model, venv, cfg
