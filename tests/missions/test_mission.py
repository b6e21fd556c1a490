"""Tests for rx150_env.missions.mission: the report's seed mission, YAML loading and validation, and
random missions with the seed's structure.

The seed numbers are copied from configs/missions/seed.yaml as literals, so an edit to the file
(or to the loader) that changes the report's mission fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from rx150_env.arm.ik import max_reach, solve_ik, solve_ik_batch
from rx150_env.arm.kinematics import RX150_DH
from rx150_env.missions.mission import (
    MAX_DURATION_S,
    MAX_WAYPOINTS,
    MISSION_NAMES,
    Mission,
    check_reachable,
    load_mission,
    mission_from_dict,
    random_mission,
)

SEED_WAYPOINTS = np.array(
    [
        [0.25, -0.03, 0.25],
        [0.09, -0.34, 0.05],
        [-0.12, -0.31, 0.05],
        [-0.12, -0.31, 0.05],
        [0.25, -0.03, 0.25],
    ]
)
SEED_VELOCITIES = np.array(
    [[0.0, 0.0, 0.0], [-0.1, 0.01, 0.01], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.3, 0.7, 0.0]]
)
SEED_TIMES = np.array([0.0, 3.0, 5.0, 8.0, 10.0])
SHOULDER = np.array([0.0, 0.0, RX150_DH.d[0]])

# A small valid mission for the YAML cases; each error case breaks one thing.
VALID = {
    "name": "custom",
    "description": "two reachable points and back",
    "waypoints": [[0.25, -0.03, 0.25], [0.2, 0.1, 0.15], [0.25, -0.03, 0.25]],
    "times": [0.0, 2.0, 4.0],
    "velocities": [[0.0, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.0]],
}


def _write(tmp_path: Path, data: object, name: str = "mission.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


_DROP = object()  # marks a key to delete


def _with(**changes: object) -> dict:
    data = dict(VALID)
    for key, value in changes.items():
        if value is _DROP:
            del data[key]
        else:
            data[key] = value
    return data


def _via(point: list[float]) -> list[list[float]]:
    """VALID's waypoints with the middle one replaced."""
    return [VALID["waypoints"][0], point, VALID["waypoints"][2]]


# --------------------------------------------------------------------------- seed mission


def test_seed_mission_has_the_numbers_of_seed_yaml():
    m = load_mission("seed")
    assert isinstance(m, Mission) and m.name == "seed" and "seed" in MISSION_NAMES
    assert m.num_waypoints == 5
    np.testing.assert_array_equal(m.waypoints, SEED_WAYPOINTS)
    np.testing.assert_array_equal(m.velocities, SEED_VELOCITIES)
    np.testing.assert_array_equal(m.times, SEED_TIMES)
    assert m.duration == 10.0


def test_seed_mission_arrays_are_read_only():
    # Missions are shared between environments; nobody may edit one in place.
    m = load_mission("seed")
    for arr in (m.waypoints, m.times, m.velocities):
        with pytest.raises(ValueError):
            arr[0] = 1.0


def test_seed_reference_passes_through_the_waypoints():
    m = load_mission("seed")
    q, qd, _ = m.reference(SEED_TIMES)
    np.testing.assert_allclose(q, SEED_WAYPOINTS, atol=1e-12)
    np.testing.assert_allclose(qd, SEED_VELOCITIES, atol=1e-12)
    for t, p in zip(SEED_TIMES, SEED_WAYPOINTS, strict=True):
        np.testing.assert_allclose(m.reference(float(t))[0], p, atol=1e-12)


def test_seed_path_waits_exactly_on_5_to_8_seconds():
    m = load_mission("seed")
    t = np.linspace(5.0, 8.0, 3001)
    q, qd, _ = m.reference(t)
    assert np.all(q == SEED_WAYPOINTS[2])
    assert np.all(qd == 0.0)
    # ... and moves just outside the wait.
    q_out, qd_out, _ = m.reference(np.array([5.0 - 1e-3, 8.0 + 1e-3]))
    assert np.all(np.linalg.norm(qd_out, axis=1) > 1e-4)
    assert np.all(np.linalg.norm(q_out - SEED_WAYPOINTS[2], axis=1) > 0.0)


def test_seed_returns_at_about_0_76_m_per_s():
    m = load_mission("seed")
    _, qd, _ = m.reference(10.0)
    assert np.linalg.norm(qd) == pytest.approx(0.76, abs=0.005)
    # After the end the arm holds the last waypoint.
    q_after, qd_after, _ = m.reference(10.5)
    np.testing.assert_array_equal(q_after, SEED_WAYPOINTS[4])
    np.testing.assert_array_equal(qd_after, 0.0)


