"""Bags that are small on disk and huge inside, and bags on two clocks.

* A zstd bomb (2 GiB of zeros in 64 KB) in any compressed part of a bag (rosbag2 file or
  message compression, MCAP chunks, ROS 1 chunks) is refused before, or while, it is
  decompressed: never written to the temp folder nor held in memory past the limit, one
  ``LoadError`` naming the file, the limit, ``MAX_LOG_BYTES`` and ``max_bytes``.
* Well-formed compressed bags still read exactly as uncompressed ones.
* ``--stamps header`` on a bag recorded in simulated time (header stamps near 0 s, receive
  stamps 1.7e9 s, or the reverse, or simulated time at half the wall clock's rate) places the
  commands on the header clock; two clocks that do not run together are refused, naming the
  option and both time ranges; commands that all lie outside the joint states are never
  dropped silently.
"""

from __future__ import annotations

import io
import math
import sqlite3
import struct
import tempfile

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402

from rx150_env.errors import LoadError  # noqa: E402
from rx150_env.logs import CommandLog, JointLog, read_log, write_csv  # noqa: E402
from rx150_env.logs.bags import typestore, write_bag  # noqa: E402
from rx150_env.logs.joint_log import MAX_LOG_BYTES  # noqa: E402
from rx150_env.logs.timing import ProfileWarning  # noqa: E402

GIB = 1 << 30


def _zstd():
    try:
        from compression import zstd  # Python >= 3.14
    except ImportError:
        from backports import zstd  # what rosbags installs before 3.14
    return zstd


def _log(n: int = 200) -> JointLog:
    t = np.arange(n) * 0.01
    q = 0.3 * np.sin(np.outer(t, np.arange(1, 6)))
    cmds = CommandLog(
        np.array([0.2, 0.2, 1.0]), np.array([0, 1, 2]), np.array([0.1, -0.2, 0.3]),
        np.full(3, math.nan), np.full(3, math.nan),
    )  # fmt: skip
    return JointLog(t, q, np.full(n, math.nan), np.full((n, 2), math.nan), cmds, "t")


def _bomb(size: int, *, declared: bool) -> bytes:
    """``size`` zero bytes, zstd stream-compressed 4 MiB at a time (never held whole); with
    ``declared`` the frame header carries the content size."""
    c = _zstd().ZstdCompressor(level=1)
    if declared:
        c.set_pledged_input_size(size)
    out = io.BytesIO()
    block = bytes(4 << 20)
    left = size
    while left:
        out.write(c.compress(block[: min(left, len(block))]))
        left -= min(left, len(block))
    out.write(c.flush())
    return out.getvalue()


@pytest.fixture
def tmpdir_watch(tmp_path, monkeypatch):
    """The temp folder the reader may use, and the largest file ever closed in it."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.mark.parametrize("declared", [True, False], ids=["size-in-header", "streamed"])
def test_a_zstd_bomb_in_a_file_compressed_bag_is_refused_before_decompressing(
    tmp_path, tmpdir_watch, monkeypatch, declared
):
    """The issue's case: 64 KB on disk, 2 GiB of zeros inside (default limit)."""
    bag = write_bag(_log(), tmp_path / "bag", compression="file")
    (storage,) = bag.glob("*.zstd")
    storage.write_bytes(_bomb(2 * GIB, declared=declared))
    assert storage.stat().st_size < 128 * 1024
    written: list[int] = []
    real_open = type(tmpdir_watch).open

    def watch(self, *a, **kw):  # every file opened under the temp folder, and its final size
        fh = real_open(self, *a, **kw)
        if str(self).startswith(str(tmpdir_watch)):
            close = fh.close

            def closing():
                written.append(fh.tell())
                close()

            fh.close = closing
        return fh

    monkeypatch.setattr(type(tmpdir_watch), "open", watch)
    with pytest.raises(LoadError) as err:
        read_log(bag)
    msg = str(err.value)
    assert storage.name in msg and f"at most {MAX_LOG_BYTES} bytes" in msg, msg
    assert "MAX_LOG_BYTES" in msg and "max_bytes" in msg, msg
    assert sum(written) == 0  # nothing of the bomb reached the temp folder


