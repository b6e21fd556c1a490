"""Tests for rx150_env.arm.trajectory: MATLAB-style cubic/quintic polytrajectories and the
Dynamixel time-based trapezoidal profile. SciPy serves as an independent reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BPoly, CubicHermiteSpline

from rx150_env.arm.trajectory import (
    CubicTrajectory,
    QuinticTrajectory,
    cubic_polytraj,
    quintic_polytraj,
    trapezoidal_profile,
)

PROPERTY = settings(max_examples=100, deadline=None)

# Uneven spacing, nonzero velocities/accelerations and a direction change in every column, so
# neither symmetry nor zero boundary conditions can hide a wrong coefficient.
WAYPOINTS = np.array([[0.0, 1.0, -0.5], [1.0, 0.0, 0.25], [3.0, 2.0, 0.0], [2.0, -1.0, 1.5]])
TIMES = np.array([0.0, 1.0, 2.5, 3.2])
VELOCITIES = np.array([[0.0, 1.0, 0.3], [1.0, 1.0, -0.2], [0.5, -1.0, 0.0], [-0.4, 0.0, 2.0]])
ACCELERATIONS = np.array([[0.0, -1.0, 2.0], [3.0, 0.5, -1.0], [-2.0, 0.0, 0.5], [1.0, 1.0, 0.0]])


def _cubic(t):
    return cubic_polytraj(WAYPOINTS, TIMES, t, VELOCITIES)


def _quintic(t):
    return quintic_polytraj(WAYPOINTS, TIMES, t, VELOCITIES, ACCELERATIONS)


def _quintic_reference(waypoints, times, velocities, accelerations):
    """SciPy's quintic Hermite (BPoly.from_derivatives), one column at a time."""
    return [
        BPoly.from_derivatives(
            times,
            np.stack([waypoints[:, d], velocities[:, d], accelerations[:, d]], axis=1),
        )
        for d in range(waypoints.shape[1])
    ]


def _eval_columns(polys, t, nu=0):
    return np.stack([p(t, nu) for p in polys], axis=-1)


def _inside_samples(times, per_segment=37):
    """Samples over [times[0], times[-1]], time points included."""
    pieces = [
        np.linspace(a, b, per_segment, endpoint=False)
        for a, b in zip(times[:-1], times[1:], strict=True)
    ]
    return np.concatenate([*pieces, times[-1:]])


def _close(actual, expected, tol=1e-12):
    """assert_allclose with absolute tolerance scaled by the expected magnitude."""
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    np.testing.assert_allclose(actual, expected, rtol=tol, atol=tol * scale)


@st.composite
def waypoint_sets(draw):
    """Random (waypoints, times, velocities, accelerations): P in 2..6, D in 1..4."""
    p = draw(st.integers(2, 6))
    d = draw(st.integers(1, 4))
    t0 = draw(st.floats(-5.0, 5.0))
    gaps = draw(st.lists(st.floats(0.05, 3.0), min_size=p - 1, max_size=p - 1))
    times = t0 + np.concatenate([[0.0], np.cumsum(gaps)])
    values = st.lists(st.floats(-5.0, 5.0), min_size=p * d, max_size=p * d)
    waypoints = np.array(draw(values)).reshape(p, d)
    velocities = np.array(draw(values)).reshape(p, d)
    accelerations = np.array(draw(values)).reshape(p, d)
    return waypoints, times, velocities, accelerations


# ----------------------------------------------------------------------------- cubic


def test_cubic_hits_waypoints_and_velocities_exactly():
    q, qd, _ = _cubic(TIMES)
    np.testing.assert_array_equal(q, WAYPOINTS)
    np.testing.assert_array_equal(qd, VELOCITIES)


def test_cubic_default_velocities_are_zero():
    q, qd, _ = cubic_polytraj(WAYPOINTS, TIMES, TIMES)
    np.testing.assert_array_equal(q, WAYPOINTS)
    np.testing.assert_array_equal(qd, np.zeros_like(WAYPOINTS))
    # Zero-velocity segments are smoothsteps: at the midpoint, the mean of the two ends.
    mid = 0.5 * (TIMES[:-1] + TIMES[1:])
    _close(cubic_polytraj(WAYPOINTS, TIMES, mid)[0], 0.5 * (WAYPOINTS[:-1] + WAYPOINTS[1:]))


