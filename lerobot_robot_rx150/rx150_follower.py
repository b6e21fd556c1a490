"""``RX150Follower``: LeRobot's ``Robot`` on the real RX150, through ``RX150Driver``.

The joints are the simulator's: ``observation_features`` and ``action_features`` are
``waist.pos``, ``shoulder.pos``, ``elbow.pos``, ``wrist_angle.pos``, ``wrist_rotate.pos`` (rad,
the robot's convention: the MuJoCo qpos and the Interbotix API's numbers) and ``gripper.pos``
(the left finger's position, m), in that order: the order and units of ``observation.state``
and ``action`` in the datasets ``rx150 collect --format lerobot`` writes and of the
``lerobot_env_rx150`` env, so a policy trained on them drives the arm unchanged. The ``.pos``
suffix is LeRobot's follower convention (``lerobot-rollout`` routes only ``.pos`` / ``.vel``
features to a policy); ``send_action`` also takes the bare joint names of the simulator's
datasets, which ``lerobot-replay`` passes through as they are stored.

What each call does on the bus:

* ``connect``: open the port, ping the six servos and refuse a chain that is not an RX150's,
  write the Interbotix start-up config (``RX150Driver.configure``), then this follower's
  time-based profile (``moving_time`` / ``accel_time``); torque on. A SIGTERM handler (main
  thread) switches the torque off before the process ends.
* ``get_observation``: one Sync Read of the six servos; the gripper's horn angle becomes the
  finger position through the gripper's crank (``horn_to_finger``).
* ``send_action``: a goal outside the joint limits (``rx150.joint_limits`` for the arm,
  ``FINGER_LIMITS`` for the finger) refuses the whole action with ``ConfigError`` before any
  byte is sent; ``max_relative_target`` (LeRobot's cap) and then ``velocity_limit`` (over the
  profile's cruise time) clip each arm goal towards the present position; one Sync Write of the
  arm goals; the gripper's PWM from the finger error. Returns the goals actually sent.
* ``disconnect``: torque off on every servo, port closed. A servo fault during any call stops
  the arm (torque off) and raises ``rx150_env.errors.ServoError`` (``RX150Driver``).

``calibrate`` does nothing and ``is_calibrated`` is always true: the RX150 needs no calibration.
Its zero is the servos' centre tick (2048, ``q = (ticks - 2048) * 2 pi / 4096``) and the
directions come from the Drive Mode bits of the motor config, which ``connect`` writes.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
import time
from functools import cached_property
from typing import Any

import numpy as np
from lerobot.cameras import make_cameras_from_configs
from lerobot.lerobot_types import RobotAction, RobotObservation
from lerobot.robots.robot import Robot
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_robot_rx150.config_rx150_follower import ROBOT_TYPE, RX150FollowerConfig
from rx150_env.arm.kinematics import (
    ARM_JOINT_LIMITS,
    ARM_JOINT_NAMES,
    FINGER_LIMITS,
    NUM_ARM_JOINTS,
    horn_to_finger,
)
from rx150_env.errors import ConfigError
from rx150_env.hardware.driver import JointState, RX150Driver
from rx150_env.hardware.rx150 import JOINT_NAMES

__all__ = ["RX150Follower", "KEYS"]

_log = logging.getLogger("lerobot_robot_rx150")
#: The follower's feature keys, in the order of the simulator's ``observation.state``.
KEYS = tuple(f"{j}.pos" for j in JOINT_NAMES)
# A state older than this is read again before goals are clipped against it; below the
# driver's own 0.2 s, so its check uses the same state and passes the clipped goals.
_STATE_MAX_AGE = 0.1
# Goals this close outside a limit are float32 rounding of the limit itself (datasets and
# policies store float32: 0.037 m reads back as 0.0370000005) and are taken as the limit.
_LIMIT_SLACK = 1e-6
# Clip a hair inside the velocity limit: the driver checks the same bound with 1e-9 of slack.
_SPEED_MARGIN = 1.0 - 1e-6


class RX150Follower(Robot):
    """The RX150 as a LeRobot follower arm (``--robot.type=rx150_follower``).

    Args:
        config: ``RX150FollowerConfig`` (port, latency, velocity limit, profile, caps, gripper
            PWM, cameras).
    """

    config_class = RX150FollowerConfig
    name = ROBOT_TYPE

    def __init__(self, config: RX150FollowerConfig) -> None:
        super().__init__(config)
        self.config = config
        self.driver: RX150Driver | None = None
        self.cameras = make_cameras_from_configs(config.cameras)
        self._old_sigterm: Any = None

    # ----- features ----------------------------------------------------------------------
    @property
    def _cameras_ft(self) -> dict[str, tuple]:
        return {cam: (cfg.height, cfg.width, 3) for cam, cfg in self.config.cameras.items()}

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        """``<joint>.pos`` (float: rad x 5, gripper finger m), then one image per camera."""
        return {**dict.fromkeys(KEYS, float), **self._cameras_ft}

    @cached_property
    def action_features(self) -> dict[str, type]:
        """``<joint>.pos`` goals: rad x 5, the gripper's finger target (m)."""
        return dict.fromkeys(KEYS, float)

    # ----- life cycle --------------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self.driver is not None and all(c.is_connected for c in self.cameras.values())

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        """Open the port, check the chain is an RX150's, configure, torque on; cameras."""
        cfg = self.config
        # LeRobot's followers switch the torque off on disconnect (its
        # disable_torque_on_disconnect default): this one's documented end of run.
        drv = RX150Driver(cfg.port, cfg.baudrate, velocity_limit=cfg.velocity_limit,
                          latency_ms=cfg.latency_ms, on_exit="torque-off")  # fmt: skip
        try:
            drv.open()
            # The driver's connect checks: chain, firmware / latency timer, EEPROM.
            drv.check_bus_setup(drv.check_chain())
            drv.check_eeprom(refuse=True)
            self.driver = drv
            self.configure()
            for cam in self.cameras.values():
                cam.connect()
        except BaseException:
            self.driver = None
            drv.close()  # torque off (best effort), port closed
            raise
        if threading.current_thread() is threading.main_thread():
            self._old_sigterm = signal.signal(signal.SIGTERM, self._on_sigterm)
        _log.info("%s connected on %s", self, cfg.port)

    def _on_sigterm(self, signum: int, frame: Any) -> None:
        if self.driver is not None:
            self.driver.stop()  # torque off first, then unwind (LeRobot's finally disconnects)
        raise SystemExit(128 + signum)

    @property
    def is_calibrated(self) -> bool:
        """Always true: the RX150's zero is the servos' centre tick (see ``calibrate``)."""
        return True

    def calibrate(self) -> None:
        """Nothing to do: the RX150 needs no calibration.

        Joint zero is the centre tick 2048 of every servo and the directions are the motor
        config's Drive Mode bits (written by ``connect``), as the Interbotix driver has it.
        """
        _log.info("%s needs no calibration (zero = tick 2048, directions = Drive Mode)", self)

    def configure(self) -> None:
        """Torque off, the Interbotix motor config and modes (gripper in PWM), this
        follower's time-based profile, torque on."""
        drv = self._need_driver()
        drv.configure()
        drv.set_profile(self.config.moving_time, self.config.accel_time)
        drv.write_gripper_pwm(0)

    @check_if_not_connected
    def disconnect(self) -> None:
        """Torque off on every servo, close the port and the cameras."""
        drv, self.driver = self.driver, None
        try:
            if drv is not None:
                drv.close()
        finally:
            for cam in self.cameras.values():
                with contextlib.suppress(Exception):
                    cam.disconnect()
            if self._old_sigterm is not None:
                with contextlib.suppress(ValueError):  # not the main thread
                    signal.signal(signal.SIGTERM, self._old_sigterm)
                self._old_sigterm = None
        _log.info("%s disconnected (torque off)", self)

    def _need_driver(self) -> RX150Driver:
        if self.driver is None:
            raise ConfigError(f"{self} is not connected (call connect())")
        return self.driver

    # ----- observations and actions ------------------------------------------------------
    @check_if_not_connected
    def get_observation(self) -> RobotObservation:
        """The six joints (one Sync Read), then the cameras' latest frames."""
        state = self._need_driver().read_state()
        obs: dict[str, Any] = _state_dict(state)
        for cam_key, cam in self.cameras.items():
            obs[cam_key] = cam.read_latest()
        return obs

    @check_if_not_connected
    def send_action(self, action: RobotAction) -> RobotAction:
        """Send goals (``<joint>.pos``, or the bare joint names of the simulator's datasets).

        Returns:
            The goals sent, as ``<joint>.pos``: the arm goals after ``max_relative_target``
            and ``velocity_limit`` clipping, the gripper's finger target.

        Raises:
            ConfigError: an unknown key, a joint given twice, a value that is not a finite
                number, or a goal outside the joint limits (nothing is sent).
        """
        drv = self._need_driver()
        goals = self._parse(action, drv)
        state = drv.last_state
        if state is None or time.monotonic() - state.time > _STATE_MAX_AGE:
            state = drv.read_state()
        present = dict(zip(JOINT_NAMES, state.position, strict=True))
        present["gripper"] = horn_to_finger(float(state.position[5]))
        sent: dict[str, float] = {}
        cruise = drv.moving_time - np.minimum(drv.accel_time, drv.moving_time / 2)
        for joint, goal in goals.items():
            i = JOINT_NAMES.index(joint)
            step = goal - present[joint]
            cap = self._relative_cap(joint)
            if i < 5:  # the profile must not ask for more than velocity_limit
                cap = min(cap, drv.velocity_limit * float(cruise[i]) * _SPEED_MARGIN)
            sent[joint] = present[joint] + max(-cap, min(cap, step))
        arm = {j: q for j, q in sent.items() if j != "gripper"}
        if arm:
            drv.write_positions(arm)
        if "gripper" in sent:
            error = goals["gripper"] - present["gripper"]
            pwm = max(-self.config.gripper_pwm,
                      min(self.config.gripper_pwm, self.config.gripper_gain * error))  # fmt: skip
            drv.write_gripper_pwm(pwm)
        return {f"{j}.pos": float(q) for j, q in sent.items()}

    def _relative_cap(self, joint: str) -> float:
        cap = self.config.max_relative_target
        if isinstance(cap, dict):
            return float(cap.get(joint, math.inf))
        if cap is None or joint == "gripper":  # one number: radians, the arm joints
            return math.inf
        return float(cap)

    @staticmethod
    def _parse(action: RobotAction, drv: RX150Driver) -> dict[str, float]:
        goals: dict[str, float] = {}
        for key, value in action.items():
            joint = key.removesuffix(".pos")
            if joint not in JOINT_NAMES:
                raise ConfigError(
                    f"action key must be one of {KEYS} (or the bare joint names); got {key!r}"
                )
            if joint in goals:
                raise ConfigError(f"action names joint {joint} twice ({joint} and {joint}.pos)")
            try:
                q = float(value)  # a Python, NumPy or torch scalar
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"action {key} must be a number; got {value!r}") from exc
            i = JOINT_NAMES.index(joint)
            lo, hi = FINGER_LIMITS if i == 5 else drv.limits[i]
            unit = "m" if i == 5 else "rad"
            # The simulator's action box is the URDF's range, up to 2 mrad wider than the
            # servos' tick limits: a simulator policy's edge goal is the limit, not an error.
            take_lo, take_hi = (
                (lo, hi)
                if i == 5
                else (
                    min(lo, ARM_JOINT_LIMITS[i, 0]),
                    max(hi, ARM_JOINT_LIMITS[i, 1]),
                )
            )
            if not (math.isfinite(q) and take_lo - _LIMIT_SLACK <= q <= take_hi + _LIMIT_SLACK):
                raise ConfigError(
                    f"action {key} must be in [{lo:.4f}, {hi:.4f}] {unit}; got {q!r} "
                    "(refused: nothing was sent)"
                )
            goals[joint] = min(max(q, lo), hi)
        return goals


def _state_dict(state: JointState) -> dict[str, float]:
    obs = {
        f"{j}.pos": float(q)
        for j, q in zip(ARM_JOINT_NAMES, state.position[:NUM_ARM_JOINTS], strict=True)
    }
    obs["gripper.pos"] = horn_to_finger(float(state.position[5]))
    return obs
