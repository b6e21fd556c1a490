"""Tests for rx150_env.arm.ik: closed-form inverse kinematics of the RX150's ee_gripper point.

Forward kinematics (``ee_position``, itself checked against the DH chain elsewhere) is the
oracle: a solution is right when FK lands on the target inside the joint limits. Pitch and
branch preferences are checked against fixed-pitch solves and brute-force references.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from rx150_env.arm.ik import SUCCESS_TOLERANCE_M, IKResult, max_reach, solve_ik, solve_ik_batch
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, RX150_DH, ee_position
from rx150_env.missions.mission import load_mission

# Derandomized: a rare failure must fail every run, not one run in three.
PROPERTY = settings(max_examples=150, deadline=None, derandomize=True, database=None)
LO, HI = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
SHOULDER = np.array([0.0, 0.0, RX150_DH.d[0]])
# Elbow fold angle is zero (arm straight) at elbow = theta_offset[2]; its sign is the branch.
ELBOW_STRAIGHT = RX150_DH.theta_offset[2]
SEED_WAYPOINTS = np.array(
    [
        [0.25, -0.03, 0.25],
        [0.09, -0.34, 0.05],
        [-0.12, -0.31, 0.05],
        [-0.12, -0.31, 0.05],
        [0.25, -0.03, 0.25],
    ]
)
# Reference fact: waypoint 2 is reachable only with the gripper pitched in about [-50, +68] deg.
WP2_PITCH_BAND_DEG = (-50.0, 68.0)
WP2_PITCH_BAND_SLACK_DEG = 1.0  # "about": the exact feasible ends are -50.1 and +68.6 deg


def _random_q(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(LO, HI, size=(n, 5))


def _pitch(q: np.ndarray) -> np.ndarray:
    return q[..., 1:4].sum(axis=-1)


def _assert_within_limits(q: np.ndarray) -> None:
    assert np.all(np.isfinite(q))
    assert np.all(q >= LO) and np.all(q <= HI), "solution outside the joint limits"


def _fk_error(q: np.ndarray, targets: np.ndarray) -> np.ndarray:
    return np.linalg.norm(ee_position(q) - targets, axis=-1)


def _same_branch(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Same waist angle (same side of the waist axis) and same elbow fold sign."""
    return (np.abs(qa[..., 0] - qb[..., 0]) < 1e-9) & (
        np.sign(ELBOW_STRAIGHT - qa[..., 2]) == np.sign(ELBOW_STRAIGHT - qb[..., 2])
    )


# --------------------------------------------------------------------------- round trips


def test_batch_round_trip_2000_random_configurations():
    q = _random_q(2000, seed=0)
    targets = ee_position(q)
    res = solve_ik_batch(targets)
    assert res.q.shape == (2000, 5)
    assert np.all(res.success)
    assert _fk_error(res.q, targets).max() <= 1e-9
    np.testing.assert_allclose(res.position_error, _fk_error(res.q, targets), atol=1e-15)
    _assert_within_limits(res.q)
    np.testing.assert_allclose(res.pitch, _pitch(res.q), atol=1e-12)


def test_batch_round_trip_with_true_q_as_guess_returns_true_q():
    # The guess's own branch and pitch are feasible, so the solver must hand the guess back.
    q = _random_q(2000, seed=1)
    res = solve_ik_batch(ee_position(q), q_guess=q)
    assert np.all(res.success)
    np.testing.assert_allclose(res.q[:, :4], q[:, :4], atol=1e-6)


def test_single_round_trip_200_random_configurations():
    q = _random_q(200, seed=2)
    targets = ee_position(q)
    for qi, p in zip(q, targets, strict=True):
        res = solve_ik(p)
        assert res.q.shape == (5,)
        assert res.success and res.position_error <= 1e-9
        assert _fk_error(res.q, p) <= 1e-9
        _assert_within_limits(res.q)
        warm = solve_ik(p, q_guess=qi)
        assert warm.success
        np.testing.assert_allclose(warm.q[:4], qi[:4], atol=1e-6)
        assert warm.pitch == pytest.approx(_pitch(qi), abs=1e-6)


