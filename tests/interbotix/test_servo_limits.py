"""The simulated servos turn no faster than their motors (``SimulatedXSDriver(speed_limit=)``),
``rx150 run-script`` warns when a script's moves were capped, and the ROS 2 constructor's
``moving_time`` / ``accel_time`` that never reach the servos (the real API's quirk) are warned
about once.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli.app import main
from rx150_env.interbotix.sim.driver import NO_LOAD_SPEED, SLEEP_POSITIONS, SimulatedXSDriver
from rx150_env.interbotix.sim.runner import run_script
from rx150_env.interbotix.sim.session import SimOptions
from rx150_env.logs import read_csv

STALL = np.array([4.1, 4.1, 4.1, 1.5, 1.5])  # N m at 12 V (the MJCF forcerange)
SHOULDER = 1


def _step_moves(driver: SimulatedXSDriver) -> tuple[np.ndarray, np.ndarray]:
    """Profile velocity 0 (steps): sleep -> home -> sleep; peak |speed| and |torque| per joint."""
    driver.set_registers("group", "arm", "Profile_Velocity", 0)
    driver.set_registers("group", "arm", "Profile_Acceleration", 0)
    speed, torque = np.zeros(5), np.zeros(5)
    for goal in ([0.0] * 5, list(SLEEP_POSITIONS)):
        driver.write_commands("arm", goal)
        for _ in range(int(1.5 / driver.dt)):
            driver.advance_to(driver.time + driver.dt)
            np.maximum(speed, np.abs(driver.data.qvel[driver._vadr]), out=speed)
            np.maximum(torque, np.abs(driver.data.actuator_force[driver._act[:5]]), out=torque)
        q = driver.data.qpos[driver._qadr]
        np.testing.assert_allclose(q, goal, atol=0.03)  # the move still arrives
    return speed, torque


def test_a_step_turns_the_joints_no_faster_than_their_motors() -> None:
    speed, torque = _step_moves(SimulatedXSDriver())
    assert speed[SHOULDER] <= NO_LOAD_SPEED[SHOULDER], speed
    assert (speed[:3] <= NO_LOAD_SPEED[0] * 1.01).all(), speed  # gravity helps the elbow down
    assert (speed[3:] <= NO_LOAD_SPEED[3]).all(), speed
    assert (torque <= STALL + 1e-9).all(), torque


def test_without_the_limit_a_step_is_three_times_too_fast() -> None:
    """What the option changes (and what the driver did before it): a step at 15 rad/s."""
    speed, torque = _step_moves(SimulatedXSDriver(speed_limit=False))
    assert speed[SHOULDER] > 2.5 * NO_LOAD_SPEED[SHOULDER], speed
    assert (torque <= STALL + 1e-9).all(), torque


STEP_SCRIPT = """\
import time
from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS
from interbotix_common_modules.common_robot.robot import robot_startup, robot_shutdown
bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')
robot_startup()
bot.arm.go_to_home_pose(moving_time=0.0, accel_time=0.0)
time.sleep(1.5)
bot.arm.go_to_sleep_pose(moving_time=2.0, accel_time=0.3)
robot_shutdown()
"""


def test_run_script_caps_a_moving_time_0_move_and_warns(capsys, tmp_path) -> None:
    script = tmp_path / "step.py"
    script.write_text(STEP_SCRIPT)
    code = main(["run-script", "--log", str(tmp_path / "log"), str(script)])
    err = capsys.readouterr().err
    assert code == 0, err
    log = read_csv(tmp_path / "log" / "joints.csv")
    measured = np.abs(np.diff(log.q[:, SHOULDER]) / np.diff(log.time)).max()
    assert measured <= NO_LOAD_SPEED[SHOULDER], measured
    warnings = [line for line in err.splitlines() if "capped" in line]
    assert len(warnings) == 1, err
    line = warnings[0]
    assert line.startswith("rx150 run-script: warning:")
    assert "shoulder commanded a step (profile velocity 0)" in line
    assert "limit 4.82 rad/s" in line and "elbow" in line and "waist" not in line


def test_an_ordinary_script_is_untouched_and_gets_no_warning(capsys, tmp_path) -> None:
    """Moves within the motors' speed: no warning, and the joint log is the same bit for bit
    with the limit on or off."""
    script = tmp_path / "ordinary.py"
    script.write_text(STEP_SCRIPT.replace("moving_time=0.0, accel_time=0.0", ""))
    logs = []
    for limit in (True, False):
        result = run_script(script, options=SimOptions(speed_limit=limit))
        assert result.exit_code == 0
        logs.append(result.session.drivers["rx150"].joint_log())
        assert result.session.summary_warnings() == []
    assert "capped" not in capsys.readouterr().err
    np.testing.assert_array_equal(logs[0].q, logs[1].q)


ROS2_TIMES = """\
from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS
from interbotix_common_modules.common_robot.robot import robot_startup, robot_shutdown
bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper', moving_time={mt}, accel_time={at})
robot_startup()
print('registers', bot.core.robot_get_motor_registers('single', 'waist', 'Profile_Velocity'))
bot.arm.go_to_home_pose()
robot_shutdown()
"""


def _run(capsys, tmp_path: Path, body: str, *opts: str) -> tuple[int, str, str]:
    script = tmp_path / "s.py"
    script.write_text(body)
    code = main(["run-script", *opts, str(script)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_ros2_constructor_times_that_never_reach_the_servos_are_warned_once(
    capsys, tmp_path
) -> None:
    code, out, err = _run(capsys, tmp_path, ROS2_TIMES.format(mt=1.5, at=0.75))
    assert code == 0, err
    assert "registers [2000]" in out  # the quirk itself: the servos keep the motor config's
    logged = [ln for ln in err.splitlines() if ln.startswith("[WARNING] [robot_manipulation]")]
    summary = [ln for ln in err.splitlines() if ln.startswith("rx150 run-script: warning:")]
    for lines in (logged, summary):
        assert len(lines) == 1, err
        assert "moving_time=1.5 s and accel_time=0.75 s" in lines[0]
        assert (
            "bot.arm.set_trajectory_time(2, 0.3) then bot.arm.set_trajectory_time(1.5, 0.75)"
            in lines[0]
        )


@pytest.mark.parametrize(
    ("body", "opts"),
    [
        (ROS2_TIMES.format(mt=2.0, at=0.3), ()),  # the defaults: what the servos hold
        (ROS2_TIMES.format(mt=1.5, at=0.75), ("--no-startup-quirks",)),  # written at start-up
        (
            "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
            "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper', moving_time=1.5)\n"
            "bot.arm.go_to_home_pose()\n",
            (),
        ),  # ROS 1 writes them (its bug was fixed)
    ],
    ids=["ros2_defaults", "no_startup_quirks", "ros1"],
)
def test_no_times_warning_when_the_servos_hold_them(capsys, tmp_path, body, opts) -> None:
    code, _, err = _run(capsys, tmp_path, body, *opts)
    assert code == 0, err
    assert "do(es) not reach the servos" not in err
