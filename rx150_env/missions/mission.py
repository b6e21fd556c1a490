"""Waypoint missions as data: the report's seed mission, YAML files, and random missions.

A mission is a timed list of Cartesian waypoints of the ``ee_gripper`` point in the base frame,
with a velocity at each waypoint; ``cubic_polytraj`` turns it into the reference path.

YAML schema (all keys other than ``description`` required unless noted; unknown keys rejected)::

    name: my_mission            # str
    description: "..."          # optional str
    waypoints: [[x, y, z], ...] # P >= 2 points, metres, base frame, z >= 0
    times: [t0, t1, ...]        # P strictly increasing seconds, t0 = 0
    velocities: [[vx, vy, vz], ...]  # optional, P rows, m/s (default all zero)

Every waypoint, and the whole cubic path between them, must be reachable by the arm within its
joint limits and stay above the floor (z >= 0); otherwise ``load_mission`` raises a
``ConfigError`` (a ``ValueError``) naming the waypoint (or time) and how far it lies outside. The
floor is checked exactly (the lowest point of each cubic segment, from its coefficients); the
reach on at least ``MIN_SAMPLES_PER_SEGMENT`` samples per segment and at 100 Hz, so no segment,
however short, escapes the check.

Limits, checked before any work that grows with them: ``MAX_WAYPOINTS`` waypoints,
``MAX_DURATION_S`` seconds, and YAML files of ``MAX_MISSION_BYTES`` (``rx150_env.yaml_io``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik_batch
from rx150_env.arm.kinematics import RX150_DH
from rx150_env.arm.trajectory import CubicTrajectory
from rx150_env.errors import ConfigError, LoadError
from rx150_env.yaml_io import load_yaml

__all__ = [
    "Mission",
    "load_mission",
    "random_mission",
    "mission_from_dict",
    "check_reachable",
    "MISSION_NAMES",
    "MAX_WAYPOINTS",
    "MAX_DURATION_S",
    "MAX_MISSION_BYTES",
    "MIN_SAMPLES_PER_SEGMENT",
]

_REQUIRED = ("name", "waypoints", "times")
_OPTIONAL = ("description", "velocities")
_CHECK_RATE_HZ = 100.0
#: Most waypoints a mission may have.
MAX_WAYPOINTS = 1000
#: Longest mission (s); the envs' time limit is far shorter (60 s).
MAX_DURATION_S = 3600.0
#: Largest mission file read (bytes).
MAX_MISSION_BYTES = 256 * 1024
#: Reach samples in every segment, however short (plus the 100 Hz grid and the lowest point).
MIN_SAMPLES_PER_SEGMENT = 8
#: Named missions shipped with the package.
MISSION_NAMES = ("seed",)


@dataclass(frozen=True, eq=False)
class Mission:
    """A timed Cartesian waypoint mission.

    Attributes:
        name: Label used in reports.
        waypoints: (P, 3) positions of the ee_gripper point in the base frame (m).
        times: (P,) strictly increasing times (s), starting at 0.
        velocities: (P, 3) velocities at the waypoints (m/s).
        description: Free text.
    """

    name: str
    waypoints: NDArray[np.float64]
    times: NDArray[np.float64]
    velocities: NDArray[np.float64]
    description: str = ""
    _path: CubicTrajectory = field(init=False, repr=False)

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints, dtype=np.float64)
        tt = np.array(self.times, dtype=np.float64)
        vv = np.array(self.velocities, dtype=np.float64)
        for arr in (wp, tt, vv):
            arr.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        object.__setattr__(self, "times", tt)
        object.__setattr__(self, "velocities", vv)
        # CubicTrajectory validates shapes, ordering and finiteness, naming the field.
        object.__setattr__(self, "_path", CubicTrajectory(wp, tt, vv))

    @property
    def duration(self) -> float:
        """Time of the last waypoint (s)."""
        return float(self.times[-1])

    @property
    def num_waypoints(self) -> int:
        """How many waypoints the mission has."""
        return int(self.waypoints.shape[0])

    def reference(self, t: float | NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Reference position, velocity and acceleration at time(s) ``t`` (s).

        Returns (3,) arrays for scalar ``t`` and (M, 3) arrays for ``t`` of shape (M,). Before 0
        and after ``duration`` the position is held with zero velocity.
        """
        q, qd, qdd = self._path(t)
        return q, qd, qdd

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, as written in the YAML files."""
        return {
            "name": self.name,
            "description": self.description,
            "waypoints": self.waypoints.tolist(),
            "times": self.times.tolist(),
            "velocities": self.velocities.tolist(),
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mission):
            return NotImplemented
        return (
            self.name == other.name
            and np.array_equal(self.waypoints, other.waypoints)
            and np.array_equal(self.times, other.times)
            and np.array_equal(self.velocities, other.velocities)
        )

    def __hash__(self) -> int:
        return hash((self.name, self.waypoints.tobytes(), self.times.tobytes()))


def _matrix(value: Any, key: str, rows: int | None, source: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(
            f"{source}: mission field '{key}' must be a list of [x, y, z] numbers"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != 3 or (rows is not None and arr.shape[0] != rows):
        want = f"({rows}, 3)" if rows is not None else "(P, 3)"
        raise ConfigError(
            f"{source}: mission field '{key}' must have shape {want}; got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{source}: mission field '{key}' contains NaN or inf")
    return arr


def _check_size(waypoints: int, duration: float, name: str) -> None:
    """The limits that bound the work of every later check (cheap: no arrays are built)."""
    if waypoints > MAX_WAYPOINTS:
        raise ConfigError(
            f"mission '{name}' has {waypoints} waypoints; the limit is MAX_WAYPOINTS = "
            f"{MAX_WAYPOINTS}"
        )
    if not duration <= MAX_DURATION_S:
        raise ConfigError(
            f"mission '{name}' lasts {duration:g} s; the limit is MAX_DURATION_S = "
            f"{MAX_DURATION_S:g} s"
        )


def _lowest_points(coef: NDArray, h: NDArray) -> tuple[NDArray, NDArray]:
    """Exact minimum of each cubic segment on ``[0, h]``: ``(value, tau)`` per segment.

    ``coef`` is (S, 4), ascending powers of tau. Candidates are both ends and the real roots of
    the derivative ``c1 + 2 c2 tau + 3 c3 tau^2`` inside the segment.
    """
    c0, c1, c2, c3 = coef.T
    a, b, c = 3.0 * c3, 2.0 * c2, c1
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        # Numerically stable quadratic roots; a == 0 falls back to the linear root -c / b.
        q = -0.5 * (b + np.copysign(root, b))
        r1 = np.where(a != 0.0, q / a, np.where(b != 0.0, -c / b, np.nan))
        r2 = np.where(q != 0.0, c / q, np.nan)
    cands = np.stack([np.zeros_like(h), h, r1, r2], axis=1)
    valid = np.isfinite(cands) & (cands >= 0.0) & (cands <= h[:, None])
    valid[:, 2:] &= (disc >= 0.0)[:, None]
    tau = np.where(valid, cands, 0.0)
    values = c0[:, None] + tau * (c1[:, None] + tau * (c2[:, None] + tau * c3[:, None]))
    values = np.where(valid, values, np.inf)
    k = np.argmin(values, axis=1)
    rows = np.arange(len(h))
    return values[rows, k], tau[rows, k]


def _sample_times(times: NDArray) -> NDArray:
    """The 100 Hz grid plus ``MIN_SAMPLES_PER_SEGMENT`` evenly spaced samples per segment."""
    per_segment = (
        times[:-1, None]
        + np.diff(times)[:, None] * np.linspace(0.0, 1.0, MIN_SAMPLES_PER_SEGMENT)[None, :]
    )
    grid = np.arange(0.0, times[-1], 1.0 / _CHECK_RATE_HZ)
    return np.unique(np.concatenate([grid, per_segment.ravel(), times]))


def check_reachable(mission: Mission) -> None:
    """Raise ``ConfigError`` if a waypoint or any point of the path is outside the workspace.

    Checks, in order: the size limits; every waypoint above the floor and reachable; the
    lowest point of every segment (exactly) above the floor; the path reachable on the samples
    of ``_sample_times`` and at each segment's lowest point.
    """
    _check_size(mission.num_waypoints, mission.duration, mission.name)
    for i, p in enumerate(mission.waypoints):
        if p[2] < 0.0:
            raise ConfigError(
                f"mission '{mission.name}' waypoint {i + 1} {p.tolist()}: z = {p[2]:.4f} m is "
                "below the mounting plane (z must be >= 0)"
            )
    res = solve_ik_batch(mission.waypoints)
    for i in np.flatnonzero(~res.success):
        p = mission.waypoints[i]
        raise ConfigError(
            f"mission '{mission.name}' waypoint {i + 1} {p.tolist()} is unreachable: "
            f"{res.position_error[i]:.4f} m outside the arm's workspace"
        )
    times = mission.times
    z_min, tau = _lowest_points(mission._path.coefficients[:, :, 2], np.diff(times))
    below = np.flatnonzero(z_min < 0.0)
    if below.size:
        i = below[0]
        raise ConfigError(
            f"mission '{mission.name}': the cubic path between waypoints {i + 1} and {i + 2} "
            f"dips below the mounting plane at t = {times[i] + tau[i]:.4f} s "
            f"(z = {z_min[i]:.4f} m; z must be >= 0); move the waypoints or change their "
            "velocities"
        )
    t = np.concatenate([_sample_times(times), times[:-1] + tau])
    path = mission.reference(t)[0]
    res = solve_ik_batch(path)
    bad = np.flatnonzero(~res.success)
    if bad.size:
        i = bad[np.argmin(t[bad])]
        raise ConfigError(
            f"mission '{mission.name}': the cubic path leaves the workspace at t = {t[i]:.2f} s "
            f"(point {np.round(path[i], 4).tolist()}, {res.position_error[i]:.4f} m outside, "
            f"z = {path[i, 2]:.4f} m); move the waypoints or change their velocities"
        )


def mission_from_dict(data: dict[str, Any], source: str = "<dict>") -> Mission:
    """Build and validate a mission from plain data (the YAML schema in the module docstring).

    Raises:
        ConfigError: unknown or missing keys, wrong shapes, bad times, over a limit,
            unreachable points.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a mission must be a mapping with keys {_REQUIRED}")
    unknown = sorted(str(k) for k in set(data) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise ConfigError(
            f"{source}: unknown mission key(s) {unknown}; allowed: {list(_REQUIRED + _OPTIONAL)}"
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise ConfigError(f"{source}: missing mission key(s) {missing}")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source}: mission field 'name' must be a non-empty string")
    for key in ("waypoints", "times", "velocities"):
        # Counted before any array is built from it.
        n = len(data[key]) if isinstance(data.get(key), (list, tuple)) else 0
        if n > MAX_WAYPOINTS:
            raise ConfigError(
                f"{source}: mission field '{key}' has {n} entries; the limit is "
                f"MAX_WAYPOINTS = {MAX_WAYPOINTS}"
            )
    waypoints = _matrix(data["waypoints"], "waypoints", None, source)
    if waypoints.shape[0] < 2:
        raise ConfigError(f"{source}: mission field 'waypoints' needs at least 2 points")
    try:
        times = np.asarray(data["times"], dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: mission field 'times' must be a list of numbers") from None
    if times.shape != (waypoints.shape[0],):
        raise ConfigError(
            f"{source}: mission field 'times' must have {waypoints.shape[0]} entries (one per "
            f"waypoint); got shape {times.shape}"
        )
    if not np.all(np.isfinite(times)):
        raise ConfigError(f"{source}: mission field 'times' contains NaN or inf")
    if times[0] != 0.0:
        raise ConfigError(f"{source}: mission field 'times' must start at 0; got {times[0]}")
    if np.any(np.diff(times) <= 0):
        i = int(np.flatnonzero(np.diff(times) <= 0)[0])
        raise ConfigError(
            f"{source}: mission field 'times' must be strictly increasing; "
            f"times[{i + 1}] = {times[i + 1]} <= times[{i}] = {times[i]}"
        )
    try:
        _check_size(waypoints.shape[0], float(times[-1]), name)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    velocities = (
        _matrix(data["velocities"], "velocities", waypoints.shape[0], source)
        if data.get("velocities") is not None
        else np.zeros_like(waypoints)
    )
    description = data.get("description", "") or ""
    if not isinstance(description, str):
        raise ConfigError(f"{source}: mission field 'description' must be a string")
    mission = Mission(name, waypoints, times, velocities, description)
    check_reachable(mission)
    return mission


def _missions_dir() -> Path:
    from importlib import resources

    # Inside the package in a wheel; the top-level configs/ folder in a source tree.
    installed = Path(str(resources.files("rx150_env") / "configs" / "missions"))
    if installed.is_dir():
        return installed
    return Path(__file__).resolve().parents[2] / "configs" / "missions"


def load_mission(name_or_path: str | Path) -> Mission:
    """Load a named mission (``"seed"``) or a YAML file (read with ``rx150_env.yaml_io``).

    Raises:
        LoadError: unknown name, missing, unreadable, oversized or unsafe file.
        ConfigError: an invalid mission.
    """
    if isinstance(name_or_path, str) and name_or_path in MISSION_NAMES:
        path = _missions_dir() / f"{name_or_path}.yaml"
    else:
        path = Path(name_or_path)
        if not path.exists():
            raise LoadError(
                f"mission {str(name_or_path)!r} is neither a named mission {MISSION_NAMES} "
                "nor an existing YAML file"
            )
    data = load_yaml(path, "mission file", MAX_MISSION_BYTES)
    return mission_from_dict(data, source=str(path))


def _path_avoids_waist_axis_and_seam(
    waypoints: NDArray, times: NDArray, velocities: NDArray
) -> bool:
    path = CubicTrajectory(waypoints, times, velocities)(np.arange(0.0, times[-1], 0.01))[0]
    rho = np.hypot(path[:, 0], path[:, 1])
    if np.min(rho) < 0.12:
        return False
    # With the gripper level, the wrist must stay inside 95 % of the shoulder-elbow-wrist
    # reach: a path that stretches the arm straight passes the elbow singularity, where the
    # joint speeds needed to follow it blow up.
    wrist_r = rho - RX150_DH.d[4]
    wrist_h = path[:, 2] - RX150_DH.d[0]
    if np.max(np.hypot(wrist_r, wrist_h)) > 0.95 * (RX150_DH.a[1] + RX150_DH.a[2]):
        return False
    if not np.all(solve_ik_batch(path, pitch=0.0).success):
        return False
    azimuth = np.unwrap(np.arctan2(path[:, 1], path[:, 0]))
    return bool(np.all(np.abs(azimuth) < np.deg2rad(165)))


def random_mission(
    rng: np.random.Generator,
    *,
    max_speed: float = 0.25,
    wait_time: float = 2.0,
    min_segment_time: float = 1.0,
    max_tries: int = 100,
) -> Mission:
    """A reachable random mission with the seed's structure.

    Five waypoints: 1 -> 2 -> 3 = 4 (a wait of ``wait_time`` s) -> 5 = 1 (return). Points are
    drawn 0.15-0.38 m from the waist axis, at azimuths within +-150 degrees and z in
    0.05-0.35 m. The path must stay 0.12 m from the waist axis, never cross the waist's
    +-180 degree seam (where the waist would have to unwind a full turn), and be reachable
    with the gripper level and the arm short of fully stretched. Each moving segment
    takes at least ``min_segment_time``
    and keeps the average speed under ``max_speed`` m/s; waypoint 2 carries a small random
    through-velocity. The same generator state gives the same mission.

    Raises:
        ConfigError (a ValueError): bad arguments, or no reachable mission found in
            ``max_tries`` draws.
    """
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)); "
            f"got {type(rng).__name__}"
        )
    if not max_speed > 0:
        raise ConfigError(f"max_speed must be > 0 m/s; got {max_speed}")
    if not wait_time > 0:
        raise ConfigError(f"wait_time must be > 0 s; got {wait_time}")
    if not min_segment_time > 0:
        raise ConfigError(f"min_segment_time must be > 0 s; got {min_segment_time}")
    for _ in range(max_tries):
        radius = rng.uniform(0.15, 0.38, size=3)
        azimuth = rng.uniform(-np.deg2rad(150), np.deg2rad(150), size=3)
        z = rng.uniform(0.05, 0.35, size=3)
        pts = np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), z], axis=1)
        p1, p2, p3 = pts
        waypoints = np.stack([p1, p2, p3, p3, p1])
        seg = [np.linalg.norm(p2 - p1), np.linalg.norm(p3 - p2), np.linalg.norm(p1 - p3)]
        dur = [max(min_segment_time, d / max_speed) for d in seg]
        times = np.cumsum([0.0, dur[0], dur[1], wait_time, dur[2]])
        velocities = np.zeros((5, 3))
        # A through-velocity at waypoint 2 along the chord from 1 to 3, like the seed's.
        chord = p3 - p1
        velocities[1] = rng.uniform(0.0, 0.5) * chord / (times[2] - times[0])
        if not _path_avoids_waist_axis_and_seam(waypoints, times, velocities):
            continue
        try:
            return mission_from_dict(
                {
                    "name": "random",
                    "description": "random mission with the seed's structure",
                    "waypoints": waypoints.tolist(),
                    "times": times.tolist(),
                    "velocities": velocities.tolist(),
                },
                source="random_mission",
            )
        except ValueError:
            continue
    raise ConfigError(f"random_mission found no reachable mission in max_tries={max_tries} draws")
