"""Logs as real arms write them: holes in the stamps, stamps that span days, other topic names.

* a hole of tens of seconds between samples is refused by ``read_log`` (and so by ``score``,
  ``replay`` and ``sysid``) with the row and the times, unless ``max_gap`` allows it;
* a log whose stamps span more than ``MAX_LOG_DURATION_S`` is refused before anything is
  allocated for it (a replay at 2 ms steps of 10^5 s is tens of GB);
* the joint-state topic (``/joint_states``, ``/<robot>/joint_states_filtered``) and the command
  namespace are options; a wrong one lists the bag's topics.

Bags are written with the real ``rosbags`` library (``write_bag``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rx150_env.cli.app import main  # noqa: E402
from rx150_env.errors import LoadError  # noqa: E402
from rx150_env.logs import CommandLog, JointLog, read_log, write_csv  # noqa: E402
from rx150_env.logs.bags import write_bag  # noqa: E402
from rx150_env.logs.joint_log import MAX_LOG_DURATION_S  # noqa: E402


def _log(times: np.ndarray, commands: bool = True) -> JointLog:
    n = times.size
    q = np.zeros((n, 5)) + 0.05 * np.sin(times)[:, None]
    cmds = None
    if commands:
        cmds = CommandLog(
            np.array([times[1]]), np.array([0]), np.array([0.2]), np.full(1, math.nan),
            np.full(1, math.nan),
        )  # fmt: skip
    return JointLog(times, q, np.full(n, math.nan), np.full((n, 2), math.nan), cmds, "t")


def _one_line_2(capsys, argv, *needles) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def _holey() -> np.ndarray:
    return np.concatenate([np.arange(100) * 0.01, 40.0 + np.arange(100) * 0.01])


@pytest.mark.parametrize("fmt", ["csv", "ros2-sqlite3"])
def test_a_hole_in_the_stamps_is_refused(tmp_path, capsys, fmt) -> None:
    log = _log(_holey(), commands=False)  # the stamps are the point, not a move's timing
    path = tmp_path / "log"
    if fmt == "csv":
        write_csv(log, path)
    else:
        write_bag(log, path, fmt=fmt)
    with pytest.raises(LoadError, match=r"hole of 39\.0\d* s .*row 100"):
        read_log(path)
    assert len(read_log(path, max_gap=60.0)) == 200  # allowed when asked for
    for cmd in ("score", "replay", "sysid"):
        extra = ["--out", str(tmp_path / "p.yaml")] if cmd == "sysid" else []
        _one_line_2(capsys, [cmd, str(path), *extra], "hole", "--max-gap")


def test_ordinary_jitter_is_not_a_hole(tmp_path) -> None:
    rng = np.random.default_rng(0)
    t = np.cumsum(0.01 + rng.uniform(0, 0.02, 500))  # 10-30 ms between samples, a few at 0.2 s
    t[[50, 300]] += 0.2
    t = np.maximum.accumulate(t) + np.arange(500) * 1e-9
    write_csv(_log(t - t[0], commands=False), tmp_path / "log")
    assert len(read_log(tmp_path / "log")) == 500


def test_stamps_spanning_days_are_refused_before_allocating(tmp_path, capsys) -> None:
    t = np.array([0.0, 0.01, 0.02, 1e5])
    log = _log(t)
    write_csv(log, tmp_path / "log")
    with pytest.raises(LoadError, match="MAX_LOG_DURATION_S"):
        read_log(tmp_path / "log", max_gap=math.inf)
    from rx150_env.twin.replay import replay

    with pytest.raises(LoadError, match="MAX_LOG_DURATION_S"):
        replay(log)  # a JointLog built in memory: refused before the 5e7-step arrays
    assert MAX_LOG_DURATION_S <= 24 * 3600


def test_other_joint_state_topics(tmp_path, capsys) -> None:
    from rosbags.rosbag2 import Writer

    from rx150_env.logs.bags import typestore

    # A bag of /joint_states (no namespace) and /rx150/commands/...: as a real launch records.
    log = _log(np.arange(50) * 0.01)
    src = tmp_path / "ns"
    write_bag(log, src, robot_name="rx150")
    store = typestore()
    out = tmp_path / "plain"
    from rosbags.highlevel import AnyReader

    with AnyReader([src], default_typestore=store) as reader, Writer(out, version=9) as writer:
        conns = {}
        for c in reader.connections:
            topic = "/joint_states" if c.topic.endswith("joint_states") else c.topic
            conns[c.id] = writer.add_connection(topic, c.msgtype, typestore=store)
        for c, t, raw in reader.messages():
            writer.write(conns[c.id], t, raw)
    with pytest.raises(LoadError, match=r"no topic '/rx150/joint_states'.*'/joint_states'"):
        read_log(out)
    got = read_log(out, topic="/joint_states")
    np.testing.assert_allclose(got.q, log.q)
    assert got.commands is not None and len(got.commands) == 1
    # Commands under another namespace: --commands names it.
    assert read_log(out, topic="/joint_states", commands="/other/commands").commands is None
    err = _one_line_2(capsys, ["score", str(out), "--topic", "/js"], "'/joint_states'")
    assert "--topic" in err
    assert main(["replay", str(out), "--topic", "/joint_states", "--json"]) == 0
    capsys.readouterr()
    _one_line_2(capsys, ["score", str(out), "--topic", "../x"], "--topic")
