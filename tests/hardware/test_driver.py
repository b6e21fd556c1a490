"""RX150Driver on the simulated chain: start-up config, goals, safety, every fault named."""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest

from rx150_env.errors import ConfigError, ServoError

sdk = pytest.importorskip("dynamixel_sdk")
from rx150_env.hardware.chain_sim import SIM_LATENCY_MS  # noqa: E402
from rx150_env.hardware.driver import DEFAULT_LATENCY_MS, RX150Driver, open_port  # noqa: E402

LAT = SIM_LATENCY_MS  # the simulated chain answers from a thread (conftest.py)


def torques(chain) -> list[int]:
    return [s.get("Torque_Enable") for s in chain.servos]


def test_connect_checks_the_chain_and_writes_the_interbotix_config(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        assert torques(chain) == [1] * 6
        regs = {n: [s.get(n) for s in chain.servos] for n in
                ("Drive_Mode", "Operating_Mode", "Return_Delay_Time", "Velocity_Limit",
                 "Min_Position_Limit", "Max_Position_Limit", "Profile_Velocity",
                 "Profile_Acceleration")}  # fmt: skip
        assert regs["Drive_Mode"] == [4, 5, 5, 5, 4, 0]  # reverse + time-based profile
        assert regs["Operating_Mode"] == [3, 3, 3, 3, 3, 16]  # gripper in PWM
        assert regs["Return_Delay_Time"] == [0] * 6 and regs["Velocity_Limit"] == [131] * 6
        assert regs["Min_Position_Limit"] == [0, 841, 887, 910, 0, 0]
        assert regs["Profile_Velocity"][:5] == [2000] * 5
        assert regs["Profile_Acceleration"][:5] == [300] * 5
        # The robot's convention: the reported angles are the MuJoCo qpos.
        state = drv.read_state()
        _, qpos, _, _ = chain.driver.joint_states()
        assert state.position[:5] == pytest.approx(qpos[:5], abs=0.01)
    assert torques(chain) == [1] * 6  # on_exit "hold" (the default): the servos hold


def test_a_chain_that_is_not_an_rx150s_is_refused(chain) -> None:
    chain.servo(6).set("ID", 9)  # the gripper answers on another ID
    with pytest.raises(ConfigError, match=r"ID 6 \(gripper\) does not answer"):
        RX150Driver(chain.port, latency_ms=LAT).connect()


def test_goals_move_the_arm_and_unsafe_goals_send_nothing(chain) -> None:
    with RX150Driver(chain.port, velocity_limit=2.0, latency_ms=LAT) as drv:
        drv.set_profile(0.6, 0.1)
        t0 = time.monotonic()
        drv.write_positions({"waist": 0.4, "shoulder": -1.5})
        # Within the simulated servo's tracking error (friction; gravity on the shoulder),
        # after the 0.6 s move (waited for with a deadline: a loaded machine runs it late).
        goal = np.array([0.4, -1.5])
        while np.abs(drv.read_state().position[:2] - goal).max() > 0.06:
            assert time.monotonic() - t0 < 20.0, drv.last_state
            time.sleep(0.02)
        assert time.monotonic() - t0 > 0.3  # it moved through the profile, not in one step
        before = chain.packets
        with pytest.raises(ConfigError, match=r"joint elbow must be in \[-1.7802, 1.6581\]"):
            drv.write_positions({"waist": 0.0, "elbow": 1.7})
        with pytest.raises(ConfigError, match="above velocity_limit 2.000"):
            drv.write_positions({"waist": -1.0})  # 1.4 rad in 0.5 s of cruise
        assert chain.packets == before  # refused before any byte was sent


@pytest.mark.parametrize(
    ("fault", "kind", "names"),
    [
        ("silent", "silent", ()),
        ("slow", "silent", ()),
        ("bad_crc", "corrupt", ()),
        ("drop_byte", "corrupt", ()),
        ("overload", "hardware", ("overload",)),
        ("overheating", "hardware", ("overheating",)),
        ("voltage", "hardware", ("input voltage",)),
    ],
)
def test_every_fault_stops_the_arm_and_names_the_servo(chain, fault, kind, names) -> None:
    with RX150Driver(chain.port, latency_ms=LAT, on_exit="torque-off") as drv:
        drv.read_state()
        # A slow reply: later than all the driver's tries together (the five timeouts below),
        # or a late reply to one try would answer the next.
        chain.inject(3, fault, delay=8 * drv.packet_timeout)
        t0 = time.monotonic()
        with pytest.raises(ServoError) as err:
            drv.read_state()
        # Bounded: the sync read's tries, servo 3's own tries and the stop's write to it each
        # wait one packet timeout at most (plus slack for a loaded machine).
        assert time.monotonic() - t0 < 5 * drv.packet_timeout + 5.0
        e = err.value
        assert (e.servo_id, e.joint, e.kind, e.names) == (3, "elbow", kind, names)
        assert "servo 3 (elbow)" in str(e) and "torque off on every servo" in str(e)
        assert torques(chain) == [0] * 6
        chain.clear_faults()
        if kind == "hardware":
            drv.reboot(["elbow"])  # clears the error; the servo answers again
            assert chain.servo(3).get("Hardware_Error_Status") == 0
            assert drv.read_state().position.shape == (6,)


def test_a_one_off_dropped_byte_is_retried_and_reported(chain) -> None:
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        chain.inject(5, "drop_byte", count=1)
        drv.read_state()
        assert drv.warnings and torques(chain) == [1] * 6


def test_ctrl_c_and_exceptions_switch_the_torque_off(chain, sigint_raises) -> None:
    with pytest.raises(KeyboardInterrupt):
        with RX150Driver(chain.port, latency_ms=LAT, on_exit="torque-off"):
            assert torques(chain) == [1] * 6
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
    assert torques(chain) == [0] * 6
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(RuntimeError):
        with RX150Driver(chain.port, latency_ms=LAT, on_exit="torque-off"):
            raise RuntimeError("a bug in the user's loop")
    assert torques(chain) == [0] * 6


def test_velocity_limit_latency_and_port_are_checked() -> None:
    with pytest.raises(ConfigError, match="velocity_limit"):
        RX150Driver("/dev/null", velocity_limit=-1.0)
    with pytest.raises(ConfigError, match=r"latency_ms must be in \[0, 10000\] ms"):
        RX150Driver("/dev/null", latency_ms=-5)
    with pytest.raises(ConfigError, match="latency_ms"):
        RX150Driver("/dev/null", latency_ms=float("nan"))
    with pytest.raises(ConfigError, match="cannot be opened"):
        RX150Driver("/dev/no-such-port").open()
    assert round(math.pi / (0.229 * 2 * math.pi / 60)) == 131


def test_the_default_packet_timeouts_are_the_sdks_own() -> None:
    # Real hardware keeps the SDK's U2D2 timeouts; latency_ms only stretches them.
    assert DEFAULT_LATENCY_MS == sdk.port_handler.LATENCY_TIMER
    plain, ours, slow = (sdk.PortHandler("/dev/null"), open_port("/dev/null"),
                         open_port("/dev/null", 250))  # fmt: skip
    for p in (plain, ours, slow):
        p.tx_time_per_byte = 0.01  # as setBaudRate(1_000_000) sets it
    for length in (11, 21, 66):
        plain.setPacketTimeout(length)
        ours.setPacketTimeout(length)
        slow.setPacketTimeout(length)
        assert ours.packet_timeout == pytest.approx(plain.packet_timeout)
        assert slow.packet_timeout == pytest.approx(plain.packet_timeout + 2 * (250 - 16))
    plain.setPacketTimeoutMillis(40.0)
    ours.setPacketTimeoutMillis(40.0)
    assert ours.packet_timeout == pytest.approx(plain.packet_timeout)
    assert RX150Driver("/dev/null").packet_timeout == pytest.approx(0.034)


def test_a_reply_later_than_the_timeout_is_a_silent_servo_and_one_within_it_is_not(chain):
    with RX150Driver(chain.port, latency_ms=LAT) as drv:
        chain.inject(4, "slow", count=1, delay=0.1 * drv.packet_timeout)
        assert drv.read_register("wrist_angle", "ID") == 4 and not drv.warnings
        chain.inject(4, "slow", count=1, delay=1.5 * drv.packet_timeout)
        assert drv.read_register("wrist_angle", "ID") == 4  # the retry gets through
        assert drv.warnings == ["servo 4 (wrist_angle): read of ID needed 2 tries"]
