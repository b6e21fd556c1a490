"""Other arms' logs are never taken as an RX150's (issue 31 §7): a CSV's ``# robot_model:``
comment, or joints beyond the RX150's ranges, refuse a log on ``score``, ``replay`` and
``sysid`` unless ``--as-model rx150``."""

from __future__ import annotations

import gymnasium as gym
import pytest

from rx150_env.cli.app import main
from rx150_env.errors import LoadError
from rx150_env.logs import from_episode, read_log, write_csv
from rx150_env.policies import CONTROLLERS, ScriptedBaseline
from rx150_env.rl.evaluation import run_episode


@pytest.fixture(scope="module")
def seed_log(tmp_path_factory):
    env = gym.make("RX150Waypoints-v0", mission="seed")
    policy = ScriptedBaseline(env, CONTROLLERS["compensated"])
    episode = run_episode(env, policy, 0, 0, policy.reset)
    env.close()
    folder = tmp_path_factory.mktemp("log")
    write_csv(from_episode(episode), folder)
    return folder


def _declare(folder, tmp_path, model: str):
    out = tmp_path / model
    out.mkdir()
    text = (folder / "joints.csv").read_text()
    (out / "joints.csv").write_text(f"# robot_model: {model}\n{text}")
    return out


@pytest.mark.parametrize("command", ["score", "replay", "sysid"])
def test_a_log_declared_of_another_arm_is_refused_without_as_model(
    seed_log, tmp_path, capsys, command
) -> None:
    other = _declare(seed_log, tmp_path, "wx200")
    extra = {
        "score": [],
        "replay": [],
        "sysid": ["--fit", "delay", "--max-iter", "1", "--out", str(tmp_path / "p.yaml")],
    }[command]
    assert main([command, str(other), *extra]) == 2
    err = capsys.readouterr().err
    assert "declares robot_model 'wx200', not 'rx150'" in err and "--as-model rx150" in err
    if command == "score":
        assert main([command, str(other), "--as-model", "rx150", "--json"]) == 0


def test_a_log_declared_an_rx150_reads_as_one(seed_log, tmp_path) -> None:
    mine = _declare(seed_log, tmp_path, "rx150")
    assert len(read_log(mine)) == len(read_log(seed_log))


def test_joints_beyond_the_rx150s_ranges_say_another_arm(seed_log, tmp_path) -> None:
    lines = (seed_log / "joints.csv").read_text().splitlines()
    header = lines[0].split(",")
    col = header.index("shoulder")
    rows = [line.split(",") for line in lines[1:]]
    rows[10][col] = "2.4"  # beyond the RX150's 1.745 rad (a WidowX 200's shoulder goes there)
    out = tmp_path / "wide"
    out.mkdir()
    (out / "joints.csv").write_text("\n".join([lines[0], *(",".join(r) for r in rows)]) + "\n")
    with pytest.raises(LoadError, match=r"joint 'shoulder' reaches 2.400 rad, beyond the RX150"):
        read_log(out)
    assert len(read_log(out, as_model="rx150")) == len(rows)
