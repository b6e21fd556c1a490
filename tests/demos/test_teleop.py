"""Keyboard teleoperation (rx150_env.demos.teleop, ``rx150 teleop``): a scripted key stream goes
through the same input layer as a person's keys, picks and places the cube, and is recorded
as a LeRobot dataset that loads offline.

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not installed.
"""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = pytest.mark.lerobot

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

import rx150_env  # noqa: E402, F401
from rx150_env.arm.grasp import grasp_ee_height  # noqa: E402
from rx150_env.cli.app import main  # noqa: E402
from rx150_env.demos.comparison import compare_demos  # noqa: E402
from rx150_env.demos.lerobot_dataset import collect_lerobot, episode_arrays, read_rx150_meta  # noqa: E402
from rx150_env.demos.teleop import (  # noqa: E402
    KEYS,
    GamepadKeys,
    ScriptedKeys,
    TeleopController,
    record_teleop,
)
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.policies.pick_place import PickPlaceExpert  # noqa: E402

ENV_ID = "RX150PickPlace-v0"
STEP = 0.005


def _moves(
    start: np.ndarray, goal: np.ndarray, wait: int = 12
) -> tuple[list[list[str]], np.ndarray]:
    """Key presses (one per axis per step) taking the gripper target from start to goal."""
    n = np.round((goal - start) / STEP).astype(int)
    keys = [("w", "s"), ("a", "d"), ("r", "f")]
    steps: list[list[str]] = []
    for i in range(int(np.abs(n).max())):
        steps.append([keys[a][0 if n[a] > 0 else 1] for a in range(3) if abs(n[a]) > i])
    return steps + [[]] * wait, start + STEP * n


