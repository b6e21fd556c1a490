"""The Interbotix API mirror on the real bus: ``rx150 run-script SCRIPT --hardware PORT``.

``HardwareXSDriver`` answers the same calls as the mirror's ``SimulatedXSDriver`` (the
``xs_sdk`` node's services and topics: operating modes, registers, PID gains, torque, reboot,
group / single / trajectory commands, joint states, robot info, the joint log) with an
``RX150Driver`` on a serial port, so an unmodified Interbotix script drives the real arm, or a
``SimulatedChain``, without ROS. The session's real-time clock calls ``advance_to`` about every
millisecond: trajectory points are written when they fall due and the six servos are sampled at
100 Hz (the motor config's ``joint_state_publisher.update_rate``) into the same joint log
(``joints.csv`` + ``commands.csv``) the simulated runs write, on wall-clock time from the
session's start.

A fault stops the run: a servo error or a lost port while sampling, or a trajectory point the
driver refuses when it falls due, halts the arm (``RX150Driver.halt``, under its ``on_exit``
policy), drops the points still pending and is raised to the session's clock (which stops the
script, ``rx150 run-script``); from then on every call raises that fault (``fault``). Joint
states are never older than one sampling period: a sample that old is read again first.

Joint states are the ``JOINT_STATE_NAMES`` of the simulated driver: the five arm joints and the
gripper's horn angle (rad), then the fingers (m) from the horn through the gripper's crank. The
effort entries are the servos' own units (mA on the XM430-W350 joints, percent of maximum torque
on the XL430-W250 ones), where the simulated driver reports N m.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rx150_env.arm.kinematics import FINGER_LIMITS, NUM_ARM_JOINTS, horn_to_finger
from rx150_env.errors import ConfigError, RX150Error, check_choice, check_number
from rx150_env.hardware import control_table as ct
from rx150_env.hardware.driver import (
    DEFAULT_LATENCY_MS,
    DEFAULT_ON_EXIT,
    EXIT_POLICIES,
    RX150Driver,
)
from rx150_env.hardware.goal_check import check_velocity_limit
from rx150_env.hardware.rx150 import JOINT_NAMES
from rx150_env.interbotix.xs_sdk import (
    ARM_MODES,
    GRIPPER_MODES,
    JOINT_STATE_NAMES,
    motor_indices,
    robot_info,
    trajectory_times,
)
from rx150_env.logs import CommandLog, JointLog

__all__ = ["HardwareXSDriver", "hardware_factory"]

_LOG_PERIOD = 0.01  # s between joint-state samples (100 Hz)
# Finger metres per radian of horn near the middle of the gripper's travel (the crank's mean
# lever arm), for the fingers' velocity.
_LEVER = (FINGER_LIMITS[1] - FINGER_LIMITS[0]) / (1.2680 + 0.3779)
_GAINS = {
    "kp_pos": "Position_P_Gain",
    "ki_pos": "Position_I_Gain",
    "kd_pos": "Position_D_Gain",
    "k1": "Feedforward_1st_Gain",
    "k2": "Feedforward_2nd_Gain",
    "kp_vel": "Velocity_P_Gain",
    "ki_vel": "Velocity_I_Gain",
}


class HardwareXSDriver:
    """The mirror's driver interface on a connected ``RX150Driver``.

    Args:
        driver: A driver whose ``connect()`` has run (chain checked, motor config written).
        robot_name: The namespace the API addresses.
    """

    def __init__(self, driver: RX150Driver, robot_name: str = "rx150") -> None:
        self.robot_name = robot_name
        self.hw = driver
        self.lock = driver.lock
        self.modes = ["position"] * 5 + ["pwm"]
        self.object_names: tuple[str, ...] = ()
        self._t0 = time.monotonic()
        self._now = 0.0
        self._next_sample = 0.0
        # (due time, joints, values, seconds since the trajectory's previous point)
        self._pending: list[tuple[float, list[str], list[float], float]] = []
        self._rows: list[tuple[float, np.ndarray]] = []
        self._efforts: list[np.ndarray] = []  # arm joints, as read_state gives them
        self._cmds: list[tuple[float, int, float, float, float]] = []
        #: The fault that stopped the run (None: none yet), and the session time of the
        #: sample or point it was met at (s).
        self.fault: BaseException | None = None
        self.fault_time: float | None = None
        self._state = driver.read_state()
        self._sample(0.0)

    # ----- time --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Seconds since this driver started (the session clock's time)."""
        return self._now

    def advance_to(self, t: float) -> None:
        """Write the trajectory points due by ``t`` and sample the servos every 10 ms.

        Raises:
            ServoError: a servo fault or a lost port; ConfigError: a point refused when it
                fell due. Either way the arm was halted first and the run is over
                (``fault``)."""
        with self.lock:
            self._check_fault()
            self._now = max(self._now, float(t))
            try:
                while self._pending and self._pending[0][0] <= self._now:
                    due, joints, values, after = self._pending.pop(0)
                    try:
                        self._write(joints, values, after)
                    except ConfigError as exc:
                        raise ConfigError(
                            f"trajectory point for {', '.join(joints)} due at t = {due:.3f} s "
                            f"was refused when it fell due ({self._now:.3f} s): {exc}"
                        ) from exc
                if self._now >= self._next_sample:
                    self._state = self.hw.read_state()
                    self._sample(self._now)
            except BaseException as exc:
                self._stop_at(exc)
                raise

    def _stop_at(self, exc: BaseException) -> None:
        """The run ends at this fault: halt the arm, drop what is pending, remember it."""
        if self.fault is None:
            self.fault, self.fault_time = exc, self._now
        self._pending.clear()
        if not isinstance(exc, RX150Error) or getattr(exc, "kind", None) != "port":
            self.hw.halt()  # a ServoError halted already; a refused point has not

    def _check_fault(self) -> None:
        if self.fault is not None:
            raise self.fault

    def halt(self) -> str:
        """Stop the arm where it is (``RX150Driver.halt``); pending trajectory points are
        dropped."""
        with self.lock:
            self._pending.clear()
            return self.hw.halt()

    @property
    def end_report(self) -> str | None:
        """What the end of the run did to the arm (after ``close``)."""
        return self.hw.end_report

    def _sample(self, t: float) -> None:
        self._rows.append((t, self._state.position.copy()))
        self._efforts.append(self._state.effort[:NUM_ARM_JOINTS].copy())
        self._next_sample = (math.floor(t / _LOG_PERIOD + 1e-9) + 1) * _LOG_PERIOD

    def close(self) -> None:
        """Apply the end-of-run policy (``RX150Driver.on_exit``) and close the port."""
        self.hw.close()

    # ----- services ----------------------------------------------------------------------
    def _motors(self, cmd_type: str, name: str) -> list[int]:
        return motor_indices(cmd_type, name, JOINT_NAMES)

    def set_operating_modes(
        self,
        cmd_type: str,
        name: str,
        mode: str,
        profile_type: str = "velocity",
        profile_velocity: int = 0,
        profile_acceleration: int = 0,
    ) -> None:
        """Torque off, write Operating_Mode, Drive_Mode's profile bit and the profile, torque on."""
        motors = self._motors(cmd_type, name)
        check_number(profile_velocity, "profile_velocity", 0, 32767, integer=True, unit="ms")
        check_number(
            profile_acceleration, "profile_acceleration", 0, 32767, integer=True, unit="ms"
        )
        if profile_type not in ("time", "velocity"):
            raise ConfigError(
                f"profile_type must be one of ('time', 'velocity'); got {profile_type!r}"
            )
        for i in motors:
            allowed = GRIPPER_MODES if i == 5 else ARM_MODES
            if mode not in allowed:
                raise ConfigError(
                    f"operating mode {mode!r} for motor {JOINT_NAMES[i]!r}: allowed {allowed}"
                )
        code = ct.MODE_CODES["position" if mode == "linear_position" else mode]
        with self.lock:
            for i in motors:
                joint, m = JOINT_NAMES[i], self.hw.motors[i]
                self.hw.torque(False, [joint])
                self.hw.write_register(joint, "Operating_Mode", code)
                bit = ct.DRIVE_TIME_PROFILE if profile_type == "time" else 0
                self.hw.write_register(joint, "Drive_Mode", m.drive_mode | bit)
                if i < 5:  # the goal check reads the profile registers by their type
                    self.hw.time_profile[i] = profile_type == "time"
                self.hw.write_register(joint, "Profile_Velocity", int(profile_velocity))
                self.hw.write_register(joint, "Profile_Acceleration", int(profile_acceleration))
                if i < 5:
                    self.hw.moving_time[i] = profile_velocity / 1000.0
                    self.hw.accel_time[i] = profile_acceleration / 1000.0
                self.modes[i] = mode
                self.hw.torque(True, [joint])

    def set_registers(self, cmd_type: str, name: str, reg: str, value: int) -> None:
        """Write one register of a group or motor (the profile registers update the driver's
        profile times, which the velocity check uses)."""
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"value of register {reg} must be an integer; got {value!r}")
        with self.lock:
            for i in self._motors(cmd_type, name):
                self.hw.write_register(JOINT_NAMES[i], reg, int(value))
                if i < 5 and reg == "Profile_Velocity":
                    self.hw.moving_time[i] = int(value) / 1000.0
                elif i < 5 and reg == "Profile_Acceleration":
                    self.hw.accel_time[i] = int(value) / 1000.0

    def get_registers(self, cmd_type: str, name: str, reg: str) -> list[int]:
        """One register's value per motor."""
        with self.lock:
            return [
                self.hw.read_register(JOINT_NAMES[i], reg) for i in self._motors(cmd_type, name)
            ]

    def set_pid_gains(self, cmd_type: str, name: str, kp_pos: int, **gains: int) -> None:
        """The position/velocity PID gains of a group or motor."""
        self.set_registers(cmd_type, name, "Position_P_Gain", int(kp_pos))
        for key, value in gains.items():
            self.set_registers(cmd_type, name, _GAINS[key], int(value))

    def torque_enable(self, cmd_type: str, name: str, enable: bool) -> None:
        """Torque a group or motor on or off."""
        self.hw.torque(bool(enable), [JOINT_NAMES[i] for i in self._motors(cmd_type, name)])

    def reboot(self, cmd_type: str, name: str, enable: bool, smart_reboot: bool = False) -> None:
        """Reboot motors (the config is rewritten), torque on again if ``enable``."""
        self.hw.reboot([JOINT_NAMES[i] for i in self._motors(cmd_type, name)], torque=bool(enable))

    # ----- commands ----------------------------------------------------------------------
    def _values(self, motors: list[int], commands: ArrayLike, what: str) -> list[float]:
        cmd = np.asarray(commands, dtype=np.float64).reshape(-1)
        if cmd.size != len(motors):
            names = tuple(JOINT_NAMES[i] for i in motors)
            raise ConfigError(f"{what}: got {cmd.size} commands for {len(motors)} joints {names}")
        if not np.isfinite(cmd).all():
            raise ConfigError(f"{what}: commands must be finite; got {commands!r}")
        return cmd.tolist()

    def _write(self, joints: list[str], values: list[float], after: float | None = None) -> None:
        self._check_fault()  # the run stopped at a fault: no goal goes out after it
        positions = {}
        for joint, v in zip(joints, values, strict=True):
            i = JOINT_NAMES.index(joint)
            mode = self.modes[i]
            if i < 5 and mode in ("position", "ext_position", "current_based_position"):
                positions[joint] = v
            elif mode == "pwm":
                if i == 5:
                    self.hw.write_gripper_pwm(v)
                else:
                    self.hw.write_register(joint, "Goal_PWM", int(round(v)))
            elif mode == "velocity":
                self.hw.write_register(joint, "Goal_Velocity", int(round(v)))
            elif mode == "current":
                self.hw.write_register(joint, "Goal_Current", int(round(v / ct.CURRENT_UNIT)))
            else:  # the gripper in position mode: its horn angle
                self.hw.write_register(joint, "Goal_Position", ct.rad_to_ticks(v))
        if positions:
            self.hw.write_positions(positions, after=after)
            for joint, v in positions.items():
                i = JOINT_NAMES.index(joint)
                self._cmds.append((self._now, i, v, float(self.hw.moving_time[i]),
                                   float(self.hw.accel_time[i])))  # fmt: skip

    def write_commands(self, group_name: str, commands: ArrayLike) -> None:
        """``commands/joint_group``: one value per joint of the group, in its mode's units."""
        with self.lock:
            motors = self._motors("group", group_name)
            self._write(
                [JOINT_NAMES[i] for i in motors],
                self._values(motors, commands, f"group {group_name!r}"),
            )

    def write_joint_command(self, joint_name: str, command: float) -> None:
        """``commands/joint_single``: one motor's goal in its mode's units."""
        with self.lock:
            motors = self._motors("single", joint_name)
            self._write([joint_name], self._values(motors, [command], f"joint {joint_name!r}"))

    def write_trajectory(self, cmd_type: str, name: str, traj_type: str,
                         points: list[tuple[float, ArrayLike]]) -> None:  # fmt: skip
        """``commands/joint_trajectory``: each point's values written as goals at their times."""
        if traj_type != "position":
            raise ConfigError(f"trajectory type {traj_type!r} is not supported; only 'position' is")
        with self.lock:
            self._check_fault()
            motors = self._motors(cmd_type, name)
            joints = [JOINT_NAMES[i] for i in motors]
            sched = [
                (self._now + tp, joints, self._values(motors, v, f"trajectory point {k}"))
                for k, (tp, v) in enumerate(
                    zip(trajectory_times(points), (p[1] for p in points), strict=True)
                )
            ]
            # Refuse the whole trajectory before any point is sent: each point's limits, and its
            # speed from the point before it (the first from the present position).
            arm = [k for k, j in enumerate(joints) if j != "gripper"]
            names = [joints[k] for k in arm]
            start = {j: float(self._state.position[JOINT_NAMES.index(j)]) for j in names}
            self.hw.goal_check.trajectory(
                names,
                start,
                [(t - self._now, [v[k] for k in arm]) for t, _, v in sched],
                self.hw.moving_time,
                self.hw.accel_time,
            )
            # At due time each point is checked again from the point before it (the profile
            # may have changed since), at the points' own rate.
            sched = [
                (t, j, v, t - sched[k - 1][0] if k else math.inf)
                for k, (t, j, v) in enumerate(sched)
            ]
            self._pending = sorted(self._pending + sched, key=lambda p: p[0])

    # ----- state -------------------------------------------------------------------------
    def joint_states(self) -> tuple[tuple[str, ...], list[float], list[float], list[float]]:
        """``(names, position, velocity, effort)`` in ``JOINT_STATE_NAMES`` order: the last
        sample, read again if it is older than one sampling period (10 ms).

        Raises:
            ServoError, ConfigError: the fault that stopped the run (``fault``)."""
        with self.lock:
            self._check_fault()
            if time.monotonic() - self._state.time > _LOG_PERIOD:
                try:
                    self._state = self.hw.read_state()
                except BaseException as exc:
                    self._stop_at(exc)
                    raise
            s = self._state
            horn = float(s.position[5])
            x = horn_to_finger(horn)
            xv = float(s.velocity[5]) * _LEVER
            pos = [*s.position.tolist(), x, -x]
            vel = [*s.velocity.tolist(), xv, -xv]
            eff = [*s.effort.tolist(), 0.0, 0.0]
            return JOINT_STATE_NAMES, pos, vel, eff

    def robot_info(self, cmd_type: str, name: str) -> dict:
        """The ``get_robot_info`` service's answer (the same as the simulated driver's)."""
        return robot_info(self._motors(cmd_type, name), self.modes, name)

    def speed_cap_report(self) -> str | None:
        """The goals given a profile within the velocity limit, for the run summary (the
        simulated driver's report of moves capped at the motors' speed)."""
        return self.hw.goal_check.report()

    def objects(self) -> dict[str, dict[str, Any]]:
        """No scene objects on the real arm."""
        return {}

    def joint_log(self, source: str = "rx150 hardware driver") -> JointLog:
        """The 100 Hz joint log so far, with every position goal sent (``rx150_env.logs``)."""
        with self.lock:
            t = np.array([r[0] for r in self._rows])
            q = np.array([r[1] for r in self._rows])
            fingers = np.array([[horn_to_finger(h), -horn_to_finger(h)] for h in q[:, 5]])
            c = self._cmds
            cmds = CommandLog(
                time=np.array([x[0] for x in c]),
                joint=np.array([x[1] for x in c], dtype=np.int64),
                position=np.array([x[2] for x in c]),
                moving_time=np.array([x[3] for x in c]),
                accel_time=np.array([x[4] for x in c]),
            )
            # Efforts in the xs_sdk's units (rx150_env.sim.motors): mA on the XM430-W350 joints
            # as read; the XL430-W250 joints' load percent back to Present_Load x 2.69.
            eff = np.array(self._efforts).reshape(len(t), NUM_ARM_JOINTS)
            eff[:, 3:] *= ct.CURRENT_UNIT / ct.LOAD_UNIT
            return JointLog(
                t,
                q[:, :NUM_ARM_JOINTS],
                q[:, NUM_ARM_JOINTS],
                fingers,
                cmds,
                source=source,
                effort=eff,
            )


