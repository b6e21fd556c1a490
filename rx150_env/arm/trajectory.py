"""Reference trajectories (Cartesian mission paths or joint-space moves), in pure NumPy.

Three generators, all returning ``(q, qd, qdd)`` as float64 arrays:

* :func:`cubic_polytraj` / :class:`CubicTrajectory`: a port of MATLAB's
  ``cubicpolytraj(wayPoints, timePoints, tSamples, 'VelocityBoundaryCondition', V)``. One cubic
  Hermite per segment matches position and velocity at both of its ends.
* :func:`quintic_polytraj` / :class:`QuinticTrajectory`: a port of MATLAB's ``quinticpolytraj``;
  one quintic per segment matches position, velocity and acceleration at both ends.
* :func:`trapezoidal_profile`: the Dynamixel / Interbotix "time-based profile" (accelerate,
  cruise, decelerate; every joint starts and ends together).

Layout is Python's, not MATLAB's: waypoints are ``(P, D)`` (one row per time point), samples
come back ``(M, D)``. Sample conventions follow MATLAB's: before the first time point the first
waypoint is held, strictly after the last one the last waypoint is held, both with zero velocity
and acceleration; at an interior time point the right-hand segment's values are returned; at
exactly the last time point the given end velocity and the last segment's end acceleration.

No MuJoCo, Gymnasium or SciPy import: environments, scripts and log tools all share this module.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CubicTrajectory",
    "QuinticTrajectory",
    "cubic_polytraj",
    "quintic_polytraj",
    "trapezoidal_profile",
]

FloatArray = NDArray[np.float64]
TrajectorySample = tuple[FloatArray, FloatArray, FloatArray]


def _as_float_array(value: ArrayLike, name: str) -> FloatArray:
    """Copy ``value`` to a float64 array, with a ValueError naming ``name`` if it can't be."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def _as_samples(t: ArrayLike) -> FloatArray:
    """Validate sample times: a finite scalar or 1-D array."""
    arr = _as_float_array(t, "t")
    if arr.ndim > 1:
        raise ValueError(f"t must be a scalar or 1-D array, got shape {arr.shape}")
    return arr


def _validate_waypoints(
    waypoints: ArrayLike,
    times: ArrayLike,
    derivatives: dict[str, ArrayLike | None],
) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
    """Check and copy the inputs shared by the cubic and quintic trajectories.

    Args:
        waypoints: (P, D) positions, one row per time point.
        times: (P,) strictly increasing time points.
        derivatives: Boundary conditions by argument name (e.g. ``{"velocities": V}``), each
            (P, D) or None for zeros.

    Returns:
        ``(waypoints, times, [derivative, ...])`` as read-only float64 copies, the derivatives
        in the order of ``derivatives``.

    Raises:
        ValueError: Naming the offending argument, for non-numeric or non-finite values, wrong
            shapes, fewer than 2 points, or times that are not strictly increasing.
    """
    wp = _as_float_array(waypoints, "waypoints")
    if wp.ndim != 2:
        raise ValueError(f"waypoints must be 2-D (P, D), got shape {wp.shape}")
    tp = _as_float_array(times, "times")
    if tp.ndim != 1:
        raise ValueError(f"times must be 1-D (P,), got shape {tp.shape}")
    if tp.shape[0] != wp.shape[0]:
        raise ValueError(
            f"times has {tp.shape[0]} points but waypoints has {wp.shape[0]} rows; they must match"
        )
    if wp.shape[0] < 2:
        raise ValueError(f"waypoints and times need at least 2 points, got {wp.shape[0]}")
    if wp.shape[1] < 1:
        raise ValueError("waypoints must have at least one column (D >= 1)")
    if not np.all(np.diff(tp) > 0):
        raise ValueError("times must be strictly increasing")
    out = []
    for name, value in derivatives.items():
        if value is None:
            arr = np.zeros_like(wp)
        else:
            arr = _as_float_array(value, name)
            if arr.shape != wp.shape:
                raise ValueError(
                    f"{name} must have the shape of waypoints {wp.shape}, got {arr.shape}"
                )
        out.append(arr)
    for arr in (wp, tp, *out):
        arr.setflags(write=False)
    return wp, tp, out