def person_keys(seed: int) -> list[list[str]]:
    """What a person would type for the episode of ``seed``: over the cube, turn the wrist to
    its faces and open the gripper, down, close, up, over the target, down, save."""
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    controller = TeleopController(env)
    layout = u.task.goal_layout
    o = obs["observation"]
    cube = np.asarray(o[layout["object_pos"]], dtype=np.float64)
    w, x, y, z = (float(v) for v in o[layout["object_quat"]])
    cube_yaw = math.atan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
    target = np.asarray(obs["desired_goal"], dtype=np.float64)
    p = controller.target.copy()
    env.close()
    lift = grasp_ee_height(cube[2]) - cube[2]  # ee height above the held cube's centre
    turn = (cube_yaw - controller.yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4
    steps: list[list[str]] = [["o"]] + [["q" if turn > 0 else "e"]] * int(
        round(abs(turn) / math.radians(5))
    )
    for goal, extra in (
        (np.append(cube[:2], grasp_ee_height(cube[2]) + 0.05), []),
        (np.append(cube[:2], grasp_ee_height(cube[2])), [["c"]] + [[]] * 15),
        (np.append(cube[:2], max(target[2] + lift, grasp_ee_height(cube[2])) + 0.05), []),
        (target + (0, 0, lift + 0.05), []),
        (target + (0, 0, lift), [[]] * 20),
    ):
        moves, p = _moves(p, goal)
        steps += moves + extra
    return steps + [["enter"]]


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    out = tmp_path_factory.mktemp("teleop")
    keys = person_keys(21) + [["x"]] + person_keys(23)  # save one, discard 22, save 23
    # Episode 22 is discarded at its first step; episode 23's keys were planned for seed 23.
    return record_teleop(ENV_ID, ScriptedKeys(keys), out, seed=21, episodes=2), out


def test_scripted_key_stream_records_a_successful_episode(session) -> None:
    result, out = session
    assert result.saved == 2 and result.discarded == 1 and result.success == [True, True]
    dataset = LeRobotDataset("rx150/pickplace-teleop", root=result.path)
    assert dataset.num_episodes == 2 and dataset.meta.robot_type == "rx150"
    meta = read_rx150_meta(result.path)
    assert [e["seed"] for e in meta["episodes"]] == [21, 23]
    assert all(e["final_distance_m"] < 0.02 for e in meta["episodes"])
    first = episode_arrays(dataset, 0)
    assert bool(first["next.success"][-1]) and bool(first["next.done"][-1])
    assert len(first["action"]) == meta["episodes"][0]["length"] > 150  # longer than 3 s


def test_keys_move_the_gripper_target() -> None:
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    c = TeleopController(env)
    start = c.target.copy()
    for key, axis, sign in (("w", 0, 1), ("a", 1, 1), ("r", 2, 1), ("s", 0, -1), ("f", 2, -1)):
        before = c.target.copy()
        assert c.press(key) is None
        np.testing.assert_allclose(c.target - before, sign * STEP * np.eye(3)[axis], atol=1e-12)
    yaw = c.yaw
    c.press("q")
    assert c.yaw == pytest.approx(yaw + math.radians(5))
    c.press("c")
    assert c.action()[5] == pytest.approx(-1.0)
    assert (
        c.press("enter") == "save"
        and c.press("backspace") == "discard"
        and c.press("esc") == "quit"
    )
    with pytest.raises(ConfigError, match="key must be one of"):
        c.press("F1")
    for _ in range(200):  # far out of reach: the target stops where the arm can still go
        c.press("w")
    assert c.unreachable and np.linalg.norm(c.target - start) < 0.5
    assert set(KEYS) >= {"w", "s", "a", "d", "r", "f", "q", "e", "c", "o", "enter", "esc"}


class ScriptedPad:
    """A gamepad that plays back recorded sticks and buttons, one frame per control step,
    under LeRobot's ``GamepadTeleop`` (in place of its pygame ``GamepadController``: the same
    ``InputController`` interface a physical gamepad is read through)."""

    def __init__(self, frames: list[tuple[tuple[float, float, float], str, object]]) -> None:
        from lerobot.teleoperators.gamepad.gamepad_utils import InputController

        self._base = InputController()
        self._frames = iter(frames)
        self._now: tuple[tuple[float, float, float], str, object] = ((0.0, 0.0, 0.0), "stay", None)

    def update(self) -> None:  # GamepadTeleop calls it twice a poll; the frame advances once
        pass

    def get_deltas(self) -> tuple[float, float, float]:
        self._now = next(self._frames, ((0.0, 0.0, 0.0), "stay", None))
        return self._now[0]

    def gripper_command(self) -> str:
        return self._now[1]

    def should_intervene(self) -> bool:
        return False

    def get_episode_end_status(self) -> object:
        return self._now[2]

    def stop(self) -> None:
        pass


def _pad_frames(keys: list[list[str]]) -> list[tuple[tuple[float, float, float], str, object]]:
    """The sticks and buttons a person holds to type ``keys`` (one frame per control step):
    a full stick on each axis a move key names, the gripper buttons, success to save."""
    from lerobot.teleoperators.utils import TeleopEvents

    axes = {"w": (0, 1), "s": (0, -1), "a": (1, 1), "d": (1, -1), "r": (2, 1), "f": (2, -1)}
    frames = []
    for step in keys:
        d = [0.0, 0.0, 0.0]
        grip, event = "stay", None
        for k in step:
            if k in axes:
                d[axes[k][0]] = float(axes[k][1])
            elif k in ("c", "o"):
                grip = "close" if k == "c" else "open"
            elif k == "enter":
                event = TeleopEvents.SUCCESS
            else:
                raise AssertionError(f"no gamepad input for key {k!r}")
        frames.append(((d[0], d[1], d[2]), grip, event))
    return frames


def test_a_gamepad_stream_through_lerobots_teleoperator_records_a_success(tmp_path) -> None:
    from lerobot.teleoperators.gamepad import GamepadTeleop, GamepadTeleopConfig

    # LeRobot's gamepad has no yaw axis: a seed whose cube needs no wrist turn.
    seed = next(s for s in range(100) if not {"q", "e"} & {k for st in person_keys(s) for k in st})
    teleop = GamepadTeleop(GamepadTeleopConfig(calibration_dir=tmp_path / "calibration"))
    teleop.gamepad = ScriptedPad(_pad_frames(person_keys(seed)))  # connected, scripted
    keys = GamepadKeys(teleop, dt=0.02, presses_per_s=50.0)  # full stick: a press a step
    result = record_teleop(ENV_ID, keys, tmp_path / "out", seed=seed, episodes=1)
    assert result.saved == 1 and result.success == [True]
    meta = read_rx150_meta(result.path)
    assert meta["episodes"][0]["seed"] == seed and meta["episodes"][0]["final_distance_m"] < 0.02
    keys.close()
    assert not teleop.is_connected


def test_gamepad_sticks_become_presses_at_the_stated_rate(tmp_path) -> None:
    from lerobot.teleoperators.gamepad import GamepadTeleop, GamepadTeleopConfig
    from lerobot.teleoperators.utils import TeleopEvents

    half = [((0.5, -1.0, 0.0), "stay", None)] * 50 + [((0.0, 0.0, 0.0), "close", None)]
    teleop = GamepadTeleop(GamepadTeleopConfig(calibration_dir=tmp_path / "calibration"))
    teleop.gamepad = ScriptedPad(half + [((0.0, 0.0, 0.0), "stay", TeleopEvents.FAILURE)])
    keys = GamepadKeys(teleop, dt=0.02, presses_per_s=20.0)
    pressed = [k for _ in range(50) for k in keys.poll()]  # one second
    assert pressed.count("w") == 10 and pressed.count("d") == 20 and len(pressed) == 30
    assert keys.poll() == ["c"] and keys.poll() == ["backspace"]
    with pytest.raises(ConfigError, match="presses_per_s"):
        GamepadKeys(teleop, presses_per_s=0.0)


def test_rx150_teleop_cli_with_a_key_script(tmp_path, capsys) -> None:
    script = tmp_path / "keys.txt"
    script.write_text(
        "# a person's keys, one line per control step\n"
        + "\n".join(" ".join(s) for s in person_keys(5))
        + "\n"
    )
    argv = ["teleop", "--env", ENV_ID, "--keys", str(script), "--episodes", "1", "--seed", "5"]
    assert main([*argv, "--out", str(tmp_path / "out"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["saved"] == 1 and summary["success"] == [True]
    script.write_text("w w\nzz\n")
    assert main([*argv, "--out", str(tmp_path / "out2")]) == 2
    assert "key script line 2" in capsys.readouterr().err
    assert main([*argv, "--gamepad", "--out", str(tmp_path / "out3")]) == 2
    assert "--keys and --gamepad" in capsys.readouterr().err


def test_compare_demos_person_against_expert_on_the_same_seeds(session, tmp_path, capsys) -> None:
    teleop, _ = session
    expert = collect_lerobot(ENV_ID, PickPlaceExpert, 3, tmp_path / "expert", seed=21)
    result = compare_demos([teleop.path, expert], out=tmp_path / "cmp")
    assert result["seeds"] == [21, 23]  # 22 was discarded by the person
    person, scripted = result["table"]
    assert person["success_rate"] == scripted["success_rate"] == 1.0
    # The expert places in 2.2 s by design; the scripted person takes longer.
    assert 1.5 < scripted["median_time_to_place_s"] < 3.0 < person["median_time_to_place_s"]
    for row in (person, scripted):
        assert 0.1 < row["mean_path_length_m"] < 2.0 and row["mean_jerk_rms"] > 0
        assert 0.0 < row["min_ee_height_m"] < 0.05  # both went down to the cube on the desk
    assert (tmp_path / "cmp" / "compare_demos.png").stat().st_size > 10_000
    saved = json.loads((tmp_path / "cmp" / "compare_demos.json").read_text())
    assert [len(t["per_episode"]) for t in saved["table"]] == [2, 2]
    assert main(["compare-demos", str(teleop.path), str(expert)]) == 0
    assert "2 common seeds" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="at least two"):
        compare_demos([expert])
