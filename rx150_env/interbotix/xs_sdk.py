"""The ``xs_sdk`` node's contract: what every driver behind the Interbotix API mirror answers.

The simulated driver (``rx150_env.interbotix.sim.driver.SimulatedXSDriver``, MuJoCo) and the
real bus driver (``rx150_env.hardware.xs_driver.HardwareXSDriver``, ``dynamixel_sdk``) both
take their names, modes and service answers from here: the motor and joint-state order, the
sleep positions, the operating modes each motor may run, how a command addresses its motors,
the trajectory point check and the ``get_robot_info`` answer.

Pure: NumPy and ``rx150_env.arm`` only (no MuJoCo, no modern_robotics, no mirror), so the real
bus path (``rx150 hw``, ``rx150 run-script --hardware``) imports it without the simulator
(``tests/test_layering.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from rx150_env.arm.kinematics import (
    ARM_JOINT_LIMITS,
    ARM_JOINT_NAMES,
    FINGER_LIMITS,
    NUM_ARM_JOINTS,
    horn_to_finger,
)
from rx150_env.errors import ConfigError

__all__ = [
    "MOTOR_NAMES",
    "JOINT_STATE_NAMES",
    "SLEEP_POSITIONS",
    "ALL_MODES",
    "ARM_MODES",
    "GRIPPER_MODES",
    "motor_indices",
    "trajectory_times",
    "robot_info",
]

#: Motors in the motor config's ``joint_order``.
MOTOR_NAMES = (*ARM_JOINT_NAMES, "gripper")
#: Order of the published joint states: the motors, then the two fingers.
JOINT_STATE_NAMES = (*MOTOR_NAMES, "left_finger", "right_finger")
#: The driver's sleep positions (motor config ``sleep_positions``, arm part).
SLEEP_POSITIONS = (0.0, -1.80, 1.55, 0.8, 0.0)
#: Every operating mode of the real driver (``OperatingModes.srv``).
ALL_MODES = (
    "position",
    "ext_position",
    "velocity",
    "current",
    "current_based_position",
    "pwm",
    "linear_position",
)
#: The modes an arm joint may run, and the gripper's.
ARM_MODES = ("position", "ext_position", "current_based_position", "velocity", "pwm", "current")
GRIPPER_MODES = ("pwm", "position", "linear_position")


def motor_indices(cmd_type: str, name: str, names: Sequence[str]) -> list[int]:
    """The motors an xs_sdk command addresses: group ``arm`` (five) or ``all`` (six), or one
    ``single`` joint of ``names`` (the simulated and the hardware driver both resolve them here).

    Raises:
        ConfigError: an unknown command type, group or joint name.
    """
    if cmd_type == "group":
        if name not in ("arm", "all"):
            raise ConfigError(f"group name must be one of ('arm', 'all'); got {name!r}")
        arm = NUM_ARM_JOINTS
        return list(range(arm)) if name == "arm" else list(range(arm + 1))
    if cmd_type == "single":
        if name not in names:
            raise ConfigError(f"single joint name must be one of {tuple(names)}; got {name!r}")
        return [list(names).index(name)]
    raise ConfigError(f"cmd_type must be one of ('group', 'single'); got {cmd_type!r}")


def trajectory_times(points: Sequence[tuple[float, Any]]) -> list[float]:
    """The ``time_from_start`` of each ``(time, values)`` trajectory point, checked: finite,
    >= 0 and non-decreasing (the simulated and the hardware driver both refuse the rest).

    Raises:
        ConfigError: naming the first bad point.
    """
    last = -math.inf
    times = []
    for k, (tp, _) in enumerate(points):
        tp = float(tp)
        if not math.isfinite(tp) or tp < last or tp < 0:
            raise ConfigError(
                f"trajectory point {k}: time_from_start must be >= 0 and non-decreasing; got {tp}"
            )
        times.append(tp)
        last = tp
    return times


def robot_info(motors: list[int], modes: list[str], name: str) -> dict:
    """The ``get_robot_info`` service's answer for ``motors`` (indices into ``MOTOR_NAMES``) of
    an RX150 whose motors run ``modes``, as a dict of its response fields (shared by every
    driver behind the mirror: the simulated one and ``rx150_env.hardware.xs_driver``)."""
    arm = NUM_ARM_JOINTS
    if motors == [arm]:
        # The gripper query answers for the left finger, as the real driver does.
        return {
            "mode": modes[arm],
            "profile_type": "velocity",
            "joint_names": ["left_finger"],
            "joint_ids": [arm + 1],
            "joint_lower_limits": [FINGER_LIMITS[0]],
            "joint_upper_limits": [FINGER_LIMITS[1]],
            "joint_velocity_limits": [1.0],
            "joint_sleep_positions": [horn_to_finger(0.0)],
            "joint_state_indices": [JOINT_STATE_NAMES.index("left_finger")],
            "num_joints": 1,
            "name": ["gripper"],
        }
    lo = [float(np.float32(ARM_JOINT_LIMITS[i, 0])) if i < arm else -math.pi for i in motors]
    hi = [float(np.float32(ARM_JOINT_LIMITS[i, 1])) if i < arm else math.pi for i in motors]
    return {
        "mode": modes[motors[0]],
        "profile_type": "time",
        "joint_names": [MOTOR_NAMES[i] for i in motors],
        "joint_ids": [i + 1 for i in motors],
        "joint_lower_limits": lo,
        "joint_upper_limits": hi,
        "joint_velocity_limits": [float(np.float32(math.pi))] * len(motors),
        "joint_sleep_positions": [
            float(np.float32(SLEEP_POSITIONS[i])) if i < arm else 0.0 for i in motors
        ],
        "joint_state_indices": list(motors),
        "num_joints": len(motors),
        "name": [name],
    }
