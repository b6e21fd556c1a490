"""Residual RL on a frozen actor: PPO learns a bounded correction to a cloned pick-and-place policy.

The route that lifts ``RX150PickPlace-v0`` (``action_mode: cartesian``) past its demonstrations
(``configs/residual_ppo_pickplace.yaml``, ``agents/train_residual_pickplace.py``):

* the **base** is a saved off-policy actor (``policy.npz``, ``offpolicy.ActorPolicy``: the
  shipped BC + DAgger clone), frozen;
* the **residual** is an SB3 PPO policy whose observation is the base's own input row
  (standardised, ``ActorPolicy.inputs``, clipped to +-``OBS_CLIP``) plus the base's action, and
  whose action ``r`` in [-1, 1]^5 moves it: ``clip(base + residual_scale * r, -1, 1)``. Its
  last layer starts at zero, so the untrained policy *is* the clone;
* the **shaped reward** (``shaped_reward``) replaces the env's sparse reward for the residual's
  learning only (the env and its reward are untouched, and success is the env's own
  ``distance < distance_threshold``): ``reach * (1 - tanh(10 |cube - ee|)) + place * (1 -
  tanh(10 |cube - target|)) + success * [|cube - target| < threshold]`` per step (plus
  ``lift`` while the cube is held up), and ``final`` once at the episode's last step if it
  ends in success (the figure reported).

``ResidualVecEnv`` is that action and observation over any SB3 ``VecEnv`` of Dict observations
(the batched env through ``rl.sb3_vec`` in training); ``ResidualPolicy`` is the trained result
acting through NumPy alone (``rx150 evaluate`` runs it without torch): a run folder holds
``config.yaml``, ``base_actor.npz`` (the base's archive, byte for byte) and ``residual.npz``
(the residual's weights and a JSON header, no pickle). ``evaluate_seeds`` scores any policy on
a range of reset seeds over batched worlds (the validation curve and the test figure). The
config (``RESIDUAL_DEFAULTS``, ``validate_residual_config``) is here; the training loop, the
replay of hard starts and the run's evaluations are ``rl.residual_training``.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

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
    field_name,
    fill_defaults,
)
from rx150_env.rl.offpolicy import ActorPolicy, read_mlp_archive
from rx150_env.rl.seeds import seed_range
from rx150_env.yaml_io import load_yaml, write_atomic

__all__ = [
    "RESIDUAL_DEFAULTS",
    "RESIDUAL_FILE",
    "BASE_FILE",
    "OBS_CLIP",
    "ResidualPolicy",
    "ResidualVecEnv",
    "evaluate_seeds",
    "is_residual_run",
    "load_residual_config",
    "load_residual_run",
    "save_residual",
    "shaped_reward",
    "validate_residual_config",
]

RESIDUAL_FILE = "residual.npz"
BASE_FILE = "base_actor.npz"
_FORMAT = "rx150-residual-mlp-v1"
_MAX_BYTES = 64 << 20
#: How the residual may move the gripper channel: either way, or only toward closed.
GRIPPER_RESIDUALS = ("both", "close_only")
#: m: the cube's centre this far above its resting height counts as lifted (shaped reward).
LIFT_HEIGHT = 0.01
#: m: the length scale of the shaped reward's ``align`` kernel (centring over the cube).
ALIGN_SCALE = 0.005
#: The base's standardised inputs are clipped to +-this before the residual reads them.
OBS_CLIP = 10.0
_ENV_ID = "RX150PickPlace-v0"

#: Every key of a residual config with its default.
RESIDUAL_DEFAULTS: dict[str, Any] = {
    # What rl.training.train reads to run this config here (``rx150 train --config``).
    "algorithm": "residual_ppo",
    "name": "residual_ppo_pickplace",
    "env_id": _ENV_ID,
    "env_kwargs": {"action_mode": "cartesian"},
    "base": "agents/pretrained/bc_dagger_pickplace",
    "seed": 0,
    "total_timesteps": 600_000,
    "max_minutes": 60.0,
    "torch_threads": 1,
    "n_envs": 64,
    "residual_scale": [0.5, 0.5, 0.5, 0.5, 2.0],
    "gripper_residual": "both",
    "reward": {
        "reach": 0.25,
        "align": 0.0,
        "lift": 0.0,
        "place": 0.5,
        "success": 1.0,
        "final": 0.0,
    },
    "ppo": {
        "learning_rate": 3.0e-4,
        "n_steps": 150,
        "batch_size": 2400,
        "n_epochs": 5,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "vf_coef": 0.5,
        "max_grad_norm": 0.5,
        "target_kl": 0.05,
        # gSDE (SB3's state-dependent exploration): noise that is a function of the state,
        # drawn afresh every sde_sample_freq steps (-1: once per rollout), so a push (down
        # onto a cube the clone hovers over) lasts for many steps instead of averaging out.
        "use_sde": False,
        "sde_sample_freq": -1,
    },
    "policy": {"pi": [64, 64], "vf": [256, 256], "log_std_init": -1.5, "gripper_log_std": None},
    "eval": {"freq": 96_000, "episodes": 100, "first_seed": 1_500_000},
    # Replay of hard starts: before training, the base is scored on ``episodes`` training seeds
    # from ``first_seed``; its misses are the pool, and each episode an autoreset starts comes
    # from a pool seed with probability ``fraction`` (0: off, every start a fresh draw).
    "replay": {"fraction": 0.0, "first_seed": 100_000, "episodes": 2000},
}
_RANGES: dict[str, tuple[float, float, bool]] = {  # dotted key -> (low, high, integer)
    "seed": (0, 999, True),
    "total_timesteps": (1, 10**9, True),
    "max_minutes": (0.1, 10_000, False),
    "torch_threads": (1, 64, True),
    "n_envs": (1, 1000, True),
    "reward.reach": (0.0, 100.0, False),
    "reward.align": (0.0, 100.0, False),
    "reward.lift": (0.0, 100.0, False),
    "reward.place": (0.0, 100.0, False),
    "reward.success": (0.0, 100.0, False),
    "reward.final": (0.0, 1000.0, False),
    "ppo.learning_rate": (1e-7, 1.0, False),
    "ppo.n_steps": (1, 10**5, True),
    "ppo.batch_size": (2, 10**6, True),
    "ppo.n_epochs": (1, 1000, True),
    "ppo.gamma": (0.0, 1.0, False),
    "ppo.gae_lambda": (0.0, 1.0, False),
    "ppo.clip_range": (0.0, 10.0, False),
    "ppo.ent_coef": (0.0, 10.0, False),
    "ppo.vf_coef": (0.0, 100.0, False),
    "ppo.max_grad_norm": (0.0, 1e6, False),
    "ppo.target_kl": (0.0, 100.0, False),
    "policy.log_std_init": (-20.0, 2.0, False),
    "eval.freq": (1, 10**9, True),
    "eval.episodes": (1, 10_000, True),
    "eval.first_seed": (0, 2**32 - 10_001, True),
    "replay.fraction": (0.0, 1.0, False),
    "replay.first_seed": (0, 999_999, True),
    "replay.episodes": (1, 100_000, True),
}


#: The rule of each field (dotted key) in the package's one config grammar (``rx150_env.errors``),
#: checked in this order after ``fill_defaults``.
RESIDUAL_RULES: dict[str, Any] = {
    "algorithm": Choice(("residual_ppo",)),
    "env_id": Choice((_ENV_ID,)),
    "env_kwargs": Keywords(),
    "gripper_residual": Choice(GRIPPER_RESIDUALS),
    **{k: Number(lo, hi, integer=integer) for k, (lo, hi, integer) in _RANGES.items()},
    "policy.gripper_log_std": Number(-20.0, 2.0, nullable=True),
    "ppo.use_sde": Flag(),
    "ppo.sde_sample_freq": Number(-1, 10**6, integer=True),
    "policy.pi": Sizes(8, 4096),
    "policy.vf": Sizes(8, 4096),
}


def validate_residual_config(config: Any) -> dict[str, Any]:
    """Fill defaults and check every field; returns the resolved config.

    Raises:
        ConfigError: naming the first bad or unknown field and its allowed values.
    """
    cfg = fill_defaults(config, RESIDUAL_DEFAULTS, "a residual config", free=("env_kwargs",))
    check_fields(cfg, RESIDUAL_RULES)
    if cfg["env_kwargs"].get("action_mode") != "cartesian":
        fail(
            "env_kwargs.action_mode",
            f"must be 'cartesian' (the base actor's action); got "
            f"{cfg['env_kwargs'].get('action_mode')!r}",
        )
    for key in ("name", "base"):
        if not isinstance(cfg[key], str) or not cfg[key]:
            fail(key, f"must be a non-empty string; got {cfg[key]!r}")
    # Every choice on validation seeds (rx150_env.rl.seeds): the test range stays unseen.
    seed_range("validation", cfg["eval"]["first_seed"], cfg["eval"]["episodes"])
    # The pool of hard starts is drawn from training seeds only.
    seed_range("training", cfg["replay"]["first_seed"], cfg["replay"]["episodes"])
    scale = cfg["residual_scale"]
    if not isinstance(scale, list) or len(scale) != 5:
        fail(
            "residual_scale",
            f"must be a list of 5 numbers (dx, dy, dz, dyaw, gripper); got {scale!r}",
        )
    cfg["residual_scale"] = [
        check_number(v, field_name(f"residual_scale[{i}]"), 0.0, 2.0) for i, v in enumerate(scale)
    ]
    return cfg


def load_residual_config(path: str | Path) -> dict[str, Any]:
    """A residual config file, validated (``validate_residual_config``); the ``run_id`` a run
    folder's copy carries is dropped."""
    raw = load_yaml(path, "residual config")
    if isinstance(raw, dict):
        raw = {k: v for k, v in raw.items() if k != "run_id"}
    return validate_residual_config(raw)