def test_seed_mission_passes_its_own_reachability_check():
    m = load_mission("seed")
    check_reachable(m)
    t = np.arange(0.0, m.duration + 1e-9, 0.02)
    assert np.all(solve_ik_batch(m.reference(t)[0]).success)


# --------------------------------------------------------------------------- YAML files


def test_valid_custom_yaml_round_trips_through_to_dict(tmp_path):
    m = load_mission(_write(tmp_path, VALID))
    assert m.to_dict() == VALID
    assert load_mission(str(_write(tmp_path, m.to_dict(), "again.yaml"))) == m
    assert mission_from_dict(m.to_dict()) == m


def test_velocities_and_description_are_optional(tmp_path):
    m = load_mission(_write(tmp_path, _with(velocities=_DROP, description=_DROP)))
    np.testing.assert_array_equal(m.velocities, np.zeros((3, 3)))
    assert m.description == ""


ERROR_CASES = {
    "unknown key": (_with(speed=0.1), ["speed"]),
    "missing name": (_with(name=_DROP), ["name"]),
    "missing waypoints": (_with(waypoints=_DROP), ["waypoints"]),
    "missing times": (_with(times=_DROP), ["times"]),
    "waypoint shape": (_with(waypoints=[[0.25, -0.03], [0.2, 0.1], [0.25, -0.03]]), ["waypoints"]),
    "waypoint ragged": (_with(waypoints=_via([0.2, 0.1])), ["waypoints"]),
    "one waypoint": (_with(waypoints=[[0.25, -0.03, 0.25]], times=[0.0]), ["waypoints"]),
    "times length": (_with(times=[0.0, 2.0]), ["times"]),
    "times equal": (_with(times=[0.0, 2.0, 2.0]), ["times", "increasing"]),
    "times decreasing": (_with(times=[0.0, 3.0, 2.0]), ["times", "increasing"]),
    "times not from 0": (_with(times=[1.0, 2.0, 4.0]), ["times", "0"]),
    "times NaN": (_with(times=[0.0, float("nan"), 4.0]), ["times"]),
    "waypoint NaN": (_with(waypoints=_via([0.2, float("nan"), 0.15])), ["waypoints"]),
    "waypoint inf": (_with(waypoints=_via([0.2, 0.1, float("inf")])), ["waypoints"]),
    "velocities shape": (_with(velocities=[[0.0, 0.0, 0.0]]), ["velocities"]),
    "velocities NaN": (_with(velocities=[[0.0, 0.0, float("nan")]] * 3), ["velocities"]),
    "times text": (_with(times="soon"), ["times"]),
    "empty name": (_with(name=""), ["name"]),
    "description not text": (_with(description=3), ["description"]),
    "below floor": (_with(waypoints=_via([0.2, 0.0, -0.01])), ["waypoint 2", "z"]),
    "not a mapping": ([1, 2, 3], ["mapping"]),
}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_invalid_yaml_is_rejected_naming_the_field(tmp_path, case):
    data, words = ERROR_CASES[case]
    with pytest.raises(ValueError) as exc:
        load_mission(_write(tmp_path, data))
    for word in words:
        assert word in str(exc.value), f"{case}: {word!r} not in {str(exc.value)!r}"


def test_unreachable_waypoint_names_it_and_its_distance(tmp_path):
    far = [1.0, 0.0, 0.2]
    data = _with(waypoints=_via(far))
    with pytest.raises(ValueError, match="waypoint 2") as exc:
        load_mission(_write(tmp_path, data))
    msg = str(exc.value)
    assert "unreachable" in msg
    found = re.search(r"(\d+\.\d+) m", msg)
    assert found, msg
    # (1, 0, 0.2) lies along a ray of the stretched arm: its distance is |p - shoulder| - reach.
    expected = np.linalg.norm(np.array(far) - SHOULDER) - max_reach()
    assert float(found.group(1)) == pytest.approx(expected, abs=1e-3)