def test_roll_passes_through_and_is_clipped_to_its_limit():
    p = SEED_WAYPOINTS[0]
    assert solve_ik(p, roll=0.7).q[4] == 0.7
    assert solve_ik_batch(p[None], roll=0.7).q[0, 4] == 0.7
    res = solve_ik(p, roll=10.0)
    assert res.q[4] == HI[4]
    assert res.position_error <= 1e-9  # roll does not move the ee_gripper point


# --------------------------------------------------------------------------- seed mission


@pytest.mark.parametrize("index", range(5))
def test_every_seed_waypoint_has_an_exact_solution(index):
    p = SEED_WAYPOINTS[index]
    res = solve_ik(p)
    assert res.success, f"waypoint {index + 1} {p.tolist()}: error {res.position_error} m"
    assert _fk_error(res.q, p) <= 1e-9
    _assert_within_limits(res.q)
    batch = solve_ik_batch(SEED_WAYPOINTS)
    assert np.all(batch.success)


def test_waypoint_2_pitch_is_inside_the_reference_band():
    lo, hi = WP2_PITCH_BAND_DEG
    for res in (solve_ik(SEED_WAYPOINTS[1]), solve_ik(SEED_WAYPOINTS[1], q_guess=np.zeros(5))):
        assert res.success
        assert lo <= np.rad2deg(res.pitch) <= hi, f"pitch {np.rad2deg(res.pitch):.2f} deg"


def test_waypoint_2_fixed_pitch_feasibility_matches_the_reference_band():
    # The report forced one orientation and missed waypoint 2; the band is why.
    lo, hi = WP2_PITCH_BAND_DEG
    slack = WP2_PITCH_BAND_SLACK_DEG
    outside = np.deg2rad(np.r_[np.arange(-180.0, lo - slack, 0.5), np.arange(hi + slack, 180, 0.5)])
    res = solve_ik_batch(np.tile(SEED_WAYPOINTS[1], (outside.size, 1)), pitch=outside)
    assert not np.any(res.success), np.rad2deg(outside[res.success])
    inside = np.deg2rad([lo + slack, 0.0, 30.0, hi - slack])
    res = solve_ik_batch(np.tile(SEED_WAYPOINTS[1], (inside.size, 1)), pitch=inside)
    assert np.all(res.success)


def test_seed_path_at_50hz_warm_started_is_continuous():
    mission = load_mission("seed")
    t = np.arange(0.0, mission.duration + 1e-9, 1.0 / 50.0)
    path = mission.reference(t)[0]
    q = solve_ik(SEED_WAYPOINTS[0]).q
    qs = [q]
    for p in path:
        res = solve_ik(p, q_guess=q)
        assert res.success, f"t-sample {p.tolist()}: error {res.position_error} m"
        q = res.q
        qs.append(q)
    jumps = np.abs(np.diff(np.array(qs), axis=0))
    assert jumps.max() <= 0.1, f"largest joint step {jumps.max():.3f} rad"


# --------------------------------------------------------------------------- pitch choice


def test_fixed_feasible_pitch_is_returned_exactly():
    q = _random_q(500, seed=3)
    targets, pitch = ee_position(q), _pitch(q)
    res = solve_ik_batch(targets, pitch=pitch)
    assert np.all(res.success)
    np.testing.assert_allclose(res.pitch, pitch, atol=1e-12)
    assert _fk_error(res.q, targets).max() <= 1e-9
    for i in range(20):
        single = solve_ik(targets[i], pitch=float(pitch[i]))
        assert single.success and single.pitch == pytest.approx(pitch[i], abs=1e-12)


@pytest.mark.parametrize("pitch_deg", [120.0, -120.0, 90.0])
def test_infeasible_fixed_pitch_fails_without_nan(pitch_deg):
    p = SEED_WAYPOINTS[1]
    for res in (
        solve_ik(p, pitch=np.deg2rad(pitch_deg)),
        solve_ik_batch(p[None], pitch=np.deg2rad(pitch_deg)),
    ):
        assert not np.any(res.success)
        assert np.all(np.isfinite(res.position_error)) and np.all(res.position_error > 1e-9)
        _assert_within_limits(np.atleast_2d(res.q))