# Observation, action and reward ------------------------------------------------------------
def residual_inputs(base: ActorPolicy, obs: dict[str, NDArray]) -> tuple[NDArray, NDArray]:
    """``(residual observation rows (n, base width + 5) float32, base actions (n, 5))``."""
    x = base.inputs(obs)
    a0 = base.forward(x)
    feats = np.concatenate([np.clip(x, -OBS_CLIP, OBS_CLIP), a0], axis=1).astype(np.float32)
    return feats, a0


def combine(a0: NDArray, residual: NDArray, scale: NDArray, close_only: bool = False) -> NDArray:
    """The env action: ``clip(a0 + scale * clip(residual, -1, 1), -1, 1)`` (rows);
    ``close_only`` keeps only the gripper residual's closing (negative) part, so the residual
    can close a gripper the base holds open but never open one it holds closed."""
    r = np.clip(residual, -1.0, 1.0)
    if close_only:
        r = r.copy()
        r[:, -1] = np.minimum(r[:, -1], 0.0)
    return np.clip(a0 + scale * r, -1.0, 1.0)


def shaped_reward(
    obs: dict[str, NDArray],
    minus_ee: slice,
    weights: dict[str, float],
    threshold: float,
    rest_height: float = 0.015,
) -> NDArray:
    """The residual's per-step training reward (n,) for the observations after a step.

    ``reach * (1 - tanh(10 |cube - ee|)) + lift * [cube z > rest_height + LIFT_HEIGHT and
    |cube - ee| < 2 cm] + place * (1 - tanh(10 |cube - target|)) + success * [|cube - target|
    < threshold]``; ``minus_ee`` is the ``object_minus_ee`` block of ``obs["observation"]``,
    ``rest_height`` the cube centre's height on the desk (half its size). The goal distance
    is the env's (between the float32 goals). ``align * exp(-|xy(cube - ee)| / ALIGN_SCALE)``
    (when ``align`` is given) pays for centring the gripper over the cube at the millimetre
    scale, where the reach term is flat: the open fingers clear the 3 cm cube by a few mm a
    side, and a gripper 1-2 cm off centre lands a finger on the cube or pushes it away (the
    residual's remaining misses, docs/results.md)."""
    rel = np.asarray(obs["observation"], np.float64)[:, minus_ee]
    d_ee = np.linalg.norm(rel, axis=1)
    cube = np.asarray(obs["achieved_goal"], np.float64)
    d_goal = np.linalg.norm(cube - np.asarray(obs["desired_goal"], np.float64), axis=1)
    lifted = (cube[:, 2] > rest_height + LIFT_HEIGHT) & (d_ee < 0.02)
    return (
        weights["reach"] * (1.0 - np.tanh(10.0 * d_ee))
        + weights.get("align", 0.0) * np.exp(-np.linalg.norm(rel[:, :2], axis=1) / ALIGN_SCALE)
        + weights.get("lift", 0.0) * lifted
        + weights["place"] * (1.0 - np.tanh(10.0 * d_goal))
        + weights["success"] * (d_goal < threshold)
    )


