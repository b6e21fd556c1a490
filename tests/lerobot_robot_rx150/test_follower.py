"""The LeRobot follower plugin (``lerobot_robot_rx150``, ``--robot.type=rx150_follower``) on the
simulated servo chain: connect and observe, LeRobot's own ``lerobot-replay`` moving the chain
through a dataset that ``rx150 collect --format lerobot`` wrote, unsafe goals refused before any
byte, torque off on disconnect, on an exception and on a servo fault.

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot, dynamixel-sdk or
modern-robotics (the simulated chain's Interbotix servos) is missing.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytest.importorskip("dynamixel_sdk", reason="the hardware extra (dynamixel-sdk)")
pytest.importorskip("modern_robotics", reason="the interbotix extra (the simulated chain)")
# One xdist group with the plugin's lerobot-train / lerobot-eval subprocesses: the chain's
# replies come from a thread that those, run beside it, starve past the SDK's timeout.
pytestmark = [pytest.mark.lerobot, pytest.mark.xdist_group("lerobot_heavy")]

from lerobot.robots import RobotConfig, make_robot_from_config  # noqa: E402
from lerobot.utils.errors import DeviceNotConnectedError  # noqa: E402

from lerobot_robot_rx150 import KEYS, RX150Follower, RX150FollowerConfig  # noqa: E402
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, FINGER_LIMITS  # noqa: E402
from rx150_env.demos.lerobot_dataset import episode_arrays, load_lerobot  # noqa: E402
from rx150_env.errors import ConfigError, ServoError  # noqa: E402
from rx150_env.hardware.chain_sim import SIM_LATENCY_MS  # noqa: E402
from rx150_env.hardware.rx150 import joint_limits  # noqa: E402

BIN = Path(sys.executable).parent
SUBPROCESS_S = 90  # lerobot-replay of a 3 s episode: ~10 s on a quiet machine


def torques(chain) -> list[int]:
    return [s.get("Torque_Enable") for s in chain.servos]


def follower(chain, tmp_path: Path, **kw) -> RX150Follower:
    cfg = RX150FollowerConfig(port=chain.port, latency_ms=SIM_LATENCY_MS,
                              calibration_dir=tmp_path / "calibration", **kw)  # fmt: skip
    return RX150Follower(cfg)


def wait_until(cond, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return False


def subprocess_env(tmp_path: Path) -> dict[str, str]:
    env = dict(os.environ, HF_HUB_OFFLINE="1", HF_LEROBOT_HOME=str(tmp_path / "hf"))
    env.setdefault("MUJOCO_GL", "egl")
    return env


def replay(chain, tmp_path: Path, repo_id: str, root: Path) -> subprocess.CompletedProcess:
    """LeRobot's own ``lerobot-replay`` of episode 0 on the chain, with the discover flag."""
    cmd = [
        str(BIN / "lerobot-replay"),
        "--robot.discover_packages_path=lerobot_robot_rx150",
        "--robot.type=rx150_follower",
        f"--robot.port={chain.port}",
        f"--robot.latency_ms={SIM_LATENCY_MS}",
        f"--robot.calibration_dir={tmp_path / 'calibration'}",
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}",
        "--dataset.episode=0",
        "--play_sounds=false",
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=SUBPROCESS_S,
                          env=subprocess_env(tmp_path), check=False)  # fmt: skip


@pytest.fixture(scope="module")
def pickplace(tmp_path_factory) -> Path:
    """One scripted pick-and-place episode written by ``rx150 collect --format lerobot``."""
    out = tmp_path_factory.mktemp("collect")
    cmd = [sys.executable, "-m", "rx150_env.cli", "collect", "--env", "RX150PickPlace-v0",
           "--format", "lerobot", "--episodes", "1", "--out", str(out)]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=SUBPROCESS_S,
                          env=subprocess_env(out), check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return out / "rx150" / "pickplace-scripted"


def test_rx150_follower_is_registered_with_the_simulators_joints(tmp_path: Path) -> None:
    cls = RobotConfig.get_choice_class("rx150_follower")
    assert cls is RX150FollowerConfig
    robot = make_robot_from_config(cls(port="/dev/null", calibration_dir=tmp_path))
    assert isinstance(robot, RX150Follower) and not robot.is_connected
    # The order of the simulator's observation.state and action (lerobot_dataset.JOINT_NAMES).
    names = ["waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate", "gripper"]
    assert list(robot.observation_features) == [f"{n}.pos" for n in names] == list(KEYS)
    assert robot.action_features == dict.fromkeys(KEYS, float)
    assert robot.is_calibrated
    robot.calibrate()  # nothing to do, and nothing written
    assert not any(tmp_path.iterdir())
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()
    for bad, field in (
        ({"moving_time": 0.0}, "moving_time"),
        ({"accel_time": 0.03}, "accel_time"),  # more than half of the 50 ms move
        ({"velocity_limit": -1.0}, "velocity_limit"),
        ({"max_relative_target": {"wrist": 0.1}}, "max_relative_target joint"),
        ({"gripper_pwm": 900.0}, "gripper_pwm"),
        ({"baudrate": 12345}, "baudrate"),
    ):
        with pytest.raises(ConfigError, match=field):
            RX150FollowerConfig(port="/dev/null", **bad)


