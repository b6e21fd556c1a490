"""The Dynamixel time-based profile: what the servo itself does with a new goal position.

Interbotix arms run their servos with ``profile_type: time``: ``Profile_Velocity`` holds the whole
move time ``T`` and ``Profile_Acceleration`` the ramp time ``ta`` (both in ms on the servo). Each
new ``Goal_Position`` starts a trapezoid inside the servo, and the servo's PID tracks that
reference, not the raw goal. From ``q0`` to ``q1``, with ``ta = min(accel_time, T / 2)`` and
``d = q1 - q0``::

    0 <= s < ta          q = q0 + d s^2 / (2 ta (T - ta))
    ta <= s < T - ta     q = q0 + d (s - ta/2) / (T - ta)
    T - ta <= s <= T     q = q1 - d (T - s)^2 / (2 ta (T - ta))
    s > T                q = q1
    ta = 0: q = q0 + d s / T (constant velocity);   T = 0: a step to q1 (Profile_Velocity 0)

(``s`` = time since the goal was written.) This is ``rx150_env.arm.trajectory.trapezoidal_profile``
for one shared ``T``/``ta`` with ``0 < ta <= T/2``; here every joint has its own times, the two
degenerate cases of the registers (``T = 0``, ``ta = 0``) are allowed, and evaluation is cheap
enough for every physics step, so the math is vectorised per joint rather than reused.

A goal written while a joint is still moving starts a new trapezoid from the current *profile*
position with zero initial velocity (ROBOTIS calls mid-move re-targeting "velocity override" and
does not specify it exactly; restarting from the reference position is the model API.md §4 names).

Units are seconds here. The servo registers are integer milliseconds; that quantisation happens
in the simulated driver (``rx150_env.interbotix.sim.driver``), which converts its register
values to seconds before calling ``set_times``. Pure NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.errors import ConfigError

__all__ = [
    "ServoProfile",
    "time_based_profile",
    "effective_accel_time",
    "fraction_rows",
    "MIN_TIME",
]

FloatArray = NDArray[np.float64]
#: Times below this (s) count as 0: the registers hold whole milliseconds, and a subnormal
#: moving time would only overflow the ramp formulas.
MIN_TIME = 1e-6


def effective_accel_time(moving_time: ArrayLike, accel_time: ArrayLike) -> FloatArray:
    """The ramp time the servo uses: ``accel_time`` capped at half of ``moving_time``."""
    return np.minimum(np.asarray(accel_time, dtype=np.float64), 0.5 * np.asarray(moving_time))


def _times(value: ArrayLike, name: str, n: int) -> FloatArray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim > 1 or (a.ndim == 1 and a.shape[0] != n):
        raise ConfigError(f"{name} must be a scalar or have shape ({n},); got shape {a.shape}")
    if not np.isfinite(a).all() or (a < 0).any():
        raise ConfigError(f"{name} must be finite and >= 0 s; got {value!r}")
    return np.where(np.broadcast_to(a, (n,)) < MIN_TIME, 0.0, a).astype(np.float64)


def _fraction(s: FloatArray, T: FloatArray, ta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Fraction of the move done and its rate (1/s) at elapsed time ``s`` (arrays, broadcast)."""
    s = np.clip(s, 0.0, T)
    moving = T > 0.0
    Tm = np.where(moving, T, 1.0)
    ramp = ta > 0.0
    tam = np.where(ramp, ta, 1.0)
    cruise = Tm - ta
    den = tam * cruise
    rem = Tm - s
    f_ramp = np.where(
        s < ta,
        s * s / (2.0 * den),
        np.where(s < Tm - ta, (s - 0.5 * ta) / cruise, 1.0 - rem * rem / (2.0 * den)),
    )
    r_ramp = np.where(s < ta, s / den, np.where(s < Tm - ta, 1.0 / cruise, rem / den))
    frac = np.where(moving, np.where(ramp, f_ramp, s / Tm), 1.0)
    rate = np.where(moving & (s < Tm), np.where(ramp, r_ramp, 1.0 / Tm), 0.0)
    return frac, rate


