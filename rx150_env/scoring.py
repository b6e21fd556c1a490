"""Episode scores from logged joint angles, through DH forward kinematics.

This is what the report did by hand: take the joint angles a controller logged, push them
through the DH table, and compare the end-effector path with the planned one. It works on any
log (simulation or a real arm): times and joint angles in, numbers out. No MuJoCo import.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.kinematics import RX150_DH, DHTable, as_joint_array, ee_position
from rx150_env.mission import Mission

__all__ = ["EpisodeScore", "score_episode", "estimate_lag", "WAYPOINT_TOLERANCE_M"]

#: A waypoint counts as reached when the end effector is this close at the waypoint's time.
WAYPOINT_TOLERANCE_M = 0.005
_LAG_RANGE_S = (-0.5, 1.5)
# Three-stage grid search over the shift: 20 ms, then 1 ms, then 0.1 ms.
_LAG_STEPS_S = (0.020, 0.001, 0.0001)


@dataclass(frozen=True)
class EpisodeScore:
    """DH-based score of one episode.

    Attributes:
        rms_error_m: RMS distance between measured and planned positions at the same times.
        max_error_m: Largest such distance.
        waypoint_errors_m: Distance to each waypoint at its time (measured path interpolated).
        waypoints_reached: How many of those are within ``tolerance_m``.
        num_waypoints: Number of waypoints.
        lag_s: Delay of the measured path behind the plan (s); positive means late.
        success: Every waypoint reached.
        tolerance_m: The waypoint tolerance used.
    """

    rms_error_m: float
    max_error_m: float
    waypoint_errors_m: tuple[float, ...]
    waypoints_reached: int
    num_waypoints: int
    lag_s: float
    success: bool
    tolerance_m: float

    def to_dict(self) -> dict[str, float | int | bool | list[float]]:
        d = asdict(self)
        d["waypoint_errors_m"] = list(self.waypoint_errors_m)
        return d


def estimate_lag(times: NDArray, measured: NDArray, mission: Mission) -> float:
    """The time shift that best aligns the measured path with the plan.

    Least-squares cross-correlation: the ``tau`` minimising the mean squared distance between
    ``measured(t)`` and ``reference(t - tau)`` over the mission's duration. Because the plan is
    an analytic curve it is evaluated at any shift, so the estimate is not limited to the log's
    sample period (20 ms grid, refined to 1 ms, then 0.1 ms).
    """
    inside = times <= mission.duration
    t, p = times[inside], measured[inside]

    def cost(taus: NDArray) -> NDArray:
        ref = mission.reference((t[None, :] - taus[:, None]).ravel())[0]
        diff = ref.reshape(taus.size, t.size, 3) - p[None]
        return np.einsum("kij,kij->k", diff, diff)

    taus = np.arange(_LAG_RANGE_S[0], _LAG_RANGE_S[1] + 1e-12, _LAG_STEPS_S[0])
    best = float(taus[np.argmin(cost(taus))])
    for coarse, fine in zip(_LAG_STEPS_S[:-1], _LAG_STEPS_S[1:], strict=True):
        taus = best + np.arange(-coarse, coarse + 1e-12, fine)
        best = float(taus[np.argmin(cost(taus))])
    return best


def score_episode(
    times: ArrayLike,
    joints: ArrayLike,
    mission: Mission,
    tolerance_m: float = WAYPOINT_TOLERANCE_M,
    table: DHTable = RX150_DH,
) -> EpisodeScore:
    """Score logged joint angles against a mission.

    Args:
        times: (N,) sample times (s) since the mission start, increasing.
        joints: (N, 5) arm joint angles (rad), robot convention.
        mission: The mission that was flown.
        tolerance_m: Waypoint tolerance (m).
        table: DH table for FK (``RX150_DH``, or ``SEED_DH`` to score as the report did).

    Raises:
        ValueError: mismatched or non-finite inputs, fewer than 2 samples, or a log that does
            not cover the mission.
    """
    t = np.asarray(times, dtype=np.float64)
    q = as_joint_array(joints, "joints")
    if t.ndim != 1 or q.shape != (t.size, 5) or t.size < 2:
        raise ValueError(
            f"times must be (N,) and joints (N, 5) with N >= 2; got {t.shape} and {q.shape}"
        )
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("times must be finite and strictly increasing")
    if t[0] > 0.0 or t[-1] < mission.duration:
        raise ValueError(
            f"the log covers t = {t[0]:.3f}..{t[-1]:.3f} s but the mission needs "
            f"0..{mission.duration} s"
        )
    if not tolerance_m > 0:
        raise ValueError(f"tolerance_m must be > 0; got {tolerance_m}")
    measured = ee_position(q, table)
    planned = mission.reference(t)[0]
    err = np.linalg.norm(measured - planned, axis=1)
    at_waypoints = np.stack([np.interp(mission.times, t, measured[:, k]) for k in range(3)], axis=1)
    wp_err = np.linalg.norm(at_waypoints - mission.waypoints, axis=1)
    reached = int(np.sum(wp_err <= tolerance_m))
    return EpisodeScore(
        rms_error_m=float(np.sqrt(np.mean(err**2))),
        max_error_m=float(err.max()),
        waypoint_errors_m=tuple(float(e) for e in wp_err),
        waypoints_reached=reached,
        num_waypoints=mission.num_waypoints,
        lag_s=estimate_lag(t, measured, mission),
        success=reached == mission.num_waypoints,
        tolerance_m=float(tolerance_m),
    )
