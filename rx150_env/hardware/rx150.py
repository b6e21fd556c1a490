"""The RX150's servos: IDs, models and the motor config the Interbotix driver writes.

Transcribed from Interbotix/interbotix_ros_manipulators ``interbotix_xsarm_control/config/
rx150.yaml`` and ``modes.yaml`` (rolling @ 04a3506c, identical on main; FACTS.md §4): six
servos on one bus, no shadow or sister servos (the RX150 has a single shoulder servo, unlike
the RX200 and WX250s), every one at Baud_Rate 3 (1 Mbps), Return_Delay_Time 0,
Velocity_Limit 131 (30 rev/min = pi rad/s) and Secondary_ID 255; Drive_Mode 1 (reverse) on the
shoulder, elbow and wrist_angle. The arm group runs in position mode with the time-based
profile (2000 ms moves, 300 ms ramps), the gripper in PWM mode; both torqued on.

Joint angles are the robot's convention (the URDF's, MuJoCo's qpos, the Interbotix API's):
with the motor config's drive modes written, ``q = (ticks - 2048) * 2 pi / 4096`` on every
servo; the reverse bit is what makes the three pitch joints agree with the URDF's axes. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, ARM_JOINT_NAMES, NUM_ARM_JOINTS
from rx150_env.hardware.control_table import ticks_to_rad

__all__ = [
    "Motor",
    "MOTORS",
    "JOINT_NAMES",
    "MOTOR_REGISTERS",
    "ARM_MODE",
    "GRIPPER_MODE",
    "SLEEP_POSITIONS",
    "joint_limits",
]

#: The six servos in the motor config's ``joint_order``.
JOINT_NAMES = (*ARM_JOINT_NAMES, "gripper")


@dataclass(frozen=True)
class Motor:
    """One servo of the arm as the motor config describes it."""

    name: str
    id: int
    model_number: int
    drive_mode: int
    min_position: int
    max_position: int
    baud_rate: int = 3
    return_delay_time: int = 0
    velocity_limit: int = 131
    secondary_id: int = 255


MOTORS = (
    Motor("waist", 1, 1020, 0, 0, 4095),
    Motor("shoulder", 2, 1020, 1, 841, 3185),
    Motor("elbow", 3, 1020, 1, 887, 3129),
    Motor("wrist_angle", 4, 1060, 1, 910, 3447),
    Motor("wrist_rotate", 5, 1060, 0, 0, 4095),
    Motor("gripper", 6, 1060, 0, 0, 4095),
)

#: Motor-config registers written at start-up (with torque off), in the driver's order.
MOTOR_REGISTERS = (
    ("Baud_Rate", "baud_rate"),
    ("Return_Delay_Time", "return_delay_time"),
    ("Drive_Mode", "drive_mode"),
    ("Velocity_Limit", "velocity_limit"),
    ("Min_Position_Limit", "min_position"),
    ("Max_Position_Limit", "max_position"),
    ("Secondary_ID", "secondary_id"),
)


@dataclass(frozen=True)
class Mode:
    """``modes.yaml`` for a group or a single motor."""

    operating_mode: str
    profile_type: str = "velocity"
    profile_velocity: int = 0
    profile_acceleration: int = 0
    torque_enable: bool = True


ARM_MODE = Mode("position", "time", 2000, 300)
GRIPPER_MODE = Mode("pwm")
#: The motor config's ``sleep_positions`` (rad), gripper included.
SLEEP_POSITIONS = (0.0, -1.80, 1.55, 0.8, 0.0, 0.0)


def joint_limits() -> np.ndarray:
    """Goal limits (rad), shape (5, 2): the URDF's joint limits within the servos' own
    Min/Max_Position_Limit (a goal outside either is refused before it is sent)."""
    ticks = np.array([[ticks_to_rad(m.min_position), ticks_to_rad(m.max_position)]
                      for m in MOTORS[:NUM_ARM_JOINTS]])  # fmt: skip
    return np.stack(
        [
            np.maximum(ARM_JOINT_LIMITS[:, 0], ticks[:, 0]),
            np.minimum(ARM_JOINT_LIMITS[:, 1], ticks[:, 1]),
        ],
        axis=1,
    )
