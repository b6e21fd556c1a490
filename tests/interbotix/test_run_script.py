"""``rx150 run-script``: unmodified Interbotix scripts against the simulated arm.

Every example in examples/interbotix runs once, through the same command a user types.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli.app import main
from rx150_env.interbotix.sim.driver import SLEEP_POSITIONS
from rx150_env.logs import read_csv

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "interbotix"


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["run-script", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _calls(log: Path) -> list[dict]:
    return [json.loads(line) for line in (log / "calls.jsonl").read_text().splitlines()]


def _script(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "script.py"
    p.write_text(body)
    return p


@pytest.mark.parametrize(
    ("example", "expected"),
    [
        ("pick_place.py", {"arm.set_ee_cartesian_trajectory": 4, "gripper.grasp": 1}),
        ("square_vertical.py", {"arm.set_ee_cartesian_trajectory": 4}),
        ("gripper_pressure.py", {"gripper.grasp": 2, "gripper.release": 2}),
        ("joint_moves.py", {"arm.set_joint_positions": 2, "arm.set_single_joint_position": 2}),
    ],
)
def test_examples_run_with_every_call_succeeding(capsys, tmp_path, example, expected) -> None:
    code, out, err = _run(capsys, "--strict", "--log", str(tmp_path), str(EXAMPLES / example))
    assert code == 0, err  # --strict: nothing touched the floor, every goal reached
    calls = _calls(tmp_path)
    for name, n in expected.items():
        assert sum(c["name"] == name for c in calls) == n
    for c in calls:
        assert c["exception"] is None and not c.get("why"), c
        assert c["return"] is not False and not (
            isinstance(c["return"], list) and c["return"][-1] is False
        )
        assert c["t_end"] >= c["t_start"]
    log = read_csv(tmp_path / "joints.csv", tmp_path / "commands.csv")
    if example == "gripper_pressure.py":  # the arm stays at sleep; the fingers end open
        assert "closed at 0.015" in out and "open at 0.037" in out
        assert log.fingers[-1, 0] >= 0.0369
        assert sum(c["pwm"] == -150.0 for c in calls if c["name"] == "gripper.grasp") == 1
        assert sum(c["pwm"] == -350.0 for c in calls if c["name"] == "gripper.grasp") == 1
    else:  # every other example ends at the sleep pose (within the servo's gravity droop)
        np.testing.assert_allclose(log.q[-1], SLEEP_POSITIONS, atol=0.02)
        assert np.allclose(log.commands.position[-5:], SLEEP_POSITIONS, atol=1e-6)
    assert "call" in err and "calls" in err  # the summary table
    if example == "pick_place.py":
        pose = next(c for c in calls if c["name"] == "arm.set_ee_pose_components")
        assert pose["return"][1] is True and pose["t_end"] - pose["t_start"] == pytest.approx(1.5)
        waist = next(c for c in calls if c["name"] == "arm.set_single_joint_position")
        i = int(np.searchsorted(log.time, waist["t_end"]))
        assert log.q[i, 0] == pytest.approx(np.pi / 2, abs=0.03)  # arrived, bar the servo lag


def test_lockstep_runs_are_byte_identical(capsys, tmp_path) -> None:
    for d in ("a", "b"):
        code, *_ = _run(capsys, "--log", str(tmp_path / d), str(EXAMPLES / "joint_moves.py"))
        assert code == 0
    for name in ("joints.csv", "commands.csv", "calls.jsonl"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_script_sleeps_run_the_simulation_however_imported(capsys, tmp_path) -> None:
    script = _script(
        tmp_path,
        "import time\nfrom time import sleep\nimport rospy\n"
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\n"
        "bot.arm.set_joint_positions([0.5, 0, 0, 0, 0], blocking=False)\n"
        "t0 = rospy.Time.now().to_sec()\n"
        "sleep(1.0); time.sleep(0.5); rospy.sleep(0.25); rospy.Rate(4).sleep()\n"
        "print('elapsed', rospy.Time.now().to_sec() - t0)\n"
        "print('waist', round(bot.arm.get_ee_pose()[1, 3], 3) != 0.0)\n",
    )
    wall = time.perf_counter()
    code, out, err = _run(capsys, str(script))
    assert code == 0, err
    assert "elapsed 2.0" in out and "waist True" in out
    assert time.perf_counter() - wall < 2.0 and time.sleep.__module__ == "time"  # restored


def test_ros2_node_clock_and_startup_shutdown(capsys, tmp_path) -> None:
    script = _script(
        tmp_path,
        "from rclpy.duration import Duration\n"
        "from interbotix_common_modules.common_robot.robot import (\n"
        "    create_interbotix_global_node, robot_shutdown, robot_startup)\n"
        "from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS\n"
        "node = create_interbotix_global_node()\n"
        "bot = InterbotixManipulatorXS(robot_model='rx150', robot_name='arm_1', node=node)\n"
        "robot_startup(node)\n"
        "t0 = node.get_clock().now().nanoseconds\n"
        "bot.arm.go_to_home_pose(blocking=False)\n"
        "node.get_clock().sleep_for(Duration(seconds=2))\n"
        "print('dt', (node.get_clock().now().nanoseconds - t0) / 1e9)\n"
        "robot_shutdown(node)\n",
    )
    code, out, err = _run(capsys, "--log", str(tmp_path / "log"), str(script))
    assert code == 0, err
    assert "dt 2.0" in out
    # At home, bar the gravity droop of the servos (kp 50 N m/rad: ~0.02 rad at the elbow).
    assert read_csv(tmp_path / "log" / "joints.csv").q[-1] == pytest.approx([0] * 5, abs=0.03)


def test_other_models_need_as_model(capsys, tmp_path) -> None:
    script = _script(
        tmp_path,
        "from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('wx250s', 'arm', 'gripper')\n"
        "print(bot.arm.set_joint_positions([-1.0, 0.5, 0.5, 0, -0.5, 1.57]))\n",
    )
    code, _, err = _run(capsys, str(script))
    assert code == 1 and "'wx250s' is not simulated; simulated models: ('rx150',)" in err
    code, _, err = _run(capsys, "--as-model", "rx150", str(script))
    # Mapped (with a warning); the 6-joint list then fails before anything moves.
    assert code == 1 and "runs as the simulated 'rx150'" in err
    assert "has 6 values; group 'arm' has 5 joints ('waist'" in err


def test_exit_status_exceptions_and_max_sim_time_pass_through(capsys, tmp_path) -> None:
    assert _run(capsys, str(_script(tmp_path, "import sys\nsys.exit(3)\n")))[0] == 3
    code, _, err = _run(capsys, str(_script(tmp_path, "raise RuntimeError('boom')\n")))
    assert code == 1 and "RuntimeError: boom" in err
    loop = _script(
        tmp_path,
        "import time\nwhile True:\n    try:\n        time.sleep(1.0)\n"
        "    except Exception:\n        pass\n",
    )
    code, _, err = _run(capsys, "--max-sim-time", "5", str(loop))
    assert code == 124 and "max_sim_time = 5 s" in err
    missing = _script(tmp_path, "import interbotix_perception_modules.armtag\n")
    code, _, err = _run(capsys, str(missing))
    assert code == 1 and "'interbotix_perception_modules' is not simulated" in err
    # Script arguments pass through untouched; ours go before the script ("--" may end them).
    echo = _script(tmp_path, "import sys\nprint(sys.argv[1:])\n")
    code, out, _ = _run(capsys, "--log", str(tmp_path / "l"), "--", str(echo), "a", "--log", "x")
    assert code == 0 and "['a', '--log', 'x']" in out and (tmp_path / "l" / "calls.jsonl").is_file()


def test_never_shadows_a_real_install(capsys, tmp_path, monkeypatch) -> None:
    fake = tmp_path / "site"
    (fake / "rospy").mkdir(parents=True)
    (fake / "rospy" / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(fake))
    script = _script(tmp_path, "print('ran')\n")
    code, out, err = _run(capsys, str(script))
    assert code == 2 and "real ROS / Interbotix install is importable (rospy)" in err
    assert "ran" not in out
    code, out, _ = _run(capsys, "--force-sim", str(script))
    assert code == 0 and "ran" in out
    assert "rospy" not in sys.modules or sys.modules["rospy"].__file__


@pytest.mark.slow
def test_video_of_a_short_script(capsys, tmp_path, gl_backend, request) -> None:
    """Software rendering and ffmpeg take seconds: only with -m slow or RX150_RUN_SLOW=1."""
    if "slow" not in (request.config.option.markexpr or "") and not os.environ.get(
        "RX150_RUN_SLOW"
    ):
        pytest.skip("slow (offscreen rendering): run with -m slow or RX150_RUN_SLOW=1")
    script = _script(
        tmp_path,
        "from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('rx150', gripper_name=None)\n"
        "bot.arm.set_single_joint_position('waist', 0.1, moving_time=0.1)\n",
    )
    code, _, err = _run(capsys, "--video", "--log", str(tmp_path / "log"), str(script))
    assert code == 0, err
    video = next((tmp_path / "log").glob("video.*"))  # mp4, or GIF without ffmpeg
    assert video.stat().st_size > 0 and f"video {video}" in err


def test_identified_parameters_drive_the_simulated_arm(capsys, tmp_path) -> None:
    from rx150_env.sim.params import ModelParams, save_params

    nominal = ModelParams.nominal()
    params = save_params(
        tmp_path / "params.yaml",
        nominal.replace(kp=tuple(0.85 * k for k in nominal.kp), delay=0.01),
    )
    script = str(EXAMPLES / "joint_moves.py")
    assert _run(capsys, "--log", str(tmp_path / "shipped"), script)[0] == 0
    assert _run(capsys, "--params", str(params), "--log", str(tmp_path / "own"), script)[0] == 0
    shipped = read_csv(tmp_path / "shipped" / "joints.csv")
    own = read_csv(tmp_path / "own" / "joints.csv")
    # Same calls, same goals; a softer, delayed servo moves differently (and droops more).
    assert _calls(tmp_path / "own") and len(_calls(tmp_path / "own")) == len(
        _calls(tmp_path / "shipped")
    )
    assert np.abs(own.q - shipped.q).max() > 1e-3
    code, _, err = _run(capsys, "--params", str(tmp_path / "missing.yaml"), script)
    assert code == 2 and "missing.yaml" in err and len(err.strip().splitlines()) == 1


# ----- the table scene: a cube the script really picks ---------------------------------------
PLACE = (0.20, 0.15)  # examples/interbotix/pick_place_table.py's PLACE


def _objects(log: Path) -> dict:
    return json.loads((log / "objects.json").read_text())["rx150"]["cube0_cube"]


def test_table_example_lifts_the_cube_and_places_it(capsys, tmp_path) -> None:
    from rx150_env.sim.table_scene import CUBE_SIZE, TABLE_TOP_Z

    script = EXAMPLES / "pick_place_table.py"
    assert f"PLACE = {PLACE!r}".replace("0.2,", "0.20,") in script.read_text()
    code, _, err = _run(
        capsys, "--scene", "table", "--cube", "0.25", "0",
        "--place", *map(str, PLACE), "--log", str(tmp_path), str(script),
    )  # fmt: skip
    assert code == 0, err
    for c in _calls(tmp_path):
        assert c["exception"] is None and not c.get("why"), c
        assert c["return"] is not False and not (
            isinstance(c["return"], list) and c["return"][-1] is False
        )
    cube = _objects(tmp_path)
    half = 0.5 * CUBE_SIZE
    # Lifted: its bottom face rose more than 3 cm above the desk top.
    assert cube["max_z"] - half > TABLE_TOP_Z + 0.03
    x, y, z = cube["position"]
    assert np.hypot(x - PLACE[0], y - PLACE[1]) < 0.02
    assert z == pytest.approx(TABLE_TOP_Z + half, abs=0.002)  # resting on the desk
    assert cube["placed"] is True and cube["place_error"] < 0.02
    assert "cube0_cube ended at" in err and "(placed:" in err


def test_table_report_shows_an_untouched_cube_where_it_was(capsys, tmp_path) -> None:
    script = _script(
        tmp_path,
        "import time\nfrom interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\ntime.sleep(0.5)\n",
    )
    code, _, err = _run(
        capsys, "--scene", "table", "--cube", "0.3", "-0.1",
        "--place", *map(str, PLACE), "--log", str(tmp_path / "log"), str(script),
    )  # fmt: skip
    assert code == 0, err
    cube = _objects(tmp_path / "log")
    np.testing.assert_allclose(cube["position"], [0.3, -0.1, 0.015], atol=1e-3)
    assert cube["max_z"] == pytest.approx(0.015, abs=1e-3)
    assert cube["placed"] is False and "NOT placed" in err


def test_table_scene_options_are_validated(capsys, tmp_path) -> None:
    from rx150_env.errors import ConfigError
    from rx150_env.interbotix.sim.session import SimOptions

    script = str(_script(tmp_path, "pass\n"))
    with pytest.raises(SystemExit) as exc:
        main(["run-script", "--scene", "desk", script])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--scene" in err and "'floor'" in err and "'table'" in err
    code, _, err = _run(capsys, "--cube", "0.25", "0", script)
    assert code == 2 and "--cube needs --scene table" in err and "floor, table" in err
    code, _, err = _run(capsys, "--scene", "table", "--cube", "0.05", "0", script)
    assert code == 2 and "--cube (0.05, 0)" in err and "0.13 m" in err
    code, _, err = _run(capsys, "--scene", "table", "--cube", "0.25", "0.9", script)
    assert code == 2 and "--cube y must be in [-0.585, 0.585] m" in err
    code, _, err = _run(capsys, "--scene", "table", "--place", "0.2", "nan", script)
    assert code == 2 and "--place y" in err and "finite" in err
    # The Python API refuses a place point where there is no object to place, as the CLI does.
    from rx150_env.interbotix.sim.runner import run_script

    with pytest.raises(ConfigError, match="place needs scene 'scene_table'"):
        run_script(script, place=(0.2, 0.1))
    with pytest.raises(ConfigError, match="scene must be one of"):
        SimOptions(scene="table")
    with pytest.raises(ConfigError, match="cube needs scene 'scene_table'"):
        SimOptions(cube=(0.25, 0.0))