def test_cubic_is_c1_at_interior_points():
    traj = CubicTrajectory(WAYPOINTS, TIMES, VELOCITIES)
    c = traj.coefficients
    h = np.diff(TIMES)[:, None]
    # Left segment's end (tau = h) equals the next waypoint/velocity to rounding.
    left_q = c[:, 0] + c[:, 1] * h + c[:, 2] * h**2 + c[:, 3] * h**3
    left_qd = c[:, 1] + 2 * c[:, 2] * h + 3 * c[:, 3] * h**2
    _close(left_q, WAYPOINTS[1:])
    _close(left_qd, VELOCITIES[1:])
    eps = 1e-9
    for tk in TIMES[1:-1]:
        q_l, qd_l, _ = traj(tk - eps)
        q_r, qd_r, _ = traj(tk + eps)
        np.testing.assert_allclose(q_l, q_r, rtol=0, atol=1e-7)
        np.testing.assert_allclose(qd_l, qd_r, rtol=0, atol=1e-6)


@pytest.mark.parametrize("segment", [0, 1, 2])
def test_cubic_segments_are_exact_cubics(segment):
    a, b = TIMES[segment], TIMES[segment + 1]
    t = np.linspace(a, b, 201)[:-1]  # the right end belongs to the next segment
    q, qd, qdd = _cubic(t)
    for d in range(q.shape[1]):
        cubic = np.polynomial.Polynomial.fit(t, q[:, d], 3)
        assert np.max(np.abs(cubic(t) - q[:, d])) < 1e-12
        # Velocity and acceleration are its derivatives, not separate fits.
        _close(cubic.deriv(1)(t), qd[:, d], 1e-10)
        _close(cubic.deriv(2)(t), qdd[:, d], 1e-9)
    # The 4th finite difference of a cubic on a uniform grid is zero.
    assert np.max(np.abs(np.diff(q, 4, axis=0))) < 1e-12
    # ... and these data really are cubic, so a quadratic can't fit them.
    quad = np.polynomial.Polynomial.fit(t, q[:, 0], 2)
    assert np.max(np.abs(quad(t) - q[:, 0])) > 1e-4


def test_cubic_holds_outside_the_time_span():
    before = np.array([-100.0, -1.0, -1e-12])
    after = TIMES[-1] + np.array([1e-12, 1.0, 100.0])
    q, qd, qdd = _cubic(before)
    np.testing.assert_array_equal(q, np.tile(WAYPOINTS[0], (3, 1)))
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)
    q, qd, qdd = _cubic(after)
    np.testing.assert_array_equal(q, np.tile(WAYPOINTS[-1], (3, 1)))
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)


def test_cubic_matches_scipy_cubic_hermite_spline():
    t = _inside_samples(TIMES)
    ref = CubicHermiteSpline(TIMES, WAYPOINTS, VELOCITIES, axis=0)
    q, qd, qdd = _cubic(t)
    _close(q, ref(t))
    _close(qd, ref(t, 1))
    _close(qdd, ref(t, 2))


def test_cubic_derivatives_match_finite_differences():
    h = 1e-6
    # Keep the stencil inside one segment: acceleration jumps at the time points.
    t = np.concatenate(
        [np.linspace(a + 0.01, b - 0.01, 15) for a, b in zip(TIMES[:-1], TIMES[1:], strict=True)]
    )
    q_p, qd_p, _ = _cubic(t + h)
    q_m, qd_m, _ = _cubic(t - h)
    _, qd, qdd = _cubic(t)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, rtol=0, atol=1e-7)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, rtol=0, atol=1e-6)


def _hermite_acc(p0, p1, v0, v1, h):
    """Start and end accelerations of the cubic Hermite segment, by hand."""
    start = (6 * (p1 - p0) / h - 4 * v0 - 2 * v1) / h
    end = (-6 * (p1 - p0) / h + 2 * v0 + 4 * v1) / h
    return start, end