def _vec_env_wrapper() -> Any:
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class _ResidualVecEnv(VecEnvWrapper):
        """The residual's view of a ``VecEnv`` of PickPlace Dict observations (see the module
        docstring): Box observations (base inputs + base action), Box(-1, 1, (5,)) actions,
        and the shaped reward when ``reward`` is given (else the env's own)."""

        def __init__(
            self,
            venv: Any,
            base: ActorPolicy,
            scale: NDArray,
            reward: dict[str, float] | None,
            minus_ee: slice,
            threshold: float,
            rest_height: float,
            close_only: bool,
        ) -> None:
            width = base.weights[0][0].shape[1] + 5
            obs_space = spaces.Box(-np.inf, np.inf, (width,), np.float32)
            act_space = spaces.Box(-1.0, 1.0, (5,), np.float32)
            super().__init__(venv, observation_space=obs_space, action_space=act_space)
            self.base = base
            self.scale = np.asarray(scale, np.float64)
            self.reward = reward
            self.minus_ee = minus_ee
            self.threshold = threshold
            self.rest_height = rest_height
            self.close_only = close_only
            self._a0: NDArray | None = None

        def _view(self, obs: dict[str, NDArray]) -> NDArray:
            feats, self._a0 = residual_inputs(self.base, obs)
            return feats

        def reset(self) -> NDArray:
            return self._view(self.venv.reset())

        def step_async(self, actions: NDArray) -> None:
            assert self._a0 is not None, "reset() before step()"
            self.venv.step_async(
                combine(self._a0, actions, self.scale, self.close_only).astype(np.float32)
            )

        def step_wait(self) -> tuple[NDArray, NDArray, NDArray, list[dict[str, Any]]]:
            obs, rewards, dones, infos = self.venv.step_wait()
            if self.reward is not None:
                # The reward of the step is measured on its outcome: the terminal observation
                # where the world was reset in the same step.
                outcome = {k: v.copy() for k, v in obs.items()}
                for i in np.flatnonzero(dones).tolist():
                    for k, v in infos[i]["terminal_observation"].items():
                        outcome[k][i] = v
                rewards = shaped_reward(
                    outcome, self.minus_ee, self.reward, self.threshold, self.rest_height
                )
                final = self.reward.get("final", 0.0)
                if final:  # the figure that counts: success at the episode's last step
                    for i in np.flatnonzero(dones).tolist():
                        rewards[i] += final * bool(infos[i].get("is_success", False))
                rewards = rewards.astype(np.float32)
            for i in np.flatnonzero(dones).tolist():
                term = {k: np.asarray(v)[None] for k, v in infos[i]["terminal_observation"].items()}
                infos[i]["terminal_observation"] = residual_inputs(self.base, term)[0][0]
            return self._view(obs), rewards, dones, infos

    return _ResidualVecEnv


