"""Episode scores from logged joint angles, through DH forward kinematics.

This is what the report did by hand: take the joint angles a controller logged, push them
through the DH table, and compare the end-effector path with the planned one. It works on any
log (simulation or a real arm): times and joint angles in, numbers out. No MuJoCo import.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.kinematics import RX150_DH, DHTable, as_joint_array, ee_position
from rx150_env.arm.trajectory import CubicTrajectory
from rx150_env.errors import ConfigError, check_choice, check_number
from rx150_env.missions.mission import Mission

__all__ = [
    "EpisodeScore",
    "score_episode",
    "window_log",
    "estimate_lag",
    "WAYPOINT_TOLERANCE_M",
    "LAG_MIN_IMPROVEMENT",
    "LAG_RANGE_S",
    "LAG_RESOLUTION_S",
    "NO_LAG",
    "SCORE_WINDOWS",
]

#: A waypoint counts as reached when the end effector is this close at the waypoint's time.
WAYPOINT_TOLERANCE_M = 0.005
#: The lag is reported only when the best shift lowers the mean squared distance to the plan
#: by at least this fraction of its value at no shift (see ``estimate_lag``).
LAG_MIN_IMPROVEMENT = 0.05
#: Shifts searched (s): from 0.5 s early to 1.5 s late.
LAG_RANGE_S = (-0.5, 1.5)
#: Resolution of the lag (s): lags are whole multiples of it.
LAG_RESOLUTION_S = 1e-4
_LATTICE_PER_S = 10_000  # 1 / LAG_RESOLUTION_S; lags are n / this, the nearest float to n e-4
#: The lag reported when there is none: one shared NaN object, so that equal scores and their
#: dicts still compare equal (containers test identity before ``==``; NaN != NaN).
NO_LAG = float("nan")
_LAG_COARSE_S = 0.020  # first grid over the whole range
_LAG_COARSE_SAMPLES = 50  # log samples the coarse grid uses (every k-th)
_LAG_PARABOLA_2 = 10  # lattice points (1 ms) either side of the first vertex, second parabola
_LAG_WINDOW = 2  # lattice points either side of the current best in the final search
_LAG_MAX_MOVES = 50  # window moves before giving up on a runaway (non-convex) cost


@dataclass(frozen=True)
class EpisodeScore:
    """DH-based score of one episode.

    Attributes:
        rms_error_m: RMS distance between measured and planned positions at the same times.
        max_error_m: Largest such distance.
        waypoint_errors_m: Distance to each waypoint at its time (measured path interpolated).
        waypoints_reached: How many of those are within ``tolerance_m``.
        num_waypoints: Number of waypoints.
        lag_s: Delay of the measured path behind the plan (s); positive means late. NaN
            when no shift clearly aligns the path with the plan (see ``estimate_lag``).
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

    def __eq__(self, other: object) -> bool:
        # Field tuples, as every dataclass compared before Python 3.13: a tuple tests identity
        # before ==, so two scores without a lag (the one NO_LAG object) are equal. From 3.13 on
        # the generated __eq__ compares field by field, and NaN != NaN.
        if other.__class__ is not self.__class__:
            return NotImplemented
        return _field_tuple(self) == _field_tuple(other)

    def to_dict(self) -> dict[str, float | int | bool | list[float]]:
        """The fields as JSON-ready plain values."""
        d = asdict(self)
        d["waypoint_errors_m"] = list(self.waypoint_errors_m)
        return d


def _field_tuple(score: EpisodeScore) -> tuple:
    return tuple(getattr(score, f.name) for f in fields(score))


