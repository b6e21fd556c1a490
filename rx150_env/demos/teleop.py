"""Demonstrations by a person: keyboard teleoperation recorded as a LeRobot dataset.

A person drives the gripper in Cartesian space; every key goes through one input layer,
``TeleopController.press``, whatever produced it (a terminal, a gamepad through LeRobot's
gamepad teleoperator, or a scripted key or gamepad stream in the tests):

| key | effect |
|---|---|
| ``w`` / ``s`` | gripper target +x / -x (``step_m``, 5 mm per press) |
| ``a`` / ``d`` | +y / -y |
| ``r`` / ``f`` | up / down |
| ``q`` / ``e`` | gripper yaw +/- (``step_deg``, 5 degrees per press) |
| ``c`` / ``o`` | close / open the gripper |
| ``enter`` | save the episode and start the next |
| ``backspace`` (or ``x``) | discard the episode and start the next |
| ``esc`` | stop (the episode in progress is discarded) |

The target is held pointing down (``arm.grasp.grasp_joints``: the top-down IK the scripted
expert uses, wrist_rotate from the yaw), with the nominal arm's gravity feed-forward added to
the servo targets, so the gripper stays where the person puts it. An unreachable target is
not taken (the gripper stays at the last reachable one; ``info["teleop_unreachable"]``).

``record_teleop`` runs episodes from ``seed, seed + 1, ...`` and writes the saved ones through
``demos.lerobot_dataset`` (``rx150/<stem>-teleop``), each with its seed and the task's success
when it was saved; an episode that reaches its time limit unsaved is discarded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.grasp import grasp_joints
from rx150_env.arm.kinematics import FINGER_LIMITS, NUM_ARM_JOINTS
from rx150_env.errors import ConfigError, check_number
from rx150_env.policies.controller_model import ControllerModel

__all__ = [
    "KEYS",
    "TeleopController",
    "ScriptedKeys",
    "TerminalKeys",
    "GamepadKeys",
    "record_teleop",
    "read_key_script",
]

#: key -> (kind, argument): the whole keyboard layout (see the module docstring).
KEYS: dict[str, tuple[str, Any]] = {
    "w": ("move", (1, 0, 0)),
    "s": ("move", (-1, 0, 0)),
    "a": ("move", (0, 1, 0)),
    "d": ("move", (0, -1, 0)),
    "r": ("move", (0, 0, 1)),
    "f": ("move", (0, 0, -1)),
    "q": ("yaw", 1),
    "e": ("yaw", -1),
    "c": ("grip", FINGER_LIMITS[0]),
    "o": ("grip", FINGER_LIMITS[1]),
    "enter": ("episode", "save"),
    "backspace": ("episode", "discard"),
    "x": ("episode", "discard"),
    "esc": ("episode", "quit"),
}
_MAX_KEY_SCRIPT_BYTES = 16 * 1024 * 1024


class TeleopController:
    """Keys in, the env's absolute action out: a Cartesian gripper target held by top-down IK.

    Args:
        env: An RX150 env in absolute action mode (``RX150PickPlace-v0``...).
        step_m: Gripper displacement per move key, 1 mm to 5 cm.
        step_deg: Yaw change per yaw key, 1 to 45 degrees.
    """

    def __init__(self, env: gym.Env, step_m: float = 0.005, step_deg: float = 5.0) -> None:
        u = env.unwrapped
        if getattr(u.robot, "action_mode", None) != "absolute":
            raise ConfigError("teleop needs action_mode 'absolute'")
        self.robot = u.robot
        self.step_m = check_number(step_m, "step_m", 0.001, 0.05, unit="m")
        self.step_rad = math.radians(check_number(step_deg, "step_deg", 1.0, 45.0))
        self.arm = ControllerModel().build()
        self.unreachable = False
        self.reset()

    def reset(self) -> None:
        """Start from where the arm is: its gripper position, yaw and opening."""
        d = self.robot.data
        q = np.array(d.qpos[:NUM_ARM_JOINTS], dtype=np.float64)
        self.target = np.array(self.robot.ee_position(), dtype=np.float64)
        self.yaw = float(q[0] - q[4])  # top_down_roll's inverse: roll = waist - yaw
        self.grip = float(d.ctrl[5])
        self.q_des = q
        self._solve(self.target)

    def _solve(self, target: NDArray) -> bool:
        res = grasp_joints(target, self.yaw, q_guess=self.q_des)
        if not res.success:
            return False
        self.q_des = np.asarray(res.q, dtype=np.float64)
        return True

    def press(self, key: str) -> str | None:
        """Apply one key; returns ``"save"``, ``"discard"`` or ``"quit"`` for episode keys.

        Raises:
            ConfigError: a key that is not in ``KEYS``.
        """
        if key not in KEYS:
            raise ConfigError(f"key must be one of {sorted(KEYS)}; got {key!r}")
        kind, arg = KEYS[key]
        if kind == "episode":
            return str(arg)
        if kind == "grip":
            self.grip = float(arg)
        elif kind == "move":
            new = self.target + self.step_m * np.asarray(arg, dtype=np.float64)
            self.unreachable = not self._solve(new)
            if not self.unreachable:
                self.target = new
        else:
            old = self.yaw
            self.yaw = old + self.step_rad * float(arg)
            self.unreachable = not self._solve(self.target)
            if self.unreachable:
                self.yaw = old
        return None

    def action(self) -> NDArray[np.float32]:
        """The env's [-1, 1] action for the current target (servo targets + gravity / kp)."""
        ctrl = np.append(self.q_des + self.arm.gravity(self.q_des) / self.arm.kp, self.grip)
        return np.clip(self.robot.ctrl_to_action(ctrl), -1.0, 1.0).astype(np.float32)