class _PiecewisePolynomialTrajectory:
    """Shared evaluation of a piecewise polynomial held constant outside its time span.

    Subclasses supply per-segment coefficients in ascending powers of the local time
    ``tau = t - times[i]``; this class finds segments, applies the hold and end conventions,
    and evaluates position, velocity and acceleration.

    Args:
        waypoints: (P, D) validated waypoints (held outside the time span).
        times: (P,) validated, strictly increasing time points.
        coefficients: (P - 1, K, D) segment coefficients, ascending in ``t - times[i]``.
        end_velocity: (D,) velocity returned at exactly ``times[-1]``.
        end_acceleration: (D,) acceleration at exactly ``times[-1]``; None for the last
            segment's own end value.
        start_accelerations: (P - 1, D) accelerations returned at each segment start instead
            of ``2 * coefficients[:, 2]``; None to use the coefficients.
    """

    def __init__(
        self,
        waypoints: FloatArray,
        times: FloatArray,
        coefficients: FloatArray,
        end_velocity: FloatArray,
        end_acceleration: FloatArray | None,
        start_accelerations: FloatArray | None = None,
    ) -> None:
        self._waypoints = waypoints
        self._times = times
        self._times_list = times.tolist()  # bisect on a list beats np.searchsorted per scalar
        self._coef = coefficients
        num_seg, k, dim = coefficients.shape
        self._powers = np.arange(k, dtype=np.float64)
        # One (K, 3D) matrix per segment holds q, qd and qdd coefficients side by side, so a
        # sample is a single product of the power basis [1, tau, ..., tau^(K-1)] with it.
        stacked = np.zeros((num_seg, k, 3 * dim))
        stacked[:, :, :dim] = coefficients
        stacked[:, :-1, dim : 2 * dim] = coefficients[:, 1:, :] * self._powers[1:, None]
        stacked[:, :-2, 2 * dim :] = stacked[:, 1:-1, dim : 2 * dim] * self._powers[1:-1, None]
        if start_accelerations is not None:
            # Given accelerations verbatim: 2 * (a / 2) loses a when a / 2 underflows.
            stacked[:, 0, 2 * dim :] = start_accelerations
        self._stacked = stacked
        for arr in (self._coef, self._stacked):
            arr.setflags(write=False)
        # Exact values at t == end_time, so the last waypoint and end velocity come back
        # bit-for-bit instead of as the rounded value of the last polynomial at tau = h.
        if end_acceleration is None:
            end_acceleration = self._evaluate(num_seg - 1, times[-1] - times[-2])[2]
        self._end = (waypoints[-1], end_velocity, np.asarray(end_acceleration, dtype=np.float64))
        self._zeros = np.zeros(waypoints.shape[1])

    def _evaluate(self, seg: int | NDArray[np.intp], tau: float | FloatArray) -> TrajectorySample:
        """(q, qd, qdd) of segment(s) ``seg`` at local time(s) ``tau`` (both scalar or (M,))."""
        basis = np.power(np.asarray(tau, dtype=np.float64)[..., None], self._powers)
        out = np.matmul(basis[..., None, :], self._stacked[seg])[..., 0, :]
        dim = self.dim
        return out[..., :dim], out[..., dim : 2 * dim], out[..., 2 * dim :]

    @property
    def waypoints(self) -> FloatArray:
        """(P, D) read-only waypoints."""
        return self._waypoints

    @property
    def times(self) -> FloatArray:
        """(P,) read-only time points."""
        return self._times

    @property
    def coefficients(self) -> FloatArray:
        """(P - 1, K, D) read-only coefficients of each segment, ascending in ``t - times[i]``."""
        return self._coef

    @property
    def start_time(self) -> float:
        """First time point (s)."""
        return float(self._times[0])

    @property
    def end_time(self) -> float:
        """Last time point (s)."""
        return float(self._times[-1])

    @property
    def duration(self) -> float:
        """``end_time - start_time`` (s)."""
        return self.end_time - self.start_time

    @property
    def num_segments(self) -> int:
        """Number of polynomial segments, P - 1."""
        return int(self._coef.shape[0])

    @property
    def dim(self) -> int:
        """Number of joints (columns) D."""
        return int(self._coef.shape[2])

    def __call__(self, t: ArrayLike) -> TrajectorySample:
        """Sample the trajectory.

        Args:
            t: Sample time (s), a scalar or (M,) array, on the same clock as ``times``.

        Returns:
            ``(q, qd, qdd)``: float64 arrays of shape (D,) for scalar ``t``, (M, D) otherwise.

        Raises:
            ValueError: If ``t`` is not finite or has more than one dimension.
        """
        # Plain floats skip array conversion: this is the once-per-control-step path.
        if isinstance(t, float) and math.isfinite(t):
            return self._sample_scalar(t)
        ts = _as_samples(t)
        if ts.ndim == 0:
            return self._sample_scalar(float(ts))
        return self._sample_vector(ts)

    def _sample_scalar(self, t: float) -> TrajectorySample:
        # The per-step path for environments: bisect on a list, no masks.
        times = self._times_list
        if t < times[0]:
            return self._waypoints[0].copy(), self._zeros.copy(), self._zeros.copy()
        if t > times[-1]:
            return self._waypoints[-1].copy(), self._zeros.copy(), self._zeros.copy()
        if t == times[-1]:
            q_end, qd_end, qdd_end = self._end
            return q_end.copy(), qd_end.copy(), qdd_end.copy()
        # Right-hand segment at an interior time point, as MATLAB's ppval does.
        seg = bisect.bisect_right(times, t) - 1
        return self._evaluate(seg, t - times[seg])

    def _sample_vector(self, ts: FloatArray) -> TrajectorySample:
        times = self._times
        seg = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, self.num_segments - 1)
        q, qd, qdd = self._evaluate(seg, ts - times[seg])
        before = ts < times[0]
        after = ts > times[-1]
        at_end = ts == times[-1]
        q[before] = self._waypoints[0]
        q[after] = self._waypoints[-1]
        q[at_end] = self._end[0]
        qd[at_end] = self._end[1]
        qdd[at_end] = self._end[2]
        outside = before | after
        qd[outside] = 0.0
        qdd[outside] = 0.0
        return q, qd, qdd


