"""Issue 29 §2, §3, §6, §7 against the simulated chain, each with its fault injected as real
bytes on the pty: one goal check on every route to the bus, one process per port, the EEPROM
compared with the RX150's config at connect, baud rates and replies."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli import main
from rx150_env.errors import ConfigError, ServoError
from rx150_env.logs import read_log

pytest.importorskip("dynamixel_sdk")
from rx150_env.hardware import control_table as ct  # noqa: E402
from rx150_env.hardware.chain_sim import SIM_LATENCY_MS  # noqa: E402
from rx150_env.hardware.driver import RX150Driver  # noqa: E402
from rx150_env.hardware.protocol import Instruction  # noqa: E402

LAT = ["--latency-ms", "250"]
ROOT = Path(__file__).resolve().parents[2]
_WRITES = (Instruction.WRITE, Instruction.SYNC_WRITE, Instruction.BULK_WRITE,
           Instruction.REG_WRITE, Instruction.REBOOT)  # fmt: skip


def _script(tmp_path: Path, body: str, name: str = "s.py") -> Path:
    path = tmp_path / name
    path.write_text(
        "import time\nfrom interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        'bot = InterbotixManipulatorXS("rx150", "arm", "gripper")\n' + textwrap.dedent(body)
    )
    return path


def _run(chain, script: Path, *extra: str, log: Path | None = None) -> int:
    args = ["run-script", "--hardware", chain.port, *LAT, *extra]
    if log is not None:
        args += ["--log", str(log)]
    return main([*args, str(script)])


def _driver(chain, **kw) -> RX150Driver:
    return RX150Driver(chain.port, latency_ms=SIM_LATENCY_MS, **kw)


def _writes(chain) -> int:
    return sum(chain.instructions[i] for i in _WRITES)


# ----- §2: every goal passes one check of limits and speed ------------------------------------
def test_moving_time_zero_is_capped_at_the_velocity_limit_and_said(chain, tmp_path, capsys) -> None:
    script = _script(tmp_path, """
        bot.arm.set_single_joint_position("waist", 2.5, moving_time=0.0, accel_time=0.0)
        time.sleep(1.5)
    """)  # fmt: skip
    assert _run(chain, script, log=tmp_path / "log") == 0
    log = read_log(tmp_path / "log")
    waist = log.q[:, 0]
    assert waist[-1] == pytest.approx(2.5, abs=0.05)  # it got there
    # The servo was given a profile: 2.5 rad at pi rad/s is 796 ms (Profile_Velocity 0, what
    # the script asked, is a step at the motor's full speed).
    assert chain.servo(1).get("Profile_Velocity") == 796
    # (Its mean speed from 10 % to 90 % of the way measured 3.0-3.2 rad/s, against 3.8-4.2 for
    # the step, on a quiet machine; on a loaded one the physics thread catches up in bursts and
    # the 10 ms samples cannot tell, so the register above is what this test holds to.)
    err = capsys.readouterr().err
    assert "moving_time 0" in err and "waist" in err and "velocity_limit" in err


def test_goal_pwm_1e6_is_a_one_line_refusal_before_any_byte(chain, tmp_path, capsys) -> None:
    script = _script(tmp_path, """
        bot.dxl.robot_set_operating_modes("single", "waist", "pwm")
        bot.dxl.robot_write_joint_command("waist", 1e6)
    """)  # fmt: skip
    assert _run(chain, script) != 0
    err = capsys.readouterr().err
    # The script's traceback ends in the refusal: one line naming the register and its range.
    assert "OverflowError" not in err
    assert "ConfigError: value of register Goal_PWM must be in [-885, 885]" in err
    assert chain.servo(1).get("Goal_PWM") == 0


def test_velocity_limit_is_checked_before_the_script_or_the_port(tmp_path, capsys) -> None:
    script = tmp_path / "s.py"
    script.write_text("print('the script ran')\n")
    code = main(["run-script", "--hardware", str(tmp_path / "no-port"), "--velocity-limit",
                 "nan", str(script)])  # fmt: skip
    out = capsys.readouterr()
    assert code != 0
    assert "--velocity-limit must be a finite number in (0, " in out.err
    assert "the script ran" not in out.out


def test_a_cartesian_trajectory_runs_on_hardware(chain, tmp_path) -> None:
    script = _script(tmp_path, """
        bot.arm.go_to_home_pose()
        ok = bot.arm.set_ee_cartesian_trajectory(z=-0.05, moving_time=1.0)
        assert ok
        print("cartesian done")
    """)  # fmt: skip
    assert _run(chain, script, log=tmp_path / "log") == 0
    log = read_log(tmp_path / "log")
    assert len(log.commands.time) > 15  # the 0.05 s waypoints reached the bus


def test_a_trajectory_point_is_checked_against_the_point_before_it() -> None:
    from rx150_env.hardware.goal_check import GoalCheck
    from rx150_env.hardware.rx150 import JOINT_NAMES, joint_limits

    check = GoalCheck(JOINT_NAMES[:5], joint_limits(), np.pi)
    mt, at = np.full(5, 0.2), np.full(5, 0.1)
    # Far from the start at the end, but each point 0.05 rad from the one before it.
    points = [(0.05 * k, [0.05 * k]) for k in range(21)]
    check.trajectory(["waist"], {"waist": 0.0}, points, mt, at)
    # One jump between two points is refused, naming the point.
    points[10] = (0.5, [1.0])
    with pytest.raises(ConfigError, match="trajectory point 10 .*above velocity_limit"):
        check.trajectory(["waist"], {"waist": 0.0}, points, mt, at)


def test_the_velocity_limit_stays_out_of_the_servos_eeprom(chain) -> None:
    with _driver(chain, velocity_limit=2.0) as drv:
        assert drv.velocity_limit == 2.0
        assert [s.get("Velocity_Limit") for s in chain.servos] == [131] * 6


def test_a_goal_position_written_by_name_passes_the_speed_check(chain) -> None:
    with _driver(chain) as drv:
        drv.set_profile(0.1, 0.0)
        before = chain.servo(1).get("Goal_Position")
        with pytest.raises(ConfigError, match="above velocity_limit"):
            drv.write_register("waist", "Goal_Position", ct.rad_to_ticks(2.5))
        with pytest.raises(ConfigError, match="Baud_Rate is refused"):
            drv.write_register("waist", "Baud_Rate", 1)
        assert chain.servo(1).get("Goal_Position") == before


# ----- §3: one process per port; diagnostics never move the arm -------------------------------
def test_a_second_process_on_the_port_is_refused_naming_the_holder(chain, capsys) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys, time
            from rx150_env.hardware.driver import RX150Driver
            drv = RX150Driver({chain.port!r}, latency_ms=250).connect()
            print("held", flush=True)
            sys.stdin.readline()
            drv.close()
        """)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        assert [s.get("Torque_Enable") for s in chain.servos] == [1] * 6
        writes = _writes(chain)
        code = main(["hw", "read", chain.port, *LAT])
        err = capsys.readouterr().err
        assert code != 0
        assert f"in use by process {holder.pid}" in err
        assert len(err.strip().splitlines()) == 1
        assert _writes(chain) == writes  # nothing was sent
        assert [s.get("Torque_Enable") for s in chain.servos] == [1] * 6  # the arm still held
    finally:
        holder.communicate("\n", timeout=30)
    # Released with the holder: the port opens again.
    assert main(["hw", "ping", chain.port, "1", *LAT]) == 0


