"""ROS bags in and out: joint logs from ROS 1 and ROS 2 (sqlite3, MCAP) recordings.

Reads, through the pure-Python ``rosbags`` package (the ``logs`` extra; no ROS install):

* ``/<robot_name>/joint_states`` (``sensor_msgs/JointState``): joints matched by name, in any
  order; joints other than the arm's five, ``gripper``, ``left_finger`` and ``right_finger``
  are ignored.
* The Interbotix command topics ``/<robot_name>/commands/joint_group``
  (``JointGroupCommand``: group ``arm`` or ``all``, goals in the group's joint order),
  ``commands/joint_single`` (``JointSingleCommand``: one joint) and
  ``commands/joint_trajectory`` (``JointTrajectoryCommand``: each point becomes a goal at the
  message time plus its ``time_from_start``). Gripper commands (PWM effort) are skipped.

The profile times (``moving_time``/``accel_time``) are written to the servos through a ROS
service, which a bag does not record: commands read from a bag carry the times given to
``read_bag`` (default NaN: unknown, and replay then uses the Interbotix defaults).

Time is the bag's receive time (``stamps="bag"``, the one clock commands and joint states
share) or the joint states' ``header.stamp`` (``stamps="header"``), in seconds from the first
joint-state message. Commands have no header: with ``stamps="header"`` their receive times are
mapped onto the header clock by the linear map the joint states' two stamps fit (a bag
recorded in simulated time has header stamps near 0 s and receive stamps of 1.7e9 s); two
clocks that do not run together are refused. Compressed bags are decompressed within
``max_bytes`` (``rx150_env.logs.compression``). ``write_bag`` writes a ``JointLog`` in the
same layout (used by the tests and to hand simulated runs to ROS tools).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, NUM_ARM_JOINTS
from rx150_env.errors import ConfigError, LoadError, check_name
from rx150_env.logs.compression import bounded_bag
from rx150_env.logs.joint_log import MAX_LOG_BYTES, CommandLog, JointLog
from rx150_env.logs.robot_model import check_joint_names

__all__ = [
    "INTERBOTIX_MSGS",
    "BAG_FORMATS",
    "STAMPS",
    "COMPRESSIONS",
    "typestore",
    "read_bag",
    "write_bag",
    "is_bag",
]

#: ``interbotix_xs_msgs`` message definitions (interbotix_ros_core; identical in ROS 1 and 2).
INTERBOTIX_MSGS = {
    "interbotix_xs_msgs/msg/JointGroupCommand": "string name\nfloat32[] cmd\n",
    "interbotix_xs_msgs/msg/JointSingleCommand": "string name\nfloat32 cmd\n",
    "interbotix_xs_msgs/msg/JointTrajectoryCommand": (
        "string cmd_type\nstring name\ntrajectory_msgs/JointTrajectory traj\n"
    ),
}
#: Formats ``write_bag`` writes.
BAG_FORMATS = ("ros1", "ros2-sqlite3", "ros2-mcap")
#: ROS 2 compression ``write_bag`` can apply (rosbag2's zstd file / message modes, or zstd
#: chunks inside an MCAP file).
COMPRESSIONS = ("none", "file", "message", "chunks")
#: Time stamp sources ``read_bag`` accepts.
STAMPS = ("bag", "header")
_JOINT_STATE = "sensor_msgs/msg/JointState"
_GROUP = "interbotix_xs_msgs/msg/JointGroupCommand"
_SINGLE = "interbotix_xs_msgs/msg/JointSingleCommand"
_TRAJ = "interbotix_xs_msgs/msg/JointTrajectoryCommand"
#: Joint groups of the RX150's motor config and the joints their ``cmd`` arrays list.
_GROUPS = {"arm": ARM_JOINT_NAMES, "all": (*ARM_JOINT_NAMES, "gripper")}
_EXTRA_JOINTS = ("gripper", "left_finger", "right_finger")


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise LoadError(
            "reading ROS bags needs the rosbags package: pip install 'rx150-env[logs]'"
        ) from exc
    import rosbags.typesys

    return rosbags.typesys


def typestore(ros1: bool = False) -> Any:
    """A rosbags typestore (ROS 1 Noetic or ROS 2 Humble) with the Interbotix messages added."""
    ts_mod = _rosbags()
    store = ts_mod.get_typestore(ts_mod.Stores.ROS1_NOETIC if ros1 else ts_mod.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in INTERBOTIX_MSGS.items():
        types.update(ts_mod.get_types_from_msg(text, name))
    store.register(types)
    return store


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` looks like a ROS bag: a ``.bag`` file or a ROS 2 bag directory."""
    p = Path(path)
    return (p.is_file() and p.suffix == ".bag") or (p.is_dir() and (p / "metadata.yaml").is_file())


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def read_bag(
    path: str | Path,
    robot_name: str = "rx150",
    *,
    stamps: str = "bag",
    moving_time: float = math.nan,
    accel_time: float = math.nan,
    topic: str | None = None,
    commands: str | None = None,
    max_bytes: int = MAX_LOG_BYTES,
    as_model: str | None = None,
) -> JointLog:
    """Read the joint states and Interbotix commands of one robot from a ROS bag.

    Joint states that name a joint the RX150 lacks (another X-series arm's) are refused unless
    ``as_model`` (``rx150_env.logs.robot_model``).

    Args:
        path: A ROS 1 ``.bag`` file or a ROS 2 bag directory (sqlite3 or MCAP storage).
        robot_name: The Interbotix robot namespace (topics ``/<robot_name>/...``).
        stamps: ``"bag"`` (receive time) or ``"header"`` (joint states' ``header.stamp``;
            commands, which have no header, keep their receive time).
        moving_time, accel_time: Profile times (s) to record with every command (a bag does
            not hold them); NaN: unknown.
        topic: The joint-state topic (default ``/<robot_name>/joint_states``; real launches
            also record ``/joint_states`` or ``/<robot>/joint_states_filtered``).
        commands: The namespace of the command topics (default ``/<robot_name>/commands``).
        max_bytes: Most bytes the bag's compressed parts (ROS 2 file or message compression,
            MCAP and ROS 1 chunks) may decompress to, checked before or while decompressing
            (``rx150_env.logs.compression``).

    Raises:
        LoadError: a compressed part past ``max_bytes``; not a bag, a truncated or corrupt
            bag, no joint-state topic (the message lists the topics there are), a joint-state
            message without an arm joint (names the joints it has), an unknown command group
            or joint, duplicate or decreasing stamps, NaN; with ``stamps="header"``, header and
            receive clocks that do not run together.
    """
    p = Path(path)
    if stamps not in STAMPS:
        raise LoadError(f"stamps must be one of {STAMPS}; got {stamps!r}")
    if not is_bag(p):
        raise LoadError(
            f"{str(p)!r} is not a ROS bag: expected a ROS 1 .bag file or a ROS 2 bag directory "
            "(with metadata.yaml)"
        )
    _rosbags()
    check_name(robot_name, "robot_name (--robot-name)")
    ns = f"/{robot_name.strip('/')}"
    topic_js = f"{ns}/joint_states" if topic is None else check_name(topic, "topic (--topic)")
    topic_js = "/" + topic_js.lstrip("/")
    cmd_ns = f"{ns}/commands" if commands is None else check_name(commands, "commands (--commands)")
    cmd_ns = "/" + cmd_ns.strip("/")
    cmd_topics = {
        f"{cmd_ns}/joint_group": _GROUP,
        f"{cmd_ns}/joint_single": _SINGLE,
        f"{cmd_ns}/joint_trajectory": _TRAJ,
    }
    js: tuple[list[int], list[int], list[list[float]]] = ([], [], [])  # stamp, receive, row
    cmd_rows: list[tuple[int, int, float]] = []  # (time ns, joint index, goal)
    with bounded_bag(p, max_bytes) as (src, decode):
        _read_messages(
            src, decode, p, topic_js, cmd_topics, stamps, robot_name, js, cmd_rows, as_model
        )
    js_t, js_recv, js_rows = js
    if len(js_t) < 2:
        raise LoadError(f"{str(p)!r}: {topic_js!r} has {len(js_t)} message(s); need at least 2")
    t_ns = np.array(js_t, dtype=np.int64)
    t0 = int(t_ns[0])
    table = np.array(js_rows)
    commands = None
    if cmd_rows:
        cmd_rows.sort(key=lambda r: r[0])  # stable: the order within one message is kept
        c_ns = np.array([r[0] for r in cmd_rows], dtype=np.int64)
        if stamps == "header":  # commands have no header: bring them onto the header clock
            c_ns = _onto_header_clock(c_ns, np.array(js_recv), np.array(js_t), p)
        m = len(cmd_rows)
        commands = CommandLog(
            time=(c_ns - t0) / 1e9,
            joint=np.array([r[1] for r in cmd_rows], dtype=np.int64),
            position=np.array([r[2] for r in cmd_rows]),
            moving_time=np.full(m, float(moving_time)),
            accel_time=np.full(m, float(accel_time)),
        )
    return JointLog(
        time=(t_ns - t0) / 1e9,
        q=table[:, :NUM_ARM_JOINTS],
        gripper=table[:, 5],
        fingers=table[:, 6:8],
        commands=commands,
        source=str(p),
        effort=table[:, 8:13],
    )


