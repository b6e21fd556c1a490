"""``rx150 run-script --hardware`` on the simulated chain: the same script, the same end, the
same log format as the plain simulated run; ``rx150 hw`` commands on the chain."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli import main
from rx150_env.logs import read_log

pytest.importorskip("dynamixel_sdk")
LAT = ["--latency-ms", "250"]  # the simulated chain answers from a thread (conftest.py)
SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "interbotix" / "joint_moves.py"


def _header(path: Path) -> list[str]:
    with path.open() as fh:
        return next(csv.reader(fh))


def test_the_same_script_ends_at_the_same_joints_with_the_same_log_format(chain, tmp_path) -> None:
    sim_dir, hw_dir = tmp_path / "sim", tmp_path / "hw"
    assert main(["run-script", "--log", str(sim_dir), str(SCRIPT)]) == 0
    assert (
        main(["run-script", "--hardware", chain.port, *LAT, "--log", str(hw_dir), str(SCRIPT)]) == 0
    )
    assert [s.get("Torque_Enable") for s in chain.servos] == [1] * 6  # --on-exit hold
    sim, hw = read_log(sim_dir), read_log(hw_dir)
    for name in ("joints.csv", "commands.csv"):
        assert _header(sim_dir / name) == _header(hw_dir / name)
    # Both logs carry the servos' efforts in the xs_sdk's units (issue 31).
    assert sim.has_effort and hw.has_effort
    # The same goals in the same order, with the same profile times.
    for field in ("joint", "position", "moving_time", "accel_time"):
        assert np.array_equal(getattr(sim.commands, field), getattr(hw.commands, field)), field
    # Where the arm ended (the last 100 Hz sample, torque still on): the sleep pose on both,
    # within the servo's tracking error.
    assert hw.q[-1] == pytest.approx(sim.q[-1], abs=0.03)
    # Wall-clock time on the hardware, the script's own time in the simulation: within the
    # 1.5-2 s moves' timing.
    assert abs(hw.time[-1] - sim.time[-1]) < 1.5
    calls = [json.loads(line)["name"] for line in (hw_dir / "calls.jsonl").read_text().splitlines()]
    sim_calls = [
        json.loads(line)["name"] for line in (sim_dir / "calls.jsonl").read_text().splitlines()
    ]
    assert calls == sim_calls


def test_a_fault_during_a_script_stops_it_names_the_servo_and_the_rest_holds(
    chain, tmp_path, capsys
) -> None:
    import threading

    timer = threading.Timer(2.5, chain.inject, (2, "overload"))
    timer.start()
    try:
        code = main(
            [
                "run-script",
                "--hardware",
                chain.port,
                *LAT,
                "--log",
                str(tmp_path / "l"),
                str(SCRIPT),
            ]
        )
    finally:
        timer.cancel()
    assert code == 3  # EXIT_SERVO_FAULT
    err = capsys.readouterr().err
    assert "servo 2 (shoulder) reports a hardware error: overload" in err
    # The shoulder's own shutdown switched it off; --on-exit hold keeps the rest on.
    assert [s.get("Torque_Enable") for s in chain.servos] == [1, 0, 1, 1, 1, 1]


def test_hw_scan_ping_read_and_option_checks(chain, capsys) -> None:
    assert main(["hw", "scan", chain.port, *LAT]) == 0
    out = capsys.readouterr().out
    assert "6 servo(s)" in out and out.count("XM430-W350") == 3 and out.count("XL430-W250") == 3
    assert main(["hw", "ping", chain.port, "4", *LAT]) == 0
    assert "model 1060 (XL430-W250)" in capsys.readouterr().out
    assert main(["hw", "read", chain.port, "2", *LAT]) == 0
    assert "shoulder" in capsys.readouterr().out
    assert (
        main(["run-script", "--hardware", chain.port, *LAT, "--scene", "table", str(SCRIPT)]) == 2
    )
    assert "--scene table need the simulator" in capsys.readouterr().err


def test_hw_simulate_prints_its_port_and_answers_there() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "rx150_env.cli", "hw", "simulate", "--seconds", "20"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/pts/")
        out = subprocess.run([sys.executable, "-m", "rx150_env.cli", "hw", "ping", port, "1", *LAT],
                             capture_output=True, text=True, timeout=30)  # fmt: skip
        assert "model 1020 (XM430-W350)" in out.stdout, out.stderr
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert "--latency-ms 250" in err  # what its users need
