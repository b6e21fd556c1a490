"""Dynamixel Protocol 2.0 packets: CRC-16, byte stuffing, instruction and status packets.

Pure byte handling, no serial port and no SDK: the simulated servo chain
(``rx150_env.hardware.chain_sim``) parses what the driver sends with it and answers with it;
the driver itself talks through ``dynamixel_sdk``, whose packets these functions reproduce bit
for bit (``tests/hardware/test_protocol.py`` checks both against the packet examples of the
ROBOTIS e-Manual, "Protocol 2.0").

A packet is ``FF FF FD 00 | ID | LEN_L LEN_H | INST | params... | CRC_L CRC_H`` where the length
counts the instruction, the (stuffed) parameters and the CRC; a status packet's first parameter
is its error byte. Inside instruction + parameters, every ``FF FF FD`` is followed by an extra
``FD`` (byte stuffing) so that no header appears in the middle of a packet; the CRC covers the
stuffed bytes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = [
    "HEADER",
    "BROADCAST_ID",
    "MAX_ID",
    "Instruction",
    "ErrorNumber",
    "ALERT_BIT",
    "HARDWARE_ERROR_BITS",
    "hardware_error_names",
    "HARDWARE_ERROR_MEANINGS",
    "describe_hardware_error",
    "crc16",
    "stuff",
    "unstuff",
    "instruction_packet",
    "status_packet",
    "Packet",
    "PacketReader",
    "parse_packet",
    "to_le",
    "from_le",
]

#: The three header bytes and the reserved byte that start every packet.
HEADER = b"\xff\xff\xfd\x00"
#: Packet ID every servo executes (and, for read instructions, answers in its turn).
BROADCAST_ID = 0xFE
#: The highest ID a servo can have (253 and 255 would collide with the header bytes).
MAX_ID = 252
#: The longest packet this module accepts (length field), to resynchronise on garbage quickly.
MAX_LENGTH = 1024


class Instruction(enum.IntEnum):
    """Instruction codes (e-Manual, Protocol 2.0, "Instruction")."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    BULK_READ = 0x92
    BULK_WRITE = 0x93


class ErrorNumber(enum.IntEnum):
    """Bits 0-6 of a status packet's error byte: why the instruction was not processed."""

    NONE = 0x00
    RESULT_FAIL = 0x01
    INSTRUCTION = 0x02
    CRC = 0x03
    DATA_RANGE = 0x04
    DATA_LENGTH = 0x05
    DATA_LIMIT = 0x06
    ACCESS = 0x07


#: Bit 7 of a status packet's error byte: the servo has a hardware error (read register 70).
ALERT_BIT = 0x80
#: Bits of Hardware Error Status (70) and Shutdown (63) on the X series.
HARDWARE_ERROR_BITS = {
    0: "input voltage",
    2: "overheating",
    3: "motor encoder",
    4: "electrical shock",
    5: "overload",
}


def hardware_error_names(bits: int) -> list[str]:
    """The names of the set bits of a Hardware Error Status value (unknown bits as ``bit N``)."""
    return [HARDWARE_ERROR_BITS.get(b, f"bit {b}") for b in range(8) if bits >> b & 1]


#: What each Hardware Error Status bit means (ROBOTIS e-Manual, X series, address 70), and
#: what the servo does about it with the factory Shutdown mask (52 = bits 2, 4 and 5).
HARDWARE_ERROR_MEANINGS = {
    0: "input voltage outside the configured operating voltage (the servo keeps its torque: "
    "not in the default Shutdown mask)",
    2: "internal temperature above the configured Temperature Limit (the servo switched its "
    "torque off)",
    3: "malfunction of the motor encoder",
    4: "electrical shock on the circuit or too little power to run the motor (the servo "
    "switched its torque off)",
    5: "persistent load above the motor's maximum output (the servo switched its torque off)",
}


def describe_hardware_error(bits: int) -> str:
    """One line for a Hardware Error Status value: each set bit, its name and meaning."""
    parts = [
        f"bit {b} {HARDWARE_ERROR_BITS.get(b, 'unknown')}: "
        f"{HARDWARE_ERROR_MEANINGS.get(b, 'not defined by ROBOTIS')}"
        for b in range(8)
        if bits >> b & 1
    ]
    return "; ".join(parts) or "no bit set"


