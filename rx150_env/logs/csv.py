"""The CSV form of a joint log: ``joints.csv`` and ``commands.csv`` (see ``joint_log``).

Pure NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import LoadError
from rx150_env.logs.joint_log import MAX_LOG_BYTES, CommandLog, JointLog
from rx150_env.yaml_io import read_text

__all__ = [
    "JOINT_COLUMNS",
    "EFFORT_COLUMNS",
    "PWM_COLUMNS",
    "COMMAND_COLUMNS",
    "write_csv",
    "read_csv",
]

#: Columns of ``joints.csv``, in order.
JOINT_COLUMNS = ("time", *ARM_JOINT_NAMES, "gripper", "left_finger", "right_finger")
#: Optional columns after them: each arm joint's effort (xs_sdk units), then its PWM.
EFFORT_COLUMNS = tuple(f"{j}_effort" for j in ARM_JOINT_NAMES)
PWM_COLUMNS = tuple(f"{j}_pwm" for j in ARM_JOINT_NAMES)
_ALL_JOINT_COLUMNS = (*JOINT_COLUMNS, *EFFORT_COLUMNS, *PWM_COLUMNS)
#: Columns of ``commands.csv``, in order.
COMMAND_COLUMNS = ("time", "joint", "position", "moving_time", "accel_time")


def _fmt(x: float) -> str:
    # repr round-trips a float64 exactly; NaN is written as "nan".
    return "nan" if math.isnan(x) else repr(float(x))


def write_csv(log: JointLog, directory: str | Path) -> tuple[Path, Path | None]:
    """Write ``joints.csv`` (and ``commands.csv`` when the log has commands) into ``directory``.

    Values round-trip exactly (``repr`` of each float64). The effort and PWM columns are
    written (both, ``nan`` where not measured) when the log measured either. Returns the paths
    written.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    joints = out / "joints.csv"
    parts = [log.time, log.q, log.gripper, log.fingers]
    header = list(JOINT_COLUMNS)
    if log.has_effort or log.has_pwm:  # both sets, so logs of one kind share one header
        parts += [log.effort, log.pwm]
        header += [*EFFORT_COLUMNS, *PWM_COLUMNS]
    table = np.column_stack(parts)
    with joints.open("w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in table:
            fh.write(",".join(_fmt(x) for x in row) + "\n")
    if log.commands is None:
        return joints, None
    commands = out / "commands.csv"
    c = log.commands
    with commands.open("w", newline="") as fh:
        fh.write(",".join(COMMAND_COLUMNS) + "\n")
        for i in range(len(c)):
            fh.write(
                f"{_fmt(c.time[i])},{ARM_JOINT_NAMES[c.joint[i]]},{_fmt(c.position[i])},"
                f"{_fmt(c.moving_time[i])},{_fmt(c.accel_time[i])}\n"
            )
    return joints, commands


def _rows(path: Path, columns: tuple[str, ...], required: tuple[str, ...]) -> dict[str, list[str]]:
    text = read_text(path, "log file", MAX_LOG_BYTES).removeprefix("\ufeff")  # Excel's BOM
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines:
        raise LoadError(f"{str(path)!r} is empty; expected a header row {','.join(columns)}")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    try:
        return _table(reader, path, columns, required)
    except csv.Error as exc:  # a field over csv's limit, a stray quote: one line, with the row
        raise LoadError(f"{str(path)!r} row {reader.line_num}: not a CSV row: {exc}") from None


def _table(
    reader: Any, path: Path, columns: tuple[str, ...], required: tuple[str, ...]
) -> dict[str, list[str]]:
    header = [h.strip() for h in next(reader)]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise LoadError(f"{str(path)!r}: duplicate column(s) {dup} in the header {header}")
    unknown = [h for h in header if h not in columns]
    if unknown:
        raise LoadError(f"{str(path)!r}: unknown column(s) {unknown}; allowed: {list(columns)}")
    missing = [c for c in required if c not in header]
    if missing:
        raise LoadError(f"{str(path)!r}: missing column(s) {missing}; header is {header}")
    out: dict[str, list[str]] = {h: [] for h in header}
    for lineno, row in enumerate(reader, start=2):
        if len(row) != len(header):
            raise LoadError(
                f"{str(path)!r} row {lineno}: {len(row)} values for {len(header)} columns"
            )
        for h, v in zip(header, row, strict=True):
            out[h].append(v.strip())
    return out


def _floats(values: list[str], path: Path, column: str) -> NDArray[np.float64]:
    out = np.empty(len(values))
    for i, v in enumerate(values):
        try:
            out[i] = float(v) if v != "" else math.nan
        except ValueError:
            raise LoadError(
                f"{str(path)!r}: column {column!r} row {i + 2} is not a number: {v!r}"
            ) from None
    return out


def read_csv(joints: str | Path, commands: str | Path | None = None) -> JointLog:
    """Read a joint log from ``joints.csv`` (and, if given, ``commands.csv``).

    Raises:
        LoadError: missing file or column, unknown column, a non-number, NaN in a required
            column, or time stamps that do not increase strictly; the message names it.
    """
    jpath = Path(joints)
    cols = _rows(jpath, _ALL_JOINT_COLUMNS, ("time", *ARM_JOINT_NAMES))
    t = _floats(cols["time"], jpath, "time")
    q = np.column_stack([_floats(cols[n], jpath, n) for n in ARM_JOINT_NAMES])
    n = t.size

    def optional(name: str) -> NDArray[np.float64]:
        return _floats(cols[name], jpath, name) if name in cols else np.full(n, math.nan)

    gripper = optional("gripper")
    fingers = np.column_stack([optional("left_finger"), optional("right_finger")])
    effort = np.column_stack([optional(c) for c in EFFORT_COLUMNS])
    pwm = np.column_stack([optional(c) for c in PWM_COLUMNS])
    cmd_log = None
    if commands is not None:
        cpath = Path(commands)
        c = _rows(cpath, COMMAND_COLUMNS, ("time", "joint", "position"))
        names = c["joint"]
        bad = [v for v in names if v not in ARM_JOINT_NAMES]
        if bad:
            raise LoadError(
                f"{str(cpath)!r}: unknown joint name {bad[0]!r}; allowed: {list(ARM_JOINT_NAMES)}"
            )
        m = len(names)
        cmd_log = CommandLog(
            time=_floats(c["time"], cpath, "time"),
            joint=np.array([ARM_JOINT_NAMES.index(v) for v in names], dtype=np.int64),
            position=_floats(c["position"], cpath, "position"),
            moving_time=(
                _floats(c["moving_time"], cpath, "moving_time")
                if "moving_time" in c
                else np.full(m, math.nan)
            ),
            accel_time=(
                _floats(c["accel_time"], cpath, "accel_time")
                if "accel_time" in c
                else np.full(m, math.nan)
            ),
        )
    return JointLog(t, q, gripper, fingers, cmd_log, source=str(jpath), effort=effort, pwm=pwm)
