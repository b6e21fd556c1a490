"""``rx150 score`` on a recorded bag gives the env's own episode score."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("rosbags")

from rx150_env.cli.app import main  # noqa: E402
from rx150_env.logs import from_episode, read_log  # noqa: E402
from rx150_env.logs.bags import write_bag  # noqa: E402
from rx150_env.policies import CONTROLLERS, ScriptedBaseline  # noqa: E402
from rx150_env.rl.evaluation import run_episode  # noqa: E402


@pytest.fixture(scope="module")
def episode():
    """One scripted-baseline episode of the seed mission, scored by the env."""
    env = gym.make("RX150Waypoints-v0", mission="seed")
    policy = ScriptedBaseline(env, CONTROLLERS["compensated"])
    out = run_episode(env, policy, 0, 0, policy.reset)
    env.close()
    return out


def test_score_and_the_env_give_one_answer_in_both_windows(episode, tmp_path, capsys):
    """The report's score (to the mission's end) is the default of both ``rx150 score`` and
    the env; the whole episode (the settle too) is ``--end log`` and ``score_window="episode"``
    (issue 30 §3: 0.243 against 0.281 m before)."""
    env = gym.make("RX150Waypoints-v0", mission="seed", score_window="episode")
    policy = ScriptedBaseline(env, CONTROLLERS["compensated"])
    whole = run_episode(env, policy, 0, 0, policy.reset)
    env.close()
    np.testing.assert_array_equal(whole.joints, episode.joints)
    bag = write_bag(from_episode(episode), tmp_path / "seed", fmt="ros2-sqlite3")
    for end, want in (([], episode.score), (["--end", "log"], whole.score)):
        assert main(["score", str(bag), "--mission", "seed", *end, "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        for key, value in want.to_dict().items():
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (end, key)
    assert episode.score.rms_error_m != pytest.approx(whole.score.rms_error_m, rel=1e-6)


def test_score_start_interpolates_a_wall_clock_log(episode, tmp_path, capsys):
    """A log of a real arm has its samples where its clock put them: none at --start nor at
    the mission's end. The window's edges are interpolated, as the scorer does inside."""
    log = from_episode(episode)
    rng = np.random.default_rng(3)
    lead = 0.4123  # the mission starts this long after the log's first sample
    t = np.arange(log.time.size) * 0.02 + rng.uniform(-0.004, 0.004, log.time.size)
    t[0] = 0.0
    t = np.sort(t)
    tm = np.clip(t + 0.0031, 0.0, log.time[-1])  # mission times: none at 0 nor at the end
    wall = np.concatenate([[0.0], lead + tm])  # one sample of the arm at rest first
    q = np.stack([np.interp(tm, log.time, log.q[:, j]) for j in range(5)], 1)
    q = np.vstack([log.q[:1], q])
    bag = write_bag(type(log)(wall, q), tmp_path / "wall.bag", fmt="ros1")
    assert main(["score", str(bag), "--mission", "seed", "--start", str(lead), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["rms_error_m"] == pytest.approx(episode.score.rms_error_m, rel=0.05)
    assert got["waypoints_reached"] == episode.score.waypoints_reached


def test_score_of_a_bag_of_the_seed_mission_is_the_episode_score(episode, tmp_path, capsys):
    log = from_episode(episode)
    np.testing.assert_array_equal(log.q, episode.joints)
    bag = write_bag(log, tmp_path / "seed", fmt="ros2-sqlite3")
    np.testing.assert_allclose(read_log(bag).time, episode.times, rtol=0, atol=1e-12)
    assert (
        main(
            [
                "score",
                str(bag),
                "--mission",
                "seed",
                "--json",
                "--out",
                str(tmp_path / "out"),
            ]
        )
        == 0
    )
    got = json.loads(capsys.readouterr().out)
    want = episode.score.to_dict()
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    for name in ("trajectory_3d.png", "tracking.png"):
        assert (tmp_path / "out" / name).read_bytes()[:4] == b"\x89PNG"


def test_score_names_a_log_too_short_for_the_mission(episode, tmp_path, capsys):
    bag = tmp_path / "short.bag"
    log = from_episode(episode)
    cut = type(log)(log.time[:100], log.q[:100])
    write_bag(cut, bag, fmt="ros1")
    assert main(["score", str(bag), "--mission", "seed"]) == 2
    assert "the mission needs" in capsys.readouterr().err