def ResidualVecEnv(  # noqa: N802 (a class built on first use: SB3 is an optional extra)
    venv: Any,
    base: ActorPolicy,
    scale: Any,
    reward: dict[str, float] | None = None,
    close_only: bool = False,
) -> Any:
    """The residual's ``VecEnv`` over ``venv`` (PickPlace Dict observations); ``reward``
    (the config's ``reward`` weights) turns the shaped training reward on; ``close_only`` as
    in ``combine``."""
    single = venv.get_attr("unwrapped")[0]
    minus_ee = single.task.goal_layout["object_minus_ee"]
    threshold = float(single.task.distance_threshold)
    return _vec_env_wrapper()(
        venv, base, np.asarray(scale), reward, minus_ee, threshold, single.task.half, close_only
    )


# The trained policy ------------------------------------------------------------------------
class ResidualPolicy:
    """A frozen base actor plus a saved residual MLP (tanh hidden layers, linear output),
    acting through NumPy: SB3-style ``predict`` on the env's raw Dict observations."""

    def __init__(self, base: ActorPolicy, path: str | Path) -> None:
        path = Path(path)
        header, self.weights, extra = read_mlp_archive(
            path, _FORMAT, _MAX_BYTES, "a residual", required=("scale",)
        )
        self.scale = np.asarray(extra["scale"], np.float64)
        width = base.weights[0][0].shape[1] + 5
        if self.weights[0][0].shape[1] != width or self.weights[-1][0].shape[0] != 5:
            raise ConfigError(
                f"{path}: the residual takes {self.weights[0][0].shape[1]} inputs and gives "
                f"{self.weights[-1][0].shape[0]}; its base needs {width} and 5"
            )
        if self.scale.shape != (5,):
            raise ConfigError(f"{path}: scale must hold 5 numbers; got {self.scale.shape}")
        self.base = base
        self.header = header
        self.close_only = bool(header.get("close_only", False))
        self.run_id = header.get("run_id")
        self.model = self
        self.path = path

    def residual(self, feats: NDArray) -> NDArray:
        """The residual's deterministic action rows (n, 5) in [-1, 1] for its inputs."""
        x = feats.astype(np.float64)
        for i, (w, b) in enumerate(self.weights):
            x = x @ w.T + b
            if i < len(self.weights) - 1:
                x = np.tanh(x)
        return np.clip(x, -1.0, 1.0)

    def act(self, obs: dict[str, NDArray]) -> NDArray:
        """Deterministic env actions (n, 5) for a batch of Dict observations."""
        feats, a0 = residual_inputs(self.base, obs)
        return combine(a0, self.residual(feats), self.scale, self.close_only)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """The action for one Dict observation (or a batch, leading axis)."""
        single = np.asarray(observation["observation"]).ndim == 1
        obs = {k: np.atleast_2d(observation[k]) for k in observation}
        out = self.act(obs).astype(np.float32)
        return (out[0] if single else out), None

    def reset(self) -> None:
        """Stateless."""