def test_cubic_matlab_conventions_at_time_points():
    h = np.diff(TIMES)
    acc = [
        _hermite_acc(WAYPOINTS[i], WAYPOINTS[i + 1], VELOCITIES[i], VELOCITIES[i + 1], h[i])
        for i in range(len(h))
    ]
    _, qd, qdd = _cubic(TIMES)
    # First point: segment 0 at its start.
    _close(qdd[0], acc[0][0])
    # Interior points: the right-hand segment's start acceleration ...
    for k in (1, 2):
        _close(qdd[k], acc[k][0])
        # ... which here differs from the left-hand segment's end (a cubic is only C1).
        assert np.max(np.abs(acc[k - 1][1] - acc[k][0])) > 0.1
    # Last point: the given end velocity and the last segment's end acceleration.
    np.testing.assert_array_equal(qd[-1], VELOCITIES[-1])
    _close(qdd[-1], acc[-1][1])
    assert np.any(VELOCITIES[-1] != 0) and np.any(np.abs(acc[-1][1]) > 0.1)
    # Scalar evaluation follows the same conventions.
    for k, tk in enumerate(TIMES):
        q_s, qd_s, qdd_s = _cubic(float(tk))
        np.testing.assert_array_equal(q_s, WAYPOINTS[k])
        np.testing.assert_array_equal(qd_s, VELOCITIES[k])
        _close(qdd_s, qdd[k])


def test_cubic_output_shapes_and_dtypes():
    for t in (1.3, np.float64(1.3), np.array(1.3), 1):
        out = _cubic(t)
        assert [a.shape for a in out] == [(3,)] * 3
        assert all(a.dtype == np.float64 for a in out)
    for t in ([0.5, 1.0, 4.0], np.linspace(-1, 4, 7), np.array([2.0])):
        out = _cubic(t)
        assert [a.shape for a in out] == [(len(t), 3)] * 3
        assert all(a.dtype == np.float64 for a in out)
    assert [a.shape for a in _cubic(np.array([]))] == [(0, 3)] * 3
    # Integer inputs still give float results.
    q, _, _ = cubic_polytraj([[0], [1]], [0, 1], 0.5)
    assert q.dtype == np.float64 and q.shape == (1,)
    np.testing.assert_allclose(q, [0.5])


def test_cubic_trajectory_object():
    traj = CubicTrajectory(WAYPOINTS, TIMES, VELOCITIES)
    assert traj.start_time == 0.0 and traj.end_time == 3.2
    assert traj.duration == pytest.approx(3.2)
    assert traj.num_segments == 3 and traj.dim == 3
    assert traj.coefficients.shape == (3, 4, 3)
    np.testing.assert_array_equal(traj.coefficients[:, 0], WAYPOINTS[:-1])
    np.testing.assert_array_equal(traj.coefficients[:, 1], VELOCITIES[:-1])
    with pytest.raises(ValueError, match="read-only"):
        traj.coefficients[0, 0, 0] = 1.0
    # cubic_polytraj is this object, called.
    t = np.linspace(-0.5, 3.7, 50)
    for a, b in zip(traj(t), cubic_polytraj(WAYPOINTS, TIMES, t, VELOCITIES), strict=True):
        np.testing.assert_array_equal(a, b)
    # Scalar (per-step) and vectorised evaluation agree.
    vec = traj(t)
    for i, ti in enumerate(t):
        for a, b in zip(traj(float(ti)), vec, strict=True):
            np.testing.assert_allclose(a, b[i], rtol=1e-14, atol=1e-14)


def test_cubic_trajectory_copies_its_inputs():
    wp, tp, vel = WAYPOINTS.copy(), TIMES.copy(), VELOCITIES.copy()
    traj = CubicTrajectory(wp, tp, vel)
    before = traj(np.linspace(0, 3.2, 11))
    wp[:] = 99.0
    tp[:] = np.arange(4) * 10.0
    vel[:] = -7.0
    for a, b in zip(traj(np.linspace(0, 3.2, 11)), before, strict=True):
        np.testing.assert_array_equal(a, b)
    # Returned arrays are the caller's to modify.
    q, qd, qdd = traj(3.2)
    q[:] = qd[:] = qdd[:] = 0.0
    np.testing.assert_array_equal(traj(3.2)[0], WAYPOINTS[-1])
    np.testing.assert_array_equal(traj(-1.0)[0], WAYPOINTS[0])


@PROPERTY
@given(waypoint_sets())
def test_cubic_property_interpolates_and_matches_scipy(data):
    waypoints, times, velocities, _ = data
    traj = CubicTrajectory(waypoints, times, velocities)
    q, qd, _ = traj(times)
    np.testing.assert_array_equal(q, waypoints)
    np.testing.assert_array_equal(qd, velocities)
    t = _inside_samples(times, 9)
    ref = CubicHermiteSpline(times, waypoints, velocities, axis=0)
    q, qd, qdd = traj(t)
    _close(q, ref(t))
    _close(qd, ref(t, 1))
    _close(qdd, ref(t, 2))


