"""Every way ``rx150 run-script --hardware`` ends, on a real subprocess driving the simulated
chain: signals (SIGTERM, SIGHUP, SIGINT), the time limit (the watchdog; a plain
``time.sleep`` loop), and faults injected while the script sleeps or moves (an overload, a
trajectory point refused when it falls due, the adapter unplugged). Each ends under the
end-of-run policy, writes its logs with ``end.json`` saying how it ended, and exits with the
status that names the path (docs/hardware.md, "How a run ends")."""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli import main
from rx150_env.logs import read_log

pytest.importorskip("dynamixel_sdk")
LAT = ["--latency-ms", "250"]  # the simulated chain answers from a thread (conftest.py)
ROOT = Path(__file__).resolve().parents[2]

HEAD = """
import time
from interbotix_xs_modules.arm import InterbotixManipulatorXS

bot = InterbotixManipulatorXS("rx150", "arm", "gripper")
"""
#: A 3 s move of the waist to 1.0 rad (blocking), then a long sleep at rest.
MOVE_THEN_SLEEP = (
    HEAD
    + """
print("moving", flush=True)
bot.arm.set_single_joint_position("waist", 1.0, moving_time=3.0, accel_time=0.5)
print("sleeping", flush=True)
time.sleep(30)
print("woke", flush=True)
"""
)


def _default_signals() -> None:
    # The child must see SIGINT and SIGHUP as a terminal would deliver them, even when the
    # tests run from a shell that ignores them (a background job, nohup).
    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


class Run:
    """``rx150 run-script --hardware`` on ``chain`` in a subprocess, its stdout read by a
    thread (``wait_for`` a line the script prints)."""

    def __init__(self, chain, tmp_path: Path, body: str, *options: str) -> None:
        script = tmp_path / "script.py"
        script.write_text(textwrap.dedent(body))
        self.log = tmp_path / "log"
        cmd = [sys.executable, "-m", "rx150_env.cli", "run-script", "--hardware", chain.port,
               *LAT, "--log", str(self.log), *options, str(script)]  # fmt: skip
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
            preexec_fn=_default_signals,
        )  # fmt: skip
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.strip())

    def wait_for(self, text: str, timeout: float = 40.0) -> float:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                if self.lines.get(timeout=0.2) == text:
                    return time.monotonic()
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
        self.proc.kill()
        pytest.fail(f"the script never printed {text!r}: {self.proc.stderr.read()[-3000:]}")

    def end(self, timeout: float = 30.0) -> tuple[int, str, float]:
        t0 = time.monotonic()
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
            pytest.fail(f"run-script did not end within {timeout} s: {err[-3000:]}")
        return self.proc.returncode, err, time.monotonic() - t0

    def end_record(self) -> dict:
        assert (self.log / "end.json").is_file(), "no end.json: the logs were not written"
        return json.loads((self.log / "end.json").read_text())


def torques(chain) -> list[int]:
    return [s.get("Torque_Enable") for s in chain.servos]


def waist(chain) -> float:
    return float(chain.driver.joint_states()[1][0])


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_signal_during_a_move_stops_the_arm_holds_it_and_writes_the_logs(
    chain, tmp_path, sig
) -> None:
    run = Run(chain, tmp_path, MOVE_THEN_SLEEP)
    run.wait_for("moving")
    time.sleep(1.2)  # inside the 3 s move
    run.proc.send_signal(sig)
    code, err, _ = run.end()
    name = signal.Signals(sig).name
    assert code == 128 + sig, err[-2000:]
    assert f"{name} received" in err
    end = run.end_record()
    assert end["ended_by"] == f"signal {name}" and end["exit_code"] == 128 + sig
    assert end["arms"]["rx150"].startswith("hold: torque on")
    assert torques(chain) == [1] * 6  # the default policy: the arm is held, not dropped
    stopped = waist(chain)
    assert 0.05 < stopped < 0.9, stopped  # the move stopped where it was; it did not finish
    time.sleep(1.0)
    assert waist(chain) == pytest.approx(stopped, abs=0.05)
    log = read_log(run.log)
    assert log.time[-1] > 1.0 and np.isfinite(log.q).all()