class ScriptedKeys:
    """A key stream fixed in advance: ``steps[i]`` are the keys pressed at control step i of
    the whole session (episodes follow each other); afterwards, ``esc``."""

    def __init__(self, steps: Iterable[Iterable[str]]) -> None:
        self._steps: Iterator[list[str]] = iter([list(s) for s in steps])

    def poll(self) -> list[str]:
        return next(self._steps, ["esc"])


def read_key_script(path: str | Path) -> ScriptedKeys:
    """A key script file: one line per control step, its keys separated by spaces (an empty
    line: no key); ``#`` starts a comment. Every key must be in ``KEYS``."""
    from rx150_env.yaml_io import read_text

    steps = []
    for n, line in enumerate(read_text(path, "key script", _MAX_KEY_SCRIPT_BYTES).splitlines(), 1):
        keys = line.split("#", 1)[0].split()
        for k in keys:
            if k not in KEYS:
                raise ConfigError(
                    f"key script line {n}: key must be one of {sorted(KEYS)}; got {k!r}"
                )
        steps.append(keys)
    return ScriptedKeys(steps)


class GamepadKeys:
    """Keys from a gamepad, through LeRobot's gamepad teleoperator (``GamepadTeleop``).

    The left stick moves the gripper target in x and y, the right stick's vertical axis in z
    (LeRobot's mapping); a full stick gives ``presses_per_s`` move presses a second, a
    partial one proportionally fewer. LeRobot's close / open gripper buttons are ``c`` /
    ``o``; its *success* button saves the episode, *failure* and *rerecord* discard it. The
    gamepad has no yaw axis in LeRobot's mapping: turn the wrist from the keyboard
    (``q`` / ``e``) or grasp cubes that need no turn.

    Args:
        teleop: A connected LeRobot teleoperator with ``delta_x``, ``delta_y``, ``delta_z``
            (and ``gripper``) actions and ``get_teleop_events`` (``GamepadTeleop``).
        dt: The control period (s): ``poll`` is called once per step (the RX150 ids: 0.02).
        presses_per_s: Move presses a second at full stick, 1 to 100 (20: 10 cm/s at the
            default 5 mm step).
    """

    _AXES = (("delta_x", "w", "s"), ("delta_y", "a", "d"), ("delta_z", "r", "f"))
    _GRIP = {0: "c", 2: "o"}  # lerobot.teleoperators.gamepad.GripperAction CLOSE, OPEN

    def __init__(self, teleop: Any, dt: float = 0.02, presses_per_s: float = 20.0) -> None:
        self.teleop = teleop
        self.dt = check_number(dt, "dt", 1e-4, 1.0, low_open=True, unit="s")
        self.rate = check_number(presses_per_s, "presses_per_s", 1.0, 100.0)
        self._owed = [0.0, 0.0, 0.0]

    @classmethod
    def connect(cls, dt: float = 0.02, presses_per_s: float = 20.0) -> GamepadKeys:
        """The first gamepad on this machine (LeRobot's ``gamepad`` extra: pygame, hidapi)."""
        from lerobot.teleoperators.gamepad import GamepadTeleop, GamepadTeleopConfig

        teleop = GamepadTeleop(GamepadTeleopConfig(use_gripper=True))
        teleop.connect()
        if getattr(teleop.gamepad, "joystick", True) is None:
            teleop.disconnect()
            raise ConfigError("gamepad: none is connected (LeRobot's gamepad teleoperator)")
        return cls(teleop, dt, presses_per_s)

    def poll(self) -> list[str]:
        from lerobot.teleoperators.utils import TeleopEvents

        action = self.teleop.get_action()
        keys: list[str] = []
        for i, (name, plus, minus) in enumerate(self._AXES):
            d = float(np.clip(action.get(name, 0.0), -1.0, 1.0))
            if d == 0.0:
                self._owed[i] = 0.0  # a released stick stops at once
                continue
            self._owed[i] += d * self.rate * self.dt
            while abs(self._owed[i]) >= 1.0 - 1e-9:
                keys.append(plus if self._owed[i] > 0 else minus)
                self._owed[i] -= math.copysign(1.0, self._owed[i])
        grip = self._GRIP.get(int(action.get("gripper", 1)))
        if grip is not None:
            keys.append(grip)
        events = self.teleop.get_teleop_events()
        if events.get(TeleopEvents.SUCCESS):
            keys.append("enter")
        elif events.get(TeleopEvents.TERMINATE_EPISODE) or events.get(
            TeleopEvents.RERECORD_EPISODE
        ):
            keys.append("backspace")
        return keys

    def close(self) -> None:
        self.teleop.disconnect()