def test_no_guess_prefers_pitch_zero_else_the_nearest_feasible_pitch():
    q = _random_q(400, seed=4)
    targets = ee_position(q)
    res = solve_ik_batch(targets)
    zero_ok = solve_ik_batch(targets, pitch=0.0).success
    assert zero_ok.any() and (~zero_ok).any()
    np.testing.assert_allclose(res.pitch[zero_ok], 0.0, atol=1e-12)
    # Where 0 is infeasible, no pitch on a fine grid may be feasible and nearer to 0.
    grid = np.linspace(_pitch(LO), _pitch(HI), 2001)
    for i in np.flatnonzero(~zero_ok)[:30]:
        feasible = grid[solve_ik_batch(np.tile(targets[i], (grid.size, 1)), pitch=grid).success]
        assert abs(res.pitch[i]) <= np.abs(feasible).min() + 1e-9


def test_guess_pitch_is_kept_when_feasible_on_the_solutions_branch():
    # Spec: with pitch=None the feasible pitch nearest to the guess's wins. Where the guess's
    # pitch is feasible on the very branch the solver returned, it must be returned unchanged.
    q = _random_q(2000, seed=5)
    guess = _random_q(2000, seed=6)
    targets, pref = ee_position(q), _pitch(guess)
    res = solve_ik_batch(targets, q_guess=guess)
    at_pref = solve_ik_batch(targets, pitch=pref, q_guess=res.q)
    kept_possible = at_pref.success & _same_branch(at_pref.q, res.q)
    drifted = kept_possible & (np.abs(res.pitch - pref) > 1e-9)
    assert kept_possible.sum() > 100
    assert not drifted.any(), (
        f"{drifted.sum()}/{kept_possible.sum()} targets: guess pitch feasible on the returned "
        f"branch but another pitch returned; first: target {targets[drifted][0].tolist()}, "
        f"q_guess {guess[drifted][0].tolist()}, pitch {res.pitch[drifted][0]} != {pref[drifted][0]}"
    )


def test_guess_pitch_kept_simple_example():
    # Pitch 0 is feasible for (0.1, 0, 0.3) with waist 0 (the no-guess answer), and a guess of
    # pitch 0 on the same elbow branch must keep it.
    p = np.array([0.1, 0.0, 0.3])
    assert solve_ik(p).pitch == 0.0
    res = solve_ik(p, q_guess=[2.0, 0.0, 0.0, 0.0, 0.0])
    assert res.success
    assert res.pitch == pytest.approx(0.0, abs=1e-9), f"q {res.q.tolist()}"


def test_every_reachable_target_is_solved_with_any_guess():
    # "Every reachable position gets a solution": a guess may change the branch, never success.
    q = _random_q(20000, seed=7)
    guess = _random_q(20000, seed=8)
    targets = ee_position(q)
    res = solve_ik_batch(targets, q_guess=guess)
    failed = np.flatnonzero(~res.success)
    assert failed.size == 0, (
        f"{failed.size}/20000 reachable targets unsolved; first: target "
        f"{targets[failed[0]].tolist()}, q_guess {guess[failed[0]].tolist()}, "
        f"error {res.position_error[failed[0]]:.4g} m"
    )


def test_success_iff_exact_with_any_guess():
    # success must mean exactly "FK lands within SUCCESS_TOLERANCE_M", whatever the guess.
    q = _random_q(20000, seed=7)
    guess = _random_q(20000, seed=8)
    targets = ee_position(q)
    res = solve_ik_batch(targets, q_guess=guess)
    exact = _fk_error(res.q, targets) <= SUCCESS_TOLERANCE_M
    wrong = np.flatnonzero(res.success != exact)
    assert wrong.size == 0, (
        f"{wrong.size} targets with success={res.success[wrong[0]]} but FK error "
        f"{_fk_error(res.q, targets)[wrong[0]]:.3g} m; first: target "
        f"{targets[wrong[0]].tolist()}, q_guess {guess[wrong[0]].tolist()}"
    )


