"""``read_log``: a joint log from any supported source, chosen by what the path is.

Pure NumPy: no MuJoCo, no Gymnasium; ``rosbags`` is imported only when a bag is read.
"""

from __future__ import annotations

import math
from pathlib import Path

from rx150_env.errors import LoadError
from rx150_env.logs.bags import is_bag, read_bag
from rx150_env.logs.csv import read_csv
from rx150_env.logs.joint_log import MAX_GAP_S, MAX_LOG_BYTES, JointLog, check_log_times
from rx150_env.logs.robot_model import (
    OTHER_ARM_JOINTS,
    check_joint_names,
    check_model,
    declared_model,
)
from rx150_env.logs.timing import resolve_profiles

__all__ = ["read_log"]


def read_log(
    path: str | Path,
    robot_name: str = "rx150",
    *,
    moving_time: float = math.nan,
    accel_time: float = math.nan,
    stamps: str = "bag",
    max_gap: float = MAX_GAP_S,
    topic: str | None = None,
    commands: str | None = None,
    max_bytes: int = MAX_LOG_BYTES,
    as_model: str | None = None,
) -> JointLog:
    """Read a joint log from any supported source, chosen by what ``path`` is.

    A log of another X-series arm (declared in a CSV's ``# robot_model:`` comment, or said by
    its joint names or ranges; ``rx150_env.logs.robot_model``) is refused unless ``as_model``
    is ``"rx150"``: take it as an RX150's.

    * a folder holding ``joints.csv`` (and optionally ``commands.csv``), or a ``.csv`` file
      (a ``commands.csv`` beside a ``joints.csv`` is read with it);
    * a ROS 1 ``.bag`` file, or a ROS 2 bag folder (``metadata.yaml``; sqlite3 or MCAP);
    * a ``.db3``/``.mcap`` file inside a ROS 2 bag folder (the folder is read).

    Args:
        path: The log.
        robot_name: Bags: the Interbotix namespace of the topics.
        moving_time, accel_time: Profile times of the commands the log does not time (a bag
            times none): used for those a timing file beside the log does not time, and
            checked against the motion; NaN: inferred from the motion
            (``rx150_env.logs.timing.resolve_profiles``; a ``ProfileWarning`` per move whose
            motion does not fit).
        stamps: Bags: ``"bag"`` (receive time) or ``"header"`` (joint-state header stamps).
        max_gap: Largest gap between samples (s) accepted (``check_log_times``); ``inf``:
            any (the total span is bounded all the same).
        topic: Bags: the joint-state topic (default ``/<robot_name>/joint_states``).
        commands: Bags: the namespace of the command topics (default
            ``/<robot_name>/commands``).
        max_bytes: Bags: most bytes a compressed bag may decompress to (checked before or
            while decompressing; ``rx150_env.logs.compression``).
        as_model: ``"rx150"``: read another arm's log as an RX150's (``--as-model``).

    Raises:
        LoadError: the path does not exist or is none of the above, or the log is invalid.
    """
    p = Path(path)
    if not p.exists():
        raise LoadError(f"log {str(p)!r} does not exist")
    from rx150_env.errors import check_number

    max_gap = (
        check_number(max_gap, "max_gap (--max-gap)", 0.0, low_open=True, unit="s")
        if (max_gap != float("inf"))
        else max_gap
    )
    log = check_log_times(
        _read(p, robot_name, stamps, topic, commands, max_bytes, as_model), max_gap
    )
    csv_file = p / "joints.csv" if p.is_dir() and not is_bag(p) else p
    declared = declared_model(csv_file) if csv_file.suffix == ".csv" else None
    check_model(f"log {str(p)!r}", log.q, declared, as_model)
    return resolve_profiles(log, p, moving_time, accel_time)


def _read(
    p: Path,
    robot_name: str,
    stamps: str,
    topic: str | None,
    commands: str | None,
    max_bytes: int,
    as_model: str | None = None,
) -> JointLog:
    if p.is_file() and p.suffix in (".db3", ".mcap") and (p.parent / "metadata.yaml").is_file():
        p = p.parent
    if is_bag(p):
        return read_bag(
            p,
            robot_name,
            stamps=stamps,
            topic=topic,
            commands=commands,
            max_bytes=max_bytes,
            as_model=as_model,
        )
    if p.is_dir() and (p / "joints.csv").is_file():
        cmds = p / "commands.csv"
        return _read_csv(p / "joints.csv", cmds if cmds.is_file() else None)
    if p.is_file() and p.suffix == ".csv":
        cmds = p.with_name("commands.csv")
        return _read_csv(p, cmds if p.name == "joints.csv" and cmds.is_file() else None)
    raise LoadError(
        f"log {str(p)!r} is not a supported log: expected a joints.csv file or folder, a ROS 1 "
        ".bag file, or a ROS 2 bag folder (metadata.yaml with .db3 or .mcap storage)"
    )


def _read_csv(joints: Path, commands: Path | None) -> JointLog:
    try:
        return read_csv(joints, commands)
    except LoadError as exc:  # a column of another arm's joint: say whose
        other = [j for j in OTHER_ARM_JOINTS if f"'{j}'" in str(exc)]
        if other and "unknown column" in str(exc):
            check_joint_names(other, repr(str(joints)), None)
        raise