def test_path_leaving_the_workspace_names_the_time(tmp_path):
    # Both waypoints are fine, but the end velocity dips the cubic below the mounting plane.
    data = _with(
        waypoints=[[0.25, -0.03, 0.25], [0.0, -0.29, 0.02]],
        times=[0.0, 3.0],
        velocities=[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    )
    with pytest.raises(ValueError, match=r"t = \d+\.\d+ s"):
        load_mission(_write(tmp_path, data))


def test_invalid_yaml_syntax(tmp_path):
    path = _write(tmp_path, "name: [unclosed\nwaypoints: {\n")
    with pytest.raises(ValueError, match="YAML") as exc:
        load_mission(path)
    assert str(path) in str(exc.value)


def test_empty_yaml_file(tmp_path):
    with pytest.raises(ValueError, match="mapping"):
        load_mission(_write(tmp_path, ""))


@pytest.mark.parametrize("missing", ["nowhere.yaml", "nope"])
def test_nonexistent_path_or_name(tmp_path, missing):
    target = str(tmp_path / missing) if missing.endswith(".yaml") else missing
    with pytest.raises(ValueError, match=re.escape(target)):
        load_mission(target)


# --------------------------------------------------------------------------- random missions


def _assert_seed_structure(m: Mission) -> None:
    assert m.num_waypoints == 5
    np.testing.assert_array_equal(m.waypoints[2], m.waypoints[3])  # the wait
    np.testing.assert_array_equal(m.waypoints[4], m.waypoints[0])  # the return
    assert m.times[0] == 0.0 and np.all(np.diff(m.times) > 0)
    for i in (0, 2, 3):  # waypoints 1, 3, 4 (1-based): at rest
        np.testing.assert_array_equal(m.velocities[i], 0.0)
    # The wait really holds still.
    q, qd, _ = m.reference(np.linspace(m.times[2], m.times[3], 101))
    assert np.all(q == m.waypoints[2]) and np.all(qd == 0.0)


def _assert_reachable(m: Mission) -> None:
    check_reachable(m)
    assert np.all(m.waypoints[:, 2] >= 0.0)
    t = np.arange(0.0, m.duration + 1e-9, 0.02)
    path = m.reference(t)[0]
    assert np.all(solve_ik_batch(path).success)
    # Warm-started along the path (as a controller would), the solution never jumps.
    q = solve_ik(path[0]).q
    steps = []
    for p in path[1:]:
        res = solve_ik(p, q_guess=q)
        assert res.success
        steps.append(np.abs(res.q - q).max())
        q = res.q
    assert max(steps) < 0.25


def test_random_mission_is_deterministic_per_seed():
    a = random_mission(np.random.default_rng(123))
    b = random_mission(np.random.default_rng(123))
    assert a == b
    assert a.to_dict() == b.to_dict()
    assert random_mission(np.random.default_rng(124)) != a
    # The generator advances: two draws from one generator differ.
    rng = np.random.default_rng(123)
    assert random_mission(rng) == a
    assert random_mission(rng) != a


def test_random_mission_has_the_seed_structure_and_is_reachable():
    m = random_mission(np.random.default_rng(0))
    _assert_seed_structure(m)
    _assert_reachable(m)


def test_fifty_random_missions_are_valid():
    missions = [random_mission(np.random.default_rng(seed)) for seed in range(50)]
    assert len({m.waypoints.tobytes() for m in missions}) == 50
    for m in missions:
        _assert_seed_structure(m)
        check_reachable(m)
        # A random mission must survive the same validation as a YAML file.
        assert mission_from_dict(m.to_dict()) == m
        t = np.arange(0.0, m.duration + 1e-9, 0.02)
        assert np.all(solve_ik_batch(m.reference(t)[0]).success)


def test_random_mission_warm_start_is_continuous_for_a_few_seeds():
    for seed in range(3):
        _assert_reachable(random_mission(np.random.default_rng(seed)))


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"max_speed": 0.0}, "max_speed"),
        ({"max_speed": -1.0}, "max_speed"),
        ({"max_speed": float("nan")}, "max_speed"),
        ({"wait_time": 0.0}, "wait_time"),
        ({"min_segment_time": -1.0}, "min_segment_time"),
        ({"max_tries": 0}, "max_tries"),
    ],
)
def test_random_mission_bad_arguments(kwargs, word):
    with pytest.raises(ValueError, match=word):
        random_mission(np.random.default_rng(0), **kwargs)


@pytest.mark.parametrize("rng", [0, None, "seed"], ids=["int", "None", "str"])
def test_random_mission_rejects_a_non_generator(rng):
    with pytest.raises(ValueError, match="rng"):
        random_mission(rng)


# --------------------------------------------------------------------------- short segments


def _short_last_segment(velocity: list[float], h: float = 0.005) -> dict:
    """VALID with a last segment of ``h`` s that arrives with ``velocity``: the cubic swings
    out by about ``|velocity| * h * 4 / 27`` between two samples of a 100 Hz grid."""
    wp = VALID["waypoints"]
    return _with(
        waypoints=[wp[0], wp[1], wp[1]],
        times=[0.0, 2.0, 2.0 + h],
        velocities=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], velocity],
    )


