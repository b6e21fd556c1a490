"""``RX150FollowerConfig``: LeRobot's ``--robot.type=rx150_follower`` and its options."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lerobot.cameras import CameraConfig
from lerobot.robots.config import RobotConfig

from rx150_env.errors import ConfigError, check_number
from rx150_env.hardware import control_table as ct
from rx150_env.hardware.driver import DEFAULT_BAUDRATE, DEFAULT_LATENCY_MS
from rx150_env.hardware.rx150 import JOINT_NAMES

__all__ = ["RX150FollowerConfig", "ROBOT_TYPE"]

#: The ``--robot.type`` this plugin registers.
ROBOT_TYPE = "rx150_follower"


@RobotConfig.register_subclass(ROBOT_TYPE)
@dataclass(kw_only=True)
class RX150FollowerConfig(RobotConfig):
    """The real RX150 (or a simulated servo chain) on one U2D2 port.

    Attributes:
        port: Serial port of the U2D2 (``/dev/ttyUSB0``, ``/dev/ttyDXL``; a simulated chain's
            ``/dev/pts/N``).
        baudrate: Bus speed (bps); the Interbotix motor config's is 1 Mbps.
        latency_ms: The port's latency the reply timeouts allow for: 16 ms (the SDK's, a U2D2
            at its FTDI default) is what real hardware needs; a simulated chain on a loaded
            machine needs ``rx150_env.hardware.chain_sim.SIM_LATENCY_MS`` (250).
        velocity_limit: Fastest joint speed a goal may ask for (rad/s); goals are clipped to it
            (``send_action`` returns the clipped goal); the driver's own limit, not written
            to the servos' Velocity_Limit (which stays the motor config's 131 = pi rad/s).
        moving_time: Duration of the servos' time-based profile for each goal (s): each action
            restarts a move of this length from where the joint is. The simulator's envs have
            no profile; 50 ms (2.5 periods at their 50 Hz) follows their targets closely.
        accel_time: The profile's ramp time (s), at most half of ``moving_time``; 0 (no ramp)
            by default, as a stream of goals at the control rate makes the ramps itself.
        max_relative_target: LeRobot's per-action cap on ``|goal - present|`` (rad for the
            arm, m for the gripper's finger): one number for the five arm joints, or a mapping
            ``joint -> cap`` (any of the six joints); none by default.
        gripper_pwm: Largest PWM the gripper gets (0-885; the Interbotix API's default
            ``gripper_pressure`` 0.5 is 250); it runs in PWM mode, as Interbotix runs it.
        gripper_gain: PWM per metre of finger error: the gripper's PWM is
            ``clip(gripper_gain * (target - finger), +-gripper_pwm)``, a force-limited finger
            servo like the simulator's (full PWM at 2 mm with the defaults).
        cameras: LeRobot cameras observed beside the joints (none by default).
    """

    port: str
    baudrate: int = DEFAULT_BAUDRATE
    latency_ms: float = DEFAULT_LATENCY_MS
    velocity_limit: float = math.pi
    moving_time: float = 0.05
    accel_time: float = 0.0
    max_relative_target: float | dict[str, float] | None = None
    gripper_pwm: float = 250.0
    gripper_gain: float = 125_000.0
    cameras: dict[str, CameraConfig] = field(default_factory=dict)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.port, str) or not self.port:
            raise ConfigError(f"port must be a serial port path; got {self.port!r}")
        if self.baudrate not in ct.BAUD_RATES.values():
            raise ConfigError(
                f"baudrate must be one of {sorted(ct.BAUD_RATES.values())}; got {self.baudrate!r}"
            )
        check_number(self.latency_ms, "latency_ms", 0.0, 10_000.0, unit="ms")
        check_number(self.velocity_limit, "velocity_limit", 0.0, 1023 * ct.VELOCITY_UNIT,
                     low_open=True, unit="rad/s")  # fmt: skip
        # A profile of at least one millisecond: with none (0) the servos move at their own
        # top speed and velocity_limit could not hold.
        check_number(self.moving_time, "moving_time", 0.001, 32.767, unit="s")
        check_number(self.accel_time, "accel_time", 0.0, self.moving_time / 2, unit="s")
        check_number(self.gripper_pwm, "gripper_pwm", 0.0, 885.0)
        check_number(self.gripper_gain, "gripper_gain", 0.0, 1e7, unit="PWM/m")
        cap = self.max_relative_target
        if isinstance(cap, dict):
            for joint, value in cap.items():
                if joint not in JOINT_NAMES:
                    raise ConfigError(
                        f"max_relative_target joint must be one of {JOINT_NAMES}; got {joint!r}"
                    )
                check_number(value, f"max_relative_target[{joint}]", 0.0, 10.0, low_open=True)
        elif cap is not None:
            check_number(cap, "max_relative_target", 0.0, 10.0, low_open=True, unit="rad")