def test_reachable_target_solved_with_guess_simple_example():
    p = np.array([0.1, 0.0, 0.1])
    assert solve_ik(p).success
    res = solve_ik(p, q_guess=[-2.0, -1.0, 0.0, 2.0, 0.0])
    assert res.success, f"error {res.position_error:.4g} m, q {res.q.tolist()}"


def _elbow_mirror(q: np.ndarray) -> np.ndarray:
    """The other elbow solution of q: the same wrist point, target and pitch."""
    o1, o2 = RX150_DH.theta_offset[1], RX150_DH.theta_offset[2]
    a2, a3 = RX150_DH.a[1], RX150_DH.a[2]
    t2 = o1 - q[1]  # DH angle of the upper arm
    t23 = t2 - q[2] + o2  # DH angle of the forearm
    psi = np.arctan2(a2 * np.sin(t2) + a3 * np.sin(t23), a2 * np.cos(t2) + a3 * np.cos(t23))
    t2m, t23m = 2 * psi - t2, 2 * psi - t23  # reflect both links about shoulder-wrist line
    out = q.copy()
    out[1] = np.mod(o1 - t2m + np.pi, 2 * np.pi) - np.pi
    out[2] = np.mod(t2m - t23m + o2 + np.pi, 2 * np.pi) - np.pi
    out[3] = _pitch(q) - out[1] - out[2]
    return out


def test_guess_selects_its_elbow_branch():
    # Targets reachable elbow-up and elbow-down at one pitch: each guess gets its own back.
    pairs = []
    for q in _random_q(200, seed=12):
        q[4] = 0.0
        mirrored = _elbow_mirror(q)
        if np.all(mirrored >= LO) and np.all(mirrored <= HI) and np.ptp(q - mirrored) > 0.05:
            pairs.append((q, mirrored))
    assert len(pairs) > 20
    for q, mirrored in pairs:
        p = ee_position(q)
        assert _fk_error(mirrored, p) < 1e-12
        assert not _same_branch(q, mirrored)
        for guess in (q, mirrored):
            np.testing.assert_allclose(solve_ik(p, q_guess=guess).q, guess, atol=1e-9)
            np.testing.assert_allclose(
                solve_ik_batch(p[None], q_guess=guess).q[0], guess, atol=1e-9
            )


# --------------------------------------------------------------------------- unreachable


@pytest.mark.parametrize(
    "target",
    [(1.0, 0.0, 0.2), (0.0, 0.0, 2.0), (2.0, 0.5, -0.8), (-0.6, -0.6, 0.4), (0.4, -0.2, 0.6)],
    ids=["far-forward", "straight-up", "below-floor-far", "behind", "up-right"],
)
def test_unreachable_along_a_ray_returns_the_stretched_arm(target):
    p = np.array(target)
    expected = np.linalg.norm(p - SHOULDER) - max_reach()
    assert expected > 0
    for res in (solve_ik(p), solve_ik_batch(p[None])):
        assert not np.any(res.success)
        _assert_within_limits(np.atleast_2d(res.q))
        assert np.asarray(res.position_error).item() == pytest.approx(expected, abs=1e-6)
        np.testing.assert_allclose(res.position_error, _fk_error(res.q, p), atol=1e-12)


def _nearest_reachable_distance(p: np.ndarray, q_start: np.ndarray) -> float:
    """Distance to the workspace by bounded local optimisation.

    Starts from the solver's own answer (so any local improvement on it shows) and from a few
    seeded random configurations.
    """
    starts = np.vstack([q_start, np.random.default_rng(0).uniform(LO, HI, size=(5, 5))])
    best = np.inf
    for q0 in starts:
        opt = minimize(
            lambda q: np.sum((ee_position(q) - p) ** 2),
            q0,
            method="L-BFGS-B",
            bounds=ARM_JOINT_LIMITS,
            options={"ftol": 1e-15, "gtol": 1e-12},
        )
        best = min(best, float(np.sqrt(opt.fun)))
    return best