def _crc_table() -> tuple[int, ...]:
    # CRC-16 with polynomial x^16 + x^15 + x^2 + 1 (0x8005), MSB first, initial value 0.
    table = []
    for i in range(256):
        c = i << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x8005) if c & 0x8000 else (c << 1)
        table.append(c & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes | bytearray, crc: int = 0) -> int:
    """The Protocol 2.0 CRC of ``data`` (from the header up to, not including, the CRC)."""
    for b in data:
        crc = ((crc << 8) ^ _CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` of ``body`` (instruction + parameters).

    A stuffed ``FD`` never starts a new pattern: a pattern needs two ``FF`` before its ``FD``.
    """
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    """Remove the stuffing ``FD`` after every ``FF FF FD`` of a received body."""
    out = bytearray()
    i, n = 0, len(body)
    while i < n:
        out.append(body[i])
        if body[i] == 0xFD and out[-3:] == b"\xff\xff\xfd" and i + 1 < n and body[i + 1] == 0xFD:
            i += 1  # the stuffing byte
        i += 1
    return bytes(out)


def _packet(packet_id: int, body: bytes) -> bytes:
    body = stuff(body)
    length = len(body) + 2
    head = HEADER + bytes([packet_id, length & 0xFF, length >> 8])
    crc = crc16(head + body)
    return head + body + bytes([crc & 0xFF, crc >> 8])


def instruction_packet(packet_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet for servo ``packet_id`` (``BROADCAST_ID`` for all)."""
    if not 0 <= packet_id <= BROADCAST_ID or packet_id == 0xFD:
        raise ValueError(f"packet_id must be in [0, {MAX_ID}] or {BROADCAST_ID}; got {packet_id}")
    return _packet(packet_id, bytes([int(instruction)]) + bytes(params))


def status_packet(servo_id: int, error: int = 0, params: bytes = b"") -> bytes:
    """A status packet from servo ``servo_id`` with error byte ``error``."""
    if not 0 <= servo_id <= MAX_ID:
        raise ValueError(f"servo_id must be in [0, {MAX_ID}]; got {servo_id}")
    return _packet(servo_id, bytes([Instruction.STATUS, error & 0xFF]) + bytes(params))


@dataclass(frozen=True)
class Packet:
    """A received packet.

    Attributes:
        id: Packet ID.
        instruction: Instruction byte (``Instruction.STATUS`` for a status packet).
        params: Parameters after unstuffing (for a status packet, after the error byte).
        error: A status packet's error byte (None for an instruction packet).
        crc_ok: Whether the CRC matched; a packet with a bad CRC is still reported so that a
            servo can answer it with ``ErrorNumber.CRC``.
    """

    id: int
    instruction: int
    params: bytes
    error: int | None = None
    crc_ok: bool = True


class PacketReader:
    """Split a byte stream into packets: feed bytes as they arrive, take whole packets out.

    Bytes before a header are skipped (line noise, a reply cut short); a length field that
    cannot be right drops the header and searches again.
    """

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[Packet]:
        """Add ``data``; return every packet completed by it, in order."""
        self._buf += data
        out = []
        while True:
            start = self._buf.find(HEADER)
            if start < 0:
                # Keep a partial header at the end, drop the rest.
                n = min(3, len(self._buf))
                keep = next((k for k in range(n, 0, -1) if HEADER.startswith(self._buf[-k:])), 0)
                del self._buf[: len(self._buf) - keep]
                return out
            if start:
                del self._buf[:start]
            if len(self._buf) < 7:
                return out
            length = self._buf[5] | self._buf[6] << 8
            if length < 3 or length > MAX_LENGTH or self._buf[4] in (0xFD, 0xFF):
                del self._buf[:1]
                continue
            total = 7 + length
            if len(self._buf) < total:
                return out
            raw = bytes(self._buf[:total])
            del self._buf[:total]
            out.append(parse_packet(raw))

    @property
    def pending(self) -> int:
        """How many bytes wait for the rest of their packet."""
        return len(self._buf)

    def clear(self) -> None:
        """Drop any partial packet."""
        self._buf.clear()


def parse_packet(raw: bytes) -> Packet:
    """Parse one whole packet (header to CRC).

    Raises:
        ValueError: ``raw`` does not start with the header or its length field disagrees with
            its size (a CRC mismatch is not an error here: see ``Packet.crc_ok``).
    """
    if raw[:4] != HEADER or len(raw) < 10:
        raise ValueError(f"not a Protocol 2.0 packet: {raw.hex(' ')}")
    length = raw[5] | raw[6] << 8
    if len(raw) != 7 + length:
        raise ValueError(f"length field {length} does not match a {len(raw)}-byte packet")
    crc = raw[-2] | raw[-1] << 8
    crc_ok = crc == crc16(raw[:-2])
    body = unstuff(raw[7:-2])
    inst = body[0]
    if inst == Instruction.STATUS:
        if len(body) < 2:
            raise ValueError(f"status packet without an error byte: {raw.hex(' ')}")
        return Packet(raw[4], inst, bytes(body[2:]), body[1], crc_ok)
    return Packet(raw[4], inst, bytes(body[1:]), None, crc_ok)


def to_le(value: int, size: int) -> bytes:
    """``value`` as ``size`` little-endian bytes (two's complement for negative values)."""
    return int(value).to_bytes(size, "little", signed=value < 0)


def from_le(data: bytes, signed: bool = False) -> int:
    """A little-endian integer."""
    return int.from_bytes(data, "little", signed=signed)
