"""``Recording``: one run of the arm as the viewer shows it, whatever it came from.

A recording is a time axis, one or more tracks (the model's ``qpos`` at each sample: the logged
arm, its twin), plots (named series over the same samples: joints, errors, reward terms), the
mission (waypoints and planned path) and the figures of the run (the episode score, replay
RMS...), always computed on the full data: the page decimates for display only.

Builders, one per source: ``from_joint_log`` (bags, CSV, ``run-script --log``),
``from_replay`` (a log and its simulated twin), ``from_episode_log`` (an ``EpisodeLog`` of
``rx150_env.rl.evaluation``) and ``record_episode`` (runs a policy in an env and keeps the whole
``qpos``, the reward terms of every step and the score).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, GRIPPER_HOME
from rx150_env.errors import ConfigError
from rx150_env.logs import JointLog
from rx150_env.missions.mission import Mission
from rx150_env.missions.scoring import EpisodeScore
from rx150_env.sim.model import load_model

__all__ = [
    "Track",
    "Series",
    "Plot",
    "Recording",
    "log_qpos",
    "from_joint_log",
    "from_replay",
    "from_episode_log",
    "record_episode",
]

_N = len(ARM_JOINT_NAMES)
#: Scalar ``info`` distances (m) an episode plots over time, in mm.
_DISTANCES = ("tracking_error", "distance")
#: The colour a second track (the twin) is drawn in, over or beside the first.
TWIN_RGBA = (0.2, 0.6, 1.0, 0.45)


@dataclass(frozen=True)
class Track:
    """One arm drawn in 3D.

    Attributes:
        name: Legend name ("log", "twin", "episode").
        qpos: (N, nq) the model's positions at every sample of the recording.
        rgba: A single colour for every geom (a ghost), or None for the model's own colours.
    """

    name: str
    qpos: NDArray[np.float64]
    rgba: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Series:
    """One line of a plot: ``values`` (N,) at the recording's sample times; ``color`` picks
    the palette entry (None: the series' index), ``dashed`` draws it dashed (a twin's line)."""

    name: str
    values: NDArray[np.float64]
    color: int | None = None
    dashed: bool = False


@dataclass(frozen=True)
class Plot:
    """A panel of lines that share a unit."""

    title: str
    unit: str
    series: tuple[Series, ...]


@dataclass
class Recording:
    """One run as the viewer shows it.

    Attributes:
        title: The page's heading.
        kind: ``"episode"``, ``"log"``, ``"replay"`` or ``"dataset"``.
        model: The compiled model the tracks' ``qpos`` belong to.
        time: (N,) strictly increasing sample times (s).
        tracks: The arms drawn (the first one's end-effector path is drawn too).
        plots: Panels synchronised with the timeline.
        mission: The mission flown, if any (its waypoints and planned path are drawn).
        target: A Reach/PickPlace target position (m, world), if any.
        summary: The run's figures (name -> value), computed on the full data.
        mocap_pos: (nmocap, 3) mocap body positions (a task's target marker), if any.
    """

    title: str
    kind: str
    model: mujoco.MjModel
    time: NDArray[np.float64]
    tracks: list[Track]
    plots: list[Plot] = field(default_factory=list)
    mission: Mission | None = None
    target: NDArray[np.float64] | None = None
    summary: dict[str, Any] = field(default_factory=dict)
    mocap_pos: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=np.float64)
        n = t.size
        if t.ndim != 1 or n < 1 or not np.isfinite(t).all() or (np.diff(t) <= 0).any():
            raise ConfigError("recording time must be 1-D, finite and strictly increasing")
        self.time = t
        if not self.tracks:
            raise ConfigError("a recording needs at least one track")
        for tr in self.tracks:
            if tr.qpos.shape != (n, self.model.nq):
                raise ConfigError(
                    f"track {tr.name!r}: qpos must have shape ({n}, {self.model.nq}); "
                    f"got {tr.qpos.shape}"
                )
        for p in self.plots:
            for s in p.series:
                if np.shape(s.values) != (n,):
                    raise ConfigError(
                        f"plot {p.title!r} series {s.name!r}: values must have shape ({n},); "
                        f"got {np.shape(s.values)}"
                    )


def log_qpos(log_q: NDArray, fingers: NDArray | None, model: mujoco.MjModel) -> NDArray:
    """(N, nq) model positions for logged arm angles (N, 5) and finger positions (N, 2; NaN:
    not measured, drawn at ``GRIPPER_HOME``): the arm and fingers are the first 7 ``qpos``."""
    q = np.asarray(log_q, dtype=np.float64)
    out = np.tile(model.qpos0, (q.shape[0], 1))
    out[:, :_N] = q
    if model.nq >= _N + 2:
        left = GRIPPER_HOME if fingers is None else np.asarray(fingers, dtype=np.float64)[:, 0]
        left = np.where(np.isfinite(left), left, GRIPPER_HOME)
        out[:, _N] = left
        out[:, _N + 1] = -left
    return out


def _joint_plot(title: str, tracks: dict[str, NDArray]) -> Plot:
    series = []
    for k, (label, q) in enumerate(tracks.items()):
        for j, name in enumerate(ARM_JOINT_NAMES):
            full = name + (f" ({label})" if label else "")
            series.append(Series(full, np.degrees(q[:, j]), color=j, dashed=k > 0))
    return Plot(title, "deg", tuple(series))


def _score_summary(score: EpisodeScore | None) -> dict[str, Any]:
    if score is None:
        return {}
    return {
        "DH rms error (mm)": 1e3 * score.rms_error_m,
        "DH max error (mm)": 1e3 * score.max_error_m,
        "waypoints reached": f"{score.waypoints_reached}/{score.num_waypoints}",
        "lag (ms)": 1e3 * score.lag_s,
        "success": bool(score.success),
    }


def _mission_error(mission: Mission, times: NDArray, joints: NDArray, n: int) -> Plot:
    """Distance of the DH end effector from the mission's planned position at the same time
    (mm) over the samples ``score_episode`` scores (``window_log``'s, the first ``n`` of the
    log: the mission starts with it); NaN after them."""
    from rx150_env.arm.kinematics import ee_position

    err = np.full(n, np.nan)
    planned = mission.reference(times)[0]
    err[: times.size] = 1e3 * np.linalg.norm(ee_position(joints) - planned, axis=1)
    return Plot("distance from the planned path (DH)", "mm", (Series("error", err),))


def from_joint_log(
    log: JointLog, mission: Mission | None = None, model: mujoco.MjModel | None = None
) -> Recording:
    """A joint log (bag, CSV, ``run-script --log``) as a recording; with a mission (flown from
    the log's start), the DH score of the part it covers (as ``rx150 score`` computes it), its
    waypoints and planned path, and the distance from that path over time."""
    from rx150_env.missions.scoring import score_episode, window_log

    log = log.shifted()
    model = load_model("scene") if model is None else model
    plots = [_joint_plot("joints", {"": log.q})]
    if np.isfinite(log.fingers[:, 0]).any():
        plots.append(Plot("fingers", "mm", (Series("left finger", 1e3 * log.fingers[:, 0]),)))
    summary: dict[str, Any] = {
        "source": log.source,
        "duration (s)": log.duration,
        "samples": len(log),
        "commands": 0 if log.commands is None else len(log.commands),
    }
    if mission is not None:
        times, joints, _ = window_log(log.time, log.q, mission)
        summary.update(_score_summary(score_episode(times=times, joints=joints, mission=mission)))
        plots.append(_mission_error(mission, times, joints, len(log)))
    return Recording(
        title=f"log {log.source}",
        kind="log",
        model=model,
        time=np.asarray(log.time),
        tracks=[Track("log", log_qpos(log.q, log.fingers, model))],
        plots=plots,
        mission=mission,
        summary=summary,
    )


def from_replay(result: Any, log: JointLog | None = None) -> Recording:
    """A replay (``rx150_env.twin.replay.ReplayResult``): the logged arm and its simulated
    twin, their joints, the twin's error per joint and at the end effector over time."""
    from rx150_env.arm.kinematics import ee_position

    model = load_model("scene")
    fingers = None if log is None else log.fingers
    logged, sim = np.asarray(result.logged), np.asarray(result.simulated)
    err = np.degrees(sim - logged)
    ee = 1e3 * np.linalg.norm(ee_position(sim) - ee_position(logged), axis=1)
    plots = [
        _joint_plot("joints: log and twin", {"log": logged, "twin": sim}),
        Plot(
            "twin - log",
            "deg",
            tuple(Series(n, err[:, j]) for j, n in enumerate(ARM_JOINT_NAMES)),
        ),
        Plot("end-effector distance twin to log", "mm", (Series("ee distance", ee),)),
    ]
    d = result.to_dict()
    summary: dict[str, Any] = {
        "source": d["source"],
        "duration (s)": d["duration_s"],
        "samples": d["samples"],
        "rms all joints (deg)": d["rms_all_deg"],
        "ee rms (mm)": d["ee_rms_mm"],
        "lag (ms)": 1e3 * d["lag_s"],
    }
    for name, r, m in zip(d["joints"], d["rms_deg"], d["max_deg"], strict=True):
        summary[f"{name} rms / max (deg)"] = f"{r:.3f} / {m:.3f}"
    return Recording(
        title=f"replay of {result.source}: log and twin",
        kind="replay",
        model=model,
        time=np.asarray(result.time),
        tracks=[
            Track("log", log_qpos(logged, fingers, model)),
            Track("twin", log_qpos(sim, fingers, model), TWIN_RGBA),
        ],
        plots=plots,
        summary=summary,
    )


def from_episode_log(episode: Any, model: mujoco.MjModel | None = None) -> Recording:
    """An ``EpisodeLog`` (``rx150_env.rl.evaluation``): its joints (the arm only; fingers at
    home), mission and score."""
    model = load_model("scene") if model is None else model
    joints = np.asarray(episode.joints, dtype=np.float64)
    summary: dict[str, Any] = {"seed": episode.seed, "return": float(episode.total_reward)}
    summary["success"] = bool(episode.success)
    summary.update(_score_summary(episode.score))
    if episode.final_distance is not None:
        summary["final distance (mm)"] = 1e3 * float(episode.final_distance)
    return Recording(
        title=f"episode, seed {episode.seed}",
        kind="episode",
        model=model,
        time=np.asarray(episode.times, dtype=np.float64),
        tracks=[Track("episode", log_qpos(joints, None, model))],
        plots=[_joint_plot("joints", {"": joints})],
        mission=episode.mission,
        target=None if episode.target is None else np.asarray(episode.target),
        summary=summary,
    )


def record_episode(
    env: Any,
    policy: Any,
    seed: int,
    title: str = "",
    stored: dict[str, NDArray] | None = None,
    steps: int | None = None,
) -> Recording:
    """Run one episode of ``env`` (``gymnasium.make``'d) with ``policy`` from ``seed`` and keep
    what the viewer shows: the whole ``qpos`` after the reset and after every step, the reward
    and every ``info["reward_<term>"]``, the mission and its DH score, the target.

    Args:
        env: An RX150 env.
        policy: Has ``predict(obs, deterministic=True)`` (a dataset's actions: ``ActionReplay``).
        seed: Reset seed.
        title: The page's heading (default: the env id and seed).
        stored: Extra series (name -> (steps,) values per step, e.g. a dataset's stored
            rewards) plotted beside the replayed reward; the reset's sample holds NaN.
        steps: Stop after this many steps even if the episode goes on (stored actions run out).
    """
    from rx150_env.rl.rollout import rollout

    u = env.unwrapped
    qpos, times, rewards = [], [], []
    terms: dict[str, list[float]] = {}
    errors: dict[str, list[float]] = {}  # info["tracking_error"], info["distance"] (m)
    info: dict[str, Any] = {}
    for step in rollout(env, policy, seed):
        qpos.append(u.data.qpos.copy())
        times.append(step.index * u.dt)
        rewards.append(step.reward if step.index else math.nan)
        for k, v in step.info.items():
            if k.startswith("reward_") and np.ndim(v) == 0:
                terms.setdefault(k[len("reward_") :], [math.nan] * step.index).append(float(v))
        for k in _DISTANCES:
            v = step.info.get(k)
            if v is not None and np.ndim(v) == 0:
                errors.setdefault(k, [math.nan] * step.index).append(1e3 * float(v))
        for vals in (*terms.values(), *errors.values()):
            if len(vals) < len(times):
                vals.append(math.nan)
        info = step.info
        if steps is not None and step.index >= steps:
            break
    q = np.array(qpos)
    plots = [_joint_plot("joints", {"": q[:, :_N]})]
    reward_series = [Series("reward", np.array(rewards))]
    if stored:
        for name, values in stored.items():
            v = np.full(len(times), math.nan)
            stored_v = np.asarray(values, dtype=np.float64)[: len(times) - 1]
            v[1 : 1 + stored_v.size] = stored_v
            reward_series.append(Series(name, v))
    plots.append(Plot("reward", "", tuple(reward_series)))
    if terms:
        plots.append(
            Plot("reward terms", "", tuple(Series(k, np.array(v)) for k, v in terms.items()))
        )
    if errors:
        series = tuple(Series(k.replace("_", " "), np.array(v)) for k, v in errors.items())
        plots.append(Plot("distance", "mm", series))
    mission = getattr(u, "mission", None)
    score = getattr(getattr(u, "task", None), "score", None)
    summary: dict[str, Any] = {
        "env": getattr(env.spec, "id", type(u).__name__),
        "seed": seed,
        "steps": len(times) - 1,
        "return": float(np.nansum(rewards)),
        "success": bool(info.get("is_success", score.success if score else False)),
    }
    summary.update(_score_summary(score))
    if "distance" in info:
        summary["final distance (mm)"] = 1e3 * float(info["distance"])
    target = getattr(u, "target", None)
    return Recording(
        title=title or f"{summary['env']}, seed {seed}",
        kind="episode",
        model=u.model,
        time=np.array(times),
        tracks=[Track("episode", q)],
        plots=plots,
        mission=mission if isinstance(mission, Mission) else None,
        target=None if target is None else np.array(target, dtype=np.float64),
        summary=summary,
        mocap_pos=u.data.mocap_pos.copy() if u.model.nmocap else None,
    )
