"""Stable-Baselines3 ``VecEnv`` over an ``RX150VectorEnv``: ``vec_env: batch`` in training.

``BatchVecEnv`` gives SB3 what ``DummyVecEnv`` over ``Monitor``-wrapped single envs gives it:
same-step autoreset with ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]``,
float32 rewards, and at each episode end ``info["episode"]`` (``r``, ``l``, ``t``, as
``Monitor`` rounds them) with the ``info_keywords`` copied in, and a ``Monitor``-format CSV.
Seeds follow ``VecEnv.seed``: world i gets ``seed + i``, as env i of a ``DummyVecEnv``, so the
two run the same episodes.

``env_method("compute_reward", ...)`` (what SB3's ``HerReplayBuffer`` calls to relabel goals)
runs the single env's ``compute_reward``: the step reward's one formula, for every world.

The infos of worlds whose episode did not end are empty dicts (SB3 reads infos only at
episode ends; building N dicts per step would cost more than the physics). The step info of
every world is on ``last_info``, in Gymnasium's vector form.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor, ResultsWriter
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from rx150_env.envs.vector_env import RX150VectorEnv
from rx150_env.registration import make_vector_env

__all__ = ["BatchVecEnv", "SCORE_FIELDS", "make_batch_vec_env"]

#: Methods ``env_method`` runs: functions of their arguments that every world shares.
SHARED_METHODS = ("compute_reward",)
#: ``info["episode_score"]`` fields flattened to ``score_<field>`` at episode ends (as the
#: training module's ``EpisodeScoreInfo`` does for single envs).
SCORE_FIELDS = ("rms_error_m", "max_error_m", "waypoints_reached", "lag_s")


def _world_info(info: dict[str, Any], world: int) -> dict[str, Any]:
    """World ``world``'s entries of a Gymnasium vector info (nested dicts included)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        mask = info.get(f"_{key}")
        if key.startswith("_") or mask is None or not mask[world]:
            continue
        if isinstance(value, dict):
            out[key] = _world_info(value, world)
        else:
            v = value[world]
            out[key] = v.item() if isinstance(v, np.generic) else v
    return out


def _rows(obs: Any, ids: np.ndarray) -> Any:
    """Rows ``ids`` of a batched observation (an array, or a dict of arrays), copied."""
    if isinstance(obs, dict):
        return {k: v[ids] for k, v in obs.items()}
    return obs[ids]


def _row(obs: Any, i: int) -> Any:
    if isinstance(obs, dict):
        return {k: v[i] for k, v in obs.items()}
    return obs[i]


def _set_rows(obs: Any, ids: np.ndarray, rows: Any) -> None:
    if isinstance(obs, dict):
        for k, v in obs.items():
            v[ids] = rows[k]
    else:
        obs[ids] = rows