@PROPERTY
@given(waypoint_sets())
def test_cubic_property_c1_continuity(data):
    waypoints, times, velocities, _ = data
    traj = CubicTrajectory(waypoints, times, velocities)
    eps = 1e-9
    inner = times[1:-1]
    q_l, qd_l, qdd_l = traj(inner - eps)
    q_r, qd_r, qdd_r = traj(inner + eps)
    # |jump| <= eps * (bound on the next derivative) for a C1 function.
    vel_bound = np.max(np.abs(np.concatenate([qd_l, qd_r])), initial=0.0)
    acc_bound = np.max(np.abs(np.concatenate([qdd_l, qdd_r])), initial=0.0)
    np.testing.assert_allclose(q_l, q_r, rtol=0, atol=4 * eps * vel_bound + 1e-9)
    np.testing.assert_allclose(qd_l, qd_r, rtol=0, atol=4 * eps * acc_bound + 1e-9)


# ----------------------------------------------------------------------------- quintic


def test_quintic_hits_waypoints_velocities_and_accelerations():
    q, qd, qdd = _quintic(TIMES)
    np.testing.assert_array_equal(q, WAYPOINTS)
    np.testing.assert_array_equal(qd, VELOCITIES)
    np.testing.assert_array_equal(qdd, ACCELERATIONS)
    q, qd, qdd = quintic_polytraj(WAYPOINTS, TIMES, TIMES)
    np.testing.assert_array_equal(q, WAYPOINTS)
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)


def test_quintic_matches_scipy_and_is_c2():
    t = _inside_samples(TIMES)
    ref = _quintic_reference(WAYPOINTS, TIMES, VELOCITIES, ACCELERATIONS)
    q, qd, qdd = _quintic(t)
    _close(q, _eval_columns(ref, t))
    _close(qd, _eval_columns(ref, t, 1))
    _close(qdd, _eval_columns(ref, t, 2), 1e-11)
    traj = QuinticTrajectory(WAYPOINTS, TIMES, VELOCITIES, ACCELERATIONS)
    c = traj.coefficients
    assert c.shape == (3, 6, 3)
    h = np.diff(TIMES)[:, None]
    powers = np.arange(6)
    ends = [
        sum(c[:, k] * h**k for k in powers),
        sum(k * c[:, k] * h ** (k - 1) for k in powers[1:]),
        sum(k * (k - 1) * c[:, k] * h ** (k - 2) for k in powers[2:]),
    ]
    _close(ends[0], WAYPOINTS[1:])
    _close(ends[1], VELOCITIES[1:])
    _close(ends[2], ACCELERATIONS[1:], 1e-11)


@pytest.mark.parametrize("segment", [0, 1, 2])
def test_quintic_segments_are_exact_quintics(segment):
    a, b = TIMES[segment], TIMES[segment + 1]
    t = np.linspace(a, b, 201)[:-1]
    q, qd, _ = _quintic(t)
    for d in range(q.shape[1]):
        fit = np.polynomial.Polynomial.fit(t, q[:, d], 5)
        assert np.max(np.abs(fit(t) - q[:, d])) < 1e-12
        _close(fit.deriv(1)(t), qd[:, d], 1e-10)
    assert np.max(np.abs(np.diff(q, 6, axis=0))) < 1e-12


def test_quintic_holds_outside_and_end_conventions():
    q, qd, qdd = _quintic(np.array([-5.0, TIMES[0] - 1e-12, TIMES[-1] + 1e-12, 50.0]))
    np.testing.assert_array_equal(q, [WAYPOINTS[0], WAYPOINTS[0], WAYPOINTS[-1], WAYPOINTS[-1]])
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd, 0.0)
    for k, tk in enumerate(TIMES):
        q, qd, qdd = _quintic(float(tk))
        assert q.shape == (3,)
        np.testing.assert_array_equal(q, WAYPOINTS[k])
        np.testing.assert_array_equal(qd, VELOCITIES[k])
        np.testing.assert_array_equal(qdd, ACCELERATIONS[k])


