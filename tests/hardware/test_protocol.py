"""Protocol 2.0 packets against the ROBOTIS e-Manual's examples, and against dynamixel_sdk.

Every byte string below is copied from the e-Manual's "Protocol 2.0" page (ROBOTIS-GIT/emanual,
``docs/en/dxl/protocol2.md``, "Instruction Details"): servo ID 1 (and 2) an XM430-W210, model
1030, firmware 38.
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rx150_env.hardware.protocol import (
    ALERT_BIT,
    BROADCAST_ID,
    Instruction,
    PacketReader,
    crc16,
    hardware_error_names,
    instruction_packet,
    parse_packet,
    status_packet,
    stuff,
    to_le,
    unstuff,
)


def h(text: str) -> bytes:
    return bytes.fromhex(text)


#: (instruction packet, its parts) from the e-Manual.
DOC_INSTRUCTIONS = [
    ("FF FF FD 00 01 03 00 01 19 4E", 1, Instruction.PING, ""),  # Ping ID 1
    ("FF FF FD 00 FE 03 00 01 31 42", BROADCAST_ID, Instruction.PING, ""),  # broadcast ping
    ("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15", 1, Instruction.READ, "84 00 04 00"),
    ("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89", 1, Instruction.WRITE, "74 00 00 02 00 00"),
    ("FF FF FD 00 01 09 00 04 68 00 C8 00 00 00 AE 8E", 1, Instruction.REG_WRITE,
     "68 00 C8 00 00 00"),
    ("FF FF FD 00 01 03 00 05 02 CE", 1, Instruction.ACTION, ""),
    ("FF FF FD 00 01 04 00 06 01 A1 E6", 1, Instruction.FACTORY_RESET, "01"),
    ("FF FF FD 00 01 03 00 08 2F 4E", 1, Instruction.REBOOT, ""),
    ("FF FF FD 00 01 08 00 10 01 44 58 4C 22 B1 DC", 1, Instruction.CLEAR, "01 44 58 4C 22"),
    ("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA", BROADCAST_ID, Instruction.SYNC_READ,
     "84 00 04 00 01 02"),
    ("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87", BROADCAST_ID,
     Instruction.SYNC_WRITE, "74 00 04 00 01 96 00 00 00 02 AA 00 00 00"),
    ("FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05", BROADCAST_ID,
     Instruction.BULK_READ, "01 90 00 02 00 02 92 00 01 00"),
]  # fmt: skip

#: (status packet, id, error, params) from the e-Manual.
DOC_STATUS = [
    ("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D", 1, 0, "06 04 26"),  # ping: model 1030, fw 38
    ("FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D", 2, 0, "06 04 26"),
    ("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0", 1, 0, "A6 00 00 00"),  # position 166
    ("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE", 2, 0, "1F 08 00 00"),  # position 2079
    ("FF FF FD 00 01 04 00 55 00 A1 0C", 1, 0, ""),  # write / reboot / action answer
    ("FF FF FD 00 01 06 00 55 00 77 00 C3 69", 1, 0, "77 00"),  # voltage 11.9 V
    ("FF FF FD 00 02 05 00 55 00 24 8B A9", 2, 0, "24"),  # temperature 36 C
]


@pytest.mark.parametrize(("raw", "pid", "inst", "params"), DOC_INSTRUCTIONS)
def test_instruction_packets_are_the_manuals_bytes(raw, pid, inst, params) -> None:
    assert instruction_packet(pid, inst, h(params)) == h(raw)
    p = parse_packet(h(raw))
    assert (p.id, p.instruction, p.params, p.error, p.crc_ok) == (pid, inst, h(params), None, True)


@pytest.mark.parametrize(("raw", "sid", "error", "params"), DOC_STATUS)
def test_status_packets_are_the_manuals_bytes(raw, sid, error, params) -> None:
    assert status_packet(sid, error, h(params)) == h(raw)
    p = parse_packet(h(raw))
    assert (p.id, p.instruction, p.error, p.params, p.crc_ok) == (
        sid, Instruction.STATUS, error, h(params), True
    )  # fmt: skip


def test_crc_of_the_manuals_ping_and_a_corrupted_byte() -> None:
    raw = h("FF FF FD 00 01 03 00 01 19 4E")
    assert crc16(raw[:-2]) == 0x4E19
    bad = bytearray(raw)
    bad[7] ^= 0x02  # the instruction byte flips to READ
    assert parse_packet(bytes(bad)).crc_ok is False


def test_byte_stuffing_inserts_fd_and_reading_removes_it() -> None:
    # Writing FF FF FD to Goal Position: the e-Manual's rule adds one FD after the pattern.
    body = h("03 74 00 FF FF FD 00")
    assert stuff(body) == h("03 74 00 FF FF FD FD 00")
    pkt = instruction_packet(1, Instruction.WRITE, h("74 00 FF FF FD 00"))
    assert pkt[5] == 10  # length counts the stuffed byte
    assert parse_packet(pkt).params == h("74 00 FF FF FD 00")


@given(st.binary(max_size=64))
def test_stuffing_round_trips_and_never_leaves_a_header_inside(body: bytes) -> None:
    stuffed = stuff(body)
    assert unstuff(stuffed) == body
    # No FF FF FD inside is followed by anything but the stuffing FD.
    for i in range(len(stuffed) - 3):
        if stuffed[i : i + 3] == b"\xff\xff\xfd":
            assert stuffed[i + 3] == 0xFD


@given(
    st.integers(0, 252),
    st.binary(max_size=40),
    st.lists(st.integers(0, 12), max_size=4),
    st.binary(max_size=8),
)
def test_reader_finds_every_packet_in_a_stream_cut_anywhere(pid, params, cuts, noise) -> None:
    pkts = [instruction_packet(pid, Instruction.WRITE, params), status_packet(pid, 0, params)]
    stream = noise.replace(b"\xff", b"") + b"".join(pkts)
    reader = PacketReader()
    got = []
    pos = 0
    for c in [*cuts, len(stream)]:
        got += reader.feed(stream[pos : pos + c])
        pos += c
    got += reader.feed(stream[pos:])
    assert [(p.id, p.params, p.crc_ok) for p in got] == [(pid, params, True)] * 2


def test_reader_reports_a_bad_crc_and_resynchronises_after_a_dropped_byte() -> None:
    good = instruction_packet(3, Instruction.PING)
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    reader = PacketReader()
    out = reader.feed(bytes(bad) + good)
    assert [p.crc_ok for p in out] == [False, True]
    # A reply one byte short swallows the start of the next packet; the one after is found.
    short = status_packet(1, 0, h("A6 00 00 00"))[:-1]
    out = reader.feed(short + good + good)
    assert out[-1].crc_ok and out[-1].id == 3


def test_hardware_error_bits_are_named() -> None:
    assert hardware_error_names(0x20) == ["overload"]
    assert hardware_error_names(0x25) == ["input voltage", "overheating", "overload"]
    assert ALERT_BIT == 0x80
    assert to_le(-1, 4) == b"\xff\xff\xff\xff" and to_le(2048, 4) == h("00 08 00 00")


def test_the_sdks_packets_are_ours() -> None:
    # dynamixel_sdk builds its packets itself; ours must be byte-identical (the simulated chain
    # parses the SDK's bytes with this module).
    sdk = pytest.importorskip("dynamixel_sdk")
    ph = sdk.PacketHandler(2.0)
    txpacket = [0] * 14
    txpacket[4], txpacket[5], txpacket[6], txpacket[7] = 1, 7, 0, Instruction.READ
    txpacket[8:12] = [0x84, 0x00, 0x04, 0x00]

    class Port:
        is_using = False
        written = b""

        def clearPort(self):  # noqa: N802 (the SDK's name)
            pass

        def writePort(self, packet):  # noqa: N802
            Port.written = bytes(packet)
            return len(packet)

    ph.txPacket(Port(), txpacket)
    assert Port.written == instruction_packet(1, Instruction.READ, h("84 00 04 00"))