def test_hw_read_writes_nothing_even_when_a_servo_is_silent(chain, capsys) -> None:
    drv = _driver(chain).connect()
    drv.close(torque_off=False)  # the arm left holding, as a script that holds would
    chain.inject(3, "silent")
    writes = _writes(chain)
    assert main(["hw", "read", chain.port, *LAT]) == 1
    out = capsys.readouterr().out
    assert "not read" in out
    assert _writes(chain) == writes
    assert [s.get("Torque_Enable") for s in chain.servos] == [1] * 6


# ----- §6: what a script wrote into the EEPROM does not follow the next run --------------------
def test_a_homing_offset_written_by_a_script_is_refused_next_run_and_restored(
    chain, tmp_path, capsys
) -> None:
    writer = _script(tmp_path, """
        bot.dxl.robot_torque_enable("single", "shoulder", False)
        bot.dxl.robot_set_motor_registers("single", "shoulder", "Homing_Offset", 500)
        bot.dxl.robot_torque_enable("single", "shoulder", True)
    """, "writer.py")  # fmt: skip
    assert _run(chain, writer) == 0
    assert chain.servo(2).get("Homing_Offset") == 500
    capsys.readouterr()
    ordinary = _script(tmp_path, "bot.arm.go_to_home_pose()\n", "home.py")
    assert _run(chain, ordinary) != 0
    err = capsys.readouterr().err
    assert "servo 2 (shoulder) Homing_Offset is 500, not 0" in err
    assert "rx150 hw restore" in err
    assert main(["hw", "check", chain.port, *LAT]) == 1
    assert "Homing_Offset is 500" in capsys.readouterr().out
    assert main(["hw", "restore", chain.port, "--torque-off", *LAT]) == 0
    assert chain.servo(2).get("Homing_Offset") == 0
    assert main(["hw", "check", chain.port, *LAT]) == 0
    assert _run(chain, ordinary) == 0