def save_residual(
    model: Any, path: str | Path, scale: Any, run_id: str, extra: dict[str, Any] | None = None
) -> None:
    """Write the PPO policy's deterministic actor (its ``mlp_extractor.policy_net`` and
    ``action_net``) as ``residual.npz``: weights, ``scale`` and a JSON header."""
    from torch import nn

    policy = model.policy
    if not isinstance(policy.activation_fn(), nn.Tanh):
        raise ConfigError("save_residual: the residual policy must use tanh activations")
    linears = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)]
    linears.append(policy.action_net)
    arrays: dict[str, NDArray] = {}
    for i, lin in enumerate(linears):
        arrays[f"w{i}"] = lin.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = lin.bias.detach().cpu().numpy().astype(np.float32)
    arrays["scale"] = np.asarray(scale, np.float64)
    header = {
        "format": _FORMAT,
        "layers": len(linears),
        "activation": "tanh",
        "run_id": run_id,
        **(extra or {}),
    }
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(Path(path), buf.getvalue())


def is_residual_run(run_dir: str | Path) -> bool:
    """Whether a folder is a residual run (``residual.npz`` beside its ``base_actor.npz``)."""
    return (Path(run_dir) / RESIDUAL_FILE).is_file()


def load_residual_run(
    run_dir: str | Path, env_kwargs: dict[str, Any] | None = None, nominal: bool = False
) -> tuple[ResidualPolicy, dict[str, Any]]:
    """``(policy, config)`` of a residual run folder; ``env_kwargs`` update the run's env
    keywords, ``nominal`` drops its randomisation and identified arm first."""
    run = Path(run_dir)
    cfg = load_residual_config(run / "config.yaml")
    kwargs = dict(cfg["env_kwargs"])
    if nominal:
        kwargs = {k: v for k, v in kwargs.items() if k not in ("randomize", "model_params")}
    kwargs.update(env_kwargs or {})
    cfg = validate_residual_config({**cfg, "env_kwargs": kwargs})
    if not (run / BASE_FILE).is_file():
        raise ConfigError(f"{run} has {RESIDUAL_FILE} but no {BASE_FILE} (its base actor)")
    policy = ResidualPolicy(ActorPolicy(run / BASE_FILE), run / RESIDUAL_FILE)
    total = sum(float(np.abs(w).sum()) for w, _ in policy.weights + policy.base.weights)
    if not math.isfinite(total):
        raise ConfigError(f"{run} holds non-finite weights")
    return policy, cfg