class CubicTrajectory(_PiecewisePolynomialTrajectory):
    """Precomputed piecewise-cubic Hermite trajectory (MATLAB ``cubicpolytraj``).

    Build once, then call with a time per control step. Segment ``i`` on
    ``[times[i], times[i + 1]]`` is ``sum_k coefficients[i, k] * (t - times[i]) ** k``.

    Args:
        waypoints: (P, D) positions at the time points, P >= 2.
        times: (P,) strictly increasing time points (s).
        velocities: (P, D) velocities at the time points; None for all zeros.

    Raises:
        ValueError: Naming the argument, for bad shapes, fewer than 2 points, non-finite
            values, or times that are not strictly increasing.
    """

    def __init__(
        self, waypoints: ArrayLike, times: ArrayLike, velocities: ArrayLike | None = None
    ) -> None:
        wp, tp, (vel,) = _validate_waypoints(waypoints, times, {"velocities": velocities})
        h = np.diff(tp)[:, None]
        p0, p1, v0, v1 = wp[:-1], wp[1:], vel[:-1], vel[1:]
        slope = (p1 - p0) / h
        coef = np.empty((wp.shape[0] - 1, 4, wp.shape[1]))
        coef[:, 0] = p0
        coef[:, 1] = v0
        coef[:, 2] = (3.0 * slope - 2.0 * v0 - v1) / h
        coef[:, 3] = (v0 + v1 - 2.0 * slope) / h**2
        self._velocities = vel
        super().__init__(wp, tp, coef, vel[-1], None)

    @property
    def velocities(self) -> FloatArray:
        """(P, D) read-only velocities at the time points."""
        return self._velocities