def test_connect_finds_the_rx150_and_observes_its_joints(chain, tmp_path: Path) -> None:
    robot = follower(chain, tmp_path)
    robot.connect()
    try:
        assert robot.is_connected and torques(chain) == [1] * 6
        names = ("Operating_Mode", "Drive_Mode", "Profile_Velocity", "Profile_Acceleration")
        regs = {n: [s.get(n) for s in chain.servos] for n in names}
        assert regs["Operating_Mode"] == [3, 3, 3, 3, 3, 16]  # the gripper in PWM mode
        assert regs["Drive_Mode"] == [4, 5, 5, 5, 4, 0]  # the motor config + time profile
        assert regs["Profile_Velocity"][:5] == [50] * 5  # the follower's 50 ms moves
        assert regs["Profile_Acceleration"][:5] == [0] * 5
        obs = robot.get_observation()
        assert list(obs) == list(KEYS)
        _, pos, _, _ = chain.driver.joint_states()  # MuJoCo: 5 joints, horn, left finger...
        assert [obs[k] for k in KEYS[:5]] == pytest.approx(pos[:5], abs=0.01)  # rad
        assert obs["gripper.pos"] == pytest.approx(pos[6], abs=5e-4)  # the left finger, m
        assert FINGER_LIMITS[0] <= obs["gripper.pos"] <= FINGER_LIMITS[1]
        # A goal moves the MuJoCo arm, in the same units.
        goal = {"waist.pos": 0.3, "elbow.pos": -0.2, "gripper.pos": 0.03}
        assert wait_until(lambda: _track(robot, goal, 0.02))
        _, pos, _, _ = chain.driver.joint_states()
        assert pos[0] == pytest.approx(0.3, abs=0.03) and pos[2] == pytest.approx(-0.2, abs=0.03)
        assert pos[6] == pytest.approx(0.03, abs=2e-3)
    finally:
        robot.disconnect()
    assert not robot.is_connected and torques(chain) == [0] * 6


def _track(robot: RX150Follower, goal: dict[str, float], tol: float) -> bool:
    obs = robot.get_observation()
    robot.send_action(goal)
    return all(abs(obs[k] - v) < (tol if k != "gripper.pos" else 1e-3) for k, v in goal.items())


def test_a_chain_that_is_not_an_rx150s_is_refused(chain, tmp_path: Path) -> None:
    chain.servo(4).set("ID", 9)  # the wrist_angle servo answers on another ID
    robot = follower(chain, tmp_path)
    with pytest.raises(ConfigError, match=r"ID 4 \(wrist_angle\) does not answer"):
        robot.connect()
    assert not robot.is_connected and torques(chain) == [0] * 6


def test_lerobot_replay_through_the_plugin_moves_the_simulated_chain(
    chain, tmp_path: Path, pickplace: Path
) -> None:
    # The simulator's dataset names its joints bare (waist ... gripper); lerobot-replay passes
    # them through as they are stored, and the follower takes them.
    ep = episode_arrays(load_lerobot(pickplace), 0)
    targets = ep["action"].astype(np.float64)
    start = len(chain.driver.joint_log().time)
    t0 = time.monotonic()
    done = replay(chain, tmp_path, "rx150/pickplace-scripted", pickplace)
    wall = time.monotonic() - t0
    assert done.returncode == 0, done.stderr[-3000:]
    assert "RX150Follower connected" in done.stderr and "disconnected (torque off)" in done.stderr
    assert torques(chain) == [0] * 6, "torque stays on after lerobot-replay"
    log = chain.driver.joint_log()
    q, finger = log.q[start:], log.fingers[start:, 0]
    # The arm went where the dataset's servo targets go: over the cube (frame 30, after the
    # fastest move: wrist_angle 0 -> 1.73 rad in 0.6 s, faster than velocity_limit allows),
    # through the grasp pose (frame 60) and to the final pose held for the last 0.8 s, within
    # the servo's tracking error (the sag after torque off comes later in the log).
    for frame, tol in ((30, 0.12), (60, 0.08), (len(targets) - 1, 0.05)):
        err = np.abs(q - targets[frame, :5]).max(axis=1)
        assert err.min() < tol, f"frame {frame}: closest {err.min():.3f} rad ({wall:.1f} s)"
    moved = np.abs(targets[-1, :5] - q[0]).max()
    assert moved > 1.0  # it started far from there (waist 0 -> 1.36 rad)
    # The finger opened to the dataset's 37 mm, then closed to its 15 mm (no cube here).
    opened = int(np.argmax(finger > 0.034))
    assert finger[opened] > 0.034 and finger[opened:].min() < 0.017