@pytest.mark.parametrize(
    "target",
    [(1.0, 0.0, 0.2), (2.0, 0.5, -0.8), (0.3, 0.3, -1.0), (3.0, 1.0, -2.0)],
    ids=["far-forward", "below-floor-far", "steep-below", "far-below-cone"],
)
def test_unreachable_answer_is_the_nearest_reachable_point(target):
    # Spec (nearest=True): the nearest reachable solution. The stretched arm is nearest only
    # where it can point at the target; the shoulder limit stops that below about -28 degrees.
    p = np.array(target)
    res = solve_ik(p, nearest=True)
    assert not res.success
    nearest = _nearest_reachable_distance(p, res.q)
    assert res.position_error <= nearest + 1e-6, (
        f"target {target}: position_error {res.position_error:.6f} m, "
        f"a reachable point lies {nearest:.6f} m away"
    )
    # The default answer (the stretched arm, no search) is never nearer than the search's.
    fast = solve_ik(p)
    assert not fast.success
    assert fast.position_error >= res.position_error - 1e-12
    np.testing.assert_allclose(fast.position_error, _fk_error(fast.q, p), atol=1e-12)


def test_nearest_search_single_and_batch_agree():
    targets = np.array([[0.3, 0.3, -1.0], [0.05, -0.6, 0.5]])
    batch = solve_ik_batch(targets, nearest=True)
    for i, p in enumerate(targets):
        one = solve_ik(p, nearest=True)
        np.testing.assert_allclose(one.q, batch.q[i], atol=1e-9)
        assert not one.success and not batch.success[i]
    # A reachable target is solved the same way with or without the search option.
    p = ee_position(_random_q(1, 3))[0]
    np.testing.assert_array_equal(solve_ik(p, nearest=True).q, solve_ik(p).q)


# --------------------------------------------------------------------------- special targets


@pytest.mark.parametrize("z", [0.05, 0.3, 0.5, 0.55])
def test_target_on_the_waist_axis(z):
    p = np.array([0.0, 0.0, z])
    guess = np.array([1.2, 0.0, 0.0, 0.0, 0.0])
    for res in (solve_ik(p), solve_ik(p, q_guess=guess), solve_ik_batch(p[None], q_guess=guess)):
        assert np.all(res.success) and np.all(np.isfinite(res.q))
        assert _fk_error(res.q, p).max() <= 1e-9
        _assert_within_limits(np.atleast_2d(res.q))


@pytest.mark.parametrize("z", [0.05, 0.3, 0.5, 0.55])
def test_waist_axis_target_keeps_the_guess_waist(z):
    # On the axis any waist angle works, so the one nearest the guess (no spin) must win, in
    # the single and the batch solver alike.
    p = np.array([0.0, 0.0, z])
    guess = np.array([1.2, 0.0, 0.0, 0.0, 0.0])
    assert solve_ik_batch(p[None], q_guess=guess).q[0, 0] == pytest.approx(1.2)
    assert solve_ik(p, q_guess=guess).q[0] == pytest.approx(1.2)


def test_batch_and_single_agree():
    rng = np.random.default_rng(9)
    targets = np.vstack([ee_position(_random_q(150, 10)), rng.uniform(-0.6, 0.6, size=(150, 3))])
    guesses = _random_q(300, 11)
    cases = [
        ({}, lambda i: {}),
        ({"pitch": 0.4}, lambda i: {"pitch": 0.4}),
        ({"q_guess": guesses}, lambda i: {"q_guess": guesses[i]}),
        ({"pitch": 0.4, "q_guess": guesses}, lambda i: {"pitch": 0.4, "q_guess": guesses[i]}),
    ]
    for batch_kw, single_kw in cases:
        batch = solve_ik_batch(targets, **batch_kw)
        for i, p in enumerate(targets):
            one = solve_ik(p, **single_kw(i))
            assert isinstance(one, IKResult)
            assert bool(one.success) == bool(batch.success[i])
            np.testing.assert_allclose(one.q, batch.q[i], atol=1e-9)
            assert one.position_error == pytest.approx(batch.position_error[i], abs=1e-12)


def test_empty_batch():
    res = solve_ik_batch(np.zeros((0, 3)))
    assert res.q.shape == (0, 5) and res.success.shape == (0,)


