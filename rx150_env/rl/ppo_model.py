"""The SB3 PPO model of a validated config: new, fine-tuned from a run, or resumed.

``new_model`` builds PPO on the normalised training envs (``init_from``: the weights,
optimiser state and statistics of an earlier run, loaded safely: the statistics from
``vecnormalize.npz``, the weights through SB3's ``set_parameters``, tensors only);
``resumed_model`` reloads a run's latest save to continue it. ``model_overrides`` rebuilds,
from the config, every entry of a ``model.zip`` that SB3 pickles (``runs.load_ppo`` refuses
any other), so loading a run executes nothing from its folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym

from rx150_env.errors import LoadError
from rx150_env.rl.runs import (
    MODEL_FILE,
    STATS_FILE,
    load_legacy_normalization,
    load_normalization,
    load_ppo,
)

__all__ = ["new_model", "resumed_model", "model_overrides", "learning_rate", "policy_kwargs"]


def new_model(
    cfg: dict[str, Any], base: Any, run: Path, verbose: int, init_from: Path | None = None
) -> tuple[Any, Any]:
    """PPO on the vec env ``base`` normalised as configured: ``(model, normalised env)``.

    With ``init_from`` (a run folder) the statistics carry on from that run (and keep
    adapting) and the policy and optimiser start from its ``model.zip``.

    Raises:
        LoadError: ``init_from``'s weights do not fit the config's network.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    norm = cfg["normalize"]
    p = dict(cfg["ppo"])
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
        "MultiInputPolicy" if isinstance(venv.observation_space, gym.spaces.Dict) else "MlpPolicy"
    )
    model = PPO(
        policy,
        venv,
        learning_rate=learning_rate(cfg["ppo"]),
        policy_kwargs=policy_kwargs(cfg),
        seed=cfg["seed"],
        tensorboard_log=str(run / "tb"),
        verbose=verbose,
        device="cpu",
        **p,
    )
    if init_from is not None:
        try:
            model.set_parameters(str(init_from / MODEL_FILE), exact_match=True, device="cpu")
        except (RuntimeError, ValueError, KeyError) as exc:
            line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise LoadError(
                f"--init-from {str(init_from)!r}: its weights do not fit the config's "
                f"network ({line})"
            ) from None
    return model, venv


def resumed_model(
    cfg: dict[str, Any],
    base: Any,
    run: Path,
    model_path: Path,
    stats_path: Path,
    trust_pickle: bool,
) -> tuple[Any, Any]:
    """The saved ``model_path`` on ``base`` normalised with ``stats_path`` (a legacy ``.pkl``
    beside it only with ``trust_pickle``), training again: ``(model, normalised env)``."""
    norm = cfg["normalize"]
    if stats_path.is_file():
        venv = load_normalization(stats_path, base)
    else:
        venv = load_legacy_normalization(stats_path.with_suffix(".pkl"), base, trust_pickle)
    venv.training = True
    venv.norm_reward = norm["reward"]
    model = load_ppo(model_path, venv, model_overrides(cfg, venv))
    model.tensorboard_log = str(run / "tb")
    return model, venv


def learning_rate(p: dict[str, Any]) -> Any:
    """SB3's learning rate of the ``ppo`` section: a constant, or linear down to 0."""
    lr0 = p["learning_rate"]
    return (lambda f: lr0 * f) if p["lr_schedule"] == "linear" else lr0


def policy_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """SB3's ``policy_kwargs`` of a config: the activation name as its torch class."""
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

    lr = learning_rate(cfg["ppo"])
    dict_obs = isinstance(venv.observation_space, gym.spaces.Dict)
    return {
        "policy_class": MultiInputActorCriticPolicy if dict_obs else ActorCriticPolicy,
        "policy_kwargs": policy_kwargs(cfg),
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