def hardware_factory(port: str, *, velocity_limit: float = math.pi, baudrate: int = 1_000_000,
                     latency_ms: float = DEFAULT_LATENCY_MS, on_exit: str = DEFAULT_ON_EXIT,
                     ) -> Callable[[str], HardwareXSDriver]:  # fmt: skip
    """A ``SimOptions.driver_factory``: each robot name connects the arm on ``port`` (one arm
    per port; a second robot name on the same port is refused). ``latency_ms`` and
    ``on_exit`` (the end-of-run policy): see ``RX150Driver``."""
    check_number(latency_ms, "latency_ms", 0.0, 10_000.0, unit="ms")
    # Checked here, before the script runs and before the port is opened.
    check_velocity_limit(velocity_limit, "--velocity-limit")
    if baudrate not in ct.BAUD_RATES.values():
        raise ConfigError(
            f"--baudrate must be one of {sorted(ct.BAUD_RATES.values())}; got {baudrate!r}"
        )
    check_choice(on_exit, "on_exit", EXIT_POLICIES)
    used: list[str] = []

    def factory(robot_name: str) -> HardwareXSDriver:
        if used:
            raise ConfigError(
                f"port {port!r} drives one arm ({used[0]!r}); robot {robot_name!r} needs its own"
            )
        drv = RX150Driver(port, baudrate, velocity_limit=velocity_limit, latency_ms=latency_ms,
                          on_exit=on_exit)  # fmt: skip
        try:
            drv.connect()
        except BaseException:
            drv.close()
            raise
        used.append(robot_name)
        return HardwareXSDriver(drv, robot_name)

    return factory
