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

from rx150_env.arm.servo_profile import ServoProfile, effective_accel_time, fraction_rows
from rx150_env.errors import ConfigError, check_keys, check_number

__all__ = [
    "ProfileSettings",
    "load_profile_settings",
    "ProfiledServos",
    "BatchProfiledServos",
    "INTERBOTIX_DEFAULT",
]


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


class BatchProfiledServos:
    """``ProfiledServos`` over N worlds: the first ``n`` servos of each world behind its own
    time-based profile, stepped one physics step at a time for all worlds together.

    Each world's profile state is a row of arrays, updated with the same float operations as
    ``ServoProfile`` (``fraction_rows``), on each world's own clock, so every world moves bit
    for bit as a single env with ``ProfiledServos`` would.

    Args:
        settings: Profile registers (shared by every world and joint).
        num_worlds: N.
        n: Number of leading actuators behind the profile (the arm joints).
    """

    def __init__(self, settings: ProfileSettings, num_worlds: int, n: int = 5) -> None:
        self.settings = settings
        self.n = n
        # As ServoProfile's registers: times below MIN_TIME count as 0, the ramp is capped.
        one = ServoProfile(np.zeros(n), settings.moving_time, settings.accel_time)
        self._move = one.moving_time.copy()
        self._accel = effective_accel_time(self._move, one.accel_time)
        shape = (num_worlds, n)
        self._q0, self._q1, self._d = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self._t0, self._T, self._ta = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self._end = np.full(num_worlds, -np.inf)

    @property
    def goal(self) -> NDArray[np.float64]:
        """(N, n) the goals last written, live (``ServoProfile.goal`` of every world)."""
        return self._q1

    def reset(self, ids: NDArray[np.intp], time: NDArray, ctrl: NDArray) -> None:
        """Worlds ``ids`` at rest on their reset targets ``ctrl[:, :n]`` at ``time``."""
        self._q0[ids] = self._q1[ids] = ctrl[:, : self.n]
        self._d[ids] = 0.0
        self._t0[ids] = time[:, None]
        self._T[ids] = self._ta[ids] = 0.0
        self._end[ids] = time

    def position(self, ids: NDArray[np.intp], time: NDArray) -> NDArray[np.float64]:
        """(n_ids, n) profile positions of the worlds ``ids`` at their times ``time``."""
        s = time[:, None] - self._t0[ids]
        q = self._q0[ids] + self._d[ids] * fraction_rows(s, self._T[ids], self._ta[ids])
        # A world whose every joint has arrived holds its goals exactly (ServoProfile).
        return np.where((time >= self._end[ids])[:, None], self._q1[ids], q)

    def set_goal(self, ids: NDArray[np.intp], time: NDArray, goal: NDArray) -> None:
        """Write new goals at ``time``: each joint starts a trapezoid from where it stands."""
        now = self.position(ids, time)
        self._q0[ids] = now
        self._q1[ids] = goal
        self._d[ids] = goal - now
        self._t0[ids] = time[:, None]
        self._T[ids] = self._move
        self._ta[ids] = self._accel
        self._end[ids] = np.max(self._t0[ids] + self._T[ids], axis=1)

    def step(
        self,
        physics: Any,
        ctrl: NDArray,
        ids: NDArray[np.intp],
        nstep: int,
    ) -> NDArray[np.bool_]:
        """Write ``ctrl`` (n_ids, nu) as the goals of the worlds ``ids`` now, then run
        ``nstep`` physics steps of ``physics`` (a ``BatchPhysics``) on the profiles, as
        ``ProfiledServos.step`` does for one world. Returns the worlds' soundness."""
        time = physics.time
        self.set_goal(ids, time[ids], ctrl[:, : self.n])
        physics.ctrl[ids, self.n :] = ctrl[:, self.n :]
        errors: dict[int, str] = {}
        live = ids
        for _ in range(nstep):
            physics.ctrl[live, : self.n] = self.position(live, time[live])
            physics.step(None, live, nstep=1)
            if physics.last_error:  # a world MuJoCo stopped steps no further
                errors.update(physics.last_error)
                live = live[~np.isin(live, list(physics.last_error))]
        physics.last_error = errors
        return physics.step_health(ids)
