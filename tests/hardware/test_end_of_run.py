"""The driver's end-of-run policy (``RX150Driver(on_exit=)``) and its faults, on the simulated
chain: hold (the default) keeps every servo torqued, sleep parks the arm then switches off,
torque-off drops it; on a fault each servo first does what the real one does (an overload
switches its own torque off, a voltage error rides through), the rest follows the policy."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from rx150_env.errors import ConfigError, ServoError

sdk = pytest.importorskip("dynamixel_sdk")
from rx150_env.hardware.chain_sim import SIM_LATENCY_MS  # noqa: E402
from rx150_env.hardware.driver import RX150Driver  # noqa: E402
from rx150_env.hardware.rx150 import SLEEP_POSITIONS  # noqa: E402

LAT = SIM_LATENCY_MS


def torques(chain) -> list[int]:
    return [s.get("Torque_Enable") for s in chain.servos]


def wait_until(drv: RX150Driver, goal: dict[str, float], tol: float = 0.06) -> None:
    idx = {"waist": 0, "shoulder": 1, "elbow": 2, "wrist_angle": 3}
    t0 = time.monotonic()
    while max(abs(drv.read_state().position[idx[j]] - q) for j, q in goal.items()) > tol:
        assert time.monotonic() - t0 < 20.0, drv.last_state
        time.sleep(0.02)


def test_the_policy_is_checked() -> None:
    with pytest.raises(
        ConfigError, match=r"on_exit must be one of \('hold', 'sleep', 'torque-off'"
    ):
        RX150Driver("/dev/null", on_exit="drop")


def test_hold_keeps_the_torque_and_the_pose_at_a_normal_end(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        drv.set_profile(1.2, 0.2)
        drv.write_positions({"waist": 0.3, "shoulder": -1.5})
        wait_until(drv, {"waist": 0.3, "shoulder": -1.5})
    assert torques(chain) == [1] * 6
    assert drv.end_report.startswith("hold: torque on")
    time.sleep(0.5)  # nothing drops after the port closed
    _, q, _, _ = chain.driver.joint_states()
    assert q[:2] == pytest.approx([0.3, -1.5], abs=0.06)


def test_sleep_parks_the_arm_then_switches_off(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT, on_exit="sleep") as drv:
        drv.set_profile(1.2, 0.2)
        drv.write_positions({"waist": 0.5, "shoulder": -1.5})
        wait_until(drv, {"waist": 0.5, "shoulder": -1.5})
    assert torques(chain) == [0] * 6
    assert drv.end_report.startswith("sleep: moved to the sleep pose")
    _, q, _, _ = chain.driver.joint_states()
    assert np.abs(np.asarray(q[:4]) - SLEEP_POSITIONS[:4]).max() < 0.1


def test_an_overload_drops_only_its_servo_and_the_rest_holds_where_it_is(chain) -> None:
    # The XM430's factory Shutdown mask (52) has the overload bit: that servo switches its
    # own torque off; with "hold" the others stop where they are, torque on.
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        drv.set_profile(3.0, 0.5)
        drv.write_positions({"waist": 1.0})  # a 3 s move
        time.sleep(1.0)
        chain.inject(2, "overload")
        with pytest.raises(ServoError) as err:
            drv.read_state()
        e = err.value
        assert (e.servo_id, e.kind, e.names) == (2, "hardware", ("overload",))
        assert "Hardware Error Status 0x20: bit 5 overload: persistent load" in str(e)
        assert torques(chain) == [1, 0, 1, 1, 1, 1]
        stopped_at = chain.driver.joint_states()[1][0]
        assert 0.05 < stopped_at < 0.9  # the move stopped: the waist did not go on to 1.0
        time.sleep(1.5)
        assert chain.driver.joint_states()[1][0] == pytest.approx(stopped_at, abs=0.05)
        drv.reboot(["shoulder"])
    assert torques(chain) == [1] * 6


def test_a_voltage_error_rides_through_with_the_torque_on(chain) -> None:
    # Input voltage is not in the default Shutdown mask: the servo keeps its torque.
    with RX150Driver(chain.port, latency_ms=LAT, on_exit="torque-off") as drv:
        drv.read_state()
        chain.inject(4, "voltage")
        with pytest.raises(ServoError, match=r"0x01: bit 0 input voltage") as err:
            drv.read_state()
        assert err.value.kind == "hardware"
        assert torques(chain) == [0] * 6  # the owner's policy here: torque off on all


def test_a_voltage_error_under_hold_leaves_every_servo_torqued(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        drv.read_state()
        chain.inject(4, "voltage")
        with pytest.raises(ServoError):
            drv.read_state()
        assert torques(chain) == [1] * 6


def test_an_unplugged_adapter_is_a_port_fault(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        drv.read_state()
        chain.unplug()
        with pytest.raises(ServoError, match="adapter was unplugged") as err:
            drv.read_state()
        assert err.value.kind == "port"


def test_sighup_ends_a_with_block_under_the_policy(chain) -> None:
    # As a terminal delivers it, even when the tests run under nohup (SIGHUP ignored).
    old = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        with pytest.raises(SystemExit) as exc:
            with RX150Driver(chain.port, latency_ms=LAT, on_exit="torque-off"):
                os.kill(os.getpid(), signal.SIGHUP)
                time.sleep(1.0)
        assert exc.value.code == 128 + signal.SIGHUP
        assert torques(chain) == [0] * 6
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, old)
