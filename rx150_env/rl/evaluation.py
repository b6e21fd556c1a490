"""Run policies for whole episodes and collect what the reports need.

Any object with an SB3-style ``predict(obs, deterministic=True) -> (action, state)`` works: the
scripted baseline, a trained SB3 model (wrapped by ``NormalizedPolicy`` when it was trained
behind ``VecNormalize``), or a random policy.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import NUM_ARM_JOINTS, ee_position
from rx150_env.missions.mission import Mission
from rx150_env.missions.scoring import EpisodeScore
from rx150_env.rl.rollout import rollout

__all__ = ["EpisodeLog", "run_episode", "NormalizedPolicy", "summarize"]


@dataclass
class EpisodeLog:
    """One episode: the joints logged after every step and what came of it.

    Attributes:
        seed: Reset seed.
        times: (N,) control times (s).
        joints: (N, 5) logged arm joint angles (rad).
        mission: Waypoints: the mission flown; Reach: None.
        score: Waypoints: the DH episode score.
        final_distance: Reach: distance to the target at the last step (m).
        target: Reach: the episode's target (m).
        success: ``info["is_success"]`` of the last step.
        total_reward: Undiscounted return.
        frames: Rendered frames when asked for.
    """

    seed: int
    times: NDArray
    joints: NDArray
    mission: Mission | None = None
    score: EpisodeScore | None = None
    final_distance: float | None = None
    target: NDArray | None = None
    success: bool = False
    total_reward: float = 0.0
    frames: list[NDArray] = field(default_factory=list)

    @property
    def measured(self) -> NDArray:
        """(N, 3) end-effector positions from the logged joints (DH FK)."""
        return ee_position(self.joints)


class NormalizedPolicy:
    """An SB3 model trained behind ``VecNormalize``, acting on raw observations."""

    def __init__(self, model: Any, vec_normalize: Any | None) -> None:
        self.model = model
        self.vec_normalize = vec_normalize

    def predict(
        self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray, Any]:
        """SB3's ``predict`` on the observation normalised with the run's statistics."""
        if self.vec_normalize is not None:
            obs = self.vec_normalize.normalize_obs(obs)
        return self.model.predict(obs, state, episode_start, deterministic=deterministic)


def run_episode(
    env: gym.Env,
    policy: Any,
    seed: int,
    render_every: int = 0,
    on_reset: Callable[[], None] | None = None,
) -> EpisodeLog:
    """Run one episode of ``env`` with ``policy`` from ``env.reset(seed=seed)``.

    Args:
        env: An RX150 env (``gymnasium.make``'d).
        policy: Has ``predict(obs, deterministic=True)``.
        seed: Reset seed.
        render_every: Keep ``env.render()`` every this many steps (0: none; needs
            ``render_mode="rgb_array"``).
        on_reset: Called after the reset (None: the policy's ``reset``, if it has one).
    """
    unwrapped = env.unwrapped
    frames: list[NDArray] = []
    total = 0.0
    times: list[float] = []
    joints: list[NDArray] = []
    for step in rollout(env, policy, seed, on_reset=on_reset):
        # A frame shows the state the policy acts on: after the reset and every render_every steps.
        if render_every and step.index % render_every == 0:
            frames.append(env.render())
        total += step.reward
        times.append(step.index * unwrapped.dt)
        joints.append(unwrapped.data.qpos[:NUM_ARM_JOINTS].copy())
        info = step.info
    if render_every and step.index % render_every != 0:
        frames.append(env.render())
    log = EpisodeLog(
        seed=seed,
        times=np.array(times),
        joints=np.array(joints),
        success=bool(info.get("is_success", False)),
        total_reward=total,
        frames=frames,
    )
    if hasattr(unwrapped, "mission"):
        log.mission = unwrapped.mission
        score = getattr(unwrapped.task, "score", None)
        log.score = score
    if "distance" in info:
        log.final_distance = float(info["distance"])
    target = getattr(unwrapped, "target", None)
    if target is not None:
        log.target = np.array(target, dtype=np.float64)
    return log


def _miss(log: EpisodeLog) -> dict[str, Any]:
    """Where a Reach episode missed: its seed, final distance, target (and its azimuth, radius
    from the waist axis and height) and where the waist ended."""
    out: dict[str, Any] = {"seed": log.seed, "final_distance_m": log.final_distance}
    if log.target is not None:
        x, y, z = (float(v) for v in log.target)
        out.update(
            target_m=[x, y, z],
            target_azimuth_deg=math.degrees(math.atan2(y, x)),
            target_radius_m=math.hypot(x, y),
        )
    out["final_waist_deg"] = math.degrees(float(log.joints[-1, 0]))
    return out


def _mean_finite(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def summarize(logs: list[EpisodeLog]) -> dict[str, Any]:
    """Mean figures over episodes (Waypoints: DH scores; Reach: distances and success)."""
    out: dict[str, Any] = {"episodes": len(logs)}
    scores = [log.score for log in logs if log.score is not None]
    if scores:
        out.update(
            rms_error_m=float(np.mean([s.rms_error_m for s in scores])),
            max_error_m=float(np.mean([s.max_error_m for s in scores])),
            worst_max_error_m=float(np.max([s.max_error_m for s in scores])),
            worst_waypoint_error_m=float(np.max([max(s.waypoint_errors_m) for s in scores])),
            waypoints_reached=float(np.mean([s.waypoints_reached for s in scores])),
            waypoints_reached_fraction=float(
                np.sum([s.waypoints_reached for s in scores])
                / np.sum([s.num_waypoints for s in scores])
            ),
            # A policy that does not track has no lag (NaN): average the episodes that have one.
            lag_s=_mean_finite([s.lag_s for s in scores]),
            lag_episodes=int(np.isfinite([s.lag_s for s in scores]).sum()),
            # An episode cut short by a physics error has no score: it counts as a failure.
            success_rate=float(
                np.mean([log.score is not None and log.score.success for log in logs])
            ),
            unscored_episodes=len(logs) - len(scores),
        )
    dists = [log.final_distance for log in logs if log.final_distance is not None]
    if dists:
        d = np.array(dists)
        # Distance rules other than the task's own success have names of their own.
        out.update(
            within_5mm_rate=float(np.mean(d < 0.005)),
            within_10mm_rate=float(np.mean(d < 0.010)),
            within_20mm_rate=float(np.mean(d < 0.020)),
            mean_final_distance_m=float(d.mean()),
            median_final_distance_m=float(np.median(d)),
            misses=[_miss(log) for log in logs if not log.success],
        )
        # Success is the task's success: the env's own flag at the last step (Reach: the
        # final distance under 5 mm; PickPlace: the cube within 2 cm of its target).
        out["success_rate"] = float(np.mean([log.success for log in logs]))
    out["mean_return"] = float(np.mean([log.total_reward for log in logs]))
    return out
