"""Demonstration datasets: episodes of a policy recorded as a Minari dataset.

Minari (Farama's offline-RL format) wraps the env in a ``DataCollector`` that stores every
observation, action, reward and end flag. Each step also keeps three info fields of fixed
type, so that every episode has the same info structure (Minari refuses anything else):

* ``is_success`` (bool) and ``distance`` (float, m: the task's distance to its goal, NaN if
  the task reports none), as the env's ``info`` gives them;
* ``dh_rms_error_m``: the DH score's RMS error on the final step of a Waypoints episode
  (``info["episode_score"]``), NaN elsewhere.

Each episode's metadata (``dataset.storage.get_episode_metadata``) holds ``success`` and
``final_distance_m`` (both from the final step), ``dh_rms_error_m`` and ``seed``. With
``images=True`` every step's info also carries the rendered camera frame (``image``, uint8
H x W x 3).

Episodes are reset with seeds ``seed, seed + 1, ...``, so a dataset is reproducible.
"""

from __future__ import annotations

import math
import os
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.errors import ConfigError, check_number

__all__ = ["collect_dataset", "load_collected", "DATASET_NAMESPACE"]

#: Minari dataset ids written here are ``rx150/<name>-v0``.
DATASET_NAMESPACE = "rx150"
_IMAGE_SIZE = 96  # pixels, square: enough for a policy's camera input, small on disk
_IMAGE_SHADOW_SIZE = 256


def _info_fields(info: dict[str, Any], image: np.ndarray | None) -> dict[str, Any]:
    score = info.get("episode_score")
    dh = float(score["rms_error_m"]) if isinstance(score, dict) else math.nan
    out: dict[str, Any] = {
        "is_success": bool(info.get("is_success", False)),
        "distance": float(info.get("distance", math.nan)),
        "dh_rms_error_m": dh,
    }
    if image is not None:
        out["image"] = image
    return out


def _stack(items: list[Any]) -> Any:
    """A list of observations (arrays or dicts of arrays) as one array (or dict of arrays)."""
    if isinstance(items[0], dict):
        return {k: np.stack([it[k] for it in items]) for k in items[0]}
    return np.stack(items)


def _run_episode(env: gym.Env, policy: Any, seed: int, images: bool) -> tuple[Any, dict]:
    """One episode as a Minari ``EpisodeBuffer`` and its metadata."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    observations, actions, rewards, terms, truncs = [obs], [], [], [], []
    infos = [_info_fields(info, env.render() if images else None)]
    done = False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        action = np.asarray(action, dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        rewards.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated))
        infos.append(_info_fields(info, env.render() if images else None))
        done = terminated or truncated
    buffer = EpisodeBuffer(
        seed=seed,
        observations=_stack(observations),
        actions=np.stack(actions),
        rewards=np.asarray(rewards),
        terminations=np.asarray(terms),
        truncations=np.asarray(truncs),
        infos=_stack(infos),
    )
    meta = {
        "success": infos[-1]["is_success"],
        "final_distance_m": infos[-1]["distance"],
        "dh_rms_error_m": infos[-1]["dh_rms_error_m"],
    }
    return buffer, meta


def collect_dataset(
    env_id: str,
    make_policy: Callable[[gym.Env], Any],
    episodes: int,
    out: str | Path,
    *,
    name: str = "scripted",
    seed: int = 0,
    images: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Run ``episodes`` episodes of a policy and write them as a Minari dataset under ``out``.

    The episodes are recorded by this loop (not Minari's ``DataCollector``, whose per-step
    buffer needs JAX) and written with ``minari.create_dataset_from_buffers``.

    Args:
        env_id: A registered id (``RX150PickPlace-v0``...).
        make_policy: Builds the policy for the env; the policy has an SB3-style
            ``predict(obs, deterministic=True) -> (action, state)`` and, optionally,
            ``reset()`` (called at each episode start).
        episodes: Number of episodes, 1 to 1,000,000.
        out: The Minari datasets root; the dataset lands in ``out/rx150/<env>-<name>-v0``.
        name: Part of the dataset id: letters, digits, ``_``.
        seed: Seed of the first episode; episode i uses ``seed + i``.
        images: Also store each step's camera frame (``info["image"]``, 96 x 96 RGB).
        env_kwargs: Keywords for ``gym.make``.
        overwrite: Replace an existing dataset of the same id instead of refusing.

    Returns:
        The dataset's directory.

    Raises:
        ConfigError: bad arguments, or the dataset exists and ``overwrite`` is False.
    """
    import minari

    episodes = check_number(episodes, "episodes", 1, 1_000_000, integer=True)
    seed = check_number(seed, "seed", 0, 2**31 - 1, integer=True)
    if not (isinstance(name, str) and name.replace("_", "").isalnum()):
        raise ConfigError(f"name must be letters, digits and '_'; got {name!r}")
    if env_id not in gym.registry:
        raise ConfigError(f"env {env_id!r} is not registered; rx150 ids: see `rx150 info`")
    root = Path(out).resolve()
    stem = env_id.removeprefix("RX150").split("-v")[0].lower()
    dataset_id = f"{DATASET_NAMESPACE}/{stem}-{name}-v0"
    target = root / dataset_id
    if target.exists():
        if not overwrite:
            raise ConfigError(f"out: dataset {str(target)!r} exists; pass overwrite=True")
        shutil.rmtree(target)
    kwargs = dict(env_kwargs or {})
    if images:
        kwargs.update(render_mode="rgb_array", width=_IMAGE_SIZE, height=_IMAGE_SIZE)
    env = gym.make(env_id, **kwargs)
    if images:  # 96-pixel frames need no 4096-texel shadow map (the cost under software GL)
        env.unwrapped.model.vis.quality.shadowsize = _IMAGE_SHADOW_SIZE
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)  # minari reads it when it writes
    try:
        policy = make_policy(env)
        buffers, metas = [], []
        for i in range(episodes):
            buffer, meta = _run_episode(env, policy, seed + i, images)
            buffers.append(buffer)
            metas.append(meta)
        from rx150_env import __version__

        with warnings.catch_warnings():
            # The project has no contact address to give.
            warnings.filterwarnings("ignore", message=".*author_email", category=UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env,
                eval_env=env.spec,
                algorithm_name=name,
                author="rx150-env",
                code_permalink=f"rx150-env {__version__}",
                description=f"{episodes} episodes of {env_id} by the {name} policy, seeds "
                f"{seed}-{seed + episodes - 1}.",
                data_format="hdf5",
            )
        dataset.storage.update_episode_metadata(metas)
    finally:
        env.close()
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
    return target


def load_collected(path: str | Path) -> Any:
    """Open a dataset written by ``collect_dataset`` with ``minari.load_dataset``.

    Args:
        path: The dataset's directory (as ``collect_dataset`` returns it).
    """
    import minari

    p = Path(path).resolve()
    if not (p / "data").is_dir():
        raise ConfigError(f"path {str(p)!r} is not a Minari dataset directory (no data/)")
    dataset_id = f"{p.parent.name}/{p.name}"
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(p.parent.parent)
    try:
        return minari.load_dataset(dataset_id)
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
