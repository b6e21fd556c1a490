"""JointLog and its CSV form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.errors import LoadError
from rx150_env.logs import CommandLog, JointLog, read_csv, write_csv

finite = st.floats(-4, 4, allow_nan=False, width=64)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(2, 30), data=st.data())
def test_csv_round_trip_is_exact(tmp_path_factory, n, data):
    t = np.cumsum(data.draw(st.lists(st.floats(1e-4, 1.0), min_size=n, max_size=n)))
    q = np.array(data.draw(st.lists(finite, min_size=5 * n, max_size=5 * n))).reshape(n, 5)
    cmds = CommandLog(
        time=t[:3] if n >= 3 else t,
        joint=np.arange(min(n, 3)),
        position=q[: min(n, 3), 0],
        moving_time=np.full(min(n, 3), 2.0),
        accel_time=np.array([0.3, np.nan, 0.0])[: min(n, 3)],
    )
    log = JointLog(t, q, gripper=q[:, 1], commands=cmds)
    joints, commands = write_csv(log, tmp_path_factory.mktemp("log"))
    back = read_csv(joints, commands)
    assert np.array_equal(back.time, log.time) and np.array_equal(back.q, log.q)
    assert np.array_equal(back.gripper, log.gripper)
    assert np.isnan(back.fingers).all()
    for name in ("time", "joint", "position", "moving_time", "accel_time"):
        np.testing.assert_array_equal(getattr(back.commands, name), getattr(cmds, name))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("time,waist,shoulder,elbow,wrist_angle\n0,0,0,0,0\n1,0,0,0,0\n", r"missing.*wrist_rotate"),
        ("time,waist,shoulder,elbow,wrist_angle,wrist_rotate,hand\n", r"unknown column.*hand"),
        (
            "time,waist,shoulder,elbow,wrist_angle,wrist_rotate\n0,0,0,0,0,0\n0,0,0,0,0,0\n",
            "duplicate",
        ),
        (
            "time,waist,shoulder,elbow,wrist_angle,wrist_rotate\n1,0,0,0,0,0\n0,0,0,0,0,0\n",
            "decreasing",
        ),
        (
            "time,waist,shoulder,elbow,wrist_angle,wrist_rotate\n0,0,0,0,0,0\n1,nan,0,0,0,0\n",
            "'waist' is not finite at row 1",
        ),
        (
            "time,waist,shoulder,elbow,wrist_angle,wrist_rotate\n0,0,0,0,0,0\n1,x,0,0,0,0\n",
            "'waist' row 3 is not a number",
        ),
        ("", "empty"),
    ],
)
def test_bad_csv_names_what_is_wrong(tmp_path, text, match):
    path = tmp_path / "joints.csv"
    path.write_text(text)
    with pytest.raises(LoadError, match=match):
        read_csv(path)


def test_unknown_command_joint_is_named(tmp_path):
    (tmp_path / "j.csv").write_text(
        "time,waist,shoulder,elbow,wrist_angle,wrist_rotate\n0,0,0,0,0,0\n1,0,0,0,0,0\n"
    )
    (tmp_path / "c.csv").write_text("time,joint,position\n0,gripper,0.1\n")
    with pytest.raises(LoadError, match="unknown joint name 'gripper'"):
        read_csv(tmp_path / "j.csv", tmp_path / "c.csv")
