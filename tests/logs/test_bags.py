"""ROS bags (ROS 1, ROS 2 sqlite3, ROS 2 MCAP) and the read_log dispatcher.

The bags here are written by the tests with the rosbags writers directly (joint order shuffled,
extra joints, all three Interbotix command types), so the reader is checked against what ROS
records, not against its own writer.
"""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402

from rx150_env.arm.kinematics import ARM_JOINT_NAMES  # noqa: E402
from rx150_env.errors import LoadError  # noqa: E402
from rx150_env.logs import CommandLog, JointLog, read_log, write_csv  # noqa: E402
from rx150_env.logs.bags import read_bag, typestore, write_bag  # noqa: E402
from rx150_env.logs.timing import ProfileWarning  # noqa: E402

T0 = 1_700_000_000_000_000_000
# As a real driver publishes them: its own order, the gripper servo and both fingers.
ORDER = [
    "elbow",
    "waist",
    "wrist_rotate",
    "gripper",
    "shoulder",
    "left_finger",
    "wrist_angle",
    "right_finger",
    "some_other_joint",
]
FORMATS = ("ros1", "ros2-sqlite3", "ros2-mcap")


def _samples(n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    ns = np.cumsum(rng.integers(5_000_000, 15_000_000, n))
    ns -= ns[0]  # irregular, from 0
    return ns, rng.uniform(-1.5, 1.5, (n, 9))


def _open(path, fmt):
    if fmt == "ros1":
        return Writer1(path), typestore(ros1=True), "serialize_ros1"
    plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
    return Writer(path, version=9, storage_plugin=plugin), typestore(), "serialize_cdr"


def _write_raw(
    path, fmt, *, robot="rx150", js_topic=None, rows=None, ns=None, names=ORDER, commands=True
):
    """Write a bag the way a recording of the real arm looks, with rosbags' writers."""
    if ns is None or rows is None:
        ns, rows = _samples()
    writer, store, ser = _open(path, fmt)
    t = store.types
    serialize = getattr(store, ser)
    js_topic = js_topic or f"/{robot}/joint_states"
    with writer:
        js = writer.add_connection(js_topic, "sensor_msgs/msg/JointState", typestore=store)
        g = writer.add_connection(
            f"/{robot}/commands/joint_group",
            "interbotix_xs_msgs/msg/JointGroupCommand",
            typestore=store,
        )
        s = writer.add_connection(
            f"/{robot}/commands/joint_single",
            "interbotix_xs_msgs/msg/JointSingleCommand",
            typestore=store,
        )
        tr = writer.add_connection(
            f"/{robot}/commands/joint_trajectory",
            "interbotix_xs_msgs/msg/JointTrajectoryCommand",
            typestore=store,
        )
        hdr = {"seq": 0} if fmt == "ros1" else {}
        for k, (tn, row) in enumerate(zip(ns, rows, strict=True)):
            stamp = t["builtin_interfaces/msg/Time"](
                sec=int(T0 + tn) // 10**9, nanosec=int(T0 + tn) % 10**9
            )
            msg = t["sensor_msgs/msg/JointState"](
                header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="", **hdr),
                name=list(names),
                position=np.asarray(row[: len(names)], dtype=np.float64),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(js, T0 + int(tn), serialize(msg, "sensor_msgs/msg/JointState"))
            if not commands:
                continue
            if k == 5:
                cmd = t["interbotix_xs_msgs/msg/JointGroupCommand"](
                    name="arm", cmd=np.array([0.1, 0.2, 0.3, 0.4, 0.5], dtype=np.float32)
                )
                writer.write(g, T0 + int(tn), serialize(cmd, cmd.__msgtype__))
            if k == 10:
                cmd = t["interbotix_xs_msgs/msg/JointSingleCommand"](name="elbow", cmd=-0.25)
                writer.write(s, T0 + int(tn), serialize(cmd, cmd.__msgtype__))
                cmd = t["interbotix_xs_msgs/msg/JointSingleCommand"](name="gripper", cmd=250.0)
                writer.write(s, T0 + int(tn), serialize(cmd, cmd.__msgtype__))
            if k == 20:
                pt = t["trajectory_msgs/msg/JointTrajectoryPoint"]
                dur = t["builtin_interfaces/msg/Duration"]
                points = [
                    pt(
                        positions=np.array([0.0, 0.1 * i, 0.0, 0.0, 0.0]),
                        velocities=np.zeros(0),
                        accelerations=np.zeros(0),
                        effort=np.zeros(0),
                        time_from_start=dur(sec=0, nanosec=50_000_000 * i),
                    )
                    for i in range(3)
                ]
                traj = t["trajectory_msgs/msg/JointTrajectory"](
                    header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="", **hdr),
                    joint_names=[],
                    points=points,
                )
                cmd = t["interbotix_xs_msgs/msg/JointTrajectoryCommand"](
                    cmd_type="group", name="arm", traj=traj
                )
                writer.write(tr, T0 + int(tn), serialize(cmd, cmd.__msgtype__))
    return ns, rows


