"""RLlib PPO (new API stack) on the registered ids, evaluated like ``rx150 evaluate``.

RLlib's env runners build their envs with ``gymnasium.make_vec(env, num_envs=...,
vectorization_mode=...)`` from the string ``"rx150_env:<id>"`` (each remote runner imports the
package) and the env keywords as ``env_config``: ``vectorize_mode="vector_entry_point"`` gives
the project's batched env (one ``mujoco.batch`` per runner), ``"sync"`` Gymnasium's
``SyncVectorEnv`` of plain envs. What RLlib needs from the envs (next-step autoreset declared
in ``metadata``, infos that ``DictInfoToList`` splits per world, specs and keywords that pickle
for remote runners) is tested on the envs themselves (``tests/envs/test_rllib_contract.py``).

``train_rllib`` writes one folder (staged beside it and renamed into place when complete)::

    rllib.json      the settings, the env id and keywords, per-iteration progress
    module.npz      the trained RLModule's weights as plain arrays (no pickle)
    evaluate.json   comparison.evaluate_policy: the same held-out episodes, baseline and
                    figures as ``rx150 evaluate``

``load_policy`` rebuilds the module from ``rllib.json`` and the arrays: nothing from the
folder is unpickled (RLlib's own checkpoints are pickles, so none is written).
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import (
    Choice,
    ConfigError,
    Keywords,
    LoadError,
    Number,
    Sizes,
    check_fields,
    fail,
    fill_defaults,
)
from rx150_env.registration import ENV_SPECS
from rx150_env.yaml_io import check_replaceable, read_text, staged_folder, write_json

__all__ = [
    "OWNER",
    "DEFAULTS",
    "RULES",
    "VECTORIZE_MODES",
    "validate_settings",
    "ppo_config",
    "train_rllib",
    "ModulePolicy",
    "load_policy",
]

OWNER = "rllib ppo"
SETTINGS_FILE = "rllib.json"
WEIGHTS_FILE = "module.npz"
VECTORIZE_MODES = ("vector_entry_point", "sync")

#: Settings of ``train_rllib`` (RLlib's names where it has one).
DEFAULTS: dict[str, Any] = {
    "env_id": "RX150Reach-v0",
    "env_kwargs": {"smoothness_weight": 0.2},
    "iterations": 50,
    "num_env_runners": 1,
    "num_envs_per_env_runner": 16,
    "vectorize_mode": "vector_entry_point",
    "rollout_fragment_length": 128,
    "minibatch_size": 512,
    "num_epochs": 10,
    "lr": 3e-4,
    "gamma": 0.97,
    "lambda_": 0.95,
    "clip_param": 0.2,
    "fcnet_hiddens": [256, 256],
    "seed": 0,
    "torch_threads": 1,
    "eval_episodes": None,
}


#: The rule of each plain setting (the package's one config grammar, ``rx150_env.errors``).
RULES: dict[str, Any] = {
    "vectorize_mode": Choice(VECTORIZE_MODES),
    "iterations": Number(1, 1_000_000, integer=True),
    "num_env_runners": Number(0, 1024, integer=True),
    "num_envs_per_env_runner": Number(1, 1024, integer=True),
    "rollout_fragment_length": Number(1, 100_000, integer=True),
    "minibatch_size": Number(1, 1_048_576, integer=True),
    "num_epochs": Number(1, 1000, integer=True),
    "seed": Number(0, 999, integer=True),
    "torch_threads": Number(1, 64, integer=True),
    "lr": Number(0, 1, low_open=True),
    "gamma": Number(0, 1, low_open=True),
    "lambda_": Number(0, 1, low_open=True),
    "clip_param": Number(0, 10, low_open=True),
    "fcnet_hiddens": Sizes(8, 4096),
    "eval_episodes": Number(1, 100_000, integer=True, nullable=True),
    "env_kwargs": Keywords(),
}


def validate_settings(settings: dict[str, Any]) -> dict[str, Any]:
    """Fill defaults and check every field (the message names it and its range).

    Raises:
        ConfigError: an unknown key, a bad value, or env keywords the env refuses.
    """
    s = fill_defaults(settings, DEFAULTS, "rllib settings", free=("env_kwargs",))
    if s["env_id"] not in ENV_SPECS:
        fail("env_id", f"must be one of {sorted(ENV_SPECS)}")
    check_fields(s, RULES)
    if (
        s["vectorize_mode"] == "vector_entry_point"
        and ENV_SPECS[s["env_id"]].vector_entry_point is None
    ):
        fail("vectorize_mode", f"{s['env_id']} has no batched env; use sync")
    try:
        gym.make(s["env_id"], **s["env_kwargs"]).close()
    except (TypeError, ValueError) as exc:
        fail("env_kwargs", str(exc))
    return s


def _train_batch(s: dict[str, Any]) -> int:
    """Env steps per iteration: every runner's worlds times the fragment (the local runner
    samples when there is no remote one)."""
    runners = max(s["num_env_runners"], 1)
    return runners * s["num_envs_per_env_runner"] * s["rollout_fragment_length"]


def ppo_config(settings: dict[str, Any]) -> Any:
    """The ``PPOConfig`` of validated ``settings`` (the env as ``"rx150_env:<id>"``)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    s = settings
    batch = _train_batch(s)
    return (
        PPOConfig()
        .environment(f"rx150_env:{s['env_id']}", env_config=dict(s["env_kwargs"]))
        .env_runners(
            num_env_runners=s["num_env_runners"],
            num_envs_per_env_runner=s["num_envs_per_env_runner"],
            gym_env_vectorize_mode=s["vectorize_mode"],
            rollout_fragment_length=s["rollout_fragment_length"],
            num_cpus_per_env_runner=1,
        )
        .training(
            train_batch_size_per_learner=batch,
            minibatch_size=min(s["minibatch_size"], batch),
            num_epochs=s["num_epochs"],
            lr=s["lr"],
            gamma=s["gamma"],
            lambda_=s["lambda_"],
            clip_param=s["clip_param"],
        )
        .rl_module(
            model_config=DefaultModelConfig(
                fcnet_hiddens=list(s["fcnet_hiddens"]), fcnet_activation="tanh"
            )
        )
        .debugging(seed=s["seed"])
        .framework("torch")
    )