def test_sigterm_under_on_exit_sleep_parks_the_arm_then_switches_off(chain, tmp_path) -> None:
    run = Run(chain, tmp_path, MOVE_THEN_SLEEP, "--on-exit", "sleep")
    run.wait_for("moving")
    time.sleep(1.2)
    run.proc.send_signal(signal.SIGTERM)
    code, err, _ = run.end()
    assert code == 143, err[-2000:]
    assert run.end_record()["arms"]["rx150"].startswith("sleep: moved to the sleep pose")
    assert torques(chain) == [0] * 6
    assert abs(waist(chain)) < 0.1  # back at the sleep pose's waist angle


def test_the_watchdog_ends_a_script_that_catches_the_limit_under_the_policy(
    chain, tmp_path
) -> None:
    body = HEAD + textwrap.dedent("""
        print("looping", flush=True)
        while True:
            try:
                bot.arm.set_single_joint_position("waist", 0.5, moving_time=1.0)
                bot.arm.set_single_joint_position("waist", -0.5, moving_time=1.0)
            except BaseException:
                pass
    """)
    run = Run(chain, tmp_path, body, "--max-sim-time", "4", "--on-exit", "torque-off")
    run.wait_for("looping")
    code, err, took = run.end()
    assert code == 124, err[-2000:]
    assert "it is ended here, its logs kept" in err
    end = run.end_record()
    assert end["ended_by"] == "time limit"
    assert end["arms"]["rx150"].startswith("torque-off")
    assert torques(chain) == [0] * 6


@pytest.mark.parametrize("catch", [False, True])
def test_a_plain_time_sleep_loop_is_held_to_the_wall_clock_limit(chain, tmp_path, catch) -> None:
    loop = (
        "while True:\n    try:\n        time.sleep(0.1)\n    except BaseException:\n        pass\n"
        if catch
        else "while True:\n    time.sleep(0.1)\n"
    )
    # The limit counts from the start (imports and connecting the arm included): 15 s
    # leaves the loop time to start on a loaded machine.
    t0 = time.monotonic()
    run = Run(chain, tmp_path, HEAD + 'print("looping", flush=True)\n' + loop,
              "--max-sim-time", "15")  # fmt: skip
    run.wait_for("looping")
    code, err, _ = run.end(timeout=60.0)
    took = time.monotonic() - t0
    assert code == 124, err[-2000:]
    assert "wall-clock time reached max_sim_time = 15 s" in err
    assert 15.0 <= took < 15.0 + 2.0 + 20.0  # the limit, the grace and a loaded machine
    assert run.end_record()["ended_by"] == "time limit"
    assert torques(chain) == [1] * 6


def test_realtime_simulation_holds_the_wall_clock_limit_too(tmp_path) -> None:
    script = tmp_path / "loop.py"
    script.write_text(HEAD + 'print("looping", flush=True)\nwhile True:\n    time.sleep(0.1)\n')
    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, "-m", "rx150_env.cli", "run-script", "--realtime", "--max-sim-time",
         "3", str(script)],
        capture_output=True, text=True, timeout=60, cwd=ROOT, preexec_fn=_default_signals,
    )  # fmt: skip
    assert out.returncode == 124, out.stderr[-2000:]
    assert time.monotonic() - t0 < 45.0


def _inject_after(run: Run, marker: str, delay: float, action) -> float:
    run.wait_for(marker)
    time.sleep(delay)
    action()
    return time.monotonic()


@pytest.mark.parametrize("when", ["moving", "sleeping"])
def test_an_overload_stops_the_run_at_the_fault_and_names_it(chain, tmp_path, when) -> None:
    run = Run(chain, tmp_path, MOVE_THEN_SLEEP)
    _inject_after(run, when, 1.0 if when == "moving" else 0.3,
                  lambda: chain.inject(2, "overload"))  # fmt: skip
    code, err, took = run.end()
    assert code == 3, err[-2000:]
    assert took < 15.0  # it did not sleep on for 30 s
    assert "servo 2 (shoulder) reports a hardware error: overload (Hardware Error Status " in err
    assert "0x20: bit 5 overload: persistent load above the motor's maximum output" in err
    end = run.end_record()
    assert end["ended_by"] == "servo fault"
    assert end["fault"] == {"servo_id": 2, "joint": "shoulder", "kind": "hardware",
                            "bits": 32, "names": ["overload"]}  # fmt: skip
    # The overloaded servo switched its own torque off (Shutdown); the rest holds.
    assert torques(chain) == [1, 0, 1, 1, 1, 1]
    log = read_log(run.log)  # up to the fault: its last sample is the one before it
    assert end["time"] - 1.0 < log.time[-1] <= end["time"], (log.time[-1], end["time"])
    if when == "moving":
        assert 0.05 < waist(chain) < 0.9  # stopped at the fault, not at the goal