def test_positions_include_the_offset_in_the_servo(chain, capsys) -> None:
    time.sleep(0.3)
    true_waist = chain.driver.joint_states()[1][0]
    chain.servo(1).set("Homing_Offset", 1000)  # as a script left it
    assert main(["hw", "read", chain.port, "1", *LAT]) == 0
    row = capsys.readouterr().out.splitlines()[1].split()
    assert float(row[6]) == pytest.approx(true_waist, abs=0.01)
    assert row[9] == "1000"
    drv = _driver(chain)
    drv.open()
    try:
        drv.check_eeprom()
        assert drv.read_state().position[0] == pytest.approx(true_waist, abs=0.01)
    finally:
        drv.close(torque_off=False)


def test_a_renumbered_waist_is_refused_found_and_restored(chain, capsys) -> None:
    chain.servo(1).set("ID", 7)  # as a script's write of ID left it
    with pytest.raises(ConfigError, match="ID 1 \\(waist\\) does not answer"):
        _driver(chain).connect()
    assert main(["hw", "scan", chain.port, *LAT]) == 0
    assert "not an RX150 ID" in capsys.readouterr().out
    assert main(["hw", "check", chain.port, *LAT]) == 1
    assert "ID 7 (XM430-W350) answers: not an RX150 ID" in capsys.readouterr().out
    assert main(["hw", "restore", chain.port, *LAT]) == 0
    assert "ID 7 -> 1 (waist)" in capsys.readouterr().out
    with _driver(chain) as drv:
        assert drv.read_state().position.shape == (6,)


def test_a_scan_of_a_chain_of_other_ids_says_why(chain, capsys) -> None:
    for s in chain.servos:
        s.set("ID", s.id + 10)
    assert main(["hw", "scan", chain.port, *LAT]) == 0
    out = capsys.readouterr().out
    assert "6 servo(s)" in out and "none of them has an RX150 ID" in out


# ----- §7: baud rates and replies -------------------------------------------------------------
def test_a_short_reply_with_a_valid_crc_is_a_bus_error(chain) -> None:
    with _driver(chain) as drv:
        chain.inject(2, "short")
        with pytest.raises(
            ServoError,
            match="servo 2 \\(shoulder\\).*a reply of 5 data byte\\(s\\) to a read of 10",
        ):
            drv.read_state()
        chain.clear_faults()
        chain.inject(3, "short")
        with pytest.raises(ServoError, match="servo 3 .*a reply of 0 data byte"):
            drv.read_register("elbow", "Present_Temperature")


def test_a_reply_outside_the_physical_range_is_a_bus_error(chain, capsys) -> None:
    chain.inject(4, "wild")
    assert main(["hw", "read", chain.port, "4", *LAT]) == 1
    row = capsys.readouterr().out.splitlines()[1].split()
    assert "off" not in row and "1727" not in " ".join(row)
    chain.clear_faults()
    with _driver(chain) as drv:
        chain.inject(4, "wild")
        with pytest.raises(ServoError, match="servo 4 \\(wrist_angle\\).*outside"):
            drv.read_state()


def test_connecting_at_the_factory_rate_moves_every_servo_or_none(chain, tmp_path) -> None:
    for s in chain.servos:
        s.set("Baud_Rate", 1)  # 57600 bps, the factory rate
    assert main(["hw", "scan", chain.port, *LAT]) == 1  # nobody at 1 Mbps
    assert main(["hw", "scan", chain.port, *LAT, "--all-rates"]) == 0
    script = _script(tmp_path, "bot.arm.go_to_home_pose()\n")
    assert _run(chain, script, "--baudrate", "57600") == 0
    assert [s.get("Baud_Rate") for s in chain.servos] == [3] * 6  # all at 1 Mbps


def test_old_firmware_is_refused_and_a_slow_latency_timer_named(chain, tmp_path) -> None:
    chain.servo(3).set("Firmware_Version", 41)
    with pytest.raises(ConfigError, match="servo 3 \\(elbow\\) has firmware V41.*V42"):
        _driver(chain).connect()  # refused: the port is released, nothing written
    chain.servo(3).set("Firmware_Version", 46)
    tty = os.path.basename(os.path.realpath(chain.port))
    (tmp_path / tty).mkdir()
    (tmp_path / tty / "latency_timer").write_text("16\n")
    drv = _driver(chain)
    drv.sysfs = tmp_path
    with drv:
        assert any("16 ms" in w and "echo 1 | sudo tee" in w for w in drv.warnings)


@pytest.mark.parametrize("sid", ["254", "300", "-1"])
def test_ids_outside_0_252_are_refused(chain, capsys, sid) -> None:
    assert main(["hw", "ping", chain.port, sid, *LAT]) != 0
    assert "servo ID must be in [0, 252]" in capsys.readouterr().err


@pytest.mark.parametrize("seconds", ["nan", "-1", "0"])
def test_simulate_refuses_seconds_that_are_not_a_duration(capsys, seconds) -> None:
    assert main(["hw", "simulate", "--seconds", seconds]) != 0
    assert "--seconds must be" in capsys.readouterr().err