def test_a_bomb_in_one_message_is_refused_within_the_limit(tmp_path):
    bag = write_bag(_log(), tmp_path / "bag", compression="message")
    (db,) = bag.glob("*.db3")
    with sqlite3.connect(db) as con:
        con.execute("UPDATE messages SET data = ? WHERE id = 3", (_bomb(64 << 20, declared=False),))
    with pytest.raises(LoadError, match=r"a message decompresses .*at most 8388608 bytes"):
        read_log(bag, max_bytes=8 << 20)
    with pytest.raises(LoadError, match="MAX_LOG_BYTES"):
        read_log(bag, max_bytes=8 << 20)


def test_an_mcap_chunk_larger_than_it_declares_is_refused(tmp_path, monkeypatch):
    """An MCAP chunk whose zstd data holds 256 MiB past the size its record declares: rosbags
    would decompress all of it before comparing the sizes."""
    import rosbags.rosbag2.storage_mcap as storage_mcap

    real = storage_mcap.zstd.compress
    extra = _bomb(256 << 20, declared=False)

    def hostile(data: bytes) -> bytes:  # a real frame of the chunk, then a bomb frame
        return real(data) + extra

    monkeypatch.setattr(storage_mcap.zstd, "compress", hostile)
    bag = write_bag(_log(), tmp_path / "bag", fmt="ros2-mcap", compression="chunks")
    monkeypatch.setattr(storage_mcap.zstd, "compress", real)
    with pytest.raises(LoadError, match=r"MCAP chunk in .*past the \d+ bytes its record declares"):
        read_log(bag)


def test_a_ros1_chunk_bomb_is_refused(tmp_path):
    """A ROS 1 bag whose bz2 chunk declares 100 bytes and holds 64 MiB."""
    import bz2

    def field(name: bytes, value: bytes) -> bytes:
        return struct.pack("<I", len(name) + 1 + len(value)) + name + b"=" + value

    c = bz2.BZ2Compressor(1)
    data = b"".join(c.compress(bytes(1 << 20)) for _ in range(64)) + c.flush()
    header = (
        field(b"op", b"\x05")
        + field(b"compression", b"bz2")
        + field(b"size", struct.pack("<I", 100))
    )
    bag = tmp_path / "bomb.bag"
    bag.write_bytes(
        b"#ROSBAG V2.0\n" + struct.pack("<I", len(header)) + header
        + struct.pack("<I", len(data)) + data
    )  # fmt: skip
    with pytest.raises(LoadError, match=r"chunk in bomb.bag decompresses past the 100 bytes"):
        read_log(bag)


@pytest.mark.parametrize(
    ("fmt", "compression"),
    [("ros2-sqlite3", "file"), ("ros2-sqlite3", "message"), ("ros2-mcap", "file"),
     ("ros2-mcap", "chunks")],
)  # fmt: skip
def test_compressed_bags_read_as_uncompressed_ones(tmp_path, fmt, compression):
    log = _log()
    # A sine fits no move's profile, and the reader says so (the commands stay untimed).
    with pytest.warns(ProfileWarning, match="fits no time-based profile"):
        plain = read_log(write_bag(log, tmp_path / "plain", fmt=fmt))
        packed = read_log(write_bag(log, tmp_path / "packed", fmt=fmt, compression=compression))
    np.testing.assert_array_equal(packed.q, plain.q)
    np.testing.assert_array_equal(packed.time, plain.time)
    np.testing.assert_array_equal(packed.commands.position, plain.commands.position)
    with pytest.raises(LoadError, match="at most 1000 bytes"):
        read_log(tmp_path / "packed", max_bytes=1000)