#: Largest disagreement (s) between a joint state's header stamp and the header clock predicted
#: from its receive time before ``stamps="header"`` refuses to place commands on that clock.
_CLOCK_FIT_S = 0.1


def _onto_header_clock(
    c_ns: np.ndarray, recv: np.ndarray, header: np.ndarray, p: Path
) -> np.ndarray:
    """Command receive times mapped onto the joint states' header clock.

    A bag recorded in simulated time has header stamps near 0 s and receive stamps of the wall
    clock (1.7e9 s), or the reverse: taken as they are, every command would land 1.7e9 s away
    from the joint states and be ignored. The joint states carry both clocks, so the map
    ``header = a + b receive`` is fitted to them (``b`` != 1: simulated time at another rate
    than the wall clock); a bag whose two clocks do not run together (a paused simulation)
    is refused, naming ``--stamps`` and both time ranges.
    """
    r = (recv - recv[0]) / 1e9
    h = (header - header[0]) / 1e9
    b, a = np.polyfit(r, h, 1) if np.ptp(r) > 0 else (1.0, float(np.mean(h - r)))
    worst = float(np.abs(a + b * r - h).max())
    if not (worst <= _CLOCK_FIT_S and b > 0):
        hs, rs = header / 1e9, recv / 1e9
        raise LoadError(
            f"{str(p)!r}: with --stamps header (stamps='header') the commands, which have no "
            "header, must be placed on the joint states' header clock, but it does not run "
            f"with the receive clock: header stamps span {hs[0]:.6f}..{hs[-1]:.6f} s, "
            f"receive stamps {rs[0]:.6f}..{rs[-1]:.6f} s (off by up to {worst:.3g} s "
            "from a linear map); use --stamps bag"
        )
    mapped = header[0] + np.round(1e9 * (a + b * (c_ns - recv[0]) / 1e9)).astype(np.int64)
    return mapped


