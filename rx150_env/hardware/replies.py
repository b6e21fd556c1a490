"""What a servo's reply may say: the length asked for, and values a servo can physically report.

A status packet with a valid CRC can still be wrong: cut short by a servo (or a bridge) that
sent fewer parameters than the read asked for, or carrying a value no RX150 servo can report
(3346 rad, 1727 V). Both are bus errors: the driver retries and then stops, as for a corrupt
packet; it never turns them into data.

The ranges are the control table's for writable items and, for the read-only ones, what the
XM430-W350 / XL430-W250 can measure (e-Manual): position within the multi-turn range
(+-256 revolutions), velocity within the register's 1023 units, current within 2047 units
(5.5 A; the XM430-W350's Current Limit is 1193), load within +-100 %, PWM within 885, input
voltage 0-30 V, temperature 0-150 C. Pure.
"""

from __future__ import annotations

from rx150_env.hardware import control_table as ct

__all__ = ["PHYSICAL_RANGES", "physical_range", "bad_value", "bad_length"]

#: Read-only registers -> (lowest, highest) value a servo reports.
PHYSICAL_RANGES = {
    "Present_Position": (-256 * ct.TICKS_PER_REV, 256 * ct.TICKS_PER_REV),
    "Position_Trajectory": (-256 * ct.TICKS_PER_REV, 256 * ct.TICKS_PER_REV),
    "Present_Velocity": (-1023, 1023),
    "Velocity_Trajectory": (-1023, 1023),
    "Present_Current": (-2047, 2047),
    "Present_Load": (-1000, 1000),
    "Present_PWM": (-885, 885),
    "Present_Input_Voltage": (0, 300),
    "Present_Temperature": (0, 150),
    "Model_Number": (0, 65535),
    "Firmware_Version": (0, 255),
    "Moving": (0, 1),
    "Registered_Instruction": (0, 1),
    "Hardware_Error_Status": (0, 255),
}


def physical_range(field: ct.Field) -> tuple[int, int] | None:
    """The values ``field`` can hold on a working servo (None: any value of its size)."""
    if field.name in PHYSICAL_RANGES:
        return PHYSICAL_RANGES[field.name]
    if field.low is not None and field.high is not None:
        return field.low, field.high
    return None


def bad_length(received: int, length: int) -> str | None:
    """Why a reply carrying ``received`` data bytes (its length field's count) is not an
    answer to a read of ``length`` bytes (None: it is)."""
    if received != length:
        return f"a reply of {received} data byte(s) to a read of {length}"
    return None


def bad_value(field: ct.Field, value: int) -> str | None:
    """Why ``value`` read from ``field`` cannot be right (None: it can)."""
    rng = physical_range(field)
    if rng is not None and not rng[0] <= value <= rng[1]:
        return f"{field.name} = {value}, outside what a servo reports [{rng[0]}, {rng[1]}]"
    return None