# --------------------------------------------------------------------------- properties

joint_vectors = st.tuples(
    *[st.floats(float(lo), float(hi), allow_nan=False) for lo, hi in ARM_JOINT_LIMITS]
).map(np.array)
box_points = st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-0.5, 0.7)).map(
    np.array
)


@PROPERTY
@given(q=joint_vectors)
def test_property_round_trip_is_exact(q):
    p = ee_position(q)
    for res in (solve_ik(p), solve_ik(p, q_guess=q)):
        assert res.success
        assert _fk_error(res.q, p) <= 1e-9
        _assert_within_limits(res.q)


@PROPERTY
@given(p=box_points)
def test_property_box_targets_finite_within_limits_and_success_iff_exact(p):
    res = solve_ik(p)
    _assert_within_limits(res.q)
    assert np.isfinite(res.position_error) and np.isfinite(res.pitch)
    assert res.success == (res.position_error <= SUCCESS_TOLERANCE_M)


@PROPERTY
@given(q=joint_vectors, guess=joint_vectors)
def test_property_reachable_with_any_guess_is_solved(q, guess):
    p = ee_position(q)
    res = solve_ik(p, q_guess=guess)
    _assert_within_limits(res.q)
    assert res.success == (res.position_error <= SUCCESS_TOLERANCE_M)
    assert res.success, f"target {p.tolist()}, q_guess {guess.tolist()}: {res.position_error}"


# --------------------------------------------------------------------------- bad input

GOOD = [0.2, 0.0, 0.2]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"position": [0.2, 0.0]}, "position"),
        ({"position": [0.2, 0.0, 0.2, 0.0]}, "position"),
        ({"position": [[0.2, 0.0, 0.2]]}, "position"),
        ({"position": [np.nan, 0.0, 0.2]}, "position"),
        ({"position": [0.2, np.inf, 0.2]}, "position"),
        ({"position": ["a", "b", "c"]}, "position"),
        ({"position": "abc"}, "position"),
        ({"position": None}, "position"),
        ({"q_guess": np.zeros(4)}, "q_guess"),
        ({"q_guess": np.zeros((2, 5))}, "q_guess"),
        ({"q_guess": [0.0, np.nan, 0.0, 0.0, 0.0]}, "q_guess"),
        ({"q_guess": ["a"] * 5}, "q_guess"),
        ({"pitch": np.nan}, "pitch"),
        ({"pitch": "a"}, "pitch"),
        ({"roll": np.inf}, "roll"),
        ({"roll": "x"}, "roll"),
    ],
    ids=lambda v: repr(v)[:40] if isinstance(v, dict) else v,
)
def test_solve_ik_bad_input_names_the_argument(kwargs, name):
    kwargs = {"position": GOOD, **kwargs}
    with pytest.raises(ValueError, match=name):
        solve_ik(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"positions": np.zeros(3)}, "positions"),
        ({"positions": np.zeros((4, 4))}, "positions"),
        ({"positions": np.zeros((4, 3, 1))}, "positions"),
        ({"positions": [[np.nan, 0.0, 0.2]] * 4}, "positions"),
        ({"positions": [[-np.inf, 0.0, 0.2]] * 4}, "positions"),
        ({"positions": [["a", "b", "c"]]}, "positions"),
        ({"q_guess": np.zeros(4)}, "q_guess"),
        ({"q_guess": np.zeros((3, 5))}, "q_guess"),
        ({"q_guess": np.full(5, np.nan)}, "q_guess"),
        ({"q_guess": ["a"] * 5}, "q_guess"),
        ({"pitch": np.nan}, "pitch"),
        ({"pitch": [0.1, 0.2]}, "pitch"),
        ({"pitch": "a"}, "pitch"),
        ({"roll": np.nan}, "roll"),
    ],
    ids=lambda v: repr(v)[:40] if isinstance(v, dict) else v,
)
def test_solve_ik_batch_bad_input_names_the_argument(kwargs, name):
    kwargs = {"positions": [GOOD] * 4, **kwargs}
    with pytest.raises(ValueError, match=name):
        solve_ik_batch(**kwargs)