def _name(fmt):
    return "log.bag" if fmt == "ros1" else "log"


@pytest.mark.parametrize("fmt", FORMATS)
def test_recorded_bag_reads_by_joint_name(tmp_path, fmt):
    ns, rows = _write_raw(tmp_path / _name(fmt), fmt)
    log = read_log(tmp_path / _name(fmt), moving_time=0.6, accel_time=0.2)
    cols = [ORDER.index(j) for j in ARM_JOINT_NAMES]
    np.testing.assert_array_equal(log.time, ns / 1e9)
    np.testing.assert_array_equal(log.q, rows[:, cols])
    np.testing.assert_array_equal(log.gripper, rows[:, ORDER.index("gripper")])
    np.testing.assert_array_equal(
        log.fingers, rows[:, [ORDER.index("left_finger"), ORDER.index("right_finger")]]
    )
    c = log.commands
    # group (5 goals), single elbow (the gripper's PWM command is skipped), 3 trajectory points
    assert len(c) == 5 + 1 + 15
    np.testing.assert_array_equal(c.joint[:6], [0, 1, 2, 3, 4, 2])
    np.testing.assert_allclose(c.position[:6], [0.1, 0.2, 0.3, 0.4, 0.5, -0.25], rtol=1e-7)
    np.testing.assert_array_equal(c.time[:5], ns[5] / 1e9)
    np.testing.assert_allclose(c.time[6::5], ns[20] / 1e9 + 0.05 * np.arange(3), atol=1e-12)
    np.testing.assert_allclose(c.position[7::5], 0.1 * np.arange(3), atol=1e-12)  # shoulder
    assert (c.moving_time == 0.6).all() and (c.accel_time == 0.2).all()


@pytest.mark.parametrize("fmt", FORMATS)
def test_write_bag_round_trip_matches_csv(tmp_path, fmt):
    ns, rows = _samples(30)
    t = ns / 1e9
    cmds = CommandLog(
        time=np.r_[np.full(5, t[3]), t[7], t[7]],
        joint=np.array([0, 1, 2, 3, 4, 4, 1]),
        position=np.float32([0.1, -0.2, 0.3, 0.4, -0.5, 0.6, 0.7]).astype(np.float64),
        moving_time=np.full(7, np.nan),
        accel_time=np.full(7, np.nan),
    )
    log = JointLog(t, rows[:, :5], rows[:, 5], rows[:, 6:8], cmds)
    write_bag(log, tmp_path / _name(fmt), fmt=fmt)
    write_csv(log, tmp_path / "csv")
    # Random samples fit no move's profile, and the reader says so (the times stay NaN).
    with pytest.warns(ProfileWarning, match="fits no time-based profile"):
        backs = (read_log(tmp_path / _name(fmt)), read_log(tmp_path / "csv"))
    for back in backs:
        for name in ("time", "q", "gripper", "fingers"):
            np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
        for name in ("time", "joint", "position"):
            np.testing.assert_array_equal(getattr(back.commands, name), getattr(cmds, name))


def test_missing_topic_lists_the_topics_there(tmp_path):
    _write_raw(tmp_path / "b", "ros2-sqlite3", robot="wx250s")
    with pytest.raises(LoadError, match=r"no topic '/rx150/joint_states'.*/wx250s/joint_states"):
        read_bag(tmp_path / "b")
    assert len(read_bag(tmp_path / "b", robot_name="wx250s")) == 40


def test_missing_arm_joint_names_the_joints_there(tmp_path):
    names = [n if n != "shoulder" else "shoulder_joint" for n in ORDER]
    _write_raw(tmp_path / "b.bag", "ros1", names=names, commands=False)
    with pytest.raises(LoadError, match=r"lacks arm joint\(s\) \['shoulder'\].*shoulder_joint"):
        read_log(tmp_path / "b.bag")


def test_duplicate_stamps_and_nan_are_named(tmp_path):
    ns, rows = _samples(10)
    ns[4] = ns[3]
    _write_raw(tmp_path / "dup", "ros2-mcap", ns=ns, rows=rows, commands=False)
    with pytest.raises(LoadError, match="duplicate stamp at row 4"):
        read_log(tmp_path / "dup")
    ns, rows = _samples(10)
    rows[6, ORDER.index("waist")] = np.nan
    _write_raw(tmp_path / "nan", "ros2-mcap", ns=ns, rows=rows, commands=False)
    with pytest.raises(LoadError, match="'waist' is not finite at row 6"):
        read_log(tmp_path / "nan")