class ModulePolicy:
    """An RLlib ``RLModule`` with SB3's ``predict``: the deterministic action (the mean of
    its Gaussian), clipped to the action space."""

    def __init__(self, module: Any, action_space: gym.spaces.Box) -> None:
        self.module = module
        self.low, self.high = action_space.low, action_space.high

    def predict(
        self, obs: NDArray, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray, Any]:
        """Action for one observation (or a batch), as ``PPO.predict`` returns it."""
        import torch
        from ray.rllib.core.columns import Columns

        batch = np.asarray(obs, dtype=np.float32)
        single = batch.ndim == 1
        with torch.no_grad():
            out = self.module.forward_inference(
                {Columns.OBS: torch.from_numpy(batch[None] if single else batch)}
            )
            dist = self.module.get_inference_action_dist_cls().from_logits(
                out[Columns.ACTION_DIST_INPUTS]
            )
            action = (dist.to_deterministic() if deterministic else dist).sample().numpy()
        action = np.clip(action, self.low, self.high)
        return (action[0] if single else action), state


def _module_spec(s: dict[str, Any]) -> tuple[Any, gym.spaces.Box]:
    env = gym.make(s["env_id"], **s["env_kwargs"])
    spaces = (env.observation_space, env.action_space)
    env.close()
    spec = ppo_config(s).get_rl_module_spec(spaces={"default_policy": spaces}, inference_only=True)
    return spec, spaces[1]


def _weights(module: Any) -> dict[str, NDArray]:
    return {k: v.detach().cpu().numpy() for k, v in module.state_dict().items()}


