"""The simulated servo chain through its pseudo-terminal, spoken to by the real dynamixel_sdk."""

from __future__ import annotations

import time

import pytest

from rx150_env.hardware.protocol import (
    ErrorNumber,
    Instruction,
    PacketReader,
    instruction_packet,
)

sdk = pytest.importorskip("dynamixel_sdk")
from rx150_env.hardware.chain_sim import SIM_LATENCY_MS  # noqa: E402
from rx150_env.hardware.driver import open_port  # noqa: E402


def wait_until(condition, timeout: float = 10.0) -> bool:
    """Poll ``condition`` until it holds or ``timeout`` (s) passes (a loaded machine runs the
    chain's threads late: wait for what must happen rather than for a fixed time)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


@pytest.fixture
def bus(chain):
    port = open_port(chain.port, SIM_LATENCY_MS)
    assert port.openPort() and port.setBaudRate(1_000_000)
    yield port, sdk.PacketHandler(2.0)
    port.closePort()


def test_scan_finds_the_rx150s_six_servos_and_models(bus) -> None:
    port, ph = bus
    found, result = ph.broadcastPing(port)
    assert result == sdk.COMM_SUCCESS
    assert {i: v[0] for i, v in found.items()} == {
        1: 1020,
        2: 1020,
        3: 1020,
        4: 1060,
        5: 1060,
        6: 1060,
    }


def test_control_table_access_rules(bus, chain) -> None:
    port, ph = bus
    assert ph.read2ByteTxRx(port, 4, 0)[0] == 1060  # Model Number of wrist_angle
    assert ph.write1ByteTxRx(port, 2, 64, 1) == (sdk.COMM_SUCCESS, 0)  # torque on
    # EEPROM (Drive Mode) while torque is on: Access Error; read-only: Access Error.
    assert ph.write1ByteTxRx(port, 2, 10, 1)[1] == ErrorNumber.ACCESS
    assert ph.write2ByteTxRx(port, 2, 0, 7)[1] == ErrorNumber.ACCESS
    assert ph.write1ByteTxRx(port, 2, 64, 0)[1] == 0
    assert ph.write1ByteTxRx(port, 2, 10, 1)[1] == 0  # torque off: allowed
    assert ph.write1ByteTxRx(port, 2, 11, 2)[1] == ErrorNumber.DATA_RANGE  # no mode 2
    assert ph.write1ByteTxRx(port, 5, 11, 0)[1] == ErrorNumber.DATA_RANGE  # XL430: no current
    assert ph.write2ByteTxRx(port, 2, 116, 5)[1] == ErrorNumber.DATA_LENGTH  # half an item
    assert ph.write4ByteTxRx(port, 2, 52, 1000)[1] == 0  # Min Position Limit
    ph.write1ByteTxRx(port, 2, 64, 1)
    assert ph.write4ByteTxRx(port, 2, 116, 900)[1] == ErrorNumber.DATA_LIMIT  # below it
    assert ph.factoryReset(port, 2, 0x01)[1] == ErrorNumber.RESULT_FAIL  # refused
    assert chain.servo(2).get("ID") == 2


def test_goal_position_moves_the_mujoco_arm_through_the_time_profile(bus, chain) -> None:
    port, ph = bus
    ph.write1ByteTxRx(port, 1, 10, 4)  # waist: time-based profile
    ph.write4ByteTxRx(port, 1, 112, 400)  # 0.4 s moves
    ph.write4ByteTxRx(port, 1, 108, 100)
    ph.write1ByteTxRx(port, 1, 64, 1)
    ph.write4ByteTxRx(port, 1, 116, 2048 + 512)  # +pi/4
    seen: list[int] = []

    def arrived() -> bool:
        seen.append(ph.read4ByteTxRx(port, 1, 132)[0])
        return abs(seen[-1] - 2560) <= 6

    assert wait_until(arrived), seen[-5:]
    # It went there through the 0.4 s profile, not in one step: positions on its way.
    assert any(2048 + 20 < q < 2048 + 490 for q in seen), seen


def test_drive_mode_reverses_positions(bus, chain) -> None:
    port, ph = bus
    # Torque is off, so the elbow may still be settling: the reversed reading mirrors one
    # between the normal readings before and after it.
    before = ph.read4ByteTxRx(port, 3, 132)[0]
    ph.write1ByteTxRx(port, 3, 10, 1)
    reversed_ = ph.read4ByteTxRx(port, 3, 132)[0]
    ph.write1ByteTxRx(port, 3, 10, 0)
    after = ph.read4ByteTxRx(port, 3, 132)[0]
    assert min(before, after) - 3 <= 4096 - reversed_ <= max(before, after) + 3


def test_crc_error_return_delay_baud_rate_and_status_return_level(bus, chain) -> None:
    port, ph = bus
    bad = bytearray(instruction_packet(1, Instruction.PING))
    bad[-1] ^= 0xFF
    port.clearPort()
    port.writePort(bytes(bad))
    reader, got, t0 = PacketReader(), [], time.monotonic()
    while not got and time.monotonic() - t0 < 10.0:
        got = reader.feed(bytes(port.readPort(64)))
    assert got[0].error == ErrorNumber.CRC and chain.crc_errors == 1

    # Return Delay Time 254 (0.508 ms) vs 0: the quickest of 30 pings (a loaded machine
    # makes some pings slow, not the quickest one quicker).
    def ping_time() -> float:
        times = []
        for _ in range(30):
            t = time.perf_counter()
            ph.ping(port, 1)
            times.append(time.perf_counter() - t)
        return min(times)

    ph.write1ByteTxRx(port, 1, 9, 254)  # 0.508 ms
    slow = ping_time()
    ph.write1ByteTxRx(port, 1, 9, 0)
    fast = ping_time()
    assert slow - fast > 0.0003
    # A servo at another baud rate does not hear the bus.
    assert ph.write1ByteTxRx(port, 6, 8, 1)[0] == sdk.COMM_SUCCESS  # 57600 after this reply
    assert ph.ping(port, 6)[1] == sdk.COMM_RX_TIMEOUT
    assert port.setBaudRate(57600) and ph.ping(port, 6)[0] == 1060
    assert ph.ping(port, 5)[1] == sdk.COMM_RX_TIMEOUT
    port.setBaudRate(1_000_000)
    # Status Return Level 0: only pings are answered.
    ph.write1ByteTxRx(port, 5, 68, 0)
    assert ph.read4ByteTxRx(port, 5, 132)[1] == sdk.COMM_RX_TIMEOUT
    assert ph.ping(port, 5)[1] == sdk.COMM_SUCCESS


def test_sync_and_bulk_read_and_write(bus, chain) -> None:
    port, ph = bus
    gw = sdk.GroupSyncWrite(port, ph, 112, 4)
    for i in (1, 2):
        gw.addParam(i, [0x10, 0x01, 0, 0])
    assert gw.txPacket() == sdk.COMM_SUCCESS
    gr = sdk.GroupSyncRead(port, ph, 112, 4)
    for i in (1, 2, 3):
        gr.addParam(i)
    assert gr.txRxPacket() == sdk.COMM_SUCCESS
    assert [gr.getData(i, 112, 4) for i in (1, 2, 3)] == [272, 272, 0]
    br = sdk.GroupBulkRead(port, ph)
    br.addParam(1, 0, 2)
    br.addParam(6, 146, 1)
    assert br.txRxPacket() == sdk.COMM_SUCCESS
    assert br.getData(1, 0, 2) == 1020 and br.getData(6, 146, 1) == 30
    bw = sdk.GroupBulkWrite(port, ph)
    bw.addParam(4, 65, 1, [1])
    assert bw.txPacket() == sdk.COMM_SUCCESS
    assert wait_until(lambda: chain.servo(4).get("LED") == 1)


def test_reboot_clears_a_hardware_error(bus, chain) -> None:
    port, ph = bus
    ph.write1ByteTxRx(port, 2, 64, 1)
    chain.inject(2, "overload")
    value, result, error = ph.read1ByteTxRx(port, 2, 70)
    assert (value, error & 0x80) == (0x20, 0x80)
    assert ph.read1ByteTxRx(port, 2, 64)[0] == 0  # Shutdown switched the torque off
    assert ph.write1ByteTxRx(port, 2, 64, 1)[1] == 0x80 | ErrorNumber.RESULT_FAIL  # until a reboot
    assert ph.reboot(port, 2)[0] == sdk.COMM_SUCCESS
    # A rebooting servo is silent for a moment.
    assert wait_until(lambda: ph.ping(port, 2)[1] == sdk.COMM_SUCCESS)
    assert ph.read1ByteTxRx(port, 2, 70) == (0, sdk.COMM_SUCCESS, 0)
