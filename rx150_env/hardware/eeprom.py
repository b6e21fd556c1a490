"""The EEPROM settings that matter, compared with the RX150's Interbotix configuration.

What a script writes into a servo's EEPROM stays there after the power goes off. The driver
compares, at connect, each servo's EEPROM with what the RX150 needs (``rx150.MOTORS``, the
Interbotix ``rx150.yaml`` / ``modes.yaml``, and the factory values the Interbotix config leaves
alone):

* **Written at every start** (as the Interbotix ``xs_sdk`` does): Baud_Rate, Return_Delay_Time,
  Drive_Mode, Velocity_Limit, Min/Max_Position_Limit, Secondary_ID, Operating_Mode. A
  difference there is rewritten by ``connect``; ``rx150 hw check`` lists it.
* **Kept** (the Interbotix config never writes them, so a script's value follows every later
  run): Homing_Offset 0, Current_Limit 1193 (XM430-W350), PWM_Limit 885, Temperature_Limit,
  the voltage limits, Shutdown 52 (overload, electrical shock, overheating). A difference there
  makes ``connect`` refuse the chain, listing each one; ``rx150 hw restore`` writes them back.
* **IDs and the bus rate**: a servo renumbered or left at another rate does not answer at its
  place; ``rx150 hw restore`` finds it (every standard rate) and puts it back.

Pure: the driver reads the block (addresses 0-63, one read per servo) and this module parses
and compares it.
"""

from __future__ import annotations

from dataclasses import dataclass

from rx150_env.hardware import control_table as ct
from rx150_env.hardware.rx150 import ARM_MODE, GRIPPER_MODE, MOTOR_REGISTERS, Motor

__all__ = [
    "EEPROM_START",
    "EEPROM_LENGTH",
    "Difference",
    "expected",
    "parse",
    "compare",
    "WRITTEN_AT_CONNECT",
    "KEPT",
]

#: The block the driver reads: ID (7) to Shutdown (63).
EEPROM_START, EEPROM_LENGTH = 7, 57
#: Registers ``connect`` writes every time (a difference is rewritten, not refused).
WRITTEN_AT_CONNECT = (*(reg for reg, _ in MOTOR_REGISTERS), "Operating_Mode")
#: Registers the motor config never writes: a difference is refused at connect.
KEPT = ("Homing_Offset", "Current_Limit", "PWM_Limit", "Temperature_Limit",
        "Max_Voltage_Limit", "Min_Voltage_Limit", "Shutdown")  # fmt: skip


@dataclass(frozen=True)
class Difference:
    """One EEPROM item that is not what the RX150 needs.

    Attributes:
        servo_id, joint: Which servo.
        register: The item.
        value: What the servo holds.
        wanted: What the RX150's configuration holds.
        kept: True for an item ``connect`` does not rewrite (it refuses the chain).
    """

    servo_id: int
    joint: str
    register: str
    value: int
    wanted: int
    kept: bool

    def __str__(self) -> str:
        who = f"servo {self.servo_id} ({self.joint})"
        return f"{who} {self.register} is {self.value}, not {self.wanted}"


def expected(motor: Motor) -> dict[str, int]:
    """The EEPROM values the RX150's configuration gives ``motor``.

    Drive_Mode is compared on its reverse bit (0) and bit 3 (torque on by a goal); its
    profile bit (2) is the operating mode's, which ``connect`` writes."""
    fields = ct.table(motor.model_number)
    out = {"ID": motor.id}
    for reg, attr in MOTOR_REGISTERS:
        out[reg] = int(getattr(motor, attr))
    mode = GRIPPER_MODE if motor.name == "gripper" else ARM_MODE
    out["Operating_Mode"] = ct.MODE_CODES[mode.operating_mode]
    out["Homing_Offset"] = 0
    for reg in KEPT[1:]:
        if reg in fields:
            out[reg] = fields[reg].initial
    return out


def parse(model_number: int, block: bytes) -> dict[str, int]:
    """The items of an EEPROM block read from ``EEPROM_START`` (``EEPROM_LENGTH`` bytes)."""
    out = {}
    for f in ct.table(model_number).values():
        lo = f.address - EEPROM_START
        if f.eeprom and lo >= 0 and lo + f.size <= len(block):
            out[f.name] = int.from_bytes(block[lo : lo + f.size], "little", signed=f.signed)
    return out


def compare(motor: Motor, values: dict[str, int]) -> list[Difference]:
    """Every item of ``values`` (a servo's EEPROM) that differs from ``expected(motor)``."""
    out = []
    for reg, want in expected(motor).items():
        if reg not in values:
            continue
        have = values[reg]
        if reg == "Drive_Mode":
            have &= ~ct.DRIVE_TIME_PROFILE
        if have != want:
            out.append(Difference(motor.id, motor.name, reg, values[reg], want, reg in KEPT))
    return out
