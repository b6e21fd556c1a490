"""One check of limits and speed for every goal that reaches the RX150's bus.

Every route from a script or a caller to the servos goes through a ``GoalCheck``: position
goals (single, group, trajectory points), the time-based profile a goal moves with, PWM,
current and velocity goals, and register writes by name. A goal that breaks a limit is refused
with a one-line ``ConfigError`` naming the joint, the value and the allowed range before any
byte is sent; a goal with no profile (``moving_time`` 0: Profile_Velocity 0 is a step at the
motor's full speed) is capped: the goal gets the shortest time-based profile that keeps it
within ``velocity_limit``, and the cap is reported (``GoalCheck.capped``).

The driver's ``velocity_limit`` is the driver's own: it is not the servos' EEPROM
Velocity_Limit (which the motor config sets to 131 = pi rad/s and ``rx150 hw check`` verifies).

Pure: no port, no SDK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rx150_env.errors import ConfigError, check_number
from rx150_env.hardware import control_table as ct

__all__ = [
    "GoalCheck",
    "Cap",
    "MAX_VELOCITY_LIMIT",
    "check_velocity_limit",
    "REFUSED_BY_NAME",
    "GOAL_LIMITS",
    "fits",
    "velocity_profile",
]

#: The highest ``velocity_limit`` a driver accepts (rad/s): the register's 1023 units.
MAX_VELOCITY_LIMIT = 1023 * ct.VELOCITY_UNIT
#: Registers a write by name may not change: they move a servo off the bus (its ID, its baud
#: rate: a rate change must move all servos or none); ``rx150 hw restore`` sets them.
REFUSED_BY_NAME = {
    "ID": "renumbers the servo: the driver would lose it (rx150 hw restore sets the IDs)",
    "Baud_Rate": "moves one servo off the bus (a rate change moves all servos or none: "
    "rx150 hw restore sets the rate)",
}
#: Goal registers -> (the limit register that bounds them, its motor-config value).
GOAL_LIMITS = {"Goal_PWM": ("PWM_Limit", 885), "Goal_Current": ("Current_Limit", 1193)}


def check_velocity_limit(value: float, name: str = "velocity_limit") -> float:
    """``value`` as a float in (0, ``MAX_VELOCITY_LIMIT``] rad/s, or a one-line ``ConfigError``."""
    return float(check_number(value, name, 0.0, MAX_VELOCITY_LIMIT, low_open=True, unit="rad/s"))


def fits(field: ct.Field, value: int) -> None:
    """Refuse a value the register cannot hold (its size and sign) or outside its range."""
    bits = 8 * field.size
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if field.signed else (0, (1 << bits) - 1)
    if field.low is not None:
        lo = max(lo, field.low)
    if field.high is not None:
        hi = min(hi, field.high)
    if not lo <= value <= hi:
        raise ConfigError(
            f"value of register {field.name} must be in [{lo}, {hi}]; got {value} "
            "(refused: nothing was sent)"
        )


@dataclass(frozen=True)
class Cap:
    """A goal with no profile, given one so that it stays within the velocity limit.

    Attributes:
        joint: The joint.
        distance: How far the goal is (rad).
        moving_time: The profile it was given (s, whole ms); no ramps.
    """

    joint: str
    distance: float
    moving_time: float


class GoalCheck:
    """Limits and speed of the RX150's goals.

    Args:
        joint_names: The five arm joints, in order.
        limits: Position limits (rad), shape (5, 2).
        velocity_limit: Fastest a position goal's profile may move a joint (rad/s).
    """

    def __init__(self, joint_names: tuple[str, ...], limits: np.ndarray,
                 velocity_limit: float) -> None:  # fmt: skip
        self.joint_names = tuple(joint_names)
        self.limits = np.asarray(limits, dtype=float)
        self.velocity_limit = check_velocity_limit(velocity_limit)
        #: Per joint: the capped goals so far (count, longest distance, longest profile).
        self.capped: dict[str, tuple[int, float, float]] = {}

    def _index(self, joint: str) -> int:
        if joint not in self.joint_names:
            raise ConfigError(f"goal joint must be one of {self.joint_names}; got {joint!r}")
        return self.joint_names.index(joint)

    def position(self, joint: str, value: float) -> float:
        """A position goal (rad) within the joint limits, as a float."""
        i = self._index(joint)
        lo, hi = self.limits[i]
        try:
            q = float(value)
        except (TypeError, ValueError):
            q = math.nan
        if not (math.isfinite(q) and lo <= q <= hi):
            raise ConfigError(
                f"goal of joint {joint} must be in [{lo:.4f}, {hi:.4f}] rad; got {value!r} "
                "(refused: nothing was sent)"
            )
        return q

    def speed(self, joint: str, goal: float, start: float, moving_time: float,
              accel_time: float, period: float | None = None) -> Cap | None:  # fmt: skip
        """Refuse a goal whose time-based profile moves faster than ``velocity_limit``.

        The profile covers ``|goal - start|`` in ``moving_time`` with ``accel_time`` ramps
        (at most half of it): its top speed is the distance over ``moving_time - accel_time``.
        ``period``: for a trajectory point, the time since the previous point; a point that
        comes before the previous move ends is reached at the points' own rate.

        Returns:
            None, or the ``Cap`` of a goal with no profile (``moving_time`` 0), whose
            ``moving_time`` the caller must write before the goal.
        """
        distance = abs(goal - start)
        if moving_time <= 0.0:
            if distance <= 0.0:
                return None
            ms = max(1, math.ceil(distance / self.velocity_limit * 1000.0 - 1e-9))
            n, d, t = self.capped.get(joint, (0, 0.0, 0.0))
            self.capped[joint] = (n + 1, max(d, distance), max(t, ms / 1000.0))
            return Cap(joint, distance, ms / 1000.0)
        ramp = min(accel_time, moving_time / 2.0)
        span = moving_time - ramp
        if period is not None and period > 0.0:
            span = min(span, period)
        elif period is not None:  # two points at the same time: a step
            span = 0.0
        need = distance / span if span > 0.0 else math.inf
        if need > self.velocity_limit + 1e-9:
            what = f"{moving_time:g} s ({ramp:g} s ramps)"
            if period is not None and period < moving_time - ramp:
                what += f", {period:g} s after the previous point"
            raise ConfigError(
                f"goal of joint {joint} ({goal:.4f} rad from {start:.4f}) in {what} needs "
                f"{need:.3f} rad/s, above velocity_limit {self.velocity_limit:.3f} rad/s "
                "(refused: nothing was sent)"
            )
        return None

    def trajectory(self, joints: list[str], start: dict[str, float],
                   points: list[tuple[float, list[float]]], moving_time: np.ndarray,
                   accel_time: np.ndarray) -> None:  # fmt: skip
        """Check a trajectory: each point's limits, and its speed from the point before it
        (the first from ``start``, the joints' present goals). ``points``: ``(time, values)``
        with times from the trajectory's start; the profile times are per arm joint."""
        prev = dict(start)
        prev_t = 0.0
        for k, (t, values) in enumerate(points):
            for joint, v in zip(joints, values, strict=True):
                i = self._index(joint)
                try:
                    q = self.position(joint, v)
                    self.speed(joint, q, prev[joint], float(moving_time[i]),
                               float(accel_time[i]), t - prev_t if k else None)  # fmt: skip
                except ConfigError as exc:
                    raise ConfigError(f"trajectory point {k} (t = {t:g} s): {exc}") from None
                prev[joint] = q
            prev_t = t

    def report(self) -> str | None:
        """One line naming the joints whose goals were capped (None if none)."""
        if not self.capped:
            return None
        parts = [
            f"{j} ({n} goal(s), up to {d:.3f} rad given {t * 1000:.0f} ms)"
            for j, (n, d, t) in self.capped.items()
        ]
        return (
            f"goals with moving_time 0 (a step at the motor's full speed) were given the "
            f"shortest profile within velocity_limit {self.velocity_limit:.3f} rad/s: "
            + ", ".join(parts)
        )

    def register(self, name: str, field: ct.Field, value: int) -> int:
        """A write by name: the register's own range, no renumbering or rate change, and goal
        registers within their limits (PWM, current; velocity within ``velocity_limit``)."""
        if name in REFUSED_BY_NAME:
            raise ConfigError(f"a write of register {name} is refused: it {REFUSED_BY_NAME[name]}")
        if not field.writable:
            raise ConfigError(f"register {name} is read-only")
        if name in GOAL_LIMITS:
            limit_name, limit = GOAL_LIMITS[name]
            if abs(value) > limit:
                raise ConfigError(
                    f"value of register {name} must be in [{-limit}, {limit}] ({limit_name} of "
                    f"the motor config); got {value} (refused: nothing was sent)"
                )
        if name == "Goal_Velocity":
            limit = math.floor(self.velocity_limit / ct.VELOCITY_UNIT)
            if abs(value) > limit:
                raise ConfigError(
                    f"value of register Goal_Velocity must be in [{-limit}, {limit}] "
                    f"(velocity_limit {self.velocity_limit:.3f} rad/s in 0.229 rev/min units); "
                    f"got {value} (refused: nothing was sent)"
                )
        fits(field, value)
        return int(value)


def velocity_profile(check: GoalCheck, joint: str, value: int) -> tuple[int, str | None]:
    """Profile_Velocity of a velocity-based profile (0.229 rev/min units; 0 is unlimited):
    capped at ``velocity_limit``. Returns the value to write and a note if it was capped."""
    limit = max(1, math.floor(check.velocity_limit / ct.VELOCITY_UNIT))
    if 0 < value <= limit:
        return int(value), None
    return limit, (
        f"joint {joint}: Profile_Velocity {value} of a velocity-based profile "
        f"({'unlimited' if value == 0 else f'{value * ct.VELOCITY_UNIT:.3f} rad/s'}) capped at "
        f"{limit} (velocity_limit {check.velocity_limit:.3f} rad/s)"
    )