class QuinticTrajectory(_PiecewisePolynomialTrajectory):
    """Precomputed piecewise-quintic trajectory (MATLAB ``quinticpolytraj``).

    Each segment matches position, velocity and acceleration at both of its ends, so the
    trajectory is C2. Coefficients are ascending in ``t - times[i]`` as for
    :class:`CubicTrajectory`.

    Args:
        waypoints: (P, D) positions at the time points, P >= 2.
        times: (P,) strictly increasing time points (s).
        velocities: (P, D) velocities at the time points; None for all zeros.
        accelerations: (P, D) accelerations at the time points; None for all zeros.

    Raises:
        ValueError: Naming the argument, for bad shapes, fewer than 2 points, non-finite
            values, or times that are not strictly increasing.
    """

    def __init__(
        self,
        waypoints: ArrayLike,
        times: ArrayLike,
        velocities: ArrayLike | None = None,
        accelerations: ArrayLike | None = None,
    ) -> None:
        wp, tp, (vel, acc) = _validate_waypoints(
            waypoints, times, {"velocities": velocities, "accelerations": accelerations}
        )
        h = np.diff(tp)[:, None]
        p0, p1, v0, v1, a0, a1 = wp[:-1], wp[1:], vel[:-1], vel[1:], acc[:-1], acc[1:]
        dp = p1 - p0
        coef = np.empty((wp.shape[0] - 1, 6, wp.shape[1]))
        coef[:, 0] = p0
        coef[:, 1] = v0
        coef[:, 2] = 0.5 * a0
        # Standard quintic boundary-value solution, written per power of h to limit rounding.
        coef[:, 3] = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (
            2.0 * h**3
        )
        coef[:, 4] = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (
            2.0 * h**4
        )
        coef[:, 5] = (12.0 * dp - 6.0 * (v1 + v0) * h + (a1 - a0) * h**2) / (2.0 * h**5)
        self._velocities = vel
        self._accelerations = acc
        super().__init__(wp, tp, coef, vel[-1], acc[-1], acc[:-1])

    @property
    def velocities(self) -> FloatArray:
        """(P, D) read-only velocities at the time points."""
        return self._velocities

    @property
    def accelerations(self) -> FloatArray:
        """(P, D) read-only accelerations at the time points."""
        return self._accelerations


def cubic_polytraj(
    waypoints: ArrayLike,
    times: ArrayLike,
    t: ArrayLike,
    velocities: ArrayLike | None = None,
) -> TrajectorySample:
    """Sample a piecewise-cubic Hermite trajectory, like MATLAB's ``cubicpolytraj``.

    Equivalent to ``cubicpolytraj(waypoints.T, times, t, 'VelocityBoundaryCondition',
    velocities.T)`` with the outputs transposed.

    Args:
        waypoints: (P, D) positions at the time points, P >= 2.
        times: (P,) strictly increasing time points (s).
        t: Sample time(s), a scalar or (M,) array.
        velocities: (P, D) velocities at the time points; None for all zeros.

    Returns:
        ``(q, qd, qdd)``: float64 arrays of shape (D,) for scalar ``t``, (M, D) otherwise.

    Raises:
        ValueError: Naming the argument (``waypoints``, ``times``, ``velocities`` or ``t``),
            for bad shapes, fewer than 2 points, non-finite values, or times that are not
            strictly increasing.
    """
    return CubicTrajectory(waypoints, times, velocities)(t)


def quintic_polytraj(
    waypoints: ArrayLike,
    times: ArrayLike,
    t: ArrayLike,
    velocities: ArrayLike | None = None,
    accelerations: ArrayLike | None = None,
) -> TrajectorySample:
    """Sample a piecewise-quintic trajectory, like MATLAB's ``quinticpolytraj``.

    Args:
        waypoints: (P, D) positions at the time points, P >= 2.
        times: (P,) strictly increasing time points (s).
        t: Sample time(s), a scalar or (M,) array.
        velocities: (P, D) velocities at the time points; None for all zeros.
        accelerations: (P, D) accelerations at the time points; None for all zeros.

    Returns:
        ``(q, qd, qdd)``: float64 arrays of shape (D,) for scalar ``t``, (M, D) otherwise.

    Raises:
        ValueError: Naming the argument (``waypoints``, ``times``, ``velocities``,
            ``accelerations`` or ``t``), for bad shapes, fewer than 2 points, non-finite
            values, or times that are not strictly increasing.
    """
    return QuinticTrajectory(waypoints, times, velocities, accelerations)(t)


