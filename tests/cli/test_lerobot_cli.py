"""``rx150 collect --format lerobot`` where LeRobot is missing (the main .venv): one clear line
that says where LeRobot lives, before any episode runs or any folder is made."""

from __future__ import annotations

import importlib.util

import pytest

from rx150_env.cli.app import main

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("lerobot") is not None, reason="LeRobot is installed here"
)


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (
            ["collect", "--env", "RX150PickPlace-v0", "--format", "lerobot", "--episodes", "1"],
            "--format lerobot",
        ),
        (["convert-dataset", "datasets/rx150/pickplace-scripted-v0"], "convert-dataset"),
        # Each names what the user ran: teleop has no --format option (issue 30).
        (["teleop", "--episodes", "1"], "teleop"),
        (["compare-demos", "datasets/lerobot/rx150/pickplace-teleop"], "compare-demos"),
    ],
)
def test_lerobot_commands_say_where_lerobot_lives(argv, names, tmp_path, capsys) -> None:
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "scripts/setup_lerobot.sh" in err and ".venv-lerobot/bin/rx150" in err
    assert f": {names} needs LeRobot" in err, err
    if names != "--format lerobot":
        assert "--format" not in err, err
    assert not (tmp_path / "out").exists()