@pytest.mark.parametrize(
    "velocity, words",
    [
        ([0.0, 0.0, 2000.0], ["between waypoints 2 and 3", "below the mounting plane", "z = -"]),
        ([-2000.0, 0.0, 0.0], ["leaves the workspace", "t = 2.00 s"]),
    ],
    ids=["dips-below-the-floor", "leaves-the-reach"],
)
def test_a_segment_shorter_than_the_sampling_step_is_checked(velocity, words):
    data = _short_last_segment(velocity)
    m = Mission(data["name"], data["waypoints"], data["times"], data["velocities"])
    # The path really leaves: more than a metre below the floor, or far out of reach.
    t = np.linspace(2.0, 2.005, 101)
    path = m.reference(t)[0]
    assert path[:, 2].min() < -1.0 or np.abs(path[:, 0]).max() > 1.0
    with pytest.raises(ValueError) as exc:
        mission_from_dict(data)
    for word in words:
        assert word in str(exc.value), str(exc.value)


@pytest.mark.parametrize("h", [1e-6, 1e-3, 0.004, 0.05, 0.5])
def test_the_lowest_point_of_a_segment_is_found_exactly(h):
    # Dip to exactly -1 cm below z = 0.01 + ...: choose the arrival speed that makes the minimum
    # of z0 - V tau^2 / h + V tau^3 / h^2 (at tau = 2h/3) equal to -0.01 m.
    z0 = VALID["waypoints"][1][2]
    speed = (z0 + 0.01) * 27 / (4 * h)
    data = _short_last_segment([0.0, 0.0, speed], h)
    with pytest.raises(ValueError, match=r"z = -0\.0100 m"):
        mission_from_dict(data)
    # Arriving a little slower keeps the path above the floor: accepted if it stays in reach.
    ok = _short_last_segment([0.0, 0.0, 0.5 * speed], h)
    try:
        mission_from_dict(ok)
    except ValueError as exc:
        assert "mounting plane" not in str(exc)


# --------------------------------------------------------------------------- limits


def _timed(fn, *args):
    import time

    start = time.perf_counter()
    with pytest.raises(ValueError) as exc:
        fn(*args)
    return time.perf_counter() - start, str(exc.value)


@pytest.mark.parametrize("via", ["dict", "yaml"])
def test_a_1e12_second_mission_is_refused_at_once_naming_the_limit(tmp_path, via):
    data = _with(times=[0.0, 2.0, 1e12])
    args = (data,) if via == "dict" else (_write(tmp_path, data),)
    elapsed, msg = _timed(mission_from_dict if via == "dict" else load_mission, *args)
    assert "MAX_DURATION_S" in msg and f"{MAX_DURATION_S:g}" in msg
    assert elapsed < 1.0


def test_a_200000_waypoint_file_is_refused_at_once_naming_the_limit(tmp_path):
    n = 200_000
    path = tmp_path / "huge.yaml"
    path.write_text(
        "name: huge\nwaypoints:\n"
        + "- [0.25, -0.03, 0.25]\n" * n
        + "times: ["
        + ", ".join(str(i) for i in range(n))
        + "]\n"
    )
    elapsed, msg = _timed(load_mission, path)
    assert "limit" in msg and str(path) in msg
    assert elapsed < 1.0


def test_200000_waypoints_as_data_are_refused_before_any_array_is_built():
    n = 200_000
    data = {"name": "huge", "waypoints": [[0.25, -0.03, 0.25]] * n, "times": list(range(n))}
    elapsed, msg = _timed(mission_from_dict, data)
    assert "MAX_WAYPOINTS" in msg and "200000" in msg
    assert elapsed < 1.0


def test_the_largest_allowed_mission_still_loads():
    # MAX_WAYPOINTS points on a small circle, 0.5 s apart: legal, and checked in well under
    # the time the old 100 Hz sampling took for long missions.
    n = MAX_WAYPOINTS
    theta = np.linspace(0.0, 0.5, n)
    wp = np.stack([0.25 * np.cos(theta), 0.25 * np.sin(theta), np.full(n, 0.2)], axis=1)
    m = mission_from_dict(
        {"name": "long", "waypoints": wp.tolist(), "times": (0.5 * np.arange(n)).tolist()}
    )
    assert m.num_waypoints == n and m.duration <= MAX_DURATION_S
