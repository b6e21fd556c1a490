"""Each move's profile times (``moving_time`` / ``accel_time``), which a bag does not record.

The Interbotix API writes a move's profile times to the servos through a ROS service, and a
bag records topics only: read from a bag, every command's times are unknown, and a replay with
one pair of times for all of them is off by tens of mm as soon as a script's moves differ.
Two sources fill them in, in this order (``resolve_profiles``):

1. a timing file, ``timing.json`` (``TIMING_FILE``), in the log's folder or beside the log:
   ``rx150 run-script --log DIR`` writes one (strict JSON through ``yaml_io.write_json``).
   Its columns ``time``, ``joint`` (names), ``position``, ``moving_time``, ``accel_time`` list
   every goal; they are matched to the log's commands joint by joint in the order they were
   sent (the two clocks need not agree), and must agree on every goal's position.
2. the motion itself (``infer_profiles``): for every move (the goals sent at one time), the
   Interbotix defaults (2.0 / 0.3 s) where they fit the logged angles from the command to the
   next command on those joints (RMS within 8 % of the move, the servo allowed to trail its
   profile by up to 80 ms), else the pair of times whose time-based profile
   (``rx150_env.arm.servo_profile``) fits best. Preferring the defaults keeps a move's times
   from absorbing the arm's own dynamics (a slow, delayed arm fits a longer profile), which
   ``rx150 sysid`` must see and identify.

Times given by the caller (``--moving-time`` / ``--accel-time``) apply to the commands the
file does not time; a move whose motion does not fit them gets a warning (``ProfileWarning``)
naming the move, the times that fit and the options. Without given times, each move gets its
inferred times; a move whose motion fits no profile gets the Interbotix defaults and a warning.

Pure NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.arm.servo_profile import time_based_profile
from rx150_env.errors import LoadError
from rx150_env.logs.joint_log import CommandLog, JointLog
from rx150_env.yaml_io import read_text, write_json

__all__ = [
    "TIMING_FILE",
    "TIMING_FORMAT",
    "DEFAULT_MOVING_TIME",
    "DEFAULT_ACCEL_TIME",
    "ProfileWarning",
    "write_timing",
    "read_timing",
    "find_timing",
    "apply_timing",
    "infer_profiles",
    "resolve_profiles",
]

#: The timing file's name (in a log folder, or beside a bag).
TIMING_FILE = "timing.json"
#: Its ``format`` field.
TIMING_FORMAT = "rx150 command timing"
#: The Interbotix defaults (``InterbotixManipulatorXS``): used where nothing else times a goal.
DEFAULT_MOVING_TIME = 2.0
DEFAULT_ACCEL_TIME = 0.3
_MAX_TIMING_BYTES = 64 * 1024 * 1024
_POSITION_TOL = 1e-4  # rad: a bag carries goals as float32
_MIN_MOVE = 0.05  # rad: smaller moves say nothing about their timing
_FIT_RMS = 0.08  # RMS misfit (fraction of the move) below which a profile fits the motion
_MT_GRID = np.geomspace(0.05, 10.0, 90)
_AT_FRACTIONS = np.linspace(0.0, 0.5, 11)
_LAGS = np.linspace(0.0, 0.08, 9)  # s: how far the servo may trail its profile
_MIN_STREAMED = 3  # untimeable moves, each cut short by the next, that make a stream


class ProfileWarning(UserWarning):
    """A log's motion does not fit the profile times given, or fits none."""


def write_timing(commands: CommandLog, path: str | Path) -> Path:
    """Write ``commands``' times, joints, goals and profile times as a timing file."""
    return write_json(
        path,
        {
            "format": TIMING_FORMAT,
            "version": 1,
            "time": commands.time,
            "joint": [ARM_JOINT_NAMES[j] for j in commands.joint],
            "position": commands.position,
            "moving_time": commands.moving_time,
            "accel_time": commands.accel_time,
        },
        indent=None,
    )