def time_based_profile(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    elapsed: ArrayLike,
    moving_time: ArrayLike,
    accel_time: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Position and velocity of one time-based move (all arguments broadcast together).

    Args:
        q_start: Profile position when the goal was written.
        q_goal: The goal.
        elapsed: Time since the goal was written (s); negative times hold ``q_start``.
        moving_time: Profile_Velocity in seconds (``T``); 0 is a step to the goal.
        accel_time: Profile_Acceleration in seconds; capped at ``T / 2``; 0 is constant velocity.

    Returns:
        ``(q, qd)`` float64 arrays of the broadcast shape.
    """
    q0 = np.asarray(q_start, dtype=np.float64)
    q1 = np.asarray(q_goal, dtype=np.float64)
    s = np.asarray(elapsed, dtype=np.float64)
    T = np.asarray(moving_time, dtype=np.float64)
    T = np.where(T < MIN_TIME, 0.0, T)
    ta = effective_accel_time(T, accel_time)
    ta = np.where(ta < MIN_TIME, 0.0, ta)
    with np.errstate(all="ignore"):  # every branch is evaluated; only the chosen one counts
        frac, rate = _fraction(s, T, ta)
    before = s < 0.0
    d = q1 - q0
    q = np.where(before, q0, q0 + d * frac)
    qd = np.where(before, 0.0, d * rate)
    return q, qd


def _frac_scalar(s: float, T: float, ta: float) -> tuple[float, float]:
    """``_fraction`` for one joint on Python floats (the per-physics-step path)."""
    if T <= 0.0 or s >= T:
        return 1.0, 0.0
    if s <= 0.0:
        return 0.0, 0.0
    if ta <= 0.0:
        return s / T, 1.0 / T
    cruise = T - ta
    if s < ta:
        den = ta * cruise
        return s * s / (2.0 * den), s / den
    if s < cruise:
        return (s - 0.5 * ta) / cruise, 1.0 / cruise
    rem = T - s
    den = ta * cruise
    return 1.0 - rem * rem / (2.0 * den), rem / den


def fraction_rows(s: FloatArray, T: FloatArray, ta: FloatArray) -> FloatArray:
    """``_frac_scalar``'s fraction over arrays, with the same float operations per element.

    The batched servo profile uses it so that N worlds move bit for bit as N single
    ``ServoProfile.position`` calls (whose per-joint Python floats it reproduces).
    """
    with np.errstate(all="ignore"):  # every branch is evaluated; only the chosen one counts
        cruise = T - ta
        den = ta * cruise
        rem = T - s
        ramp = np.where(
            s < ta,
            s * s / (2.0 * den),
            np.where(s < cruise, (s - 0.5 * ta) / cruise, 1.0 - rem * rem / (2.0 * den)),
        )
        frac = np.where(ta <= 0.0, s / T, ramp)
        frac = np.where(s <= 0.0, 0.0, frac)
        return np.where((T <= 0.0) | (s >= T), 1.0, frac)


class ServoProfile:
    """Per-joint time-based profile state for N servos (the reference each servo's PID tracks).

    Args:
        position: (N,) initial positions; every joint starts at rest there.
        moving_time: Profile_Velocity per joint (s), scalar or (N,); 0 = step goals.
        accel_time: Profile_Acceleration per joint (s), scalar or (N,).

    The register values (``moving_time``, ``accel_time``) are latched by ``set_goal``: changing
    them does not alter a move already under way, as on the servo.
    """

    def __init__(
        self,
        position: ArrayLike,
        moving_time: float | ArrayLike = 2.0,
        accel_time: float | ArrayLike = 0.3,
    ) -> None:
        q = np.array(position, dtype=np.float64)
        if q.ndim != 1 or q.size == 0 or not np.isfinite(q).all():
            raise ConfigError(f"position must be a finite 1-D array of joints; got {position!r}")
        n = q.shape[0]
        self.n = n
        self.moving_time = _times(moving_time, "moving_time", n)
        self.accel_time = _times(accel_time, "accel_time", n)
        self._q0 = q.copy()
        self._q1 = q.copy()
        self._t0 = np.zeros(n)
        self._T = np.zeros(n)
        self._ta = np.zeros(n)
        self._sync()
        self._end = -np.inf  # after this time every joint holds its goal

    def _index(self, joints: int | Sequence[int] | ArrayLike | None) -> NDArray[np.intp]:
        if joints is None:
            return np.arange(self.n)
        idx = np.atleast_1d(np.asarray(joints))
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
            raise ConfigError(f"joints must be joint indices in [0, {self.n - 1}]; got {joints!r}")
        if idx.size and (idx.min() < 0 or idx.max() >= self.n):
            raise ConfigError(f"joints must be joint indices in [0, {self.n - 1}]; got {joints!r}")
        return idx.astype(np.intp)

    def set_times(
        self,
        joints: int | Sequence[int] | None,
        moving_time: float | ArrayLike,
        accel_time: float | ArrayLike,
    ) -> None:
        """Write the profile registers (s) of ``joints`` (None: all); running moves keep theirs."""
        idx = self._index(joints)
        self.moving_time[idx] = _times(moving_time, "moving_time", idx.size)
        self.accel_time[idx] = _times(accel_time, "accel_time", idx.size)

    def set_goal(self, t: float, joints: int | Sequence[int] | None, goal: ArrayLike) -> None:
        """Write new goals at time ``t``: each joint starts a trapezoid from its profile position.

        Args:
            t: Time the goal is written (s), on the same clock as ``position(t)``.
            joints: Joint indices (None: all N, in order).
            goal: One goal per index (or a scalar for all of them).
        """
        idx = self._index(joints)
        g = np.asarray(goal, dtype=np.float64)
        if g.ndim > 1 or (g.ndim == 1 and g.shape[0] != idx.size):
            raise ConfigError(f"goal must be a scalar or have {idx.size} values; got {goal!r}")
        if not np.isfinite(g).all():
            raise ConfigError(f"goal must be finite; got {goal!r}")
        now = self.position(t)
        self._q0[idx] = now[idx]
        self._q1[idx] = g
        self._t0[idx] = t
        T = self.moving_time[idx]
        self._T[idx] = T
        self._ta[idx] = effective_accel_time(T, self.accel_time[idx])
        self._sync()

    def _sync(self) -> None:
        self._end = float(np.max(self._t0 + self._T))
        # Python floats for the per-step evaluation (numpy scalar access costs more than math).
        self._state = list(
            zip(
                self._q0.tolist(),
                (self._q1 - self._q0).tolist(),
                self._t0.tolist(),
                self._T.tolist(),
                self._ta.tolist(),
                strict=True,
            )
        )
        timing = {(t0, T, ta) for _, _, t0, T, ta in self._state}
        self._shared = next(iter(timing)) if len(timing) == 1 else None

    def hold(self, t: float, joints: int | Sequence[int] | None, position: ArrayLike) -> None:
        """Put ``joints`` at rest at ``position`` (torque-on or reboot adopts the present angle)."""
        idx = self._index(joints)
        p = np.broadcast_to(np.asarray(position, dtype=np.float64), (idx.size,))
        self._q0[idx] = p
        self._q1[idx] = p
        self._t0[idx] = t
        self._T[idx] = 0.0
        self._ta[idx] = 0.0
        self._sync()

    @property
    def goal(self) -> FloatArray:
        """(N,) the goals last written (where each joint comes to rest)."""
        return self._q1.copy()

    @property
    def end_time(self) -> float:
        """Time after which every joint holds its goal (``-inf`` before any move)."""
        return self._end

    def peak_speed(self, joints: int | Sequence[int] | None = None) -> FloatArray:
        """Peak speed (rad/s) of the moves last written to ``joints`` (None: all), from rest:
        ``|d| / (T - ta)``; ``inf`` for a step (``T = 0``) that moves, 0 where nothing moves."""
        idx = self._index(joints)
        d = np.abs(self._q1[idx] - self._q0[idx])
        T, ta = self._T[idx], self._ta[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.where(T > 0.0, d / (T - ta), np.inf)
        return np.where(d > 0.0, v, 0.0)

    def moving(self, t: float) -> bool:
        """Whether any joint's profile is still under way at time ``t``."""
        return t < self._end

    def position(self, t: float) -> FloatArray:
        """(N,) profile positions of all joints at time ``t`` (s)."""
        if t >= self._end:
            return self._q1.copy()
        return np.array(
            [q0 + d * _frac_scalar(t - t0, T, ta)[0] for q0, d, t0, T, ta in self._state]
        )

    def positions(self, times: ArrayLike) -> FloatArray:
        """(K, N) profile positions at K times at once, with the goals written so far.

        The vectorised ``position``: for a block of times between two goals (replay evaluates
        the whole step grid this way). A time before a joint's last goal counts as the moment
        it was written, as ``position`` reads it.
        """
        t = np.asarray(times, dtype=np.float64).reshape(-1, 1)
        elapsed = np.maximum(t - self._t0, 0.0)
        return time_based_profile(self._q0, self._q1, elapsed, self._T, self._ta)[0]

    def position_list(self, t: float) -> list[float]:
        """``position(t)`` as a Python list (the simulated driver's per-step path)."""
        if self._shared is not None:  # one group goal: one fraction for every joint
            t0, T, ta = self._shared
            f = _frac_scalar(t - t0, T, ta)[0]
            return [q0 + d * f for q0, d, _, _, _ in self._state]
        return [q0 + d * _frac_scalar(t - t0, T, ta)[0] for q0, d, t0, T, ta in self._state]

    def velocity(self, t: float) -> FloatArray:
        """(N,) profile velocities (rad/s) at time ``t``."""
        if t >= self._end:
            return np.zeros(self.n)
        return np.array([d * _frac_scalar(t - t0, T, ta)[1] for _, d, t0, T, ta in self._state])