def test_quintic_derivatives_match_finite_differences():
    h = 1e-6
    t = np.linspace(0.01, 3.19, 41)
    q_p, qd_p, _ = _quintic(t + h)
    q_m, qd_m, _ = _quintic(t - h)
    _, qd, qdd = _quintic(t)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, rtol=0, atol=1e-7)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, rtol=0, atol=1e-6)


@PROPERTY
@given(waypoint_sets())
def test_quintic_property_interpolates_and_matches_scipy(data):
    waypoints, times, velocities, accelerations = data
    traj = QuinticTrajectory(waypoints, times, velocities, accelerations)
    q, qd, qdd = traj(times)
    np.testing.assert_array_equal(q, waypoints)
    np.testing.assert_array_equal(qd, velocities)
    np.testing.assert_array_equal(qdd, accelerations)
    t = _inside_samples(times, 9)
    ref = _quintic_reference(waypoints, times, velocities, accelerations)
    q, qd, qdd = traj(t)
    _close(q, _eval_columns(ref, t), 1e-11)
    _close(qd, _eval_columns(ref, t, 1), 1e-11)
    _close(qdd, _eval_columns(ref, t, 2), 1e-10)


# ----------------------------------------------------------------------------- trapezoid


def test_trapezoid_endpoints_and_holds():
    q0, qg = np.array([0.0, 1.0, -0.5]), np.array([1.0, -1.0, -0.5])
    q, qd, qdd = trapezoidal_profile(q0, qg, np.array([-1.0, 0.0, 2.0, 3.0]))
    np.testing.assert_array_equal(q, [q0, q0, qg, qg])
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_array_equal(qdd[[0, 3]], 0.0)
    # The ramps' accelerations: +a at the start, -a at exactly moving_time.
    a = (qg - q0) / ((2.0 - 0.3) * 0.3)
    _close(qdd[1], a)
    _close(qdd[2], -a)


def test_trapezoid_peak_velocity_and_phases():
    q0, qg, T, ta = np.array([0.2, -1.0]), np.array([1.4, 2.0]), 3.0, 0.5
    v = (qg - q0) / (T - ta)
    t = np.linspace(ta, T - ta, 50, endpoint=False)
    q, qd, qdd = trapezoidal_profile(q0, qg, t, T, ta)
    _close(qd, np.tile(v, (50, 1)))
    np.testing.assert_array_equal(qdd, 0.0)
    _close(q, q0 + v * (t[:, None] - ta / 2))
    # Ramps: constant +-v/ta, and quadratic position.
    t_acc = np.linspace(0, ta, 20, endpoint=False)
    q, qd, qdd = trapezoidal_profile(q0, qg, t_acc, T, ta)
    _close(qdd, np.tile(v / ta, (20, 1)))
    _close(q, q0 + 0.5 * (v / ta) * t_acc[:, None] ** 2)
    t_dec = np.linspace(T - ta, T, 20)
    _, _, qdd = trapezoidal_profile(q0, qg, t_dec, T, ta)
    _close(qdd, np.tile(-v / ta, (20, 1)))
    # Area under the velocity curve is the displacement.
    t = np.linspace(0, T, 30001)
    _, qd, _ = trapezoidal_profile(q0, qg, t, T, ta)
    _close(np.trapezoid(qd, t, axis=0), qg - q0, 1e-7)


def test_trapezoid_is_continuous_with_consistent_derivatives():
    q0, qg, T, ta = np.array([0.0, 2.0]), np.array([1.0, -3.0]), 2.0, 0.3
    eps = 1e-9
    for tb in (0.0, ta, T - ta, T):
        q_l, qd_l, _ = trapezoidal_profile(q0, qg, tb - eps, T, ta)
        q_r, qd_r, _ = trapezoidal_profile(q0, qg, tb + eps, T, ta)
        np.testing.assert_allclose(q_l, q_r, rtol=0, atol=1e-7)
        np.testing.assert_allclose(qd_l, qd_r, rtol=0, atol=1e-7)
    h = 1e-6
    t = np.concatenate([np.linspace(0.01, ta - 0.01, 9), np.linspace(ta + 0.01, T - 0.01, 21)])
    q_p, qd_p, _ = trapezoidal_profile(q0, qg, t + h, T, ta)
    q_m, qd_m, _ = trapezoidal_profile(q0, qg, t - h, T, ta)
    _, qd, qdd = trapezoidal_profile(q0, qg, t, T, ta)
    np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, rtol=0, atol=1e-6)
    np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, rtol=0, atol=1e-5)


