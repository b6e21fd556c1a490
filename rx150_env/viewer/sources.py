"""What ``rx150 view`` opens: a ``Recording`` from a path, an env id, or an object in memory.

``open_recording`` decides by what the source is:

* a registered env id (``RX150Waypoints-v0``): one episode of its scripted baseline;
* a run folder (``config.yaml``, what ``rx150 train`` writes): one episode of its policy;
* a Minari dataset folder (``data/metadata.json``, what ``rx150 collect`` writes) or a LeRobot
  dataset folder (``meta/rx150.json``): one stored episode, its actions replayed from its seed
  (the env is deterministic) to recover the whole state, with the stored rewards plotted
  beside the replayed ones;
* anything ``rx150_env.logs.read_log`` reads (bag, CSV, ``run-script --log`` folder): the
  log, or with ``replay=True`` the log beside its simulated twin (``twin.replay``).

``view`` also takes a ``Recording``, a ``JointLog``, a ``ReplayResult`` or an ``EpisodeLog``
and returns the page (``ViewPage``): in a notebook, the last expression of a cell shows it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.errors import ConfigError, LoadError, check_number
from rx150_env.logs import JointLog
from rx150_env.viewer.page import ViewPage
from rx150_env.viewer.recording import (
    Recording,
    from_episode_log,
    from_joint_log,
    from_replay,
    record_episode,
)

__all__ = ["open_recording", "view", "ActionReplay", "source_kind"]


class ActionReplay:
    """A policy that plays back stored actions, in order (a dataset episode's)."""

    def __init__(self, actions: NDArray, convert: Any = None) -> None:
        self.actions = np.asarray(actions)
        self.convert = convert
        self.i = 0

    def reset(self) -> None:
        """Start again from the first action."""
        self.i = 0

    def predict(self, obs: Any, *args: Any, **kwargs: Any) -> tuple[NDArray, None]:
        """The next stored action (``convert``ed, e.g. LeRobot servo targets to env actions)."""
        a = self.actions[min(self.i, len(self.actions) - 1)]
        self.i += 1
        return (a if self.convert is None else self.convert(a)), None


def source_kind(source: str | Path) -> str:
    """``"env"``, ``"run"``, ``"minari"``, ``"lerobot"`` or ``"log"``: what ``source`` names."""
    p = Path(source)
    if not p.exists():
        from rx150_env.registration import ENV_SPECS

        if str(source) in ENV_SPECS:
            return "env"
        raise LoadError(
            f"view source {str(source)!r} is neither a path that exists nor a registered id "
            f"({', '.join(ENV_SPECS)})"
        )
    if p.is_dir() and (p / "config.yaml").is_file():
        return "run"
    if p.is_dir() and (p / "data" / "metadata.json").is_file():
        return "minari"
    if p.is_dir() and (p / "meta" / "rx150.json").is_file():
        return "lerobot"
    return "log"


def _env_episode(
    env_id: str, env_kwargs: dict[str, Any], make_policy: Any, seed: int, title: str
) -> Recording:
    import gymnasium as gym

    env = gym.make(env_id, **env_kwargs)
    try:
        return record_episode(env, make_policy(env), seed, title)
    finally:
        env.close()


def _minari(path: Path, episode: int) -> Recording:
    import gymnasium as gym

    from rx150_env.demos.minari_datasets import load_collected

    dataset = load_collected(path)
    n = int(dataset.total_episodes)
    check_number(episode, "episode (--episode)", 0, n - 1, integer=True)
    spec = dataset.spec.env_spec
    if spec is None or not str(spec.id).startswith("RX150"):
        raise ConfigError(f"{path}: not an rx150 Minari dataset (env spec {spec})")
    kwargs = {
        k: v for k, v in (spec.kwargs or {}).items() if k not in ("render_mode", "width", "height")
    }
    (meta,) = dataset.storage.get_episode_metadata([episode])
    (ep,) = dataset.iterate_episodes([episode])
    seed = int(meta["seed"])
    env = gym.make(str(spec.id), **kwargs)
    try:
        rec = record_episode(
            env,
            ActionReplay(ep.actions),
            seed,
            f"Minari {dataset.spec.dataset_id}, episode {episode} (seed {seed})",
            stored={"reward (stored)": np.asarray(ep.rewards, dtype=np.float64)},
            steps=len(ep.actions),
        )
    finally:
        env.close()
    _compare_stored(rec, np.asarray(ep.rewards, dtype=np.float64))
    rec.kind = "dataset"
    rec.summary["stored success"] = bool(meta["success"])
    return rec


def _compare_stored(rec: Recording, stored: NDArray) -> None:
    """Say in the summary how far the replayed rewards are from the stored ones."""
    replayed = next(s.values for p in rec.plots for s in p.series if s.name == "reward")[1:]
    m = min(replayed.size, stored.size)
    diff = float(np.max(np.abs(replayed[:m] - stored[:m]))) if m else math.nan
    rec.summary["max |replayed - stored reward|"] = diff
    rec.summary["stored steps"] = int(stored.size)


def _lerobot(path: Path, episode: int) -> Recording:
    import gymnasium as gym

    from rx150_env.demos import lerobot_dataset as lr

    meta = lr.read_rx150_meta(path)
    records = meta["episodes"]
    check_number(episode, "episode (--episode)", 0, len(records) - 1, integer=True)
    kwargs = dict(meta["env_kwargs"])
    mp = kwargs.get("model_params")
    if isinstance(mp, str) and not Path(mp).is_absolute():
        kwargs["model_params"] = str(path / mp)
    stored = lr.episode_arrays(lr.load_lerobot(path), episode)
    seed = int(records[episode]["seed"])
    env = gym.make(meta["env_id"], **kwargs)
    try:
        rewards = np.asarray(stored.get("next.reward", []), dtype=np.float64).reshape(-1)
        rec = record_episode(
            env,
            ActionReplay(stored["action"], lambda a: lr.action_from_targets(env, a)),
            seed,
            f"LeRobot {path.name}, episode {episode} (seed {seed})",
            stored={"reward (stored)": rewards} if rewards.size else None,
            steps=len(stored["action"]),
        )
    finally:
        env.close()
    if rewards.size:
        _compare_stored(rec, rewards)
    rec.kind = "dataset"
    rec.summary["stored success"] = bool(records[episode].get("success", False))
    return rec


def open_recording(
    source: str | Path,
    *,
    seed: int | None = None,
    episode: int = 0,
    mission: str | None = None,
    replay: bool = False,
    params: str | None = None,
    trust_pickle: bool = False,
    log_kwargs: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    nominal: bool = False,
) -> Recording:
    """The recording ``source`` names (see the module docstring for what it may be).

    Args:
        source: An env id, a run folder, a Minari or LeRobot dataset folder, or a joint log.
        seed: Env ids and runs: the episode's reset seed (default 0 for an id, the held-out
            ``TEST_SEED_BASE`` for a run).
        episode: Datasets: which stored episode.
        mission: Logs: a mission (``seed`` or a YAML file) to score the log against and draw.
        replay: Logs: simulate the log on the twin and show both.
        params: Logs with ``replay``: identified parameters (``rx150 sysid`` output).
        trust_pickle: Runs: accept a legacy pickled ``vecnormalize.pkl``.
        env_kwargs, nominal: Runs: as ``rx150 evaluate --env-kwargs`` and ``--nominal``.
        log_kwargs: Logs: keywords for ``read_log`` (``max_gap``, ``stamps``, ``topic``...).

    Raises:
        LoadError: a source that does not exist or cannot be read.
        ConfigError: a bad seed or episode, or an option that does not apply to the source.
    """
    kind = source_kind(source)
    if kind in ("env", "run") and seed is not None:
        check_number(seed, "seed (--seed)", 0, 2**31 - 1, integer=True)
    if (replay or mission or params) and kind != "log":
        what = {"env": "an env id", "run": "a run folder"}.get(kind, f"a {kind} dataset")
        raise ConfigError(f"--replay, --mission and --params apply to joint logs, not {what}")
    if kind == "env":
        from rx150_env.registration import scripted_policy

        env_id = str(source)
        s = 0 if seed is None else seed
        return _env_episode(env_id, {}, scripted_policy(env_id), s, f"{env_id} scripted, seed {s}")
    if kind == "run":
        from rx150_env.rl.comparison import load_run_policy
        from rx150_env.rl.seeds import TEST_SEED_BASE

        policy, cfg = load_run_policy(
            source, trust_pickle=trust_pickle, env_kwargs=env_kwargs, nominal=nominal
        )
        s = TEST_SEED_BASE if seed is None else seed
        title = f"run {Path(source).name} on {cfg['env_id']}, seed {s}"
        return _env_episode(cfg["env_id"], dict(cfg["env_kwargs"]), lambda env: policy, s, title)
    if kind == "minari":
        return _minari(Path(source), episode)
    if kind == "lerobot":
        return _lerobot(Path(source), episode)
    from rx150_env.logs import read_log

    log = read_log(source, **(log_kwargs or {}))
    if replay:
        from rx150_env.sim.params import load_params
        from rx150_env.twin.replay import replay as run_replay

        p = load_params(params).params if params else None
        return from_replay(run_replay(log, p), log)
    m = None
    if mission:
        from rx150_env.missions.mission import load_mission

        m = load_mission(mission)
    return from_joint_log(log, m)


def view(source: Any, **kwargs: Any) -> ViewPage:
    """The page of any run: a path or env id (``open_recording``, with its keywords), a
    ``Recording``, a ``JointLog``, a ``ReplayResult`` (``twin.replay``) or an ``EpisodeLog``
    (``rl.evaluation``). In a notebook the returned page shows itself; ``.save(path)`` writes
    it, ``.html`` is the page."""
    if isinstance(source, Recording):
        rec = source
    elif isinstance(source, JointLog):
        rec = from_joint_log(source)
    elif hasattr(source, "simulated") and hasattr(source, "logged"):
        rec = from_replay(source)
    elif hasattr(source, "joints") and hasattr(source, "times"):
        rec = from_episode_log(source)
    elif isinstance(source, (str, Path)):
        rec = open_recording(source, **kwargs)
    else:
        raise ConfigError(
            "view source must be a path, an env id, a Recording, a JointLog, a ReplayResult or "
            f"an EpisodeLog; got {type(source).__name__}"
        )
    return ViewPage(rec)