def test_the_simulators_edge_goals_are_the_servos_limits(chain, tmp_path: Path) -> None:
    robot = follower(chain, tmp_path)
    robot.connect()
    try:
        drv = robot.driver
        arm = KEYS[:5]
        for side in (0, 1):
            edge = {k: float(ARM_JOINT_LIMITS[i, side]) for i, k in enumerate(arm)}
            goals = RX150Follower._parse(edge, drv)
            for i, j in enumerate(k.removesuffix(".pos") for k in arm):
                lo, hi = drv.limits[i]
                assert lo <= goals[j] <= hi
                assert abs(goals[j] - ARM_JOINT_LIMITS[i, side]) < 2e-3  # the gap is this small
        with pytest.raises(ConfigError, match="waist.pos must be in"):
            RX150Follower._parse({"waist.pos": float(ARM_JOINT_LIMITS[0, 1]) + 1e-3}, drv)
    finally:
        robot.disconnect()


def test_unsafe_goals_are_refused_before_any_byte_and_fast_ones_clipped(
    chain, tmp_path: Path
) -> None:
    robot = follower(chain, tmp_path, max_relative_target={"elbow": 0.05})
    robot.connect()
    try:
        robot.get_observation()
        lo, hi = joint_limits()[0]
        for action, match in (
            ({"waist.pos": hi + 0.01}, "waist.pos must be in"),
            ({"waist.pos": 0.1, "gripper.pos": 0.05}, "gripper.pos must be in"),
            ({"shoulder.pos": math.nan}, "shoulder.pos must be in"),
            ({"wrist.pos": 0.0}, "action key must be one of"),
            ({"waist": 0.1, "waist.pos": 0.1}, "twice"),
            ({"elbow.pos": "up"}, "must be a number"),
        ):
            before = chain.packets
            with pytest.raises(ConfigError, match=match):
                robot.send_action(action)
            assert chain.packets == before, f"{action}: bytes were sent"
        assert torques(chain) == [1] * 6  # a refused goal leaves the arm holding
        # A far goal is clipped to what the profile may do at velocity_limit, and a capped
        # joint to max_relative_target; the returned action is what was sent.
        obs = robot.get_observation()
        sent = robot.send_action({"waist": 2.0, "elbow.pos": 1.0})
        assert set(sent) == {"waist.pos", "elbow.pos"}
        cruise = 0.05 - 0.0  # moving_time - accel_time
        assert sent["waist.pos"] - obs["waist.pos"] == pytest.approx(math.pi * cruise, rel=1e-4)
        assert sent["elbow.pos"] - obs["elbow.pos"] == pytest.approx(0.05, abs=1e-9)
        ticks = 2048 + round(sent["waist.pos"] * 4096 / (2 * math.pi))
        # (a Sync Write has no reply: the chain applies it when its bus thread gets to it)
        assert wait_until(lambda: chain.servo(1).get("Goal_Position") == ticks)
    finally:
        robot.disconnect()
    assert torques(chain) == [0] * 6


def test_torque_goes_off_on_an_exception_and_on_a_servo_fault(chain, tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="policy crashed"):
        with follower(chain, tmp_path) as robot:  # LeRobot's Robot context manager
            assert torques(chain) == [1] * 6
            robot.send_action({"waist.pos": 0.2})
            raise RuntimeError("policy crashed")
    assert torques(chain) == [0] * 6 and not robot.is_connected
    robot = follower(chain, tmp_path)
    robot.connect()
    try:
        chain.inject(2, "overload")
        with pytest.raises(ServoError, match=r"servo 2 \(shoulder\).*overload"):
            robot.get_observation()
        assert torques(chain) == [0] * 6  # the driver stopped the arm at once
    finally:
        robot.disconnect()


def test_a_refused_goal_stops_lerobot_replay_with_torque_off(chain, tmp_path: Path) -> None:
    # A dataset as lerobot-record would write it for this robot (``<joint>.pos`` names): the
    # waist to 0.3 rad for 0.8 s, then past its limit.
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    feature = {"dtype": "float32", "shape": (6,), "names": list(KEYS)}
    root = tmp_path / "bad"
    ds = LeRobotDataset.create("local/rx150-bad", 50, {"action": feature,
                               "observation.state": feature}, root=root,
                               robot_type="rx150_follower", use_videos=False)  # fmt: skip
    hold = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.02], np.float32)
    for k in range(50):
        act = hold.copy()
        if k >= 40:
            act[0] = 3.5
        ds.add_frame({"action": act, "observation.state": hold, "task": "hold"})
    ds.save_episode()
    ds.finalize()
    start = len(chain.driver.joint_log().time)
    done = replay(chain, tmp_path, "local/rx150-bad", root)
    assert done.returncode != 0
    assert "action waist.pos must be in [-3.1416, 3.1401] rad; got 3.5" in done.stderr
    assert "disconnected (torque off)" in done.stderr
    assert torques(chain) == [0] * 6
    q = chain.driver.joint_log().q[start:]
    # The waist went to 0.3 rad and no further: the 3.5 rad goal never reached the bus.
    assert 0.25 < q[:, 0].max() < 0.33
