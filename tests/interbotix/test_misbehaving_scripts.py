"""Scripts that misbehave: the run still ends, its logs are kept, nothing escapes ``--log``.

* ``--max-sim-time`` holds whatever the script catches (a bare ``except:`` in a
  ``while not rospy.is_shutdown()`` / ``rclpy.ok()`` / ``while True`` loop) and whatever threads
  it leaves running; the logs written up to the limit are kept;
* the script's own arguments reach it untouched (no prefix matching, no options taken from it);
* a robot name is a ROS name, so ``..`` cannot write outside ``--log``;
* ``--video`` is checked before the run and streamed to the encoder;
* ``rx150 excite --robot-model`` never puts argument text into the generated code.

The runaway scripts run in a subprocess (the real ``rx150`` command): the runner ends that
process itself when the script will not stop.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rx150_env.cli.app import main
from rx150_env.logs import read_csv

ROOT = Path(__file__).resolve().parents[2]


def _rx150(*argv: str, timeout: float = 120) -> tuple[int, str, str, float]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-m", "rx150_env.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=ROOT,
    )
    return res.returncode, res.stdout, res.stderr, time.monotonic() - start


def _main(argv: list[str]) -> int:
    """``main``'s exit status, usage errors (argparse's ``SystemExit``) included."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def _script(tmp_path: Path, body: str, name: str = "script.py") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


_ROS1_ARM = (
    "import rospy, time, threading\n"
    "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
    "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\n"
)
_ROS2_ARM = (
    "import rclpy, time, threading\n"
    "from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS\n"
    "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\n"
)
_BARE_EXCEPT_BODY = (
    "    try:\n"
    "        bot.arm.set_single_joint_position('waist', 0.3, moving_time=0.5)\n"
    "        bot.arm.set_single_joint_position('waist', -0.3, moving_time=0.5)\n"
    "    except:\n"
    "        pass\n"
)
RUNAWAYS = {
    "rospy_is_shutdown": _ROS1_ARM + "while not rospy.is_shutdown():\n" + _BARE_EXCEPT_BODY,
    "rclpy_ok": _ROS2_ARM + "while rclpy.ok():\n" + _BARE_EXCEPT_BODY,
    "while_true": _ROS1_ARM + "while True:\n" + _BARE_EXCEPT_BODY,
    "base_exception": _ROS1_ARM
    + "while True:\n    try:\n        time.sleep(0.5)\n    except BaseException:\n        pass\n",
    "non_daemon_thread": _ROS1_ARM
    + "def spin():\n    while True:\n        try:\n            time.sleep(0.1)\n"
    "        except:\n            pass\n"
    "threading.Thread(target=spin).start()\n"
    "bot.arm.set_single_joint_position('waist', 0.3, moving_time=0.5)\n"
    "time.sleep(1.0)\n",
    "thread_waits_forever": _ROS1_ARM + "threading.Thread(target=threading.Event().wait).start()\n"
    "bot.arm.set_single_joint_position('waist', 0.3, moving_time=0.5)\n",
}


@pytest.mark.parametrize("kind", sorted(RUNAWAYS))
def test_max_sim_time_holds_whatever_the_script_catches(tmp_path, kind) -> None:
    script = _script(tmp_path, RUNAWAYS[kind])
    log = tmp_path / "log"
    code, _, err, wall = _rx150(
        "run-script", "--max-sim-time", "3", "--log", str(log), str(script), timeout=90
    )
    assert wall < 60, err
    if kind in ("non_daemon_thread", "thread_waits_forever"):
        # The script's main part ended; a thread it left running is stopped and named.
        assert "still running" in err and code in (0, 124), err
    else:
        assert code == 124, err
        assert "max_sim_time = 3 s" in err
    # The logs up to that point are kept, and the summary was printed.
    joints = read_csv(log / "joints.csv")
    assert joints.time[-1] <= 3.0 + 1e-9
    assert joints.time[-1] >= {"non_daemon_thread": 1.4, "thread_waits_forever": 0.49}.get(
        kind, 2.9
    )
    calls = [json.loads(line) for line in (log / "calls.jsonl").read_text().splitlines()]
    assert calls and "calls" in err


def test_after_the_limit_shutdown_is_reported_and_time_stops(capsys, tmp_path) -> None:
    """In-process: after the limit ``is_shutdown()`` is True, ``ok()`` False, and the loop of a
    script that catches everything ends by itself; the clock did not pass the limit."""
    script = _script(
        tmp_path,
        _ROS1_ARM + "n = 0\nwhile not rospy.is_shutdown():\n" + _BARE_EXCEPT_BODY + "    n += 1\n"
        "import rclpy\nprint('ok', rclpy.ok(), 'loops', n, 'now', rospy.get_time())\n",
    )
    code = main(["run-script", "--max-sim-time", "2.2", str(script)])
    out = capsys.readouterr()
    assert code == 124, out.err
    assert "ok False loops 3 now 2.2" in out.out


@pytest.mark.parametrize(
    "argv",
    [
        ["--max", "10"],
        ["--log", "x", "--realtime"],
        ["--", "--log", "x"],
        ["-h"],
        ["--video", "v.mp4", "a", "--", "b"],
    ],
)
def test_script_arguments_reach_the_script_untouched(capsys, tmp_path, argv) -> None:
    echo = _script(tmp_path, "import sys, json\nprint(json.dumps(sys.argv[1:]))\n")
    code = main(["run-script", "--log", str(tmp_path / "l"), str(echo), *argv])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert json.loads(out.out.strip().splitlines()[-1]) == argv
    assert not (tmp_path / "x").exists()  # no "--log x" was taken as ours