class BatchVecEnv(VecEnv):
    """An SB3 ``VecEnv`` stepping every world of ``venv`` in one batched call.

    Args:
        venv: The batched Gymnasium vector env.
        info_keywords: Info keys copied into ``info["episode"]`` at episode ends (as
            ``Monitor(info_keywords=...)``).
        monitor_file: Path prefix of a ``Monitor``-format CSV of all worlds' episodes
            (``<prefix>.monitor.csv``), or None for none.
        flatten_score: Copy ``info["episode_score"]`` fields to ``score_*`` keys at episode
            ends (NaN when an episode ends without a score), for the Waypoints ids.
        append: Append to an existing monitor CSV (a resumed run) instead of replacing it.
    """

    def __init__(
        self,
        venv: RX150VectorEnv,
        info_keywords: Sequence[str] = (),
        monitor_file: str | None = None,
        flatten_score: bool = False,
        append: bool = False,
    ) -> None:
        self.venv = venv  # before VecEnv.__init__, which reads render_mode through get_attr
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self.info_keywords = tuple(info_keywords)
        self.flatten_score = flatten_score
        self.metadata = venv.metadata
        self.last_info: dict[str, Any] = {}
        self._t_start = time.time()
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._writer = (
            ResultsWriter(
                monitor_file,
                header={"t_start": self._t_start, "env_id": str(getattr(venv.spec, "id", None))},
                extra_keys=self.info_keywords,
                override_existing=not append,
            )
            if monitor_file is not None
            else None
        )
        self._actions: np.ndarray | None = None
        #: Where the episodes an autoreset starts come from: None, each world's own generator;
        #: else called with the ended worlds' ids, it returns a seed (or None) per world, and a
        #: seeded world starts as ``reset(seed=...)`` would (``RX150VectorEnv.reset_now``).
        #: The residual's replay of hard starts sets it.
        self.start_seeds: Callable[[np.ndarray], list[int | None]] | None = None

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0]
        if any(o != options for o in self._options):
            raise ValueError(
                "set_options: the batched env takes one options dict for every world; got "
                f"different ones per world: {self._options}"
            )
        obs, info = self.venv.reset(seed=seeds, options=dict(options) or None)
        self.reset_infos = [_world_info(info, i) for i in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self.last_info = info
        self._returns += rewards
        self._lengths += 1
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(dones)
        if ended.size:
            final_obs = _rows(obs, ended)
            starts = None if self.start_seeds is None else self.start_seeds(ended)
            new_obs, reset_infos = self.venv.reset_now(ended, starts)
            _set_rows(obs, ended, new_obs)
            now = round(time.time() - self._t_start, 6)
            for row, world in enumerate(ended.tolist()):
                world_info = _world_info(info, world)
                self._flatten(world_info)
                world_info["TimeLimit.truncated"] = bool(truncated[world] and not terminated[world])
                world_info["terminal_observation"] = _row(final_obs, row)
                episode = {
                    "r": round(float(self._returns[world]), 6),
                    "l": int(self._lengths[world]),
                    "t": now,
                }
                for key in self.info_keywords:
                    # Monitor raises KeyError here when an episode ends without the key (Reach's
                    # "distance" after a physics error); a missing value is NaN instead.
                    episode[key] = world_info.get(key, float("nan"))
                world_info["episode"] = episode
                if self._writer is not None:
                    self._writer.write_row(episode)
                infos[world] = world_info
                self.reset_infos[world] = reset_infos[row]
            self._returns[ended] = 0.0
            self._lengths[ended] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def _flatten(self, info: dict[str, Any]) -> None:
        if not self.flatten_score:
            return
        score = info.get("episode_score")
        if score is not None:
            info.update({f"score_{k}": score[k] for k in SCORE_FIELDS})
        else:
            info.update({f"score_{k}": float("nan") for k in SCORE_FIELDS})
            info.setdefault("is_success", False)

    def close(self) -> None:
        self.venv.close()
        if self._writer is not None:
            self._writer.close()

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The single env's attribute (every world shares its configuration)."""
        value = getattr(self.venv.single_env, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"set_attr({attr_name!r}) is not supported by the batched env: every world shares "
            "one configuration; make a new env with other keywords"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """``compute_reward`` (HER's relabelling): the single env's, one result per index."""
        if method_name in SHARED_METHODS and hasattr(self.venv.single_env, method_name):
            method = getattr(self.venv.single_env, method_name)
            return [method(*method_args, **kwargs) for _ in self._indices(indices)]
        raise AttributeError(
            f"env_method({method_name!r}) is not supported by the batched env (its worlds are "
            f"not separate env objects; it runs {list(SHARED_METHODS)})"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """True for ``Monitor``: the episode statistics are the ones it would record."""
        return [wrapper_class is Monitor for _ in self._indices(indices)]


def make_batch_vec_env(
    env_id: str,
    env_kwargs: dict[str, Any],
    num_envs: int,
    seed: int | None,
    info_keywords: Sequence[str] = (),
    flatten_score: bool = False,
    monitor_file: str | None = None,
    nthread: int | None = None,
    append: bool = False,
) -> BatchVecEnv:
    """The ``vec_env: batch`` of the training config: ``num_envs`` batched worlds of
    ``env_id`` as an SB3 ``VecEnv``, world i seeded ``seed + i`` at the first reset."""
    venv = BatchVecEnv(
        make_vector_env(env_id, num_envs, nthread=nthread, **env_kwargs),
        info_keywords=info_keywords,
        monitor_file=monitor_file,
        flatten_score=flatten_score,
        append=append,
    )
    venv.seed(seed)
    return venv
