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
                "--end",
                "log",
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
