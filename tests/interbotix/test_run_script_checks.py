"""``rx150 run-script`` never calls a run fine when the arm hit the floor or a joint fell short
of its goal (issue 30 §6), and says where its own options go (§3)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli.app import main
from rx150_env.interbotix.sim.checks import EXIT_CHECKS, missed_goals
from rx150_env.logs import CommandLog, JointLog

#: joint_moves.py as it was: poses with the gripper at z = -47 mm, below the floor.
INTO_THE_FLOOR = """
from interbotix_xs_modules.arm import InterbotixManipulatorXS

bot = InterbotixManipulatorXS("rx150", "arm", "gripper", moving_time=1.5, accel_time=0.3)
bot.arm.go_to_home_pose()
print("set_joint_positions:", bot.arm.set_joint_positions([-1.0, 0.5, 0.5, 0.0, -0.5]))
bot.arm.set_single_joint_position("wrist_angle", 0.8)
bot.arm.set_single_joint_position("waist", 1.0, 2.0, 0.5)
bot.arm.go_to_sleep_pose()
"""


def _run(capsys, *argv: str) -> tuple[int, str]:
    code = main(["run-script", *argv])
    return code, capsys.readouterr().err


def test_a_script_driving_the_arm_into_the_floor_is_reported(tmp_path, capsys) -> None:
    script = tmp_path / "into_floor.py"
    script.write_text(INTO_THE_FLOOR)
    code, err = _run(capsys, "--log", str(tmp_path / "log"), str(script))
    assert code == 0  # reported, and the script's own status kept without --strict
    assert "warning: the arm touched the floor: link" in err
    assert "warning: joint 'waist' did not reach its goal -57.3 deg" in err
    assert "warning: joint 'wrist_angle' did not reach its goal +45.8 deg" in err
    checks = json.loads((tmp_path / "log" / "checks.json").read_text())["rx150"]
    assert {c["surface"] for c in checks["contacts"]} == {"floor"}
    assert max(c["max_depth_m"] for c in checks["contacts"]) > 0.001
    missed = {g["joint"]: g for g in checks["missed_goals"]}
    assert missed["waist"]["short_deg"] > 10 and missed["wrist_angle"]["short_deg"] > 30
    code, err = _run(capsys, "--strict", str(script))
    assert code == EXIT_CHECKS and f"--strict: exit {EXIT_CHECKS}" in err


def test_missed_goals_skip_superseded_goals_and_unknown_timing() -> None:
    t = np.arange(0.0, 4.0, 0.01)
    q = np.zeros((t.size, 5))
    q[:, 0] = np.minimum(t, 1.0) * 0.5  # the waist reaches 0.5 rad, not its goal of 1.0
    cmds = CommandLog(
        time=np.array([0.0, 0.0, 0.5, 2.0]),
        joint=np.array([0, 1, 1, 2]),
        position=np.array([1.0, 0.9, 0.0, 0.7]),
        moving_time=np.array([1.0, 1.0, 0.5, math.nan]),
        accel_time=np.array([0.3, 0.3, 0.1, math.nan]),
    )
    missed = missed_goals(JointLog(t, q, commands=cmds))
    # shoulder's 0.9 was replaced at 0.5 s before it was due; the elbow's timing is unknown
    assert [(g.joint, g.goal_rad) for g in missed] == [("waist", 1.0)]
    assert missed[0].reached_rad == pytest.approx(0.5)


def test_run_script_options_after_the_script_are_warned_about(tmp_path, capsys) -> None:
    script = tmp_path / "wx.py"
    script.write_text(
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        "try:\n"
        "    InterbotixManipulatorXS('wx250', 'arm', 'gripper')\n"
        "except Exception as exc:\n"
        "    print('caught', exc)\n"
    )
    code, err = _run(capsys, str(script), "--as-model", "rx150")
    assert code == 0  # the script caught the error: only the warning tells
    assert "warning: --as-model after the script go(es) to the script, not to run-script" in err
    assert f"e.g. rx150 run-script --as-model rx150 {script}" in err
    code = main(["run-script", str(script)])
    printed = capsys.readouterr().out
    assert "pass --as-model rx150 before the script" in printed


def test_the_example_poses_stay_above_the_floor() -> None:
    text = (Path(__file__).resolve().parents[2] / "examples/interbotix/joint_moves.py").read_text()
    assert "[-1.0, 0.5, 0.5, 0.0, -0.5]" not in text