# --- two clocks ---------------------------------------------------------------------------

WALL = 1_700_000_000_000_000_000


def _sim_time_bag(path, header_of, receive_of, n: int = 300):
    """A ROS 2 bag whose joint states' header stamps come from ``header_of(t)`` and whose
    receive stamps (joint states and commands) from ``receive_of(t)``, t the run's time (s)."""
    store = typestore()
    T = store.types
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3)
    t = np.arange(n) * 0.01
    with writer:
        js = writer.add_connection(
            "/rx150/joint_states", "sensor_msgs/msg/JointState", typestore=store
        )
        g = writer.add_connection(
            "/rx150/commands/joint_group",
            "interbotix_xs_msgs/msg/JointGroupCommand",
            typestore=store,
        )
        cmd_at = {100: 0.4, 200: -0.2}
        for k, tk in enumerate(t):
            h = int(header_of(tk))
            stamp = T["builtin_interfaces/msg/Time"](sec=h // 10**9, nanosec=h % 10**9)
            msg = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                name=["waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate"],
                position=np.full(5, 0.1 * math.sin(tk)),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(js, int(receive_of(tk)), store.serialize_cdr(msg, msg.__msgtype__))
            if k in cmd_at:
                cmd = T["interbotix_xs_msgs/msg/JointGroupCommand"](
                    name="arm", cmd=np.full(5, cmd_at[k], dtype=np.float32)
                )
                writer.write(
                    g, int(receive_of(tk)) + 1000, store.serialize_cdr(cmd, cmd.__msgtype__)
                )
    return path


@pytest.mark.parametrize(
    ("header_of", "receive_of"),
    [
        (lambda t: 1e9 * (5 + t), lambda t: WALL + 1e9 * t + 3e6),  # sim time, wall receive
        (lambda t: WALL + 1e9 * t, lambda t: 1e9 * (5 + t) + 3e6),  # the reverse
        (lambda t: 1e9 * (5 + t), lambda t: WALL + 2e9 * t),  # sim time at half speed
    ],
    ids=["sim-header", "sim-receive", "half-speed"],
)
def test_header_stamps_on_another_clock_keep_the_commands(tmp_path, header_of, receive_of):
    bag = _sim_time_bag(tmp_path / "bag", header_of, receive_of)
    log = read_log(bag, stamps="header")
    np.testing.assert_allclose(log.time[-1], 2.99, atol=1e-6)
    # The commands come when they came in the run: 1.00 s and 2.00 s after its start.
    np.testing.assert_allclose(log.commands.time, [1.0] * 5 + [2.0] * 5, atol=2e-3)


def test_two_clocks_that_do_not_run_together_are_refused(tmp_path):
    """Simulated time paused for 1.5 s while the wall clock ran on."""

    def receive(t):
        return WALL + 1e9 * (t + (1.5 if t > 1.5 else 0.0))

    bag = _sim_time_bag(tmp_path / "bag", lambda t: 1e9 * (5 + t), receive)
    with pytest.raises(LoadError) as err:
        read_log(bag, stamps="header", max_gap=math.inf)
    msg = str(err.value)
    assert "--stamps header" in msg and "--stamps bag" in msg, msg
    assert "5.000000..7.990000 s" in msg and "1700000000.000000..1700000004.490000 s" in msg, msg


def test_commands_on_another_clock_than_the_joints_are_refused(tmp_path):
    """A CSV log whose commands.csv is in wall-clock seconds and joints.csv from 0."""
    log = _log()
    c = log.commands
    far = CommandLog(c.time + 1.7e9, c.joint, c.position, c.moving_time, c.accel_time)
    write_csv(JointLog(log.time, log.q, commands=far), tmp_path / "log")
    with pytest.raises(LoadError, match=r"none of the 3 commands .* different clocks"):
        read_log(tmp_path / "log")