def test_hw_read_shows_no_torque_for_a_servo_it_could_not_read(chain, capsys) -> None:
    chain.servo(5).model_number = 1200  # a model without a control table here
    assert main(["hw", "read", chain.port, "5", *LAT]) == 1
    row = capsys.readouterr().out.splitlines()[1].split()
    assert "off" not in row and "?" in row


def test_a_baud_change_that_one_servo_misses_puts_the_others_back(chain) -> None:
    for s in chain.servos:
        s.set("Baud_Rate", 1)  # all at 57600 bps
    drv = RX150Driver(chain.port, 57600, latency_ms=SIM_LATENCY_MS)
    drv.open()
    try:
        drv.check_chain()
        drv.torque(False)
        chain.inject(4, "silent")  # servo 4 misses the change
        with pytest.raises(ServoError, match="servo 4"):
            drv.set_bus_baudrate(1_000_000)
        chain.clear_faults()
        assert [s.get("Baud_Rate") for s in chain.servos] == [1] * 6  # none moved
        assert drv.baudrate == 57600
        assert drv.ping(1)[0] == 1020  # and the bus still answers at the old rate
    finally:
        drv.close(torque_off=False)


def test_a_stale_lock_file_is_taken_over_and_a_live_one_named(chain, tmp_path) -> None:
    from rx150_env.hardware.port_lock import PortLock

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    lock = PortLock(chain.port, tmp_path)
    lock.path.write_text(f"{int(dead.stdout):>10}\n")  # its holder is gone
    with lock:
        assert lock.path.read_text().strip() == str(os.getpid())
        with pytest.raises(ConfigError, match=f"in use by process {os.getpid()}"):
            PortLock(chain.port, tmp_path).acquire()
    assert not lock.path.exists()


def test_a_capped_step_never_asks_more_than_the_velocity_limit() -> None:
    from hypothesis import given
    from hypothesis import strategies as st

    from rx150_env.hardware.goal_check import GoalCheck
    from rx150_env.hardware.rx150 import JOINT_NAMES, joint_limits

    @given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.05, 20.0))
    def check(goal: float, start: float, vlimit: float) -> None:
        cap = GoalCheck(JOINT_NAMES[:5], joint_limits(), vlimit).speed("waist", goal, start, 0, 0)
        if goal == start:
            assert cap is None
        else:  # the profile it gets (whole ms) covers the step at most at the limit
            assert abs(goal - start) / cap.moving_time <= vlimit * (1 + 1e-9)
            assert cap.moving_time - 0.001 < abs(goal - start) / vlimit + 1e-9

    check()


def test_register_writes_by_name_that_cannot_fit_are_refused() -> None:
    from rx150_env.hardware.goal_check import GoalCheck
    from rx150_env.hardware.rx150 import JOINT_NAMES, joint_limits

    check = GoalCheck(JOINT_NAMES[:5], joint_limits(), np.pi)
    xm = ct.XM430_W350
    for name, value in (("Goal_PWM", 886), ("Goal_Current", -1194), ("Goal_Velocity", 132),
                        ("Profile_Velocity", 10**9), ("Homing_Offset", 2**31)):  # fmt: skip
        with pytest.raises(ConfigError, match=f"register {name} must be in"):
            check.register(name, xm[name], value)
    assert check.register("Goal_Velocity", xm["Goal_Velocity"], 131) == 131  # pi rad/s


def test_a_point_is_checked_again_when_it_falls_due_from_the_point_before_it(chain) -> None:
    from rx150_env.hardware.xs_driver import HardwareXSDriver

    with _driver(chain) as drv:
        xs = HardwareXSDriver(drv)
        xs.write_trajectory("single", "waist", "position", [(0.0, [0.0]), (1.0, [0.8])])
        xs.advance_to(0.0)  # point 0 written (2 s profile)
        # The profile becomes 0.1 s after the trajectory was accepted: point 1 would step.
        xs.set_operating_modes("single", "waist", "position", "time", 100, 0)
        before = chain.servo(1).get("Goal_Position")
        with pytest.raises(ConfigError, match="waist .*above velocity_limit"):
            xs.advance_to(1.0)
        assert chain.servo(1).get("Goal_Position") == before


def test_hw_check_passes_a_factory_chain_that_connect_configures(chain, capsys) -> None:
    writes = _writes(chain)
    assert main(["hw", "check", chain.port, *LAT]) == 0  # Return_Delay_Time 250, ...: rewritten
    out = capsys.readouterr().out
    assert "servo 1 (waist) Return_Delay_Time is 250, not 0 (connect rewrites it)" in out
    assert "the chain can be connected" in out
    assert _writes(chain) == writes  # read-only
