"""Tests for rx150_env.missions.scoring: episode scores from logged joints, and the lag estimate.

Logs are built from the seed mission's own reference, pushed through IK, so the measured path
is known exactly: a shifted copy of the plan (known lag), the plan plus a known offset (known
errors), or something unrelated to the plan (no lag).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.arm.ik import solve_ik_batch
from rx150_env.arm.kinematics import SEED_DH, ee_position
from rx150_env.missions.mission import load_mission, random_mission
from rx150_env.missions.scoring import (
    LAG_MIN_IMPROVEMENT,
    LAG_RANGE_S,
    LAG_RESOLUTION_S,
    NO_LAG,
    EpisodeScore,
    estimate_lag,
    score_episode,
)

MISSION = load_mission("seed")
DT = 0.02
TIMES = np.arange(round(MISSION.duration / DT) + 1) * DT  # 0 .. 10 s, as the env logs
PROPERTY = settings(max_examples=25, deadline=None, derandomize=True, database=None)


def _joints_for(positions: np.ndarray) -> np.ndarray:
    res = solve_ik_batch(positions)
    assert np.all(res.success)
    return res.q


def _delayed_log(delay_s: float) -> np.ndarray:
    """Joints whose end effector follows the plan exactly, ``delay_s`` late."""
    return _joints_for(MISSION.reference(TIMES - delay_s)[0])


def _brute_force_lag(times: np.ndarray, measured: np.ndarray, around_s: float) -> float:
    """Every shift of the 0.1 ms lattice within 0.1 s of ``around_s``, through
    ``Mission.reference`` itself (the whole range would take seconds)."""
    n = np.arange(round(around_s / 1e-4) - 1000, round(around_s / 1e-4) + 1001)
    cost = []
    for chunk in np.array_split(n, 4):
        taus = chunk / 1e4
        ref = MISSION.reference((times[None, :] - taus[:, None]).ravel())[0]
        diff = ref.reshape(taus.size, times.size, 3) - measured[None]
        cost.append(np.einsum("kij,kij->k", diff, diff))
    return float(n[np.argmin(np.concatenate(cost))] / 1e4)


# --------------------------------------------------------------------------- lag


def test_log_delayed_50_ms_has_a_50_ms_lag():
    score = score_episode(TIMES, _delayed_log(0.050), MISSION)
    assert score.lag_s == pytest.approx(0.050, abs=LAG_RESOLUTION_S / 2)
    # Same shape, shifted: the errors come from the delay alone.
    assert score.rms_error_m > 1e-3


@PROPERTY
@given(steps=st.integers(-4000, 12000).filter(lambda n: n != 0))
def test_property_delay_on_the_lattice_is_recovered_exactly(steps):
    # A delay of n * 0.1 ms anywhere inside the searched range (-0.4 .. 1.2 s) comes back
    # (no delay at all has no lag: test_exact_tracking_scores_zero_and_succeeds).
    delay = steps / 1e4
    lag = estimate_lag(TIMES, ee_position(_delayed_log(delay)), MISSION)
    assert lag == pytest.approx(delay, abs=LAG_RESOLUTION_S / 2)


@pytest.mark.parametrize("delay_s", [0.0038, 0.068, 0.3314])
def test_lag_search_agrees_with_an_exhaustive_search(delay_s):
    # A delayed log with 2 mm of noise (the lag is no longer exactly on the lattice): the fast
    # search must land on the lattice point an exhaustive search picks.
    rng = np.random.default_rng(int(delay_s * 1e4))
    measured = MISSION.reference(TIMES - delay_s)[0] + rng.normal(0.0, 0.002, (TIMES.size, 3))
    assert estimate_lag(TIMES, measured, MISSION) == _brute_force_lag(TIMES, measured, delay_s)


def test_static_arm_has_no_lag():
    # An arm that never moves: shifting the plan later keeps lowering the cost up to the end
    # of the range (more of the plan sits at its start), which is not an alignment.
    measured = np.tile(MISSION.waypoints[0], (TIMES.size, 1))
    assert math.isnan(estimate_lag(TIMES, measured, MISSION))
    score = score_episode(TIMES, _joints_for(measured), MISSION)
    assert math.isnan(score.lag_s)


def test_path_of_another_mission_has_no_lag():
    other = random_mission(np.random.default_rng(4))
    measured = other.reference(TIMES * other.duration / MISSION.duration)[0]
    assert math.isnan(estimate_lag(TIMES, measured, MISSION))


def test_constant_offset_has_no_lag():
    # Right timing, 3 mm too high: no shift helps, so there is no lag to report (J(best) equals
    # J(0) to within the rule's margin), although the path tracks.
    measured = MISSION.reference(TIMES)[0] + [0.0, 0.0, 0.003]
    assert math.isnan(estimate_lag(TIMES, measured, MISSION))


def test_clearly_better_rule_threshold():
    # A 50 ms late copy of the plan plus noise. The shift removes the delay's share of the mean
    # squared distance, D / (D + noise power): kept at 20 %, NaN at 1 % (rule: at least
    # LAG_MIN_IMPROVEMENT = 5 %).
    on_time = MISSION.reference(TIMES)[0]
    late = MISSION.reference(TIMES - 0.050)[0]
    delay_power = float(np.mean(np.sum((late - on_time) ** 2, axis=1)))
    unit = np.random.default_rng(1).normal(size=(TIMES.size, 3))
    unit /= math.sqrt(float(np.mean(np.sum(unit**2, axis=1))))
    assert LAG_MIN_IMPROVEMENT == 0.05
    for share, has_lag in ((0.20, True), (0.01, False)):
        noise = unit * math.sqrt(delay_power * (1.0 - share) / share)
        lag = estimate_lag(TIMES, late + noise, MISSION)
        assert math.isnan(lag) != has_lag, f"share {share}: lag {lag}"
        if has_lag:
            assert lag == pytest.approx(0.050, abs=0.01)


def test_lag_ignores_samples_after_the_mission():
    # The log may run on after the last waypoint (the arm at rest); the lag uses the mission.
    times = np.arange(round(12.0 / DT) + 1) * DT
    joints = _joints_for(MISSION.reference(times - 0.020)[0])
    assert score_episode(times, joints, MISSION).lag_s == pytest.approx(0.020, abs=5e-5)


# --------------------------------------------------------------------------- score fields


def test_score_fields_against_hand_computed_values():
    # The measured path is the plan plus a vertical offset growing 1 mm per second, so the error
    # at time t is exactly 1e-3 * t m: RMS sqrt(mean(t^2)) mm, max 10 mm, and at the waypoint
    # times 0, 3, 5, 8, 10 s errors of 0, 3, 5, 8, 10 mm.
    rate = 1e-3
    offset = np.zeros((TIMES.size, 3))
    offset[:, 2] = rate * TIMES
    joints = _joints_for(MISSION.reference(TIMES)[0] + offset)
    score = score_episode(TIMES, joints, MISSION, tolerance_m=0.006)
    assert isinstance(score, EpisodeScore)
    assert score.rms_error_m == pytest.approx(rate * math.sqrt(np.mean(TIMES**2)), abs=1e-9)
    assert score.max_error_m == pytest.approx(0.010, abs=1e-9)
    np.testing.assert_allclose(
        score.waypoint_errors_m, [0.0, 0.003, 0.005, 0.008, 0.010], atol=1e-9
    )
    assert score.num_waypoints == 5
    assert score.waypoints_reached == 3  # 0, 3 and 5 mm are within 6 mm
    assert score.success is False
    assert score.tolerance_m == 0.006
    d = score.to_dict()
    assert d["waypoint_errors_m"] == list(score.waypoint_errors_m)
    assert d["waypoints_reached"] == 3


def test_exact_tracking_scores_zero_and_succeeds():
    score = score_episode(TIMES, _joints_for(MISSION.reference(TIMES)[0]), MISSION)
    assert score.rms_error_m < 1e-9 and score.max_error_m < 1e-9
    assert score.waypoints_reached == 5 and score.success
    assert math.isnan(score.lag_s)  # no shift improves on a perfect match


def test_waypoint_error_interpolates_between_samples():
    # Samples every 0.3 s miss the waypoint at 5 s: the measured path is interpolated there.
    times = np.arange(0.0, 10.5, 0.3)
    times[-1] = 10.0  # the log must reach the mission's end
    joints = _joints_for(MISSION.reference(times)[0])
    measured = ee_position(joints)
    expected = np.array([np.interp(5.0, times, measured[:, k]) for k in range(3)])
    score = score_episode(times, joints, MISSION)
    assert score.waypoint_errors_m[2] == pytest.approx(
        float(np.linalg.norm(expected - MISSION.waypoints[2])), abs=1e-12
    )
    assert score.waypoint_errors_m[2] > 1e-4  # the chord really is off the curve


def test_dh_table_changes_the_score():
    joints = _delayed_log(0.0)
    ours = score_episode(TIMES, joints, MISSION)
    seed_table = score_episode(TIMES, joints, MISSION, table=SEED_DH)
    expected = np.linalg.norm(ee_position(joints, SEED_DH) - MISSION.reference(TIMES)[0], axis=1)
    assert seed_table.max_error_m == pytest.approx(float(expected.max()), abs=1e-12)
    assert seed_table.max_error_m > ours.max_error_m + 1e-4


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"times": TIMES[:, None]}, "times must be"),
        ({"joints": np.zeros((TIMES.size, 4))}, "joints"),
        ({"times": TIMES[::-1]}, "strictly increasing"),
        ({"times": TIMES[TIMES <= 9.0], "joints": np.zeros(((TIMES <= 9.0).sum(), 5))}, "covers"),
        ({"tolerance_m": 0.0}, "tolerance_m"),
    ],
)
def test_bad_input_names_the_field(kwargs, match):
    args = {"times": TIMES, "joints": np.zeros((TIMES.size, 5)), "mission": MISSION, **kwargs}
    with pytest.raises(ValueError, match=match):
        score_episode(**args)


def test_delay_beyond_the_searched_range_has_no_lag():
    # The best shift sits at the range's end: the search found no minimum, so no lag.
    delay = LAG_RANGE_S[1] + 0.2
    assert math.isnan(estimate_lag(TIMES, ee_position(_delayed_log(delay)), MISSION))


def test_scores_without_lag_still_compare_equal():
    # NaN != NaN, but a score (and its dict) must equal its recomputation: the env's info and
    # the determinism tests compare them. The lag is the one shared NO_LAG object.
    measured = np.tile(MISSION.waypoints[0], (TIMES.size, 1))
    joints = _joints_for(measured)
    a, b = score_episode(TIMES, joints, MISSION), score_episode(TIMES, joints, MISSION)
    assert math.isnan(a.lag_s) and a.lag_s is NO_LAG
    assert a == b and a.to_dict() == b.to_dict()
    assert [a.to_dict()] == [b.to_dict()]
