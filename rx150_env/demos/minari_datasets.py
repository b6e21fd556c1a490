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

Nothing is lost or mixed: the dataset is collected in a sibling staging root,
``<out>/.<stem>-<name>-v0.partial/`` (a Minari datasets root of its own), flushed to disk every
``chunk`` episodes, and renamed to ``<out>/rx150/<stem>-<name>-v0`` only once complete; an
existing dataset is replaced only then. Minari cannot resume a collection, so an interrupted
one (Ctrl-C, a crash) is kept as it stands: its completed episodes are flushed, its metadata
says ``rx150_status: partial``, and ``load_collected`` opens it from the staging root (the
error names the path). The next collection of the same id refuses to start over it unless
``overwrite``.

Dataset metadata is JSON: the env spec's keywords that are not plain data (the residual id's
``base_policy`` function) are recorded by their qualified name (``"module:qualname"``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rx150_env.errors import ConfigError, RX150Error, check_number
from rx150_env.rl.rollout import rollout
from rx150_env.yaml_io import json_safe

__all__ = [
    "collect_dataset",
    "load_collected",
    "dataset_policy",
    "CollectionInterrupted",
    "DATASET_NAMESPACE",
]


class CollectionInterrupted(RX150Error):
    """Ctrl-C during ``collect_dataset``: the completed episodes are kept as a partial dataset."""

    exit_code = 130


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

    observations, actions, rewards, terms, truncs, infos = [], [], [], [], [], []
    for step in rollout(env, policy, seed, action_dtype=np.float32):
        observations.append(step.obs)
        infos.append(_info_fields(step.info, env.render() if images else None))
        if step.index:
            actions.append(step.action)
            rewards.append(step.reward)
            terms.append(step.terminated)
            truncs.append(step.truncated)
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


class _JsonSpec(gym.Wrapper):
    """The env as Minari sees it: its spec with JSON-safe keywords (Minari writes it as JSON)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        spec = env.spec
        self._json_spec = (
            None
            if spec is None
            else dataclasses.replace(
                spec, kwargs={k: json_safe(v) for k, v in (spec.kwargs or {}).items()}
            )
        )

    @property
    def spec(self) -> Any:  # type: ignore[override]
        return self._json_spec


def _is_dataset(path: Path) -> bool:
    return (path / "data" / "metadata.json").is_file()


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
    chunk: int = 20,
    progress: Callable[[Iterable[int]], Iterable[int]] | None = None,
) -> Path:
    """Run ``episodes`` episodes of a policy and write them as a Minari dataset under ``out``.

    The episodes are recorded by this loop (not Minari's ``DataCollector``, whose per-step
    buffer needs JAX) and written with ``minari.create_dataset_from_buffers``, then
    ``update_dataset_from_buffer`` every ``chunk`` episodes, into a staging root beside the
    target that is renamed into place when complete (see the module docstring).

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
        overwrite: Replace an existing dataset of the same id (or a partial one left by an
            interrupted collection) instead of refusing; the old one is replaced only when
            the new one is complete.
        chunk: Episodes between flushes to disk, 1 to 10,000.
        progress: Wraps the episode indices (``range(episodes)``) to show progress, e.g. a
            tqdm bar; None: none.

    Returns:
        The dataset's directory.

    Raises:
        ConfigError: bad arguments, the dataset (or a partial one) exists and ``overwrite``
            is False, or the target is not a Minari dataset.
        CollectionInterrupted: on Ctrl-C, after flushing the completed episodes.
    """
    import minari  # noqa: F401 (missing Minari fails here, before any episode runs)

    episodes = check_number(episodes, "episodes", 1, 1_000_000, integer=True)
    seed = check_number(seed, "seed", 0, 2**31 - 1, integer=True)
    chunk = check_number(chunk, "chunk", 1, 10_000, integer=True)
    if not (isinstance(name, str) and name.replace("_", "").isalnum()):
        raise ConfigError(f"name must be letters, digits and '_'; got {name!r}")
    dataset_id, target, staging = _collection_paths(env_id, name, out, overwrite)
    kwargs = dict(env_kwargs or {})
    if images:
        kwargs.update(render_mode="rgb_array", width=_IMAGE_SIZE, height=_IMAGE_SIZE)
    env = gym.make(env_id, **kwargs)
    if images:  # 96-pixel frames need no 4096-texel shadow map (the cost under software GL)
        env.unwrapped.model.vis.quality.shadowsize = _IMAGE_SHADOW_SIZE
    writer = _StagedWriter(_JsonSpec(env), env_id, dataset_id, staging, name, (seed, episodes))
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(staging)  # minari reads it when it writes
    try:
        indices = progress(range(episodes)) if progress is not None else range(episodes)
        _record(env, make_policy(env), writer, indices, images, chunk, target)
    finally:
        env.close()
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous
        if not writer.done and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    _install_collected(staging, dataset_id, target)
    return target


def _record(
    env: gym.Env,
    policy: Any,
    writer: _StagedWriter,
    indices: Iterable[int],
    images: bool,
    chunk: int,
    target: Path,
) -> None:
    """Run the episodes ``indices`` (seeds ``writer.seed + i``) into ``writer``; on Ctrl-C
    or a crash the finished ones stay, as a partial dataset."""
    try:
        for i in indices:
            writer.add(*_run_episode(env, policy, writer.seed + i, images), chunk)
    except KeyboardInterrupt:
        writer.flush()
        done, where = writer.done, writer.staging / writer.dataset_id
        raise CollectionInterrupted(
            f"interrupted after {done} of {writer.episodes} episodes; "
            + (
                f"the completed ones are kept in {str(where)!r} (partial; load_collected opens it)"
                if done
                else "no episode was complete, nothing was written"
            )
            + (f"; {str(target)!r} is unchanged" if target.exists() else "")
        ) from None
    except BaseException:
        with contextlib.suppress(Exception):  # the crash is what is reported, not this
            writer.flush()  # a crash keeps the episodes that finished, as a partial dataset
        raise
    writer.complete()


class _StagedWriter:
    """The recorded episodes, flushed into a Minari dataset in the staging root: created by
    ``create_dataset_from_buffers`` at the first flush, extended by
    ``update_dataset_from_buffer`` after, marked partial until ``complete``."""

    def __init__(
        self,
        recorded: Any,
        env_id: str,
        dataset_id: str,
        staging: Path,
        name: str,
        seeds: tuple[int, int],
    ) -> None:
        self.recorded, self.env_id, self.dataset_id = recorded, env_id, dataset_id
        self.staging, self.name = staging, name
        self.seed, self.episodes = seeds  # the first seed, and how many episodes
        self.dataset: Any = None
        self.done = 0
        self.buffers: list[Any] = []
        self.metas: list[dict] = []

    def describe(self, n: int) -> str:
        env_id, seed, episodes = self.env_id, self.seed, self.episodes
        return (
            f"{n} episodes of {env_id} by the {self.name} policy, seeds {seed}-{seed + n - 1}."
            + ("" if n == episodes else f" Partial: interrupted after {n} of {episodes}.")
        )

    def add(self, buffer: Any, meta: dict, chunk: int) -> None:
        """One more episode; flushed every ``chunk``."""
        self.buffers.append(buffer)
        self.metas.append(meta)
        if len(self.buffers) >= chunk:
            self.flush()

    def flush(self) -> None:
        import minari

        from rx150_env.version import __version__

        buffers, metas, done = self.buffers, self.metas, self.done
        if not buffers:
            return
        if self.dataset is None:
            self.staging.mkdir(parents=True, exist_ok=True)
            with warnings.catch_warnings():
                # The project has no contact address to give.
                warnings.filterwarnings("ignore", message=".*author_email", category=UserWarning)
                self.dataset = minari.create_dataset_from_buffers(
                    dataset_id=self.dataset_id,
                    buffer=buffers,
                    env=self.recorded,
                    eval_env=self.recorded.spec,
                    algorithm_name=self.name,
                    author="rx150-env",
                    code_permalink=f"rx150-env {__version__}",
                    description=self.describe(len(buffers)),
                    data_format="hdf5",
                )
        else:
            self.dataset.update_dataset_from_buffer(buffers)
        storage = self.dataset.storage
        storage.update_episode_metadata(metas, range(done, done + len(buffers)))
        self.done = done + len(buffers)
        storage.update_metadata(
            {"description": self.describe(self.done), "rx150_status": "partial"}
        )
        buffers.clear()
        metas.clear()

    def complete(self) -> None:
        """Flush the last episodes and mark the dataset complete."""
        self.flush()
        assert self.dataset is not None
        self.dataset.storage.update_metadata({"rx150_status": "complete"})


def _collection_paths(
    env_id: str, name: str, out: str | Path, overwrite: bool
) -> tuple[str, Path, Path]:
    """The dataset id, its target folder and the staging root beside it, checked before
    any episode runs (an earlier partial staging root is removed when ``overwrite``)."""
    if env_id not in gym.registry:
        raise ConfigError(f"env {env_id!r} is not registered; rx150 ids: see `rx150 info`")
    root = Path(out).resolve()
    if root.exists() and not root.is_dir():
        raise ConfigError(f"out {str(root)!r} is a file, not a folder")
    stem = env_id.removeprefix("RX150").split("-v")[0].lower()
    dataset_id = f"{DATASET_NAMESPACE}/{stem}-{name}-v0"
    target = root / dataset_id
    staging = root / f".{stem}-{name}-v0.partial"
    if staging.exists():
        if not overwrite:
            raise ConfigError(
                f"out: a partial collection of {dataset_id} is in {str(staging)!r} (an "
                "interrupted run; load_collected opens it); move it away or pass overwrite=True"
            )
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        if not _is_dataset(target):
            raise ConfigError(
                f"out: {str(target)!r} exists and is not a Minari dataset; refusing to replace it"
            )
        if not overwrite:
            raise ConfigError(f"out: dataset {str(target)!r} exists; pass overwrite=True")
    if staging.exists():  # an interrupted collection's partial dataset, replaced as asked
        shutil.rmtree(staging)
    return dataset_id, target, staging


def _install_collected(staging: Path, dataset_id: str, target: Path) -> None:
    """Move a complete collection from its staging root to ``target``: only now is an
    earlier dataset replaced."""
    target.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if target.exists():
        old = staging.with_name(staging.name.replace(".partial", ".old"))
        os.replace(target, old)
    os.replace(staging / dataset_id, target)
    namespace = staging / DATASET_NAMESPACE / "namespace_metadata.json"
    if namespace.is_file() and not (target.parent / namespace.name).exists():
        os.replace(namespace, target.parent / namespace.name)
    shutil.rmtree(staging, ignore_errors=True)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def dataset_policy(
    env_id: str, policy: str, *, trust_pickle: bool = False
) -> tuple[Callable[[gym.Env], Any], str, dict[str, Any]]:
    """What ``rx150 collect --policy`` names: ``(make_policy, dataset name, env_kwargs)``.

    Args:
        env_id: The id to collect on.
        policy: ``"scripted"`` (the id's scripted policy, ``registration.scripted_policy``)
            or a run folder (its policy, on the env built with the run's own ``env_kwargs``);
            ``demos.lerobot_policy.collect_policy`` adds ``"lerobot:PATH"``.

    Raises:
        ConfigError: an id without a scripted policy, or a run trained on another id.
        LoadError: not a loadable run.
    """
    if policy == "scripted":
        from rx150_env.registration import scripted_policy

        return scripted_policy(env_id), "scripted", {}
    from rx150_env.rl.evaluation import NormalizedPolicy
    from rx150_env.rl.training import load_run

    model, venv, cfg = load_run(policy, trust_pickle=trust_pickle)
    norm = venv if hasattr(venv, "normalize_obs") else None
    if cfg["env_id"] != env_id:
        venv.close()
        raise ConfigError(f"--policy {policy} was trained on {cfg['env_id']}, not --env {env_id}")
    return (lambda env: NormalizedPolicy(model, norm)), "trained", dict(cfg["env_kwargs"])


def load_collected(path: str | Path) -> Any:
    """Open a dataset written by ``collect_dataset`` with ``minari.load_dataset``.

    Args:
        path: The dataset's directory (as ``collect_dataset`` returns it, or the partial one
            an interrupted collection names).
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
