"""The control tables of the RX150's servos (XM430-W350, XL430-W250) and their units.

Addresses, sizes, access, initial values and ranges are the ROBOTIS e-Manual's
(``docs/en/dxl/x/xm430-w350.md``, ``xl430-w250.md``): the EEPROM area (addresses 0-63) can be
written only while Torque Enable (64) is 0; the RAM area starts at 64. Register names are the
ones the Interbotix driver and ``rx150_env.interbotix`` use (``Goal_Position``, ...).

The two models differ where the XL430-W250 lacks current sensing: it has no Current Limit (38)
and no Goal Current (102), its 126 is Present Load (0.1 %) instead of Present Current
(2.69 mA), and its operating modes are velocity, position, extended position and PWM.
Indirect addresses (168+) are not part of these tables. Pure Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "Field",
    "XM430_W350",
    "XL430_W250",
    "MODEL_NAMES",
    "TABLES",
    "table",
    "BAUD_RATES",
    "OPERATING_MODES",
    "MODE_CODES",
    "DRIVE_REVERSE",
    "DRIVE_TIME_PROFILE",
    "TICKS_PER_REV",
    "CENTER_TICK",
    "RAD_PER_TICK",
    "VELOCITY_UNIT",
    "CURRENT_UNIT",
    "LOAD_UNIT",
    "VOLTAGE_UNIT",
    "RETURN_DELAY_UNIT",
    "ticks_to_rad",
    "rad_to_ticks",
]


@dataclass(frozen=True)
class Field:
    """One item of a control table.

    Attributes:
        name: Register name (``Goal_Position``).
        address: First byte.
        size: Bytes (1, 2 or 4, little-endian).
        writable: RW (True) or R.
        initial: Value after power-on (and after a reboot, for RAM items).
        low, high: The values a write may carry (None: no check, or a limit set by another
            register, checked by the servo).
        signed: Two's complement (velocities, currents, PWM, homing offset).
    """

    name: str
    address: int
    size: int
    writable: bool
    initial: int
    low: int | None = None
    high: int | None = None
    signed: bool = False

    @property
    def eeprom(self) -> bool:
        """In the EEPROM area (written only with torque off)."""
        return self.address < 64


def _f(name: str, address: int, size: int, access: str, initial: int, low: int | None = None,
       high: int | None = None, signed: bool = False) -> Field:  # fmt: skip
    return Field(name, address, size, access == "RW", initial, low, high, signed)


_COMMON_EEPROM = (
    _f("Model_Number", 0, 2, "R", 0),
    _f("Model_Information", 2, 4, "R", 0),
    _f("Firmware_Version", 6, 1, "R", 46),
    _f("ID", 7, 1, "RW", 1, 0, 252),
    _f("Baud_Rate", 8, 1, "RW", 1, 0, 7),
    _f("Return_Delay_Time", 9, 1, "RW", 250, 0, 254),
    _f("Drive_Mode", 10, 1, "RW", 0, 0, 13),
    _f("Operating_Mode", 11, 1, "RW", 3, 0, 16),
    _f("Secondary_ID", 12, 1, "RW", 255, 0, 255),
    _f("Protocol_Type", 13, 1, "RW", 2, 1, 2),
    _f("Homing_Offset", 20, 4, "RW", 0, -1044479, 1044479, signed=True),
    _f("Moving_Threshold", 24, 4, "RW", 10, 0, 1023),
)
_COMMON_RAM_HEAD = (
    _f("Torque_Enable", 64, 1, "RW", 0, 0, 1),
    _f("LED", 65, 1, "RW", 0, 0, 1),
    _f("Status_Return_Level", 68, 1, "RW", 2, 0, 2),
    _f("Registered_Instruction", 69, 1, "R", 0),
    _f("Hardware_Error_Status", 70, 1, "R", 0),
)
_COMMON_RAM_TAIL = (
    _f("Goal_Velocity", 104, 4, "RW", 0, signed=True),
    _f("Profile_Acceleration", 108, 4, "RW", 0, 0, 32767),
    _f("Profile_Velocity", 112, 4, "RW", 0, 0, 32767),
    _f("Goal_Position", 116, 4, "RW", 0, signed=True),
    _f("Realtime_Tick", 120, 2, "R", 0),
    _f("Moving", 122, 1, "R", 0),
    _f("Moving_Status", 123, 1, "R", 0),
    _f("Present_PWM", 124, 2, "R", 0, signed=True),
)
_PRESENT_TAIL = (
    _f("Present_Velocity", 128, 4, "R", 0, signed=True),
    _f("Present_Position", 132, 4, "R", 0, signed=True),
    _f("Velocity_Trajectory", 136, 4, "R", 0, signed=True),
    _f("Position_Trajectory", 140, 4, "R", 0, signed=True),
    _f("Present_Input_Voltage", 144, 2, "R", 120),
    _f("Present_Temperature", 146, 1, "R", 30),
)


def _gains(vel_i: int, pos_d: int, pos_p: int) -> tuple[Field, ...]:
    return (
        _f("Velocity_I_Gain", 76, 2, "RW", vel_i, 0, 16383),
        _f("Velocity_P_Gain", 78, 2, "RW", 100, 0, 16383),
        _f("Position_D_Gain", 80, 2, "RW", pos_d, 0, 16383),
        _f("Position_I_Gain", 82, 2, "RW", 0, 0, 16383),
        _f("Position_P_Gain", 84, 2, "RW", pos_p, 0, 16383),
        _f("Feedforward_2nd_Gain", 88, 2, "RW", 0, 0, 16383),
        _f("Feedforward_1st_Gain", 90, 2, "RW", 0, 0, 16383),
        _f("Bus_Watchdog", 98, 1, "RW", 0, 0, 127),
        _f("Goal_PWM", 100, 2, "RW", 0, signed=True),
    )


#: XM430-W350 (model 1020): waist, shoulder, elbow of the RX150.
XM430_W350: dict[str, Field] = {
    f.name: f
    for f in (
        *_COMMON_EEPROM,
        _f("Temperature_Limit", 31, 1, "RW", 80, 0, 100),
        _f("Max_Voltage_Limit", 32, 2, "RW", 160, 95, 160),
        _f("Min_Voltage_Limit", 34, 2, "RW", 95, 95, 160),
        _f("PWM_Limit", 36, 2, "RW", 885, 0, 885),
        _f("Current_Limit", 38, 2, "RW", 1193, 0, 1193),
        _f("Acceleration_Limit", 40, 4, "RW", 32767, 0, 32767),
        _f("Velocity_Limit", 44, 4, "RW", 350, 0, 1023),
        _f("Max_Position_Limit", 48, 4, "RW", 4095, 0, 4095),
        _f("Min_Position_Limit", 52, 4, "RW", 0, 0, 4095),
        _f("Shutdown", 63, 1, "RW", 52),
        *_COMMON_RAM_HEAD,
        *_gains(1920, 0, 800),
        _f("Goal_Current", 102, 2, "RW", 0, signed=True),
        *_COMMON_RAM_TAIL,
        _f("Present_Current", 126, 2, "R", 0, signed=True),
        *_PRESENT_TAIL,
    )
}
#: XL430-W250 (model 1060): wrist_angle, wrist_rotate, gripper of the RX150.
XL430_W250: dict[str, Field] = {
    f.name: f
    for f in (
        *_COMMON_EEPROM,
        _f("Temperature_Limit", 31, 1, "RW", 72, 0, 100),
        _f("Max_Voltage_Limit", 32, 2, "RW", 140, 60, 140),
        _f("Min_Voltage_Limit", 34, 2, "RW", 60, 60, 140),
        _f("PWM_Limit", 36, 2, "RW", 885, 0, 885),
        _f("Velocity_Limit", 44, 4, "RW", 265, 0, 1023),
        _f("Max_Position_Limit", 48, 4, "RW", 4095, 0, 4095),
        _f("Min_Position_Limit", 52, 4, "RW", 0, 0, 4095),
        _f("Startup_Configuration", 60, 1, "RW", 0, 0, 3),
        _f("Shutdown", 63, 1, "RW", 52),
        *_COMMON_RAM_HEAD,
        *_gains(1000, 4000, 640),
        *_COMMON_RAM_TAIL,
        _f("Present_Load", 126, 2, "R", 0, signed=True),
        *_PRESENT_TAIL,
        _f("Backup_Ready", 147, 1, "R", 0),
    )
}
#: Model number -> model name.
MODEL_NAMES = {1020: "XM430-W350", 1060: "XL430-W250"}
#: Model number -> control table.
TABLES = {1020: XM430_W350, 1060: XL430_W250}
#: Operating Mode codes each model accepts.
MODEL_MODES = {1020: (0, 1, 3, 4, 5, 16), 1060: (1, 3, 4, 16)}
#: Baud Rate (8) value -> bits per second.
BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}  # fmt: skip
#: Operating Mode (11) value -> the Interbotix mode name.
OPERATING_MODES = {0: "current", 1: "velocity", 3: "position", 4: "ext_position",
                   5: "current_based_position", 16: "pwm"}  # fmt: skip
#: Interbotix mode name -> Operating Mode value.
MODE_CODES = {v: k for k, v in OPERATING_MODES.items()}
#: Drive Mode (10) bit 0: reverse the direction of rotation (positions mirrored about 2048).
DRIVE_REVERSE = 0x01
#: Drive Mode bit 2: time-based profile (Profile_Velocity / _Acceleration in ms).
DRIVE_TIME_PROFILE = 0x04
#: Encoder ticks per revolution; the tick that is 0 rad.
TICKS_PER_REV = 4096
CENTER_TICK = 2048
RAD_PER_TICK = 2.0 * math.pi / TICKS_PER_REV
#: rad/s per unit of Present/Goal Velocity and Velocity Limit (0.229 rev/min).
VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0
#: mA per unit of the XM430-W350's Present/Goal Current.
CURRENT_UNIT = 2.69
#: Percent of the maximum torque per unit of the XL430-W250's Present Load.
LOAD_UNIT = 0.1
#: Volts per unit of Present Input Voltage and the voltage limits.
VOLTAGE_UNIT = 0.1
#: Seconds per unit of Return Delay Time.
RETURN_DELAY_UNIT = 2e-6
#: rad/s^2 per unit of a velocity-based Profile Acceleration (214.577 rev/min^2).
ACCELERATION_UNIT = 214.577 * 2.0 * math.pi / 3600.0


def table(model_number: int) -> dict[str, Field]:
    """The control table of ``model_number`` (``KeyError`` names the known models)."""
    try:
        return TABLES[model_number]
    except KeyError:
        raise KeyError(
            f"model number {model_number} has no control table here; known: {MODEL_NAMES}"
        ) from None


def ticks_to_rad(ticks: int | float) -> float:
    """Present/Goal Position ticks -> radians (2048 is 0 rad; direction set by Drive Mode)."""
    return (ticks - CENTER_TICK) * RAD_PER_TICK


def rad_to_ticks(rad: float) -> int:
    """Radians -> the nearest Goal Position tick."""
    return int(round(rad / RAD_PER_TICK)) + CENTER_TICK