def _read_messages(
    src: Path,
    decode: Any,
    p: Path,
    topic_js: str,
    cmd_topics: dict[str, str],
    stamps: str,
    robot_name: str,
    js: tuple[list[int], list[int], list[list[float]]],
    cmd_rows: list[tuple[int, int, float]],
    as_model: str | None = None,
) -> None:
    js_t, js_recv, js_rows = js
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([src], default_typestore=typestore(ros1=p.suffix == ".bag"))
        reader.open()
    except Exception as exc:  # rosbags raises several reader error types
        raise LoadError(
            f"{str(p)!r} is not a readable ROS bag (corrupt or truncated?): {exc}"
        ) from exc
    try:
        topics = {c.topic: c.msgtype for c in reader.connections}
        if topic_js not in topics:
            raise LoadError(
                f"{str(p)!r} has no topic {topic_js!r} (robot_name={robot_name!r}); name the "
                f"joint-state topic with --topic (topic=); topics there: {sorted(topics)}"
            )
        if topics[topic_js] != _JOINT_STATE:
            raise LoadError(f"{topic_js!r} has type {topics[topic_js]!r}; expected {_JOINT_STATE}")
        for topic, msgtype in cmd_topics.items():
            if topic in topics and topics[topic] != msgtype:
                raise LoadError(f"{topic!r} has type {topics[topic]!r}; expected {msgtype}")
        wanted = [c for c in reader.connections if c.topic == topic_js or c.topic in cmd_topics]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(decode(raw), conn.msgtype)
            if conn.topic == topic_js:
                if not js_t:  # the first joint state names the arm's joints
                    check_joint_names(list(msg.name), repr(str(p)), as_model)
                js_t.append(_stamp_ns(msg.header.stamp) if stamps == "header" else int(t_ns))
                js_recv.append(int(t_ns))
                js_rows.append(_joint_state_row(msg, len(js_t) - 1, p))
            else:
                cmd_rows.extend(_commands(conn.msgtype, msg, int(t_ns), p))
    except LoadError:
        raise
    except Exception as exc:
        raise LoadError(
            f"{str(p)!r}: cannot read the bag's messages (corrupt or truncated?): {exc}"
        ) from exc
    finally:
        reader.close()