def _as_real_scalar(value: float, name: str) -> float:
    """A finite Python float from a real scalar, with a ValueError naming ``name`` if not."""
    arr = _as_float_array(value, name)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
    return float(arr)


def trapezoidal_profile(
    q_start: ArrayLike,
    q_goal: ArrayLike,
    t: ArrayLike,
    moving_time: float = 2.0,
    accel_time: float = 0.3,
) -> TrajectorySample:
    """Dynamixel time-based trapezoidal velocity profile, as Interbotix arms move.

    With Drive Mode "time-based", Profile Velocity is the total ``moving_time`` and Profile
    Acceleration the ``accel_time``: constant acceleration for ``accel_time``, cruise at
    ``v = (q_goal - q_start) / (moving_time - accel_time)``, then constant deceleration for
    ``accel_time``. Every joint uses the same timing, so all start and stop together. When
    ``accel_time == moving_time / 2`` there is no cruise (a triangular profile). Defaults are
    the Interbotix API's (``moving_time=2.0``, ``accel_time=0.3``).

    Args:
        q_start: Start position, a scalar or (D,) array.
        q_goal: Goal position, same shape as ``q_start``.
        t: Time(s) since the move started (s), a scalar or (M,) array. Before 0 ``q_start``
            is held, after ``moving_time`` ``q_goal``, both with zero velocity and acceleration.
        moving_time: Total move duration (s), > 0.
        accel_time: Duration (s) of each ramp, ``0 < accel_time <= moving_time / 2``.

    Returns:
        ``(q, qd, qdd)``: float64 arrays of shape ``shape(t) + shape(q_start)``. The
        acceleration takes the later phase's value at a phase boundary and ``-a`` at exactly
        ``moving_time``, as the polynomial trajectories do.

    Raises:
        ValueError: Naming the argument, for non-finite values, ``q_start``/``q_goal`` shape
            mismatch or more than one dimension, ``t`` with more than one dimension,
            ``moving_time <= 0`` or ``accel_time`` outside ``(0, moving_time / 2]``.
    """
    q0 = _as_float_array(q_start, "q_start")
    qg = _as_float_array(q_goal, "q_goal")
    if q0.ndim > 1:
        raise ValueError(f"q_start must be a scalar or 1-D array, got shape {q0.shape}")
    if qg.shape != q0.shape:
        raise ValueError(f"q_goal must have the shape of q_start {q0.shape}, got {qg.shape}")
    ts = _as_samples(t)
    T = _as_real_scalar(moving_time, "moving_time")
    ta = _as_real_scalar(accel_time, "accel_time")
    if T <= 0.0:
        raise ValueError(f"moving_time must be > 0, got {T}")
    if not 0.0 < ta <= 0.5 * T:
        raise ValueError(
            f"accel_time must satisfy 0 < accel_time <= moving_time / 2 (= {0.5 * T:g} s), got {ta}"
        )

    delta = qg - q0
    v = delta / (T - ta)
    a = v / ta
    # Samples along leading axes, joints along the trailing one.
    tt = ts.reshape(ts.shape + (1,) * q0.ndim)
    rem = T - tt
    in_accel = (tt >= 0.0) & (tt < ta)
    in_cruise = (tt >= ta) & (tt < T - ta)
    in_decel = (tt >= T - ta) & (tt <= T)
    after = tt > T
    # Ramps written from their own ends so q is exactly q_start at 0 and q_goal at moving_time.
    q = np.select(
        [in_accel, in_cruise, in_decel, after],
        [q0 + 0.5 * a * tt**2, q0 + v * (tt - 0.5 * ta), qg - 0.5 * a * rem**2, qg],
        default=q0,
    )
    qd = np.select([in_accel, in_cruise, in_decel], [a * tt, v, a * rem], default=0.0)
    qdd = np.select([in_accel, in_decel], [a, -a], default=0.0)
    shape = ts.shape + q0.shape
    return (
        np.broadcast_to(q, shape).astype(np.float64),
        np.broadcast_to(qd, shape).astype(np.float64),
        np.broadcast_to(qdd, shape).astype(np.float64),
    )
