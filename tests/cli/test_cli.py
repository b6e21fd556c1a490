"""The ``rx150`` command line: ``baseline``, ``pose``, ``view``, ``info``, ``--version``.

``rx150 baseline`` runs end to end in a subprocess (``python -m rx150_env.cli``), as a user
would, once (the ``seed_run`` fixture, shared by the tests of its output); its options, argument
handling and errors are checked by calling ``rx150_env.cli.app.main`` in-process. The ``--video``
run (640x480 frames, software GL) uses a 0.1 s mission and is marked ``slow``;
``sim.video.write_video`` itself is tested on a few small rendered frames.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np
import pytest
from matplotlib.image import imread

import rx150_env
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, ARM_JOINT_NAMES, ee_position
from rx150_env.cli.app import main
from rx150_env.policies import COMPENSATED, ScriptedBaseline
from rx150_env.rl.evaluation import run_episode
from rx150_env.rl.report import FIGURE_SIZES
from rx150_env.sim.video import write_video

SCORE_KEYS = {
    "seed",
    "rms_error_m",
    "max_error_m",
    "waypoint_errors_m",
    "waypoints_reached",
    "num_waypoints",
    "lag_s",
    "success",
    "tolerance_m",
}


def rx150(*args: str, env: dict[str, str] | None = None, timeout: float = 120):
    """Run ``python -m rx150_env.cli ARGS`` and return the completed process."""
    return subprocess.run(
        [sys.executable, "-m", "rx150_env.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def assert_clean_error(res: subprocess.CompletedProcess, *words: str) -> None:
    """Non-zero exit, a message naming ``words`` on stderr, and no traceback."""
    assert res.returncode != 0, res.stdout
    assert "Traceback" not in res.stderr, res.stderr
    for word in words:
        assert word in res.stderr, res.stderr


def headless_env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return env


def assert_png_size(path: Path, width: int, height: int) -> None:
    image = imread(path)
    assert image.shape[:2] == (height, width) and image.shape[2] in (3, 4), image.shape
    assert image[..., :3].std() > 0.02, "blank image"


# --- rx150 baseline -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def seed_run(tmp_path_factory) -> tuple[Path, dict]:
    """``rx150 baseline --json`` into a folder that does not exist yet."""
    out = tmp_path_factory.mktemp("baseline") / "out" / "nested"
    assert not out.exists()
    res = rx150("baseline", "--json", "--out", str(out))
    assert res.returncode == 0, res.stderr
    return out, json.loads(res.stdout)  # the whole stdout is one JSON object


def test_baseline_json_reports_episodes_and_their_mean(seed_run):
    _, result = seed_run
    assert result["controller"] == "compensated"
    assert result["mission"] == "seed" and result["seed"] == 0
    assert result["config"]["lookahead"] == COMPENSATED.lookahead
    episodes = result["episodes"]
    assert isinstance(episodes, list) and len(episodes) == 1
    ep = episodes[0]
    assert set(ep) == SCORE_KEYS
    assert ep["seed"] == 0 and ep["num_waypoints"] == 5 and len(ep["waypoint_errors_m"]) == 5
    mean = result["mean"]
    assert mean["episodes"] == 1
    for key in ("rms_error_m", "max_error_m", "lag_s"):
        assert mean[key] == pytest.approx(np.mean([e[key] for e in episodes]), rel=1e-12)
    assert mean["worst_waypoint_error_m"] == max(ep["waypoint_errors_m"])
    assert mean["success_rate"] == 1.0 and ep["success"] is True


def test_baseline_cli_score_is_the_library_score(seed_run):
    """The CLI runs the compensated baseline on reset(seed=0): same numbers as in-process."""
    env = gym.make("RX150Waypoints-v0")
    policy = ScriptedBaseline(env, COMPENSATED)
    log = run_episode(env, policy, seed=0, on_reset=policy.reset)
    assert seed_run[1]["episodes"][0] == {"seed": 0, **log.score.to_dict()}


def test_baseline_pick_place_runs_the_expert(tmp_path, capsys):
    """``rx150 baseline --env RX150PickPlace-v0``: the expert's scores and the two figures."""
    out = tmp_path / "pp"
    argv = ["baseline", "--env", "RX150PickPlace-v0", "--episodes", "2", "--seed", "5"]
    assert main([*argv, "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["success_rate"] == 1.0 and [e["seed"] for e in result["episodes"]] == [5, 6]
    assert all(e["final_distance_m"] < 0.02 for e in result["episodes"])
    assert json.loads((out / "scores.json").read_text()) == result
    for name in ("trajectory_3d", "tracking"):
        h, w = imread(out / f"{name}.png").shape[:2]
        assert (w, h) == FIGURE_SIZES[name]


def test_baseline_writes_its_files(seed_run):
    out, result = seed_run
    assert result["files"] == ["trajectory_3d.png", "tracking.png", "scores.json"]
    # Plus the marker that says rx150 baseline wrote the folder (rx150_env.yaml_io).
    assert sorted(p.name for p in out.iterdir() if p.name != ".rx150-output.json") == sorted(
        result["files"]
    )
    for name in ("trajectory_3d", "tracking"):
        assert_png_size(out / f"{name}.png", *FIGURE_SIZES[name])
    assert json.loads((out / "scores.json").read_text()) == result


def test_baseline_random_missions_several_episodes(tmp_path, capsys):
    assert main([
        "baseline", "--json", "--episodes", "2", "--mission", "random", "--seed", "5",
        "--out", str(tmp_path),
    ]) == 0  # fmt: skip
    result = json.loads(capsys.readouterr().out)
    assert result["mission"] == "random" and result["seed"] == 5
    episodes = result["episodes"]
    assert [e["seed"] for e in episodes] == [5, 6]
    assert episodes[0]["rms_error_m"] != episodes[1]["rms_error_m"]  # two different missions
    assert result["mean"]["episodes"] == 2
    assert result["mean"]["rms_error_m"] == pytest.approx(
        np.mean([e["rms_error_m"] for e in episodes]), rel=1e-12
    )
    assert json.loads((tmp_path / "scores.json").read_text()) == result


def test_baseline_table_output(tmp_path, capsys):
    assert main(["baseline", "--episodes", "2", "--mission", "random", "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:2] == ["episode", "seed"])
    for column in ("rms mm", "max mm", "worst wp mm", "reached", "lag ms", "success"):
        assert column in lines[header]
    rows = [line.split() for line in lines[header + 1 : header + 3]]
    assert [r[:2] for r in rows] == [["0", "0"], ["1", "1"]]
    mean_row = lines[header + 3].split()
    assert mean_row[0] == "mean"
    result = json.loads((tmp_path / "scores.json").read_text())
    assert float(mean_row[1]) == pytest.approx(1e3 * result["mean"]["rms_error_m"], abs=0.006)
    assert float(rows[1][2]) == pytest.approx(1e3 * result["episodes"][1]["rms_error_m"], abs=0.006)
    assert lines[-1].startswith("wrote ") and "scores.json" in lines[-1]


def test_baseline_controller_and_lookahead_options(tmp_path, capsys):
    assert main([
        "baseline", "--json", "--controller", "naive", "--lookahead", "0.02",
        "--out", str(tmp_path),
    ]) == 0  # fmt: skip
    result = json.loads(capsys.readouterr().out)
    assert result["controller"] == "naive"
    assert result["config"]["lookahead"] == 0.02
    assert result["config"]["warm_start"] == "sensed"
    assert result["episodes"][0]["rms_error_m"] > 0.005  # naive: no feed-forward


def test_baseline_missing_mission_file_is_a_clean_error(tmp_path, capsys):
    assert main(["baseline", "--mission", "nonexistent.yaml", "--out", str(tmp_path / "o")]) != 0
    err = capsys.readouterr().err
    assert "nonexistent.yaml" in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("name: m\nwaypoints: [[0.25, 0, 0.2], [0.25, 0.1, 0.2]]\ntimes: [0, 2]\nspeed: 1\n",
         ["unknown", "speed"]),
        ("name: far\nwaypoints: [[0.25, 0, 0.2], [2.0, 0, 0.2]]\ntimes: [0, 2]\n",
         ["waypoint 2", "unreachable"]),
        ("name: [unclosed\n", ["YAML"]),
    ],
    ids=["unknown-key", "unreachable", "bad-yaml"],
)  # fmt: skip
def test_baseline_invalid_mission_file_is_a_clean_error(tmp_path, capsys, text, words):
    path = tmp_path / "mission.yaml"
    path.write_text(text)
    assert main(["baseline", "--mission", str(path), "--out", str(tmp_path / "o")]) != 0
    first_line = capsys.readouterr().err.splitlines()[0]  # YAML errors add parser context
    assert first_line.startswith("rx150 baseline: ")
    for word in words:
        assert word.format(path=path) in first_line


def test_baseline_rejects_zero_episodes(tmp_path, capsys):
    assert main(["baseline", "--episodes", "0", "--out", str(tmp_path / "o")]) == 2
    assert "--episodes" in capsys.readouterr().err


# --- videos ---------------------------------------------------------------------------------------


def test_write_video_from_rendered_frames(gl_backend, tmp_path):
    env = gym.make("RX150Waypoints-v0", render_mode="rgb_array", width=64, height=48)
    env.unwrapped.model.vis.quality.shadowsize = 256  # software GL: keep frames cheap
    env.reset(seed=0)
    frames = []
    for _ in range(4):
        env.step(env.action_space.sample())
        frames.append(env.render())
    env.close()
    assert frames[0].shape == (48, 64, 3)
    path = write_video(frames, tmp_path / "episode", fps=10)
    assert path == tmp_path / "episode.mp4"  # imageio-ffmpeg is installed here
    assert path.is_file() and path.stat().st_size > 0
    back = imageio.mimread(path)
    assert len(back) == 4 and back[0].shape == (48, 64, 3)


def test_write_video_falls_back_to_gif(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # makes its import fail
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(3)]
    path = write_video(frames, tmp_path / "episode", fps=10)
    assert path == tmp_path / "episode.gif"
    assert path.is_file() and path.stat().st_size > 0
    back = imageio.mimread(path)
    assert len(back) == 3 and back[0].shape[:2] == (48, 64)


@pytest.mark.slow
def test_baseline_video(gl_backend, tmp_path, request, capsys):
    """Software rendering of 640x480 frames: runs only when asked for, with ``-m slow`` (or
    any ``-m`` expression naming it) or ``RX150_RUN_SLOW=1``. In-process (the ``rx150
    baseline`` subprocess is ``seed_run``'s): the process already uses ``gl_backend``."""
    if "slow" not in (request.config.option.markexpr or "") and not os.environ.get(
        "RX150_RUN_SLOW"
    ):
        pytest.skip("slow (renders a video): run with -m slow or RX150_RUN_SLOW=1")
    # A 0.1 s mission (+ 1 s of settling = 55 steps, every 2nd one rendered): the video path
    # end to end at a twentieth of the seed mission's frames.
    mission = tmp_path / "short.yaml"
    mission.write_text(
        "name: short\nwaypoints: [[0.25, -0.03, 0.25], [0.24, -0.05, 0.24]]\ntimes: [0, 0.1]\n"
    )
    out = str(tmp_path / "o")
    assert main(["baseline", "--json", "--video", "--mission", str(mission), "--out", out]) == 0
    result = json.loads(capsys.readouterr().out)
    video = next(f for f in result["files"] if f.startswith("episode."))
    assert video in ("episode.mp4", "episode.gif")
    assert (tmp_path / "o" / video).stat().st_size > 0
    assert len(imageio.mimread(tmp_path / "o" / video, memtest=False)) > 20


# --- rx150 pose -----------------------------------------------------------------------------------


@pytest.mark.parametrize("joint", range(5), ids=ARM_JOINT_NAMES)
def test_pose_rejects_an_angle_outside_its_limits(joint, capsys):
    lo, hi = ARM_JOINT_LIMITS[joint]
    q = ["0"] * 5
    q[joint] = str(hi + 0.1)
    assert main(["pose", "--q", *q]) != 0
    captured = capsys.readouterr()
    assert captured.out == ""
    assert ARM_JOINT_NAMES[joint] in captured.err
    assert f"[{lo:.4f}, {hi:.4f}]" in captured.err


def test_pose_shoulder_out_of_range_in_a_subprocess():
    res = rx150("pose", "--q", "0", "2.0", "0", "0", "0")
    assert_clean_error(res, "shoulder", "[-1.8500, 1.7453]")
    assert len(res.stderr.strip().splitlines()) == 1


def test_pose_rejects_a_gripper_outside_its_range(capsys):
    assert main(["pose", "--q", "0", "0", "0", "0", "0", "--gripper", "0.05"]) != 0
    assert "gripper" in capsys.readouterr().err


@pytest.mark.parametrize(
    "q", [[0, 0, 0, 0, 0], [0.5, -0.4, 0.3, 1.2, -2.0], [-3.0, 1.7, -1.7, -1.7, 3.1]]
)
def test_pose_prints_the_dh_position(q, capsys):
    assert main(["pose", "--q", *map(str, q)]) == 0
    out = capsys.readouterr().out
    m = re.search(r"x (\S+)\s+y (\S+)\s+z (\S+) m", out)
    assert m, out
    printed = np.array([float(v) for v in m.groups()])
    np.testing.assert_allclose(printed, ee_position(np.array(q, dtype=float)), atol=6e-7)


def test_pose_writes_a_png_of_the_requested_size(gl_backend, tmp_path, capsys):
    """In-process (``rx150 pose`` runs as a subprocess in the shoulder-out-of-range test)."""
    path = tmp_path / "pose.png"
    assert main([
        "pose", "--q", "0.3", "-0.2", "0.4", "0.5", "0", "--out", str(path),
        "--width", "120", "--height", "90",
    ]) == 0  # fmt: skip
    assert "120x90" in capsys.readouterr().out
    assert path.is_file()
    assert_png_size(path, 120, 90)


# --- rx150 view, info, --version, no command --------------------------------------------------


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display check is Linux-only")
def test_view_without_a_display_fails_with_one_line():
    res = rx150("view", env=headless_env(), timeout=60)
    assert_clean_error(res)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "display" in lines[0].lower()


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"rx150-env {rx150_env.__version__}"


def test_info_lists_every_joint_and_keyframe(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    model = rx150_env.load_model("scene")
    assert model.njnt == 7
    lines = out.splitlines()
    for j in range(model.njnt):
        name = model.joint(j).name
        lo, hi = model.jnt_range[j]
        row = [line for line in lines if line.split()[:1] == [name]]
        assert len(row) == 1, f"joint {name} not in the table:\n{out}"
        assert f"{lo:.4f}" in row[0] and f"{hi:.4f}" in row[0]
    keyframes = [model.key(k).name for k in range(model.nkey)]
    assert {"home", "sleep", "upright"} <= set(keyframes)
    assert "keyframes: " + ", ".join(keyframes) in out
    for env_id, entry in rx150_env.ENV_SPECS.items():  # one row per registry entry
        row = [line for line in lines if line.split()[:1] == [env_id]]
        assert len(row) == 1, f"{env_id} not in the table:\n{out}"
        assert row[0].split()[1:3] == [entry.task, str(entry.max_episode_steps)]
        assert entry.entry_point in row[0]


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "usage: rx150" in capsys.readouterr().out
    res = rx150()
    assert res.returncode == 2
    assert "usage: rx150" in res.stdout


def test_unknown_controller_is_an_argparse_error():
    res = rx150("baseline", "--controller", "magic")
    assert res.returncode == 2
    assert "invalid choice" in res.stderr and "Traceback" not in res.stderr


# --- every error path: one line, exit code 2 -------------------------------------------------

REACH_CONFIG = str(Path(__file__).resolve().parents[2] / "configs" / "ppo_reach.yaml")
Q0 = ["--q", "0", "0", "0", "0", "0"]

#: id -> (argv with {tmp}/{file}/{bad_utf8} placeholders, words the one line must contain)
CLI_ERRORS = {
    "baseline-negative-seed": (["baseline", "--seed", "-1", "--out", "{tmp}/o"], ["--seed", "-1"]),
    "baseline-zero-episodes": (["baseline", "--episodes", "0", "--out", "{tmp}/o"], ["--episodes"]),
    "baseline-out-is-a-file": (["baseline", "--out", "{file}"], ["--out", "is a file"]),
    "baseline-missing-mission": (["baseline", "--mission", "{tmp}/none.yaml"], ["none.yaml"]),
    "baseline-mission-is-a-folder": (["baseline", "--mission", "{tmp}"], ["{tmp}", "not a file"]),
    "baseline-mission-not-utf8": (["baseline", "--mission", "{bad_utf8}"], ["{bad_utf8}", "UTF-8"]),
    "baseline-lookahead-out-of-range": (
        ["baseline", "--lookahead", "-5"],
        ["lookahead", "[-1, 2]"],
    ),
    "baseline-seed-not-a-number": (["baseline", "--seed", "abc"], ["--seed", "abc"]),
    "baseline-unknown-controller": (["baseline", "--controller", "magic"], ["invalid choice"]),
    "pose-zero-width": (["pose", *Q0, "--out", "{tmp}/p.png", "--width", "0"], ["--width"]),
    "pose-huge-width": (
        ["pose", *Q0, "--out", "{tmp}/p.png", "--width", "100000"],
        ["--width", "1280"],
    ),
    "pose-huge-height": (
        ["pose", *Q0, "--out", "{tmp}/p.png", "--height", "100000"],
        ["--height", "960"],
    ),
    "pose-out-missing-folder": (
        ["pose", *Q0, "--out", "{tmp}/no/such/p.png"],
        ["does not exist", "{tmp}/no/such"],
    ),
    "pose-out-is-a-folder": (["pose", *Q0, "--out", "{tmp}"], ["is a folder"]),
    "pose-joint-out-of-range": (["pose", "--q", "0", "9", "0", "0", "0"], ["shoulder"]),
    "pose-gripper-out-of-range": (["pose", *Q0, "--gripper", "1"], ["gripper"]),
    "pose-too-few-angles": (["pose", "--q", "0"], ["--q"]),
    "train-missing-config": (["train", "--config", "{tmp}/none.yaml"], ["none.yaml"]),
    "train-config-not-utf8": (["train", "--config", "{bad_utf8}"], ["{bad_utf8}", "UTF-8"]),
    "train-negative-seed": (
        ["train", "--config", REACH_CONFIG, "--seed", "-1", "--out", "{tmp}/r"],
        ["'seed'", "-1"],
    ),
    "train-name-escapes-out": (
        ["train", "--config", REACH_CONFIG, "--name", "..", "--out", "{tmp}/r"],
        ["'name'", "'..'"],
    ),
    "train-out-is-a-file": (["train", "--config", REACH_CONFIG, "--out", "{file}"], ["is a file"]),
    "train-resume-missing": (["train", "--resume", "{tmp}/none"], ["config.yaml is missing"]),
    "evaluate-missing-run": (["evaluate", "{tmp}/none"], ["model.zip is missing"]),
    "evaluate-zero-episodes": (["evaluate", "{tmp}", "--episodes", "0"], ["episodes"]),
    "evaluate-negative-seed": (["evaluate", "{tmp}", "--seed", "-1"], ["seed", "-1"]),
    "convert-nothing-to-convert": (["convert", "{tmp}", "--trust-pickle"], ["no vecnormalize.pkl"]),
    "convert-without-trust": (["convert", "{pickle_run}"], ["--trust-pickle", "arbitrary code"]),
    "run-script-log-is-a-file": (["run-script", "--log", "{file}", "{file}"], ["is a file"]),
}


@pytest.mark.parametrize("case", list(CLI_ERRORS))
def test_every_error_path_is_one_line_and_exit_2(case, tmp_path, capsys):
    argv, words = CLI_ERRORS[case]
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "bad.yaml").write_bytes(b"name: \xff\xfe\n")
    pickle_run = tmp_path / "pickle_run"
    pickle_run.mkdir()
    (pickle_run / "vecnormalize.pkl").write_bytes(b"not read")
    values = {
        "tmp": str(tmp_path),
        "file": str(tmp_path / "a_file"),
        "bad_utf8": str(tmp_path / "bad.yaml"),
        "pickle_run": str(pickle_run),
    }
    argv = [a.format(**values) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"rx150 {argv[0]}: "), lines[0]
    assert "Traceback" not in captured.err
    for word in words:
        assert word.format(**values) in lines[0], lines[0]


def test_memory_error_is_one_line_not_a_traceback(monkeypatch, capsys):
    import rx150_env.cli.robot as cli

    def explode(args):
        raise MemoryError

    monkeypatch.setattr(cli, "_cmd_info", explode)
    assert main(["info"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rx150 info: out of memory") and len(err.splitlines()) == 1


def test_view_without_a_display_is_exit_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("display check is Linux-only")
    assert main(["view"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rx150 view: no display") and len(err.splitlines()) == 1
