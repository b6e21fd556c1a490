"""Joint logs: one type for what an arm did, real or simulated.

A ``JointLog`` holds the measured joint states of one run (time, the five arm joints, the
gripper servo angle, the two finger positions) and, when known, the commands that produced
them (``CommandLog``: per-joint position goals with their Dynamixel profile times). Every
source (ROS bags, CSV, the simulator's env episodes and ``rx150 run-script --log``) becomes
this one type, so scoring, replay and identification never care where a log came from.

CSV form (radians, metres, seconds; a header row; ``#`` comment lines allowed):

* ``joints.csv``: ``time,waist,shoulder,elbow,wrist_angle,wrist_rotate,gripper,left_finger,
  right_finger``. ``gripper`` and the finger columns may be empty or ``nan`` when not measured.
  Optional ``<joint>_effort`` and ``<joint>_pwm`` columns per arm joint: the servo's effort in
  the units the Interbotix ``xs_sdk`` publishes (Present_Current x 2.69 = mA on the XM430-W350
  joints waist, shoulder, elbow; Present_Load x 2.69, no physical unit, on the XL430-W250
  wrist joints; ``rx150_env.sim.motors``) and its Present_PWM (-885..885); ``nan`` where not
  measured.
* ``commands.csv`` (optional): ``time,joint,position,moving_time,accel_time``: one row per
  joint goal sent at ``time``; ``joint`` is an arm joint name; ``moving_time``/``accel_time``
  are the profile times in force for that goal (``nan``: a bare position goal, the servo's
  own profile unknown).

``read_log`` reads any of the forms: a folder or file of that CSV form (what
``rx150 run-script --log`` writes), a ROS 1 ``.bag`` or a ROS 2 bag folder (``rx150_env.logs.bags``,
imported only then); ``from_episode`` turns an env episode (``evaluation.EpisodeLog``) into one.

Pure NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import LoadError

__all__ = [
    "JointLog",
    "CommandLog",
    "MAX_LOG_BYTES",
    "MAX_LOG_DURATION_S",
    "MAX_GAP_S",
    "check_log_times",
    "from_episode",
]

#: Largest log file read (bytes): an hour at 1 kHz is about 400 MB of CSV; refuse more.
MAX_LOG_BYTES = 512 * 1024 * 1024
#: Longest log read (s): what replay and sysid simulate, at 2 ms steps, is sized by it.
MAX_LOG_DURATION_S = 4 * 3600.0
#: Default largest gap between two samples (s) before a log counts as having a hole (a gap must
#: also exceed ``_GAP_FACTOR`` times the median sample period to count).
MAX_GAP_S = 2.0
_GAP_FACTOR = 50.0
_CLOCK_MARGIN_S = 1.0


def check_log_times(log: JointLog, max_gap: float = MAX_GAP_S) -> JointLog:
    """Refuse a log whose stamps span more than ``MAX_LOG_DURATION_S`` (before anything is
    sized by them) or that has a hole: a gap over ``max_gap`` s and over 50 median sample
    periods (a recorder that stopped, a bag of two sessions); or whose commands all lie
    outside the joint states' time range (another clock: they would never be applied).
    Returns ``log``.

    Raises:
        LoadError: naming the rows, the times and the option that allows it.
    """
    t = log.time
    if log.duration > MAX_LOG_DURATION_S:
        raise LoadError(
            f"{log.source}: the stamps span {log.duration:.6g} s; a log may span at most "
            f"MAX_LOG_DURATION_S = {MAX_LOG_DURATION_S:g} s (wrong stamps, or split the log)"
        )
    gaps = np.diff(t)
    limit = max(float(max_gap), _GAP_FACTOR * float(np.median(gaps)))
    holes = np.flatnonzero(gaps > limit)
    if holes.size:
        i = int(holes[0])
        raise LoadError(
            f"{log.source}: a hole of {gaps[i]:.4g} s in the stamps between row {i} "
            f"(t = {t[i]:.6g} s) and row {i + 1} (t = {t[i + 1]:.6g} s); split the log there, "
            f"or allow gaps up to S s with --max-gap S (max_gap; now {float(max_gap):g} s)"
        )
    c = log.commands
    if c is not None and len(c):
        # Commands on another clock than the joint states would all fall outside the run and
        # never be applied: refuse rather than replay a log whose commands are silently lost.
        near = (c.time >= t[0] - _CLOCK_MARGIN_S) & (c.time <= t[-1] + _CLOCK_MARGIN_S)
        if not near.any():
            raise LoadError(
                f"{log.source}: none of the {len(c)} commands (stamps {c.time[0]:.6g}.."
                f"{c.time[-1]:.6g} s) falls within the joint states' time range ({t[0]:.6g}.."
                f"{t[-1]:.6g} s): the two are on different clocks (bags: --stamps bag uses the "
                "one receive clock both share)"
            )
    return log


def _vector(value: ArrayLike, name: str, n: int, *, finite: bool = True) -> NDArray[np.float64]:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (n,):
        raise LoadError(f"{name} must have shape ({n},); got {a.shape}")
    if finite and not np.isfinite(a).all():
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise LoadError(f"{name} has a non-finite value at row {i}: {a[i]!r}")
    return a


def _check_times(t: NDArray, name: str) -> None:
    if t.size and not np.isfinite(t).all():
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise LoadError(f"{name} has a non-finite time stamp at row {i}")
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0])
        kind = "duplicate" if steps[i] == 0 else "decreasing"
        raise LoadError(
            f"{name} time stamps must increase strictly; {kind} stamp at row {i + 1} "
            f"({float(t[i])!r} then {float(t[i + 1])!r})"
        )


@dataclass(frozen=True, eq=False)
class CommandLog:
    """Per-joint position goals, in the order they were sent.

    Attributes:
        time: (M,) send times (s), non-decreasing (one call sends several joints at once).
        joint: (M,) arm-joint index into ``ARM_JOINT_NAMES``.
        position: (M,) goal (rad).
        moving_time: (M,) profile moving time (s) in force for that goal; NaN if unknown.
        accel_time: (M,) profile acceleration time (s); NaN if unknown.
    """

    time: NDArray[np.float64]
    joint: NDArray[np.int64]
    position: NDArray[np.float64]
    moving_time: NDArray[np.float64]
    accel_time: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=np.float64)
        m = t.shape[0] if t.ndim == 1 else -1
        if m < 0:
            raise LoadError(f"commands.time must be one-dimensional; got shape {t.shape}")
        object.__setattr__(self, "time", _vector(t, "commands.time", m))
        if (np.diff(t) < 0).any():
            i = int(np.flatnonzero(np.diff(t) < 0)[0]) + 1
            raise LoadError(f"commands.time must not decrease; row {i} goes back in time")
        j = np.asarray(self.joint)
        if j.shape != (m,) or not np.issubdtype(j.dtype, np.integer):
            raise LoadError(f"commands.joint must be ({m},) integers; got {j.dtype} {j.shape}")
        if m and (j.min() < 0 or j.max() >= len(ARM_JOINT_NAMES)):
            raise LoadError(f"commands.joint indices must be in [0, {len(ARM_JOINT_NAMES) - 1}]")
        object.__setattr__(self, "joint", j.astype(np.int64))
        object.__setattr__(self, "position", _vector(self.position, "commands.position", m))
        for name in ("moving_time", "accel_time"):
            v = _vector(getattr(self, name), f"commands.{name}", m, finite=False)
            if (v < 0).any() or np.isinf(v).any():
                raise LoadError(f"commands.{name} must be >= 0 s (or NaN if unknown)")
            object.__setattr__(self, name, v)

    def __len__(self) -> int:
        return int(self.time.shape[0])


@dataclass(frozen=True, eq=False)
class JointLog:
    """Measured joint states of one run, with the commands when known.

    Attributes:
        time: (N,) strictly increasing sample times (s).
        q: (N, 5) arm joint positions (rad), ``ARM_JOINT_NAMES`` order.
        gripper: (N,) gripper servo angle (rad); NaN where not measured.
        fingers: (N, 2) left and right finger positions (m); NaN where not measured.
        commands: The goals sent, or None for a log of bare joint states.
        source: Where the log came from (a path or a description), for messages and reports.
        effort: (N, 5) arm-joint efforts in xs_sdk units (mA on the XM430-W350 joints,
            Present_Load x 2.69 on the XL430-W250 ones); NaN where not measured.
        pwm: (N, 5) arm-joint Present_PWM (-885..885); NaN where not measured.
    """

    time: NDArray[np.float64]
    q: NDArray[np.float64]
    gripper: NDArray[np.float64] | None = None
    fingers: NDArray[np.float64] | None = None
    commands: CommandLog | None = None
    source: str = "<memory>"
    effort: NDArray[np.float64] | None = None
    pwm: NDArray[np.float64] | None = None
    _n: int = field(init=False, repr=False, default=0)

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise LoadError(f"{self.source}: a joint log needs at least 2 samples; got {t.size}")
        n = t.size
        _check_times(t, self.source)
        q = np.asarray(self.q, dtype=np.float64)
        if q.shape != (n, len(ARM_JOINT_NAMES)):
            raise LoadError(f"{self.source}: q must have shape ({n}, 5); got {q.shape}")
        bad = ~np.isfinite(q)
        if bad.any():
            i, j = (int(x[0]) for x in np.nonzero(bad))
            raise LoadError(
                f"{self.source}: joint {ARM_JOINT_NAMES[j]!r} is not finite at row {i} "
                f"(t = {t[i]:g} s)"
            )
        g = np.full(n, np.nan) if self.gripper is None else np.asarray(self.gripper, float)
        f = np.full((n, 2), np.nan) if self.fingers is None else np.asarray(self.fingers, float)
        if g.shape != (n,):
            raise LoadError(f"{self.source}: gripper must have shape ({n},); got {g.shape}")
        if f.shape != (n, 2):
            raise LoadError(f"{self.source}: fingers must have shape ({n}, 2); got {f.shape}")
        arm = (n, len(ARM_JOINT_NAMES))
        extra = {}
        for name in ("effort", "pwm"):
            v = getattr(self, name)
            a = np.full(arm, np.nan) if v is None else np.array(v, dtype=np.float64)
            if a.shape != arm:
                raise LoadError(f"{self.source}: {name} must have shape ({n}, 5); got {a.shape}")
            if np.isinf(a).any():
                i, j = (int(x[0]) for x in np.nonzero(np.isinf(a)))
                raise LoadError(
                    f"{self.source}: {ARM_JOINT_NAMES[j]}_{name} is infinite at row {i} "
                    "(NaN marks a value not measured)"
                )
            extra[name] = a
        values = (("time", t), ("q", q), ("gripper", g), ("fingers", f), *extra.items())
        for name, value in values:
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_n", n)

    def __len__(self) -> int:
        return self._n

    @property
    def has_effort(self) -> bool:
        """Whether any arm-joint effort was measured."""
        return bool(np.isfinite(self.effort).any())  # type: ignore[arg-type]

    @property
    def has_pwm(self) -> bool:
        """Whether any arm-joint PWM was measured."""
        return bool(np.isfinite(self.pwm).any())  # type: ignore[arg-type]

    def with_commands(self, commands: CommandLog | None) -> JointLog:
        """The same joint states (efforts and PWM too) with other commands."""
        return JointLog(
            self.time,
            self.q,
            self.gripper,
            self.fingers,
            commands,
            self.source,
            self.effort,
            self.pwm,
        )

    @property
    def duration(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.time[-1] - self.time[0])

    def shifted(self, t0: float | None = None) -> JointLog:
        """The same log with time (and command times) measured from ``t0`` (default: start)."""
        t0 = float(self.time[0]) if t0 is None else float(t0)
        cmds = self.commands
        if cmds is not None:
            cmds = CommandLog(
                cmds.time - t0, cmds.joint, cmds.position, cmds.moving_time, cmds.accel_time
            )
        return JointLog(
            self.time - t0,
            self.q,
            self.gripper,
            self.fingers,
            cmds,
            self.source,
            self.effort,
            self.pwm,
        )


def from_episode(episode: object, source: str = "<episode>") -> JointLog:
    """A ``JointLog`` from an env episode (``rx150_env.rl.evaluation.EpisodeLog``: ``times``,
    ``joints``), the joint angles the env logged after every control step."""
    times = getattr(episode, "times", None)
    joints = getattr(episode, "joints", None)
    if times is None or joints is None:
        raise LoadError(f"{source}: an episode needs times and joints attributes")
    return JointLog(np.asarray(times), np.asarray(joints), source=source)