def test_header_stamps_out_of_order_are_refused(tmp_path):
    # Receive order is always increasing; header stamps need not be.
    ns, rows = _samples(10)
    writer, store, ser = _open(tmp_path / "h", "ros2-sqlite3")
    t = store.types
    with writer:
        js = writer.add_connection(
            "/rx150/joint_states", "sensor_msgs/msg/JointState", typestore=store
        )
        for k, (tn, row) in enumerate(zip(ns, rows, strict=True)):
            stamp_ns = T0 + int(ns[9 - k])  # reversed
            msg = t["sensor_msgs/msg/JointState"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](
                        sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9
                    ),
                    frame_id="",
                ),
                name=ORDER,
                position=row,
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(js, T0 + int(tn), store.serialize_cdr(msg, msg.__msgtype__))
    assert len(read_log(tmp_path / "h")) == 10
    with pytest.raises(LoadError, match="decreasing stamp at row 1"):
        read_log(tmp_path / "h", stamps="header")


@pytest.mark.parametrize("fmt", FORMATS)
def test_truncated_bag_is_a_load_error(tmp_path, fmt):
    _write_raw(tmp_path / _name(fmt), fmt)
    if fmt == "ros1":
        path = tmp_path / "log.bag"
    else:
        path = next((tmp_path / "log").glob("*.db3" if fmt == "ros2-sqlite3" else "*.mcap"))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(LoadError, match="corrupt or truncated"):
        read_log(tmp_path / _name(fmt))


def test_corrupt_sqlite_and_garbage_are_load_errors(tmp_path):
    _write_raw(tmp_path / "b", "ros2-sqlite3")
    db = next((tmp_path / "b").glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("DROP TABLE messages")
    with pytest.raises(LoadError, match="corrupt or truncated"):
        read_log(tmp_path / "b")
    (tmp_path / "junk.bag").write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    with pytest.raises(LoadError, match="corrupt or truncated"):
        read_log(tmp_path / "junk.bag")


def test_unknown_group_is_named(tmp_path):
    writer, store, _ = _open(tmp_path / "g", "ros2-mcap")
    ns, rows = _samples(5)
    t = store.types
    with writer:
        js = writer.add_connection(
            "/rx150/joint_states", "sensor_msgs/msg/JointState", typestore=store
        )
        g = writer.add_connection(
            "/rx150/commands/joint_group",
            "interbotix_xs_msgs/msg/JointGroupCommand",
            typestore=store,
        )
        for tn, row in zip(ns, rows, strict=True):
            msg = t["sensor_msgs/msg/JointState"](
                header=t["std_msgs/msg/Header"](
                    stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
                ),
                name=ORDER,
                position=row,
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(js, T0 + int(tn), store.serialize_cdr(msg, msg.__msgtype__))
        cmd = t["interbotix_xs_msgs/msg/JointGroupCommand"](
            name="legs", cmd=np.zeros(2, np.float32)
        )
        writer.write(g, T0 + int(ns[2]), store.serialize_cdr(cmd, cmd.__msgtype__))
    with pytest.raises(LoadError, match="unknown group 'legs'"):
        read_log(tmp_path / "g")


def test_read_log_refuses_what_it_cannot_read(tmp_path):
    with pytest.raises(LoadError, match="does not exist"):
        read_log(tmp_path / "nothing")
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(LoadError, match="not a supported log"):
        read_log(tmp_path / "notes.txt")
    with pytest.raises(LoadError, match="stamps must be one of"):
        _write_raw(tmp_path / "b", "ros2-sqlite3", commands=False)
        read_log(tmp_path / "b", stamps="wall")


def test_a_bag_of_a_six_joint_arm_is_refused_without_as_model(tmp_path):
    """issue 31 §7: the joint names say another X-series arm (forearm_roll): refused, read
    as an RX150's (its RX150 joints) only with as_model='rx150'."""
    names = [*ORDER[:3], "forearm_roll", *ORDER[3:]]
    ns, _ = _samples()
    rows = np.random.default_rng(4).uniform(-1.5, 1.5, (ns.size, len(names)))
    _write_raw(tmp_path / "b.bag", "ros1", names=names, rows=rows, ns=ns, commands=False)
    with pytest.raises(LoadError, match=r"\['forearm_roll'\].*6-joint X-series.*--as-model rx150"):
        read_log(tmp_path / "b.bag")
    log = read_log(tmp_path / "b.bag", as_model="rx150")
    np.testing.assert_array_equal(log.q[:, 3], rows[:, names.index("wrist_angle")])