def test_our_options_are_never_taken_by_prefix(capsys, tmp_path) -> None:
    echo = _script(tmp_path, "print('ran')\n")
    with pytest.raises(SystemExit) as exc:  # a usage error: one line, exit status 2
        main(["run-script", "--max", "10", str(echo)])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert "--max" in err and "ran" not in err


@pytest.mark.parametrize("name", ["..", "../escape", "a/../../b", "", "arm 1", "/", "x\n"])
def test_robot_names_are_ros_names(capsys, tmp_path, name) -> None:
    script = _script(
        tmp_path,
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        f"a = InterbotixManipulatorXS('rx150', robot_name={name!r}, gripper_name=None)\n"
        "b = InterbotixManipulatorXS('rx150', robot_name='arm_2', gripper_name=None)\n"
        "a.arm.go_to_home_pose(moving_time=0.2)\n",
    )
    log = tmp_path / "deep" / "log"
    code = main(["run-script", "--log", str(log), str(script)])
    err = capsys.readouterr().err
    assert code == 1 and "robot_name" in err, err
    written = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.csv")}
    assert not written or all(w.startswith("deep/log/") for w in written), written


def test_namespaced_robot_names_still_work(capsys, tmp_path) -> None:
    script = _script(
        tmp_path,
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        "a = InterbotixManipulatorXS('rx150', robot_name='left/arm_1', gripper_name=None)\n"
        "b = InterbotixManipulatorXS('rx150', robot_name='/right', gripper_name=None)\n"
        "a.arm.go_to_home_pose(moving_time=0.2)\n",
    )
    log = tmp_path / "log"
    assert main(["run-script", "--log", str(log), str(script)]) == 0, capsys.readouterr().err
    assert (log / "left_arm_1" / "joints.csv").is_file() and (log / "right").is_dir()


@pytest.mark.parametrize("bad", ["folder", "missing_parent", "suffix"])
def test_a_bad_video_path_fails_before_the_script_runs(capsys, tmp_path, bad) -> None:
    marker = tmp_path / "ran"
    script = _script(tmp_path, f"open({str(marker)!r}, 'w').close()\n")
    if bad == "folder":
        (tmp_path / "v.mp4").mkdir()
        video = tmp_path / "v.mp4"
    elif bad == "missing_parent":
        video = tmp_path / "nope" / "v.mp4"
    else:
        video = tmp_path / "v.avi"
    from rx150_env.interbotix.sim.runner import run_script

    with pytest.raises(ValueError, match="video"):
        run_script(script, video=video, summary=False)
    assert not marker.exists()
    capsys.readouterr()


def test_old_video_file_form_gets_a_clear_error(capsys, tmp_path) -> None:
    script = _script(tmp_path, "print('ran')\n")
    code = main(["run-script", "--video", str(tmp_path / "run.mp4"), str(script)])
    err = capsys.readouterr().err
    assert code == 2 and "--video is a flag" in err and "--log" in err
    code = main(["run-script", "--video", str(script)])  # a flag needs --log
    err = capsys.readouterr().err
    assert code == 2 and "--video" in err and "--log DIR" in err


def test_video_frames_are_streamed_not_kept(tmp_path) -> None:
    """The recorder hands each frame to the encoder at once and keeps none in memory."""
    import numpy as np

    from rx150_env.sim.video import VideoWriter

    path = tmp_path / "v.mp4"
    with VideoWriter(path, fps=10) as writer:
        for k in range(30):
            writer.append(np.full((32, 48, 3), 8 * k, dtype=np.uint8))
        assert writer.frames == 30 and not hasattr(writer, "buffer")
    assert writer.path.is_file() and writer.path.stat().st_size > 0


@pytest.mark.parametrize(
    "model",
    ['rx150"); import os; os.system("echo pwned"); ("', "rx150\nimport os", "{robot}", "wx250s'"],
)
def test_excite_never_pastes_argument_text_into_code(capsys, tmp_path, model) -> None:
    out = tmp_path / "excite.py"
    code = _main(["excite", "--out", str(out), "--robot-model", model])
    err = capsys.readouterr().err
    assert code == 2 and "--robot-model" in err
    assert not out.exists()


@pytest.mark.parametrize("name", ["..", 'arm"); import os; ("', "a b", "x\nimport os"])
def test_excite_refuses_robot_names_that_are_not_ros_names(capsys, tmp_path, name) -> None:
    from rx150_env.errors import ConfigError
    from rx150_env.twin.excite import write_script

    out = tmp_path / "excite.py"
    assert _main(["excite", "--out", str(out), "--robot-name", name]) == 2
    assert "--robot-name" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="robot_name"):
        write_script(out, robot_name=name)
    with pytest.raises(ConfigError, match="robot_model"):
        write_script(out, robot_model='rx150"); import os; ("')
    assert not out.exists()


def test_excite_writes_the_model_and_name_as_literals(capsys, tmp_path) -> None:
    out = tmp_path / "excite.py"
    assert main(["excite", "--out", str(out), "--robot-name", "left/arm_1"]) == 0
    text = out.read_text()
    tree = ast.parse(text)
    consts = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)]
    assert "rx150" in consts and "left/arm_1" in consts
    assert "/left/arm_1/joint_states" in text
    capsys.readouterr()