class TerminalKeys:
    """Keys typed in the terminal (no echo, no Enter needed), read without blocking."""

    _NAMES = {"\r": "enter", "\n": "enter", "\x7f": "backspace", "\x08": "backspace", "\x1b": "esc"}

    def __init__(self) -> None:
        import sys
        import termios
        import tty

        self._stdin = sys.stdin
        if not self._stdin.isatty():
            raise ConfigError("teleop from the keyboard needs a terminal (or --keys FILE)")
        self._fd = self._stdin.fileno()
        self._saved = termios.tcgetattr(self._fd)
        tty.setcbreak(self._fd)

    def poll(self) -> list[str]:
        import os
        import select

        keys = []
        while select.select([self._fd], [], [], 0)[0]:
            ch = os.read(self._fd, 1).decode(errors="replace")
            name = self._NAMES.get(ch, ch.lower())
            if name in KEYS:
                keys.append(name)
        return keys

    def close(self) -> None:
        import termios

        termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)


@dataclass
class TeleopResult:
    """What a session recorded: the dataset folder (None if nothing was saved) and counts."""

    path: Path | None
    saved: int
    discarded: int
    success: list[bool]


def record_teleop(
    env_id: str,
    keys: Any,
    out: str | Path,
    *,
    seed: int = 0,
    episodes: int = 10,
    seconds: float = 60.0,
    realtime: bool = False,
    cameras: tuple[str, ...] = (),
    image_size: int = 96,
    overwrite: bool = False,
    env_kwargs: dict[str, Any] | None = None,
) -> TeleopResult:
    """Teleoperate ``env_id`` from a key source and record the saved episodes (LeRobot).

    Args:
        env_id: An RX150 id (absolute action mode).
        keys: A key source with ``poll() -> list[str]`` (``TerminalKeys``, ``GamepadKeys``,
            ``ScriptedKeys``).
        out: Parent folder of the dataset (``out/rx150/<stem>-teleop``).
        seed: Seed of the first episode; each new episode (saved or not) takes the next.
        episodes: Stop after this many saved episodes, 1 to 10,000.
        seconds: Time limit of one episode, 1 to 3,600 s (unsaved at the limit: discarded).
        realtime: Pace the control loop to the env's rate (a person at the keyboard).
        cameras, image_size, overwrite, env_kwargs: as ``collect_lerobot``.
    """
    from rx150_env.demos.lerobot_dataset import DatasetWriter, FrameSpec, step_frame

    episodes = check_number(episodes, "episodes", 1, 10_000, integer=True)
    seconds = check_number(seconds, "seconds", 1.0, 3600.0, unit="s")
    kwargs = dict(env_kwargs or {})
    if env_id not in gym.registry:
        raise ConfigError(f"env {env_id!r} is not registered; rx150 ids: see `rx150 info`")
    base = gym.spec(env_id)
    probe = gym.make(env_id, **kwargs)  # the control period, for the episode's step limit
    steps = int(round(seconds / probe.unwrapped.dt))
    probe.close()
    env = gym.make(env_id, max_episode_steps=steps, **kwargs)
    spec = None
    try:
        spec = FrameSpec(env, tuple(cameras), image_size)
        controller = TeleopController(env)
        writer = DatasetWriter(
            out,
            env_id,
            kwargs,
            spec,
            name="teleop",
            source=f"rx150 teleop ({type(keys).__name__})",
            overwrite=overwrite,
            meta={
                "episode_seconds": seconds,
                "registered_max_episode_steps": base.max_episode_steps,
            },
        )
        task = writer.task
        saved, discarded, success = 0, 0, []
        ep_seed = seed
        quit_ = False
        with writer.collecting(episodes):
            while saved < episodes and not quit_:
                obs, info = env.reset(seed=ep_seed)
                controller.reset()
                frames: list[dict[str, Any]] = []
                verdict = None
                tick = time.perf_counter()
                while verdict is None:
                    for key in keys.poll():
                        verdict = controller.press(key) or verdict
                        if verdict is not None:
                            break
                    if verdict is not None:
                        break
                    action = controller.action()
                    observed = spec.observation(obs)  # the scene the action is taken from
                    obs, reward, terminated, truncated, info = env.step(action)
                    done = bool(terminated or truncated)
                    frames.append(step_frame(observed, spec, action, reward, done, info, task))
                    if done:
                        verdict = "discard"
                    if realtime:
                        tick += env.unwrapped.dt
                        time.sleep(max(0.0, tick - time.perf_counter()))
                if verdict == "save" and frames:
                    frames[-1]["next.done"] = np.array([True])
                    ok = bool(info.get("is_success", False))
                    writer.add_episode(
                        frames,
                        {
                            "seed": ep_seed,
                            "length": len(frames),
                            "success": ok,
                            "final_distance_m": float(info.get("distance", math.nan)),
                        },
                    )
                    saved += 1
                    success.append(ok)
                else:
                    discarded += 1
                    quit_ = verdict == "quit"
                ep_seed += 1
        if saved == 0:
            writer.abort()
            return TeleopResult(None, 0, discarded, [])
        return TeleopResult(writer.commit(), saved, discarded, success)
    finally:
        if spec is not None:
            spec.close()
        env.close()