def read_timing(path: str | Path) -> CommandLog:
    """Read a timing file (size-bounded strict JSON).

    Raises:
        LoadError: not JSON, not a timing file, a column missing or of the wrong length, an
            unknown joint, or bad times.
    """
    p = Path(path)
    try:
        doc = json.loads(read_text(p, "timing file", _MAX_TIMING_BYTES))
    except ValueError as exc:
        raise LoadError(f"{str(p)!r} is not a timing file (JSON): {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != TIMING_FORMAT:
        raise LoadError(f"{str(p)!r} is not a timing file: its format is not {TIMING_FORMAT!r}")
    cols = ("time", "joint", "position", "moving_time", "accel_time")
    missing = [c for c in cols if not isinstance(doc.get(c), list)]
    if missing:
        raise LoadError(f"{str(p)!r}: timing file lacks the column(s) {missing}")
    m = len(doc["time"])
    if any(len(doc[c]) != m for c in cols):
        raise LoadError(f"{str(p)!r}: the timing file's columns differ in length")
    names = doc["joint"]
    bad = [n for n in names if n not in ARM_JOINT_NAMES]
    if bad:
        raise LoadError(f"{str(p)!r}: unknown joint {bad[0]!r}; allowed {list(ARM_JOINT_NAMES)}")

    def floats(c: str) -> NDArray[np.float64]:
        try:
            return np.array([math.nan if v is None else float(v) for v in doc[c]], np.float64)
        except (TypeError, ValueError):
            raise LoadError(f"{str(p)!r}: timing column {c!r} holds a non-number") from None

    return CommandLog(
        floats("time"),
        np.array([ARM_JOINT_NAMES.index(n) for n in names], dtype=np.int64),
        floats("position"),
        floats("moving_time"),
        floats("accel_time"),
    )


def find_timing(log_path: str | Path) -> Path | None:
    """The timing file of a log: in its folder (a log folder, a ROS 2 bag folder) or beside
    it (a ``.bag`` file, a bag folder, a ``joints.csv``)."""
    p = Path(log_path)
    for candidate in ((p / TIMING_FILE) if p.is_dir() else None, p.parent / TIMING_FILE):
        if candidate is not None and candidate.is_file():
            return candidate
    return None


def apply_timing(log: JointLog, timing: CommandLog, source: str) -> JointLog:
    """``log`` with each command's profile times taken from ``timing``, matched joint by joint
    in sending order (clocks may differ; the positions must agree).

    Raises:
        LoadError: the file times another run (a goal's position or the number of goals of a
            joint differs), naming the joint and the goal.
    """
    c = log.commands
    if c is None or len(c) == 0:
        return log
    mt, at = c.moving_time.copy(), c.accel_time.copy()
    for j, name in enumerate(ARM_JOINT_NAMES):
        mine = np.flatnonzero(c.joint == j)
        theirs = np.flatnonzero(timing.joint == j)
        if mine.size != theirs.size:
            raise LoadError(
                f"{source} holds {theirs.size} goal(s) for {name!r} but the log {log.source} "
                f"{mine.size}: the timing file is of another run (remove it, or give the "
                "times with --moving-time / --accel-time)"
            )
        off = np.abs(c.position[mine] - timing.position[theirs]) > _POSITION_TOL
        if off.any():
            k = int(np.flatnonzero(off)[0])
            raise LoadError(
                f"{source}: goal {k} of {name!r} is {timing.position[theirs[k]]:.6g} rad there "
                f"but {c.position[mine[k]]:.6g} rad in the log {log.source} (t = "
                f"{c.time[mine[k]]:.4g} s): the timing file is of another run"
            )
        mt[mine], at[mine] = timing.moving_time[theirs], timing.accel_time[theirs]
    return _with_times(log, mt, at)


def _with_times(log: JointLog, mt: NDArray, at: NDArray) -> JointLog:
    c = log.commands
    assert c is not None
    cmds = CommandLog(c.time, c.joint, c.position, mt, at)
    return log.with_commands(cmds)


def _moves(c: CommandLog) -> list[NDArray[np.int64]]:
    """Command indices grouped by send time (one move: the goals one call sends)."""
    if len(c) == 0:
        return []
    starts = np.flatnonzero(np.concatenate([[True], np.diff(c.time) > 0]))
    return np.split(np.arange(len(c)), starts[1:])


def _fit_move(
    log: JointLog, c: CommandLog, idx: NDArray, moving_time: float | None, accel_time: float
) -> tuple[float, float, float, float] | None:
    """``(moving_time, accel_time, misfit, misfit of the given times)`` of one move, or None
    where its motion says nothing (no joint moves far enough, too few samples)."""
    t0 = float(c.time[idx[0]])
    joints, starts, goals, ends = [], [], [], []
    for i in idx:
        j = int(c.joint[i])
        later = np.flatnonzero((c.joint == j) & (c.time > t0))
        end = float(c.time[later[0]]) if later.size else float(log.time[-1])
        earlier = np.flatnonzero((c.joint == j) & (c.time < t0))
        q0 = float(np.interp(t0, log.time, log.q[:, j]))
        # The move's size is goal minus the previous goal: a servo holding a pose sits off its
        # goal by gravity / stiffness, and a re-sent goal is no move at all.
        d = c.position[i] - (c.position[earlier[-1]] if earlier.size else q0)
        if abs(d) >= _MIN_MOVE:
            joints.append(j)
            starts.append(q0)
            goals.append(q0 + float(d))
            ends.append(end)
    if not joints:
        return None
    end = min(ends)
    sel = (log.time > t0) & (log.time <= end)
    if sel.sum() < 5:
        return None
    s = log.time[sel] - t0
    q0, q1 = np.array(starts), np.array(goals)
    frac = (log.q[sel][:, joints] - q0) / (q1 - q0)  # (K, J): 0 at the start, 1 at the goal

    def misfit(mt: NDArray, at: NDArray, lag: NDArray | float = 0.0) -> NDArray:
        # Broadcast (P,) candidates against (K,) samples: fraction of the move per sample.
        lag = np.broadcast_to(np.asarray(lag, dtype=np.float64), mt.shape)
        f, _ = time_based_profile(0.0, 1.0, s[None, :] - lag[:, None], mt[:, None], at[:, None])
        return np.sqrt(np.mean((frac[None, :, :] - f[:, :, None]) ** 2, axis=(1, 2)))

    mt = np.repeat(_MT_GRID, _AT_FRACTIONS.size)
    at = mt * np.tile(_AT_FRACTIONS, _MT_GRID.size)
    err = misfit(mt, at)
    best = int(np.argmin(err))
    # Refine around the best: 2 % steps in moving time, 0.02 steps in the ramp fraction, and
    # the servo's tracking lag behind its profile (which would otherwise lengthen the move).
    n_mt, n_at, n_lag = 11, 11, _LAGS.size
    mt_f = mt[best] * np.repeat(np.linspace(0.85, 1.05, n_mt), n_at * n_lag)
    ramp = np.tile(np.repeat(np.linspace(-0.05, 0.05, n_at), n_lag), n_mt)
    at_f = mt_f * np.clip(at[best] / mt[best] + ramp, 0, 0.5)
    lag_f = np.tile(_LAGS, n_mt * n_at)
    err_f = misfit(mt_f, at_f, lag_f)
    k = int(np.argmin(err_f))
    given = math.nan
    if moving_time is not None:
        given = float(
            np.min(misfit(np.full(n_lag, moving_time), np.full(n_lag, accel_time), _LAGS))
        )
    return float(mt_f[k]), float(at_f[k]), float(err_f[k]), given


def infer_profiles(
    log: JointLog, moving_time: float = math.nan, accel_time: float = math.nan
) -> tuple[JointLog, list[str]]:
    """Fill the commands' unknown (NaN) profile times from the motion that follows them.

    With ``moving_time`` or ``accel_time`` given (not NaN; the other NaN: its default), those
    times are used and only checked: each move whose motion fits them much worse than it
    fits its own best times is reported. Without, each move gets the times its motion fits
    best, or the Interbotix defaults (reported) where it fits no profile.

    Returns:
        ``(log with every command timed, warnings)``: one line per move that does not fit.
    """
    c = log.commands
    if c is None or len(c) == 0:
        return log, []
    given = not (math.isnan(moving_time) and math.isnan(accel_time))
    moving_time = moving_time if not math.isnan(moving_time) else DEFAULT_MOVING_TIME
    acc_given = accel_time if not math.isnan(accel_time) else DEFAULT_ACCEL_TIME
    mt, at = c.moving_time.copy(), c.accel_time.copy()
    notes: list[str] = []
    streamed: list[NDArray[np.int64]] = []  # untimeable goals sent before the last could end
    for idx in _moves(c):
        unknown = idx[np.isnan(mt[idx]) | np.isnan(at[idx])]
        if unknown.size == 0:
            continue
        # Without given times the Interbotix defaults are the candidate to beat: a move the
        # defaults fit keeps them (its best-fitting times would absorb the arm's own lag).
        fit = _fit_move(log, c, unknown, moving_time, acc_given)
        names = sorted({ARM_JOINT_NAMES[int(c.joint[i])] for i in unknown})
        where = f"the move at t = {c.time[unknown[0]]:.3f} s ({', '.join(names)})"
        if given:
            mt[unknown], at[unknown] = moving_time, acc_given
            if fit is not None and fit[3] > _FIT_RMS and fit[3] > 2 * fit[2]:
                notes.append(
                    f"{log.source}: {where} does not fit the profile given (moving_time "
                    f"{moving_time:g} s, accel_time {acc_given:g} s: off by {100 * fit[3]:.0f} % "
                    f"of the move); it fits moving_time {fit[0]:.2f} s, accel_time "
                    f"{fit[1]:.2f} s (--moving-time / --accel-time, or a {TIMING_FILE})"
                )
            continue
        if fit is None or fit[3] <= _FIT_RMS:
            mt[unknown], at[unknown] = DEFAULT_MOVING_TIME, DEFAULT_ACCEL_TIME
            if fit is None and _streamed(c, unknown):
                streamed.append(unknown)
            continue
        if fit[2] <= _FIT_RMS:
            mt[unknown], at[unknown] = fit[0], fit[1]
            continue
        mt[unknown], at[unknown] = DEFAULT_MOVING_TIME, DEFAULT_ACCEL_TIME
        if fit is not None:
            notes.append(
                f"{log.source}: {where} fits no time-based profile (best: moving_time "
                f"{fit[0]:.2f} s, accel_time {fit[1]:.2f} s, off by {100 * fit[2]:.0f} % of the "
                f"move); using the defaults {DEFAULT_MOVING_TIME:g} / {DEFAULT_ACCEL_TIME:g} s "
                f"(--moving-time / --accel-time, or a {TIMING_FILE})"
            )
    if len(streamed) >= _MIN_STREAMED:
        goals = np.concatenate(streamed)
        names = sorted({ARM_JOINT_NAMES[int(c.joint[i])] for i in goals})
        t0, t1 = float(c.time[goals].min()), float(c.time[goals].max())
        notes.append(
            f"{log.source}: {len(streamed)} move(s) between t = {t0:.3f} and {t1:.3f} s "
            f"({', '.join(names)}) are goals streamed closer together than a "
            f"{DEFAULT_MOVING_TIME:g} s profile lasts and too small to time from the motion (a "
            "joint trajectory: commands/joint_trajectory, set_ee_cartesian_trajectory or "
            f"set_joint_positions in a loop): they get the defaults {DEFAULT_MOVING_TIME:g} / "
            f"{DEFAULT_ACCEL_TIME:g} s, which the script may not have used; give the run's "
            f"{TIMING_FILE} or --moving-time / --accel-time"
        )
    return _with_times(log, mt, at), notes


def _streamed(c: CommandLog, idx: NDArray[np.int64]) -> bool:
    """Whether the next goal of a joint of ``idx`` comes before a default profile would end."""
    t0 = float(c.time[idx[0]])
    for i in idx:
        later = np.flatnonzero((c.joint == c.joint[i]) & (c.time > t0))
        if later.size and float(c.time[later[0]]) - t0 < DEFAULT_MOVING_TIME:
            return True
    return False


def resolve_profiles(
    log: JointLog,
    log_path: str | Path | None = None,
    moving_time: float = math.nan,
    accel_time: float = math.nan,
) -> JointLog:
    """Every command's profile times: its own, else the timing file beside ``log_path``, else
    the times given, else inferred (see the module docstring); one ``ProfileWarning`` per
    move whose motion does not fit."""
    c = log.commands
    if c is None or len(c) == 0:
        return log
    if not (np.isnan(c.moving_time).any() or np.isnan(c.accel_time).any()):
        return log
    found = find_timing(log_path) if log_path is not None else None
    if found is not None:
        timed = apply_timing(log, read_timing(found), str(found))
        keep = ~np.isnan(c.moving_time)  # the log's own times come first
        mt = np.where(keep, c.moving_time, timed.commands.moving_time)  # type: ignore[union-attr]
        at = np.where(~np.isnan(c.accel_time), c.accel_time, timed.commands.accel_time)  # type: ignore[union-attr]
        log = _with_times(log, mt, at)
    log, notes = infer_profiles(log, moving_time, accel_time)
    for note in notes:
        warnings.warn(note, ProfileWarning, stacklevel=3)
    return log