# Scoring on seed ranges --------------------------------------------------------------------
def evaluate_seeds(
    policy: Any, env_kwargs: dict[str, Any], first_seed: int, episodes: int, worlds: int = 100
) -> dict[str, Any]:
    """Run ``policy.act`` (batched, deterministic) for one episode from each reset seed
    ``first_seed .. first_seed + episodes - 1`` on batched worlds; the final-step success
    (``info["is_success"]``: the cube within the env's threshold) and distances.

    Every episode is exactly the env's ``max_episode_steps`` long (PickPlace never terminates
    but on a physics error, whose episode counts as a miss)."""
    from rx150_env.registration import make_vector_env

    check_number(episodes, "episodes", 1, 100_000, integer=True)
    check_number(first_seed, "first_seed", 0, 2**32 - 1 - episodes, integer=True)
    seeds = list(range(first_seed, first_seed + episodes))
    final = np.full(episodes, np.nan)
    success = np.zeros(episodes, dtype=bool)
    venv = make_vector_env(_ENV_ID, min(worlds, episodes), nthread=1, **env_kwargs)
    try:
        for start in range(0, episodes, venv.num_envs):
            chunk = seeds[start : start + venv.num_envs]
            n = len(chunk)
            pad = chunk + [chunk[-1]] * (venv.num_envs - n)  # a short last chunk: repeat one
            obs, _ = venv.reset(seed=pad)
            alive = np.ones(venv.num_envs, dtype=bool)
            while alive.any():
                obs, _, term, trunc, info = venv.step(policy.act(obs).astype(np.float32))
                ended = alive & (term | trunc)
                for w in np.flatnonzero(ended).tolist():
                    if w < n:
                        final[start + w] = float(info["distance"][w])
                        success[start + w] = bool(info["is_success"][w]) and not term[w]
                alive &= ~ended
    finally:
        venv.close()
    return {
        "first_seed": first_seed,
        "episodes": episodes,
        "success_rate": float(success.mean()),
        "mean_final_distance_m": float(np.nanmean(final)),
        "misses": [s for s, ok in zip(seeds, success, strict=True) if not ok],
    }