class _ReferencePositions:
    """The mission's reference position at many times at once (positions only).

    ``Mission.reference`` also returns velocity and acceleration and so costs about five times
    as much; the lag search needs only positions, tens of thousands of them. Same cubic
    segments and the same hold before 0 and after ``duration`` (agrees to 1e-15 m).
    """

    def __init__(self, mission: Mission) -> None:
        path = CubicTrajectory(mission.waypoints, mission.times, mission.velocities)
        # (P - 1, 12): per segment, the coefficients of t^0 .. t^3, each (x, y, z).
        self._coef = path.coefficients.reshape(path.coefficients.shape[0], 12).copy()
        self._times = mission.times
        self._first = mission.waypoints[0]
        self._last = mission.waypoints[-1]

    def __call__(self, s: NDArray) -> NDArray:
        times = self._times
        seg = np.searchsorted(times, s, side="right") - 1
        np.clip(seg, 0, times.size - 2, out=seg)
        u = (s - times[seg])[:, None]
        c = self._coef[seg]  # (M, 12): the four powers' (x, y, z) side by side
        x = c[:, 9:12] * u  # Horner
        x += c[:, 6:9]
        x *= u
        x += c[:, 3:6]
        x *= u
        x += c[:, 0:3]
        x[s < times[0]] = self._first
        x[s >= times[-1]] = self._last
        return x


def _shift_cost(ref: _ReferencePositions, t: NDArray, p: NDArray, taus: NDArray) -> NDArray:
    """Mean squared distance between ``p(t)`` and ``reference(t - tau)``, one per ``tau``."""
    x = ref((t[None, :] - taus[:, None]).ravel()).reshape(taus.size, t.size, 3)
    x -= p
    return np.einsum("kij,kij->k", x, x) / t.size


