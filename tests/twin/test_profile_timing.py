"""Each move's profile timing, which a bag does not record, and sysid on the simulator's logs.

A script whose moves use different ``moving_time`` runs through ``rx150 run-script --log``;
a ROS 2 bag of the same run (``write_bag``: joint states and commands, no profile times, as
``ros2 bag record`` would hold them) is then replayed:

* with the ``timing.json`` run-script writes beside the bag, it matches to well under a mm,
  where one pair of times for every move (what a bag gave before) is off by tens of mm;
* without it, each move's times are inferred from the motion (within a few mm), and times
  given that the motion does not fit get a warning naming the move and the times that fit;
* a timing file of another run is refused.

``rx150 sysid --setpoint logged`` (as ``replay`` has it) fits a run-script log to zero error.
"""

from __future__ import annotations

import json
import math
import shutil
import warnings

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rx150_env.cli.app import main  # noqa: E402
from rx150_env.errors import LoadError  # noqa: E402
from rx150_env.logs import read_log  # noqa: E402
from rx150_env.logs.bags import write_bag  # noqa: E402
from rx150_env.logs.timing import TIMING_FILE, ProfileWarning, read_timing  # noqa: E402
from rx150_env.twin.replay import replay  # noqa: E402

SCRIPT = """\
from interbotix_xs_modules.arm import InterbotixManipulatorXS

bot = InterbotixManipulatorXS("rx150", "arm", "gripper")
bot.arm.set_joint_positions([0.5, -0.3, 0.4, 0.2, 0.0], moving_time=0.8, accel_time=0.2)
bot.arm.set_joint_positions([-0.4, 0.2, -0.2, -0.3, 0.3], moving_time=3.0, accel_time=1.0)
bot.arm.set_single_joint_position("waist", 0.6, moving_time=1.2, accel_time=0.4)
"""
#: (moving_time, accel_time) of the script's three moves.
MOVES = [(0.8, 0.2), (3.0, 1.0), (1.2, 0.4)]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The run-script log folder, and a folder holding a bag of the same run."""
    root = tmp_path_factory.mktemp("timing")
    (root / "moves.py").write_text(SCRIPT)
    assert main(["run-script", "--log", str(root / "log"), str(root / "moves.py")]) == 0
    rec = root / "recording"
    rec.mkdir()
    write_bag(read_log(root / "log"), rec / "bag")
    return root / "log", rec


def _quiet_read(*args, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ProfileWarning)
        log = read_log(*args, **kw)
    return log, [str(w.message) for w in caught if issubclass(w.category, ProfileWarning)]


def test_run_script_writes_every_goals_profile_times(run):
    log_dir, _ = run
    doc = json.loads((log_dir / TIMING_FILE).read_text())  # strict JSON
    assert doc["format"] == "rx150 command timing"
    timing = read_timing(log_dir / TIMING_FILE)
    csv = read_log(log_dir).commands
    np.testing.assert_array_equal(timing.position, csv.position)
    np.testing.assert_array_equal(timing.moving_time, csv.moving_time)
    assert sorted(set(zip(timing.moving_time, timing.accel_time, strict=True))) == sorted(MOVES)


def test_a_bag_with_the_timing_file_beside_it_replays_each_move_as_run(run):
    log_dir, rec = run
    shutil.copy(log_dir / TIMING_FILE, rec / TIMING_FILE)
    try:
        bag, notes = _quiet_read(rec / "bag")
    finally:
        (rec / TIMING_FILE).unlink()
    assert notes == []
    exact = replay(bag, setpoint="logged")
    assert exact.ee_rms_mm < 0.5, exact.ee_rms_mm
    # One pair of times for every move, what a bag gave before: off by tens of mm.
    one_pair, _ = _quiet_read(rec / "bag", moving_time=2.0, accel_time=0.3)
    assert replay(one_pair, setpoint="logged").ee_rms_mm > 30.0


def test_without_the_timing_file_each_moves_profile_is_inferred(run):
    _, rec = run
    bag, notes = _quiet_read(rec / "bag")
    assert notes == []  # every move fits the profile it was given
    c = bag.commands
    starts = np.flatnonzero(np.concatenate([[True], np.diff(c.time) > 0]))
    for (mt, at), i in zip(MOVES, starts, strict=True):
        assert c.moving_time[i] == pytest.approx(mt, rel=0.08)
        assert c.accel_time[i] == pytest.approx(at, abs=0.15)  # the ramp is seen less sharply
    assert replay(bag, setpoint="logged").ee_rms_mm < 8.0


def test_times_the_motion_does_not_fit_are_warned_about(run, capsys):
    _, rec = run
    _, notes = _quiet_read(rec / "bag", moving_time=2.0)
    assert len(notes) == 3, notes
    assert "the move at t = 0.000 s" in notes[0] and "does not fit the profile given" in notes[0]
    assert "fits moving_time 0.8" in notes[0] and "--moving-time" in notes[0]
    # The command line shows them on stderr, one line each, and keeps --json stdout clean.
    assert main(["replay", str(rec / "bag"), "--moving-time", "2", "--json"]) == 0
    out, err = capsys.readouterr()
    json.loads(out)
    assert err.count("rx150 replay: warning: ") == 3, err


def test_a_timing_file_of_another_run_is_refused(run, tmp_path):
    log_dir, rec = run
    doc = json.loads((log_dir / TIMING_FILE).read_text())
    doc["position"][0] += 0.1
    (tmp_path / "bag").symlink_to(rec / "bag")
    (tmp_path / TIMING_FILE).write_text(json.dumps(doc))
    with pytest.raises(LoadError, match=r"goal 0 of 'waist' .* the timing file is of another run"):
        read_log(tmp_path / "bag")


def test_sysid_setpoint_logged_fits_the_simulators_own_log_to_zero(run, tmp_path, capsys):
    log_dir, _ = run
    errors = {}
    for setpoint in ("logged", "equilibrium"):
        argv = ["sysid", str(log_dir), "--setpoint", setpoint, "--fit", "delay", "kp"]
        argv += ["--max-iter", "8", "--out", str(tmp_path / f"{setpoint}.yaml"), "--json"]
        assert main(argv) == 0
        errors[setpoint] = json.loads(capsys.readouterr().out)["errors_rms_deg"]["fit"]["after"][0]
    assert errors["logged"] < 1e-3, errors
    assert errors["equilibrium"] > 10 * max(errors["logged"], 1e-4), errors
    assert not math.isnan(errors["equilibrium"])