def test_trapezoid_triangular_case():
    T = 1.2
    t = np.linspace(0, T, 121)
    q, qd, qdd = trapezoidal_profile(-1.0, 2.0, t, T, T / 2)
    assert q.shape == qd.shape == qdd.shape == (121,)
    peak = 3.0 / (T / 2)
    assert np.max(qd) == pytest.approx(peak)
    assert qd[60] == pytest.approx(peak) and q[60] == pytest.approx(0.5)
    # No cruise: the acceleration is never zero inside the move.
    assert np.all(qdd != 0.0)
    assert q[0] == -1.0 and q[-1] == 2.0


def test_trapezoid_default_interbotix_timing_and_shapes():
    # Defaults: 2 s move, 0.3 s ramps.
    q, qd, qdd = trapezoidal_profile(0.0, 1.7, 1.0)
    assert q.shape == qd.shape == qdd.shape == ()
    assert float(qd) == pytest.approx(1.7 / 1.7)
    assert float(qdd) == 0.0
    q, _, _ = trapezoidal_profile(0.0, 1.7, 2.0)
    assert float(q) == 1.7
    q, qd, _ = trapezoidal_profile([0, 0], [1, 2], [0.1, 0.15])
    assert q.shape == qd.shape == (2, 2) and q.dtype == np.float64
    q, _, _ = trapezoidal_profile([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], 0.4)
    assert q.shape == (3,)


@PROPERTY
@given(
    st.integers(1, 4).flatmap(
        lambda d: st.tuples(
            st.lists(st.floats(-3, 3), min_size=d, max_size=d),
            st.lists(st.floats(-3, 3), min_size=d, max_size=d),
        )
    ),
    st.floats(0.1, 5.0),
    st.floats(0.01, 0.5),
)
def test_trapezoid_property_monotone_and_synchronised(qs, moving_time, frac):
    q0, qg = (np.array(x) for x in qs)
    ta = frac * moving_time
    t = np.sort(np.linspace(-0.2, 1.2, 301) * moving_time)
    q, qd, _ = trapezoidal_profile(q0, qg, t, moving_time, ta)
    sign = np.sign(qg - q0)
    assert np.all(np.diff(q, axis=0) * sign >= -1e-12)
    assert np.all(q >= np.minimum(q0, qg) - 1e-12) and np.all(q <= np.maximum(q0, qg) + 1e-12)
    assert np.all(qd * sign >= 0)
    peak = np.abs(qg - q0) / (moving_time - ta)
    assert np.all(np.abs(qd) <= peak * (1 + 1e-12) + 1e-15)
    np.testing.assert_array_equal(q[-1], qg)
    # Same timing for every joint: the fraction of the move done is one curve.
    moving = np.abs(qg - q0) > 1e-3
    if moving.sum() >= 2:
        frac_done = (q[:, moving] - q0[moving]) / (qg - q0)[moving]
        np.testing.assert_allclose(
            frac_done, np.repeat(frac_done[:, :1], moving.sum(), 1), atol=1e-9
        )


# ----------------------------------------------------------------------------- errors

POLY_FUNCS = {
    "cubic": lambda wp, tp, t, vel=None, acc=None: cubic_polytraj(wp, tp, t, vel),
    "quintic": quintic_polytraj,
}
GOOD = dict(wp=WAYPOINTS, tp=TIMES, t=1.0, vel=VELOCITIES, acc=ACCELERATIONS)
BAD_CASES = {
    "waypoints 1-D": (dict(wp=np.arange(4.0)), r"^waypoints must be 2-D"),
    "waypoints 3-D": (dict(wp=np.zeros((4, 3, 1))), r"^waypoints must be 2-D"),
    "waypoints NaN": (dict(wp=np.where(WAYPOINTS == 0, np.nan, WAYPOINTS)), r"^waypoints .*finite"),
    "waypoints inf": (dict(wp=WAYPOINTS + np.array([np.inf, 0, 0])), r"^waypoints .*finite"),
    "waypoints text": (dict(wp=[["a", "b"], ["c", "d"]]), r"^waypoints must be numeric"),
    "times 2-D": (dict(tp=TIMES[None, :]), r"^times must be 1-D"),
    "times length": (dict(tp=TIMES[:3]), r"^times has 3 points but waypoints has 4"),
    "times equal": (dict(tp=np.array([0.0, 1.0, 1.0, 2.0])), r"^times must be strictly increasing"),
    "times falling": (dict(tp=TIMES[::-1]), r"^times must be strictly increasing"),
    "times NaN": (dict(tp=np.array([0.0, np.nan, 2.0, 3.0])), r"^times .*finite"),
    "one point": (
        dict(wp=WAYPOINTS[:1], tp=TIMES[:1], vel=VELOCITIES[:1], acc=ACCELERATIONS[:1]),
        r"waypoints and times need at least 2 points",
    ),
    "velocities shape": (dict(vel=VELOCITIES[:, :2]), r"^velocities must have the shape"),
    "velocities transposed": (dict(vel=VELOCITIES.T), r"^velocities must have the shape"),
    "velocities NaN": (dict(vel=VELOCITIES * np.nan), r"^velocities .*finite"),
    "t NaN": (dict(t=np.nan), r"^t must be finite"),
    "t inf in array": (dict(t=[0.0, np.inf]), r"^t must be finite"),
    "t 2-D": (dict(t=np.zeros((2, 2))), r"^t must be a scalar or 1-D"),
    "t text": (dict(t="soon"), r"^t must be numeric"),
}