def estimate_lag(times: NDArray, measured: NDArray, mission: Mission) -> float:
    """The time shift that best aligns the measured path with the plan, or NaN.

    Least squares: the ``tau`` minimising ``J(tau)``, the mean squared distance between
    ``measured(t)`` and ``reference(t - tau)`` over the log's samples up to the mission's end,
    on a lattice of ``LAG_RESOLUTION_S`` in ``LAG_RANGE_S``. The plan is an analytic curve, so
    the estimate is not limited to the log's sample period. The search: ``J`` on a 20 ms grid
    (from at most 100 of the samples), then a parabola through the best grid point and its
    neighbours, then a window of +-1 ms on the lattice around the vertex, moved until its
    minimum is inside it.

    "Clearly better" rule: the lag is NaN unless the best shift lowers ``J`` by at least
    ``LAG_MIN_IMPROVEMENT`` (5 %) of ``J(0)``, and lies inside the searched range (a minimum at
    the range's end means the cost kept falling: no alignment was found). A path that does
    not follow the plan has no lag; neither has one whose delay is too small to matter next to
    its other errors.

    Args:
        times: (N,) sample times (s), increasing.
        measured: (N, 3) measured end-effector positions (m).
        mission: The mission that was flown.

    Returns:
        The lag (s), positive when the measured path is late; NaN by the rule above.
    """
    inside = times <= mission.duration
    t, p = times[inside], measured[inside]
    ref = _ReferencePositions(mission)
    n_lo = round(LAG_RANGE_S[0] * _LATTICE_PER_S)
    n_hi = round(LAG_RANGE_S[1] * _LATTICE_PER_S)
    step = round(_LAG_COARSE_S * _LATTICE_PER_S)

    # 1. Coarse grid over the whole range, on a thinned log (the cost is smooth in tau).
    stride = -(-t.size // _LAG_COARSE_SAMPLES)
    grid = np.arange(n_lo, n_hi + 1, step)
    n_best = int(grid[np.argmin(_shift_cost(ref, t[::stride], p[::stride], grid / _LATTICE_PER_S))])

    # 2. Two parabola steps on the full log: through the best grid point and its neighbours,
    # then through the vertex and +-1 ms. J(0) comes with the first batch.
    cost: dict[int, float] = {}
    for half in (step, _LAG_PARABOLA_2):
        n3 = [n for n in (n_best - half, n_best, n_best + half) if n_lo <= n <= n_hi]
        todo = [n for n in (*n3, 0) if n not in cost]
        taus = np.array(todo, dtype=np.float64) / _LATTICE_PER_S
        cost.update(zip(todo, _shift_cost(ref, t, p, taus).tolist(), strict=True))
        if len(n3) < 3:
            break  # at the range's end
        j_lo, j_mid, j_hi = (cost[n] for n in n3)
        curv = j_lo - 2.0 * j_mid + j_hi
        if curv <= 0:
            break
        n_best = int(np.clip(n_best + round(0.5 * half * (j_lo - j_hi) / curv), n_lo, n_hi))

    # 3. Lattice window around the vertex, moved until its minimum lies inside it.
    for _ in range(_LAG_MAX_MOVES):
        window = range(max(n_lo, n_best - _LAG_WINDOW), min(n_hi, n_best + _LAG_WINDOW) + 1)
        todo = [n for n in window if n not in cost]
        if todo:
            taus = np.array(todo, dtype=np.float64) / _LATTICE_PER_S
            cost.update(zip(todo, _shift_cost(ref, t, p, taus).tolist(), strict=True))
        n_best = min(window, key=lambda n: (cost[n], n))  # ties: the earlier shift
        if window[0] < n_best < window[-1] or n_best in (n_lo, n_hi):
            break

    clearly_better = cost[n_best] <= (1.0 - LAG_MIN_IMPROVEMENT) * cost[0]
    if not clearly_better or n_best in (n_lo, n_hi):
        return NO_LAG
    return n_best / _LATTICE_PER_S


#: What a score covers: ``"mission"`` (the report's score: 0 to the mission's last waypoint,
#: the end sample interpolated there) or ``"episode"`` (every sample given, e.g. the settle the
#: env runs after the mission too). ``rx150 score`` (``--end mission``/``log``) and the
#: Waypoints env (``score_window=``) take the same two.
SCORE_WINDOWS = ("mission", "episode")


def _cut_at(t: NDArray, q: NDArray, end: float) -> tuple[NDArray, NDArray]:
    """Samples up to ``end``, with one interpolated at ``end`` when none lies exactly there."""
    inside = t < end
    if np.any(t == end):
        inside |= t == end
        return t[inside], q[inside]
    at_end = np.array([np.interp(end, t, q[:, j]) for j in range(q.shape[1])])
    return np.append(t[inside], end), np.vstack([q[inside], at_end])


def score_episode(
    times: ArrayLike,
    joints: ArrayLike,
    mission: Mission,
    tolerance_m: float = WAYPOINT_TOLERANCE_M,
    table: DHTable = RX150_DH,
    window: str = "mission",
) -> EpisodeScore:
    """Score logged joint angles against a mission.

    The report's score (``window="mission"``) covers the mission from its start to its last
    waypoint; ``window="episode"`` scores every sample given (the env's settle after the
    mission too). The waypoint errors and the lag do not depend on the window.

    Args:
        times: (N,) sample times (s) since the mission start, increasing.
        joints: (N, 5) arm joint angles (rad), robot convention.
        mission: The mission that was flown.
        tolerance_m: Waypoint tolerance (m).
        table: DH table for FK (``RX150_DH``, or ``SEED_DH`` to score as the report did).
        window: ``"mission"`` or ``"episode"`` (``SCORE_WINDOWS``).

    Raises:
        ConfigError (a ValueError): mismatched or non-finite inputs, fewer than 2 samples, or
            a log that does not cover the mission.
    """
    tolerance_m = check_number(tolerance_m, "tolerance_m", 0.0, low_open=True, unit="m")
    window = check_choice(window, "window", SCORE_WINDOWS)
    t = np.asarray(times, dtype=np.float64)
    q = as_joint_array(joints, "joints")
    if t.ndim != 1 or q.shape != (t.size, 5) or t.size < 2:
        raise ConfigError(
            f"times must be (N,) and joints (N, 5) with N >= 2; got {t.shape} and {q.shape}"
        )
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConfigError("times must be finite and strictly increasing")
    if t[0] > 0.0 or t[-1] < mission.duration:
        raise ConfigError(
            f"the log covers t = {t[0]:.3f}..{t[-1]:.3f} s but the mission needs "
            f"0..{mission.duration} s"
        )
    if window == "mission" and t[-1] > mission.duration:
        t, q = _cut_at(t, q, float(mission.duration))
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


#: ``window_log``'s start hint: the arm counts as at rest when its joints move less than
#: ``_REST_RAD`` over ``_REST_S`` after the start, and as far from the first waypoint beyond
#: ``_FAR_M``; motion starts where a joint has moved ``_ONSET_RAD`` from its pose at the start.
_REST_S, _REST_RAD, _FAR_M, _ONSET_RAD = 0.25, 0.005, 0.02, 0.01


def window_log(
    times: ArrayLike,
    joints: ArrayLike,
    mission: Mission,
    start: float = 0.0,
    end: float | str = "mission",
    table: DHTable = RX150_DH,
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[str]]:
    """The part of a joint log that a mission covers, and hints when the start looks wrong.

    Args:
        times: (N,) log times (s), any origin.
        joints: (N, 5) joint angles (rad).
        mission: The mission.
        start: The mission's start, seconds after the log's first sample (>= 0).
        end: Where scoring stops, seconds after the log's first sample (> ``start``);
            ``"mission"`` (default) is ``start`` + the mission's duration, ``"log"`` the
            log's last sample. The first sample at or past the end is kept, so the window
            covers the mission whenever the log does.

    Returns:
        ``(t, q, hints)``: times since the mission start (from 0), the joints, and lines to
        show a user (e.g. the arm at rest far from the first waypoint at ``start``).

    Raises:
        ConfigError: ``start`` or ``end`` out of range (named ``--start`` / ``--end``).
    """
    start = check_number(start, "--start", 0.0, unit="s")
    t_all = np.asarray(times, dtype=np.float64)
    q_all = as_joint_array(joints, "joints")
    if t_all.ndim != 1 or q_all.shape != (t_all.size, 5) or t_all.size < 2:
        raise ConfigError(
            f"times must be (N,) and joints (N, 5) with N >= 2; got {t_all.shape} and {q_all.shape}"
        )
    if isinstance(end, str):
        if end not in ("mission", "log"):
            raise ConfigError(f"--end must be a number of seconds, 'mission' or 'log'; got {end!r}")
        end_rel = mission.duration if end == "mission" else math.inf
    else:
        end_rel = check_number(end, "--end", start, low_open=True, unit="s") - start
    t_log = t_all - t_all[0] - start
    if t_log[-1] <= 0.0:
        raise ConfigError(
            f"--start {start:g} s: the log ends {float(t_all[-1] - t_all[0]):.3f} s after its start"
        )
    # A wall-clock log has no sample exactly at the window's edges: interpolate one there, as
    # the scorer does inside the window.
    if not np.any(t_log == 0.0):
        i = int(np.searchsorted(t_log, 0.0))
        at_start = np.array([np.interp(0.0, t_log, q_all[:, j]) for j in range(5)])
        t_log = np.insert(t_log, i, 0.0)
        q_all = np.insert(q_all, i, at_start, axis=0)
    keep = (t_log >= 0.0) & (t_log <= end_rel)
    t, q = t_log[keep], q_all[keep]
    if math.isfinite(end_rel) and t_log[-1] > end_rel and not np.any(t == end_rel):
        t, q = _cut_at(t_log[t_log >= 0.0], q_all[t_log >= 0.0], end_rel)
    hints: list[str] = []
    if t.size >= 2:
        after = t_log >= 0.0
        t_after, q_after = t_log[after], q_all[after]
        still = float(np.max(np.abs(q_after[t_after <= _REST_S] - q[0]))) < _REST_RAD
        far = float(np.linalg.norm(ee_position(q[0], table) - mission.waypoints[0]))
        if still and far > _FAR_M:
            moved = np.flatnonzero(np.max(np.abs(q_after - q[0]), axis=1) > _ONSET_RAD)
            onset = (
                f"; the arm starts moving {start + float(t_after[moved[0]]):.2f} s after the "
                "log's start"
                if moved.size
                else ""
            )
            hints.append(
                f"at --start {start:g} s the arm is at rest {1e3 * far:.0f} mm from the mission's "
                f"first waypoint: is --start right?{onset}"
            )
    return t, q, hints