def _joint_state_row(msg: Any, row: int, path: Path) -> list[float]:
    names = list(msg.name)
    pos = np.asarray(msg.position, dtype=np.float64)
    if len(pos) != len(names):
        raise LoadError(
            f"{str(path)!r}: joint_states message {row} has {len(names)} names but "
            f"{len(pos)} positions"
        )
    index = {n: i for i, n in enumerate(names)}
    if len(index) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise LoadError(
            f"{str(path)!r}: joint_states message {row} names joint {twice!r} twice: {names}"
        )
    missing = [j for j in ARM_JOINT_NAMES if j not in index]
    if missing:
        raise LoadError(
            f"{str(path)!r}: joint_states message {row} lacks arm joint(s) {missing}; its "
            f"joint names are {names} (expected {list(ARM_JOINT_NAMES)})"
        )
    # effort is optional in a JointState (empty, or one per name): the xs_sdk fills it with
    # Present_Current x 2.69 (mA, XM430-W350) or Present_Load x 2.69 (XL430-W250).
    eff = np.asarray(msg.effort, dtype=np.float64)
    if len(eff) not in (0, len(names)):
        raise LoadError(
            f"{str(path)!r}: joint_states message {row} has {len(names)} names but "
            f"{len(eff)} efforts (expected none or one per name)"
        )
    efforts = [float(eff[index[j]]) if len(eff) else math.nan for j in ARM_JOINT_NAMES]
    return (
        [float(pos[index[j]]) for j in ARM_JOINT_NAMES]
        + [float(pos[index[j]]) if j in index else math.nan for j in _EXTRA_JOINTS]
        + efforts
    )


def _goals(names: tuple[str, ...] | list[str], values: Any, t_ns: int, what: str) -> list:
    vals = np.asarray(values, dtype=np.float64)
    if len(vals) != len(names):
        raise LoadError(f"{what}: {len(vals)} values for the joints {list(names)}")
    out = []
    for name, v in zip(names, vals.tolist(), strict=True):
        if name == "gripper":
            continue  # the gripper runs in PWM mode: its commands are efforts, not positions
        if name not in ARM_JOINT_NAMES:
            raise LoadError(f"{what}: unknown joint {name!r}; allowed {list(_GROUPS['all'])}")
        out.append((t_ns, ARM_JOINT_NAMES.index(name), v))
    return out


def _commands(msgtype: str, msg: Any, t_ns: int, path: Path) -> list[tuple[int, int, float]]:
    where = f"{str(path)!r} at t = {t_ns} ns"
    if msgtype == _SINGLE:
        return _goals([msg.name], [msg.cmd], t_ns, f"{where}: JointSingleCommand")
    if msgtype == _GROUP:
        if msg.name not in _GROUPS:
            raise LoadError(
                f"{where}: JointGroupCommand for unknown group {msg.name!r}; "
                f"allowed {sorted(_GROUPS)}"
            )
        return _goals(_GROUPS[msg.name], msg.cmd, t_ns, f"{where}: group {msg.name!r}")
    # JointTrajectoryCommand: each point is a new goal written at its time.
    if msg.cmd_type == "group":
        if msg.name not in _GROUPS:
            raise LoadError(
                f"{where}: JointTrajectoryCommand for unknown group {msg.name!r}; "
                f"allowed {sorted(_GROUPS)}"
            )
        names = tuple(msg.traj.joint_names) or _GROUPS[msg.name]
    elif msg.cmd_type == "single":
        names = (msg.name,)
    else:
        raise LoadError(f"{where}: cmd_type must be 'group' or 'single'; got {msg.cmd_type!r}")
    out = []
    for point in msg.traj.points:
        dt = _stamp_ns(point.time_from_start)
        out.extend(_goals(names, point.positions, t_ns + dt, f"{where}: trajectory point"))
    return out


