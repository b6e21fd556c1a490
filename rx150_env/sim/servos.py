"""The servo-faithful option: the Dynamixel time-based profile between a command and the servo.

On the real arm a new goal position does not reach the servo's position loop as a step: the
servo plans a trapezoid from where its profile stands to the goal (``Profile_Velocity`` = move
time, ``Profile_Acceleration`` = ramp time, Interbotix's ``profile_type: time``) and its loop
tracks that. ``ProfiledServos`` runs the same profile model as the Interbotix mirror
(``rx150_env.arm.servo_profile.ServoProfile``) inside the physics steps: each control step writes
the commanded arm targets as new goals, and every 2 ms physics step feeds the MuJoCo position
servos the profile's current position. The gripper is commanded directly (Interbotix drives it
in PWM mode, without a position profile).

A goal written every control step restarts the trapezoid each time, at rest: with the SDK's
default 2 s move time a 50 Hz stream of goals barely moves the arm, as on the real servos.
Streaming commands want a move time near the control period (``{"moving_time": 0.1,
"accel_time": 0.05}`` say); ``"interbotix"`` is the SDK's default (2 s, 0.3 s ramps).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.servo_profile import ServoProfile
from rx150_env.errors import ConfigError, check_keys, check_number

__all__ = ["ProfileSettings", "load_profile_settings", "ProfiledServos", "INTERBOTIX_DEFAULT"]


@dataclass(frozen=True)
class ProfileSettings:
    """The time-based profile registers, in seconds, shared by the arm joints.

    Attributes:
        moving_time: Whole move time (``Profile_Velocity``); 0 makes every goal a step.
        accel_time: Ramp time (``Profile_Acceleration``), capped by the servo at half the move.
    """

    moving_time: float
    accel_time: float

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "moving_time", check_number(self.moving_time, "moving_time", 0.0, 10.0, unit="s")
        )
        object.__setattr__(
            self, "accel_time", check_number(self.accel_time, "accel_time", 0.0, 10.0, unit="s")
        )


#: Interbotix SDK defaults (``set_trajectory_time(moving_time=2.0, accel_time=0.3)``).
INTERBOTIX_DEFAULT = ProfileSettings(2.0, 0.3)


def load_profile_settings(spec: Any) -> ProfileSettings | None:
    """Resolve the ``servo_profile=`` keyword.

    Args:
        spec: ``None`` (off: step targets, today's envs), ``"interbotix"`` (the SDK default),
            a ``ProfileSettings``, or a mapping with ``moving_time`` and ``accel_time`` (s).

    Raises:
        ConfigError: anything else, an unknown key, or a time outside [0, 10] s.
    """
    if spec is None or isinstance(spec, ProfileSettings):
        return spec
    if isinstance(spec, str) and spec == "interbotix":
        return INTERBOTIX_DEFAULT
    if isinstance(spec, Mapping):
        check_keys(spec, ("moving_time", "accel_time"), "servo_profile")
        for key in ("moving_time", "accel_time"):
            if key not in spec:
                raise ConfigError(f"servo_profile needs {key!r} (s, in [0, 10])")
        return ProfileSettings(spec["moving_time"], spec["accel_time"])
    raise ConfigError(
        "servo_profile must be None, 'interbotix' or a mapping with moving_time and accel_time; "
        f"got {spec!r}"
    )


class ProfiledServos:
    """Steps the physics with the first ``n`` servos fed through a time-based profile.

    Args:
        settings: Profile registers.
        n: Number of leading actuators behind the profile (the arm joints).
    """

    def __init__(self, settings: ProfileSettings, n: int = 5) -> None:
        self.settings = settings
        self.n = n
        self.profile = ServoProfile(np.zeros(n), settings.moving_time, settings.accel_time)

    def reset(self, data: mujoco.MjData) -> None:
        """Start at rest on the reset targets ``data.ctrl[:n]`` (torque-on adopts the pose)."""
        self.profile.hold(float(data.time), None, data.ctrl[: self.n])

    def step(self, model: mujoco.MjModel, data: mujoco.MjData, ctrl: NDArray, nstep: int) -> None:
        """Write ``ctrl[:n]`` as new goals now, then run ``nstep`` physics steps on the profile."""
        p = self.profile
        p.set_goal(float(data.time), None, ctrl[: self.n])
        data.ctrl[self.n :] = ctrl[self.n :]
        for k in range(nstep):
            if not p.moving(float(data.time)):
                # Every joint holds its goal: the rest of the control step is plain stepping.
                data.ctrl[: self.n] = p.goal
                mujoco.mj_step(model, data, nstep=nstep - k)
                return
            data.ctrl[: self.n] = p.position(float(data.time))
            mujoco.mj_step(model, data)