@pytest.mark.parametrize("kind", POLY_FUNCS)
@pytest.mark.parametrize("case", BAD_CASES)
def test_polytraj_errors_name_the_argument(kind, case):
    override, pattern = BAD_CASES[case]
    args = {**GOOD, **override}
    with pytest.raises(ValueError, match=pattern):
        POLY_FUNCS[kind](args["wp"], args["tp"], args["t"], args["vel"], args["acc"])


@pytest.mark.parametrize(
    ("acc", "pattern"),
    [
        (ACCELERATIONS[:2], r"^accelerations must have the shape"),
        (ACCELERATIONS + np.nan, r"^accelerations .*finite"),
    ],
)
def test_quintic_acceleration_errors(acc, pattern):
    with pytest.raises(ValueError, match=pattern):
        quintic_polytraj(WAYPOINTS, TIMES, 1.0, VELOCITIES, acc)
    with pytest.raises(ValueError, match=pattern):
        QuinticTrajectory(WAYPOINTS, TIMES, VELOCITIES, acc)


def test_trajectory_call_errors():
    traj = CubicTrajectory(WAYPOINTS, TIMES, VELOCITIES)
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(ValueError, match=r"^t must be finite"):
            traj(bad)
    with pytest.raises(ValueError, match=r"^times must be strictly increasing"):
        CubicTrajectory(WAYPOINTS, TIMES[::-1])


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        (dict(accel_time=0.0), r"^accel_time must satisfy 0 < accel_time <= moving_time / 2"),
        (dict(accel_time=-0.1), r"^accel_time must satisfy 0 < accel_time"),
        (dict(accel_time=1.01), r"^accel_time .*\(= 1 s\), got 1.01"),
        (dict(moving_time=0.5, accel_time=0.3), r"^accel_time .*moving_time / 2 \(= 0.25 s\)"),
        (dict(accel_time=np.nan), r"^accel_time .*finite"),
        (dict(accel_time=[0.1, 0.2]), r"^accel_time must be a scalar"),
        (dict(moving_time=0.0), r"^moving_time must be > 0"),
        (dict(moving_time=-2.0), r"^moving_time must be > 0"),
        (dict(moving_time=np.inf), r"^moving_time .*finite"),
        (dict(q_start=[0.0, np.nan]), r"^q_start .*finite"),
        (dict(q_start=np.zeros((2, 1)), q_goal=np.zeros((2, 1))), r"^q_start must be a scalar"),
        (dict(q_goal=[1.0, 2.0, 3.0]), r"^q_goal must have the shape of q_start"),
        (dict(q_goal=[1.0, np.inf]), r"^q_goal .*finite"),
        (dict(t=np.nan), r"^t must be finite"),
        (dict(t=np.zeros((3, 1))), r"^t must be a scalar or 1-D"),
    ],
)
def test_trapezoid_errors_name_the_argument(kwargs, pattern):
    args = dict(q_start=[0.0, 0.0], q_goal=[1.0, 2.0], t=0.5, moving_time=2.0, accel_time=0.3)
    args.update(kwargs)
    with pytest.raises(ValueError, match=pattern):
        trapezoidal_profile(**args)