def write_bag(
    log: JointLog,
    path: str | Path,
    *,
    fmt: str = "ros2-sqlite3",
    robot_name: str = "rx150",
    start_ns: int = 1_700_000_000_000_000_000,
    compression: str = "none",
) -> Path:
    """Write ``log`` as a ROS bag: joint states and, if any, the commands.

    Goals sent together for all five arm joints become one ``JointGroupCommand`` (group
    ``arm``), any other goal a ``JointSingleCommand``. Profile times are not written (a bag
    has no place for them). Goals travel as float32, as on the real topics.

    Args:
        log: The log; its time 0 is written at ``start_ns``.
        path: ``.bag`` file (``ros1``) or a directory to create (``ros2-*``); must not exist.
        fmt: One of ``BAG_FORMATS``.
        robot_name: Topic namespace.
        start_ns: Bag time of the log's t = 0 (ns since the epoch).
        compression: ROS 2 only, one of ``COMPRESSIONS`` (``chunks``: ``ros2-mcap`` only).
    """
    if fmt not in BAG_FORMATS:
        raise ConfigError(f"fmt must be one of {BAG_FORMATS}; got {fmt!r}")
    if compression not in COMPRESSIONS:
        raise ConfigError(f"compression must be one of {COMPRESSIONS}; got {compression!r}")
    if (compression != "none" and fmt == "ros1") or (
        compression == "chunks" and fmt != "ros2-mcap"
    ):
        raise ConfigError(f"compression {compression!r} is not available for fmt {fmt!r}")
    _rosbags()
    ros1 = fmt == "ros1"
    store = typestore(ros1=ros1)
    out = Path(path)
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: Any = Writer1(out)
        serialize = store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
        writer = Writer(out, version=9, storage_plugin=plugin)
        if compression != "none":
            from rosbags.rosbag2 import CompressionFormat, CompressionMode

            mode = {"file": CompressionMode.FILE, "message": CompressionMode.MESSAGE}.get(
                compression, CompressionMode.STORAGE
            )
            writer.set_compression(mode, CompressionFormat.ZSTD)
        serialize = store.serialize_cdr
    types = store.types
    ns = f"/{robot_name.strip('/')}"

    def to_ns(t: float) -> int:
        return start_ns + int(round(t * 1e9))

    events: list[tuple[int, int, str, Any]] = []  # (ns, order, topic, message)
    names = [*ARM_JOINT_NAMES, *_EXTRA_JOINTS]
    header_t = types["std_msgs/msg/Header"]
    time_t = types["builtin_interfaces/msg/Time"]
    js_t = types[_JOINT_STATE]
    for i in range(len(log)):
        tn = to_ns(float(log.time[i]))
        pos = np.concatenate([log.q[i], [log.gripper[i]], log.fingers[i]])
        keep = [k for k in range(len(names)) if k < 5 or math.isfinite(pos[k])]
        # Efforts only where every arm joint has one (the xs_sdk fills all or none); the
        # gripper's and fingers' entries are 0, as the driver publishes them.
        arm_eff = log.effort[i]  # type: ignore[index]
        effort = (
            np.array([arm_eff[k] if k < 5 else 0.0 for k in keep], dtype=np.float64)
            if np.isfinite(arm_eff).all()
            else np.zeros(0)
        )
        stamp = time_t(sec=tn // 1_000_000_000, nanosec=tn % 1_000_000_000)
        kw = {"seq": i} if ros1 else {}
        msg = js_t(
            header=header_t(stamp=stamp, frame_id="", **kw),
            name=[names[k] for k in keep],
            position=pos[keep].astype(np.float64),
            velocity=np.zeros(0),
            effort=effort,
        )
        events.append((tn, 0, "joint_states", msg))
    c = log.commands
    if c is not None:
        group_t, single_t = types[_GROUP], types[_SINGLE]
        i = 0
        while i < len(c):
            j = i
            while j < len(c) and c.time[j] == c.time[i]:
                j += 1
            tn = to_ns(float(c.time[i]))
            if list(c.joint[i:j]) == list(range(5)):
                cmd = np.asarray(c.position[i:j], dtype=np.float32)
                events.append((tn, 1, "commands/joint_group", group_t(name="arm", cmd=cmd)))
            else:
                for k in range(i, j):
                    msg = single_t(name=ARM_JOINT_NAMES[c.joint[k]], cmd=float(c.position[k]))
                    events.append((tn, 1, "commands/joint_single", msg))
            i = j
    events.sort(key=lambda e: (e[0], e[1]))
    with writer:
        conns = {}
        for topic, msgtype in (
            ("joint_states", _JOINT_STATE),
            ("commands/joint_group", _GROUP),
            ("commands/joint_single", _SINGLE),
        ):
            if any(e[2] == topic for e in events):
                conns[topic] = (
                    writer.add_connection(f"{ns}/{topic}", msgtype, typestore=store),
                    msgtype,
                )
        for tn, _, topic, msg in events:
            conn, msgtype = conns[topic]
            writer.write(conn, tn, serialize(msg, msgtype))
    return out