def train_rllib(
    out: str | Path,
    settings: dict[str, Any] | None = None,
    *,
    overwrite: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Train RLlib PPO as ``settings`` say, evaluate it, write ``out`` (module docstring).

    Uses the Ray already initialised, else starts a local one as ``rx150 sweep`` does (and
    shuts it down at the end). Returns ``rllib.json``'s content.

    Raises:
        ConfigError: bad settings, or ``out`` holds something other than an earlier output
            of this function (without ``overwrite``), checked before training.
    """
    import torch

    from rx150_env.rl.comparison import evaluate_policy
    from rx150_env.rl.sweep import init_ray, require_ray

    s = validate_settings(settings or {})
    require_ray()
    torch.set_num_threads(s["torch_threads"])
    out = Path(out)

    check_replaceable(out, OWNER, flag="--out", overwrite=overwrite)  # before Ray starts
    started = init_ray(None, max(s["num_env_runners"], 1) + 1)
    try:
        return _train(out, s, overwrite, progress, evaluate_policy)
    finally:
        if started:
            import ray

            ray.shutdown()


def _train(
    out: Path, s: dict[str, Any], overwrite: bool, progress: bool, evaluate_policy: Any
) -> dict[str, Any]:
    with staged_folder(out, OWNER, overwrite=overwrite) as tmp:
        algo = ppo_config(s).build_algo()
        logdir = Path(algo.logdir)
        try:
            history = []
            start = time.perf_counter()
            for i in range(s["iterations"]):
                r = algo.train()
                runners = r.get("env_runners", {})
                history.append(
                    {
                        "iteration": i + 1,
                        "env_steps": int(runners.get("num_env_steps_sampled_lifetime", 0)),
                        "episode_return_mean": runners.get("episode_return_mean"),
                        "wall_s": round(time.perf_counter() - start, 2),
                    }
                )
                if progress:
                    h = history[-1]
                    print(
                        f"iteration {h['iteration']}: {h['env_steps']} steps, return "
                        f"{h['episode_return_mean']}, {h['wall_s']} s"
                    )
            module = algo.get_module()
            weights = _weights(module)
            # Which env the runners really built: the batched env or SyncVectorEnv.
            built = algo.env_runner_group.foreach_env_runner(
                lambda er: type(er.env.unwrapped).__name__ if er.env is not None else None
            )
        finally:
            algo.stop()
            # RLlib's Algorithm always makes a fresh temp folder under ~/ray_results for its
            # logs: remove what it made for this run (the progress is in rllib.json).
            shutil.rmtree(logdir, ignore_errors=True)
        np.savez(tmp / WEIGHTS_FILE, **weights)
        summary = {
            "written_by": OWNER,
            "settings": s,
            "train_batch_size": _train_batch(s),
            "env_runner_envs": sorted({b for b in built if b is not None}),
            "progress": history,
            "wall_s": history[-1]["wall_s"],
        }
        write_json(tmp / SETTINGS_FILE, summary)
        policy, _ = load_policy(tmp)  # evaluate what was written, as a user would load it
        result = evaluate_policy(
            policy,
            s["env_id"],
            s["env_kwargs"],
            run=out,
            run_id=None,
            episodes=s["eval_episodes"],
            out=tmp,
            progress=progress,
            overwrite=True,
        )
        summary["evaluate"] = result["results"]
    return summary


def load_policy(folder: str | Path) -> tuple[ModulePolicy, dict[str, Any]]:
    """Rebuild a ``train_rllib`` policy: ``(policy, rllib.json)``. Executes nothing from the
    folder: settings validated, weights read with ``allow_pickle=False``.

    Raises:
        LoadError: a missing or invalid file, or weights that do not fit the module.
    """
    import torch

    folder = Path(folder)
    path = folder / SETTINGS_FILE
    try:
        data = json.loads(read_text(path, "rllib settings", 1024 * 1024))
        s = validate_settings(data["settings"])
    except (ValueError, KeyError, TypeError, ConfigError) as exc:
        raise LoadError(f"{path}: not an rllib run ({exc})") from None
    spec, action_space = _module_spec(s)
    module = spec.build()
    try:
        with np.load(folder / WEIGHTS_FILE, allow_pickle=False) as z:
            state = {k: torch.from_numpy(z[k]) for k in z.files}
        module.load_state_dict(state, strict=True)
    except (OSError, ValueError, RuntimeError) as exc:
        raise LoadError(f"{folder / WEIGHTS_FILE}: {exc}") from None
    module.eval()
    return ModulePolicy(module, action_space), data