REFUSED = (
    HEAD
    + """
# A waist trajectory whose second point falls due 1.5 s from now; then the waist's profile
# becomes 0.1 s, so that point (0.8 rad away) would need 8 rad/s when it falls due.
bot.dxl.robot_write_trajectory("single", "waist", "position", [{0.0: [0.0]}, {1.5: [0.8]}])
if MOVE:  # the elbow on a 4 s move (the group's profile: set before the waist's own)
    bot.arm.set_single_joint_position("elbow", 0.0, moving_time=4.0, accel_time=0.5,
                                      blocking=False)
bot.dxl.robot_set_operating_modes("single", "waist", "position", "time", 100, 0)
print("scheduled", flush=True)
time.sleep(30)
print("woke", flush=True)
"""
)


@pytest.mark.parametrize("move", [False, True])
def test_a_point_refused_when_it_falls_due_stops_the_run(chain, tmp_path, move) -> None:
    run = Run(chain, tmp_path, f"MOVE = {move}\n" + REFUSED)
    run.wait_for("scheduled")
    code, err, took = run.end()
    assert code == 5, err[-2000:]
    assert took < 15.0
    assert "trajectory point for waist due at t = " in err and "refused when it fell due" in err
    assert "above velocity_limit" in err
    end = run.end_record()
    assert end["ended_by"] == "goal refused"
    assert torques(chain) == [1] * 6  # hold
    if move:  # the elbow's 4 s move (from 1.55 rad to 0) stopped at the fault, and stays
        elbow = float(chain.driver.joint_states()[1][2])
        assert 0.3 < elbow < 1.5, elbow
        time.sleep(1.0)
        assert float(chain.driver.joint_states()[1][2]) == pytest.approx(elbow, abs=0.05)


@pytest.mark.parametrize("when", ["moving", "sleeping"])
def test_an_unplugged_adapter_stops_the_run_and_keeps_the_log(chain, tmp_path, when) -> None:
    run = Run(chain, tmp_path, MOVE_THEN_SLEEP)
    _inject_after(run, when, 1.0 if when == "moving" else 0.3, chain.unplug)
    code, err, took = run.end()
    assert code == 4, err[-2000:]
    assert took < 15.0
    assert "the adapter was unplugged" in err
    end = run.end_record()
    assert end["ended_by"] == "port lost"
    log = read_log(run.log)
    assert end["time"] - 1.0 < log.time[-1] <= end["time"], (log.time[-1], end["time"])


def test_hw_torque_off_switches_the_held_arm_off(chain, capsys) -> None:
    from rx150_env.hardware.driver import RX150Driver

    with RX150Driver(chain.port, latency_ms=250):
        pass
    assert torques(chain) == [1] * 6  # a run that ended with --on-exit hold
    assert main(["hw", "torque", "off", chain.port, "wrist_rotate", *LAT]) == 0
    assert torques(chain) == [1, 1, 1, 1, 0, 1]
    assert main(["hw", "torque", "off", chain.port, *LAT]) == 0
    assert "torque off on every servo" in capsys.readouterr().out
    assert torques(chain) == [0] * 6


def test_on_exit_is_for_the_real_arm(tmp_path, capsys) -> None:
    script = tmp_path / "s.py"
    script.write_text("pass\n")
    assert main(["run-script", "--on-exit", "sleep", str(script)]) == 2
    assert "--on-exit is what the real arm does at the end: it needs --hardware" in (
        capsys.readouterr().err
    )
