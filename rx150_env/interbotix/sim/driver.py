"""A simulated Interbotix X-Series driver (the ``xs_sdk`` node's job) for one MuJoCo RX150.

The real driver owns the Dynamixel bus: it writes goals and registers to six servos and publishes
their joint states. Here the same duties act on a MuJoCo model (``rx150_env.sim.model.load_model``):

* **Registers** per motor (``waist`` ... ``wrist_rotate``, ``gripper``), read and written by name
  (``set_registers`` / ``get_registers``). ``Profile_Velocity`` / ``Profile_Acceleration`` (integer
  ms, the servo's units; converted to seconds for ``ServoProfile`` here, which is where the ms
  quantisation lives), ``Position_P_Gain`` (scales the position servo's stiffness, factory value
  = the model's kp), ``Torque_Enable`` and the goal registers take effect; every other register
  of the control table is stored and read back.
* **Operating modes** per motor: arm joints ``position`` (also ``ext_position`` and
  ``current_based_position``, which behave as position within the joint limits), ``velocity``,
  ``pwm`` and ``current`` (XM430 joints only: the XL430-W250 has no current sensing); the gripper
  ``pwm`` (default), ``position`` (horn angle) and ``linear_position`` (finger metres). A mode
  the servo cannot run raises ``ConfigError`` naming the mode, the motor and what is allowed.
* **Position mode**: each goal starts the servo's time-based profile (``ServoProfile``) and the
  MuJoCo position actuator tracks the profile position at every physics step.
* **Speed and torque limits** (``speed_limit``, on by default): a profile faster than the
  motor can turn (``Profile_Velocity`` 0 is a step; a short move over a long way) is followed at
  no more than the motor can turn: the actuator's setpoint chases the profile along the
  motor's torque-speed line (``NO_LOAD_SPEED`` unloaded: XM430-W350 46 rpm = 4.82 rad/s,
  XL430-W250 61 rpm = 6.39 rad/s at 12 V, FACTS.md §4; less under load), as the real motor
  at full PWM lags its servo's reference. The torque
  is capped at the stall torque (4.1 / 1.5 N m, the MJCF ``forcerange``) in every mode. Moves
  within the limits are untouched (the same physics step for step); capped ones are reported
  (``speed_cap_report``) and ``rx150 run-script`` warns.
* **PWM mode**: a voltage-driven DC motor, ``torque = PWM/885 * stall - k_emf * speed`` (stall
  and back-EMF constants of the XM430-W350 / XL430-W250 at 12 V, FACTS.md §9). The gripper's horn
  torque becomes finger force through the crank's mean lever arm (22 mm of finger travel over
  1.646 rad of horn, 13.4 mm/rad), so a grasp squeezes with the PWM-limited stall force.
* **Current mode**: ``torque = k_t * current`` (XM430: 4.1 N m at 2.3 A); **velocity mode**: a
  velocity servo on ``Goal_Velocity`` (0.229 rpm units). PWM and current modes run on the
  torque constants of ``torque_scale`` (``ModelParams.torque_scale``, per motor model, 1: the
  datasheet's): a PWM step is predicted with identified constants.
* **Efforts in the log**: every joint-log sample records each arm joint's effort in the units
  the Interbotix ``xs_sdk`` publishes (mA on the XM430-W350 joints, Present_Load x 2.69 on the
  XL430-W250 ones) and the PWM the motor runs at (``rx150_env.sim.motors``), converted with
  ``torque_scale``; ``joint_states()`` keeps reporting the actuator torque (N m).
* **Trajectories** (``write_trajectory``): each point is written as a new goal at its time, as the
  real driver does.

Stepping is explicit: ``advance_to(t)`` runs physics up to simulated time ``t`` (whole physics
steps: 2 ms on the floor scene, 1 ms on the desk); ``rx150_env.interbotix.sim.clock`` decides when
(lockstep or real time). Joint states are sampled at 100 Hz on either scene (the motor config's
``joint_state_publisher.update_rate``) into a joint log.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.kinematics import (
    ARM_JOINT_NAMES,
    FINGER_LIMITS,
    NUM_ARM_JOINTS,
    finger_to_horn,
    horn_to_finger,
)
from rx150_env.arm.servo_profile import ServoProfile
from rx150_env.errors import ConfigError, RX150Error, check_number
from rx150_env.interbotix.xs_sdk import (
    ALL_MODES,
    ARM_MODES,
    GRIPPER_MODES,
    JOINT_STATE_NAMES,
    MOTOR_NAMES,
    SLEEP_POSITIONS,
    motor_indices,
    robot_info,
    trajectory_times,
)
from rx150_env.logs import CommandLog, JointLog
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import STATE_LIMIT, load_model
from rx150_env.sim.motors import CAP_ACCEL, JOINT_MOTOR, torque_to_effort, torque_to_pwm
from rx150_env.sim.motors import NO_LOAD_SPEED as MOTOR_NO_LOAD_SPEED

__all__ = [
    "SimulatedXSDriver",
    "SimulationError",
    "MOTOR_NAMES",
    "JOINT_STATE_NAMES",
    "ARM_MODES",
    "GRIPPER_MODES",
    "SLEEP_POSITIONS",
    "finger_to_horn",
    "horn_to_finger",
    "robot_info",
    "NO_LOAD_SPEED",
]

_POSITION_LIKE = ("position", "ext_position", "current_based_position", "linear_position")

_XM430 = ("waist", "shoulder", "elbow")
#: No-load speed (rad/s) of each arm joint's motor at 12 V (``rx150_env.sim.motors``).
NO_LOAD_SPEED = MOTOR_NO_LOAD_SPEED
_SERVO_NAME = ("XM430-W350",) * 3 + ("XL430-W250",) * 2
#: How fast a capped setpoint may change speed, in no-load speeds per second (reaching full
#: speed in 1/_CAP_ACCEL s).
_CAP_ACCEL = CAP_ACCEL
_CAP_FLOOR = 0.2
_STALL = np.array([4.1, 4.1, 4.1, 1.5, 1.5, 1.5])  # N m at 12 V
_K_EMF = np.array([0.85, 0.85, 0.85, 0.23, 0.23, 0.23])  # N m s/rad = stall / no-load speed
_K_T = 4.1 / 2300.0  # XM430-W350: N m per mA
_PWM_MAX = 885
_CURRENT_MAX = 2300.0  # mA (XM430-W350 stall current at 12 V)
_VEL_UNIT = 0.229 * 2.0 * math.pi / 60.0  # rad/s per Goal_Velocity unit
_VEL_GAIN = np.array([2.0, 2.0, 2.0, 0.5, 0.5, 0.5])  # N m s/rad of the velocity servo (not fitted)
_LEVER = (FINGER_LIMITS[1] - FINGER_LIMITS[0]) / (1.2680 + 0.3779)  # m of finger per rad of horn
_FACTORY_P = np.array([800.0, 800.0, 800.0, 640.0, 640.0, 640.0])
_LOG_PERIOD = 0.01  # s between joint-state samples (100 Hz on every scene)

# Registers of the Dynamixel X control table the driver accepts, with the factory values the
# Interbotix motor config leaves alone (per motor: XM430 x3, XL430 x3).
_REGISTER_DEFAULTS: dict[str, tuple[int, ...]] = {
    "Return_Delay_Time": (0,) * 6,
    "Drive_Mode": (0, 1, 1, 1, 0, 0),
    "Operating_Mode": (3, 3, 3, 3, 3, 16),
    "Secondary_ID": (255,) * 6,
    "Homing_Offset": (0,) * 6,
    "Moving_Threshold": (10,) * 6,
    "Temperature_Limit": (80, 80, 80, 72, 72, 72),
    "Max_Voltage_Limit": (160, 160, 160, 140, 140, 140),
    "Min_Voltage_Limit": (95, 95, 95, 60, 60, 60),
    "PWM_Limit": (885,) * 6,
    "Current_Limit": (1193, 1193, 1193, 0, 0, 0),
    "Velocity_Limit": (131,) * 6,
    "Max_Position_Limit": (4095, 3185, 3129, 3447, 4095, 4095),
    "Min_Position_Limit": (0, 841, 887, 910, 0, 0),
    "Shutdown": (52,) * 6,
    "Torque_Enable": (1,) * 6,
    "LED": (0,) * 6,
    "Status_Return_Level": (2,) * 6,
    "Velocity_I_Gain": (1920, 1920, 1920, 1000, 1000, 1000),
    "Velocity_P_Gain": (100,) * 6,
    "Position_D_Gain": (0, 0, 0, 4000, 4000, 4000),
    "Position_I_Gain": (0,) * 6,
    "Position_P_Gain": (800, 800, 800, 640, 640, 640),
    "Feedforward_2nd_Gain": (0,) * 6,
    "Feedforward_1st_Gain": (0,) * 6,
    "Goal_PWM": (0,) * 6,
    "Goal_Current": (0,) * 6,
    "Goal_Velocity": (0,) * 6,
    "Profile_Acceleration": (300, 300, 300, 300, 300, 0),
    "Profile_Velocity": (2000, 2000, 2000, 2000, 2000, 0),
    "Goal_Position": (2048,) * 6,
}
_REGISTER_RANGE = {"Profile_Velocity": (0, 32767), "Profile_Acceleration": (0, 32767)}
_MODE_CODES = {
    "current": 0,
    "velocity": 1,
    "position": 3,
    "ext_position": 4,
    "current_based_position": 5,
    "pwm": 16,
    "linear_position": 3,
}


class SimulationError(RX150Error, RuntimeError):
    """The physics diverged (NaN or runaway state); the simulated arm cannot go on."""


@dataclass
class _Recorder:
    time: list[float] = field(default_factory=list)
    rows: list[NDArray] = field(default_factory=list)
    cmd_time: list[float] = field(default_factory=list)
    cmd_joint: list[int] = field(default_factory=list)
    cmd_position: list[float] = field(default_factory=list)
    cmd_moving: list[float] = field(default_factory=list)
    cmd_accel: list[float] = field(default_factory=list)
    effort: list[NDArray] = field(default_factory=list)
    pwm: list[NDArray] = field(default_factory=list)


class SimulatedXSDriver:
    """One simulated RX150 behind the xs_sdk interface: registers, modes, goals, joint states.

    Args:
        robot_name: The namespace the API addresses (``robot_name`` of the constructor).
        scene: Shipped MJCF scene (``rx150_env.sim.model.SCENES``).
        model: A compiled model to use instead of ``scene`` (the RX150 with objects added; it
            needs the shipped actuator, joint and keyframe names). The driver changes its
            actuator parameters as modes switch, so give each driver its own model.
        start_pose: ``"sleep"`` (the driver's sleep positions, where the arm rests at power-on
            and where Interbotix's own simulator starts) or ``"home"``.
        record: Keep a 100 Hz joint log (``joint_log()``).
        speed_limit: Follow position profiles no faster than the motors' no-load speed
            (``NO_LOAD_SPEED``); False feeds the profile to the servos however fast it is.
        torque_scale: Per motor model (XM430-W350, XL430-W250), the factor on the datasheet
            torque constants (``ModelParams.torque_scale``): PWM and current modes, efforts.

    Thread safety: every public method takes ``self.lock``; a real-time clock steps the physics
    from its own thread under the same lock.
    """

    def __init__(
        self,
        robot_name: str = "rx150",
        scene: str = "scene",
        start_pose: str = "sleep",
        record: bool = True,
        model: mujoco.MjModel | None = None,
        speed_limit: bool = True,
        torque_scale: Sequence[float] = (1.0, 1.0),
    ) -> None:
        if start_pose not in ("sleep", "home"):
            raise ConfigError(f"start_pose must be one of ('sleep', 'home'); got {start_pose!r}")
        self.robot_name = robot_name
        self.model = load_model(scene) if model is None else model
        # Physics steps per joint-state sample: 5 on the 2 ms floor scene, 10 on the 1 ms desk.
        self._log_every = max(1, round(_LOG_PERIOD / float(self.model.opt.timestep)))
        self.data = mujoco.MjData(self.model)
        self.lock = threading.RLock()
        m = self.model
        try:
            self._act = np.array([m.actuator(n).id for n in MOTOR_NAMES])
            self._qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in ARM_JOINT_NAMES])
            self._vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in ARM_JOINT_NAMES])
            self._finger_q = (
                int(m.jnt_qposadr[m.joint("left_finger").id]),
                int(m.jnt_qposadr[m.joint("right_finger").id]),
            )
            self._finger_v = int(m.jnt_dofadr[m.joint("left_finger").id])
            key = m.key(start_pose).id
        except KeyError as exc:
            raise ConfigError(
                f"model is not an RX150: it needs actuators {MOTOR_NAMES}, joints "
                f"{ARM_JOINT_NAMES} + left_finger/right_finger and keyframe {start_pose!r} ({exc})"
            ) from exc
        self._log_adr = np.array([*self._qadr, *self._finger_q])
        # Free bodies (objects on the desk): where each is now and the highest it has been
        # (centre z, checked at every joint-log sample), so a run can say what it picked up.
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self.object_names = tuple(m.body(int(m.jnt_bodyid[j])).name for j in free)
        self._obj_adr = np.array([int(m.jnt_qposadr[j]) for j in free], dtype=np.intp)
        self._obj_max_z = np.full(len(free), -np.inf)
        # The model's servo parameters are the factory (torque-on, position mode) ones.
        self._gain0 = m.actuator_gainprm[self._act].copy()
        self._bias0 = m.actuator_biasprm[self._act].copy()
        self._ctrlrange0 = m.actuator_ctrlrange[self._act].copy()
        self._force0 = m.actuator_forcerange[self._act].copy()
        self.dt = float(m.opt.timestep)
        mujoco.mj_resetDataKeyframe(m, self.data, key)
        # A model with identified delay: its servos start on the keyframe targets, not on zero.
        reset_ctrl_history(m, self.data)
        mujoco.mj_forward(m, self.data)
        self.registers = {k: np.array(v, dtype=np.int64) for k, v in _REGISTER_DEFAULTS.items()}
        self.modes = ["position"] * 5 + ["pwm"]
        self.profile = ServoProfile(self.data.qpos[self._qadr].copy(), 2.0, 0.3)
        self._goal = np.zeros(6)  # the goal register of the active mode, in SI units
        self._pending: list[tuple[float, NDArray[np.intp], NDArray]] = []  # trajectory points
        self._steps = 0
        self.speed_limit = bool(speed_limit)
        self._vmax = np.array(NO_LOAD_SPEED)
        self._capping = False  # a profile is faster than a motor: the setpoint chases it
        self._setpoint_vel = np.zeros(5)  # the chasing setpoints' speeds (rad/s)
        # Per arm joint whose moves were capped: [moves, peak commanded speed, peak measured].
        self.capped: dict[int, list[float]] = {}
        self.record = record
        self._rec = _Recorder()
        ts = np.asarray(torque_scale, dtype=np.float64)
        if ts.shape != (2,) or not (np.isfinite(ts).all() and (ts > 0).all()):
            raise ConfigError(
                f"torque_scale must be two positive factors (XM430-W350, XL430-W250); got "
                f"{torque_scale!r}"
            )
        self.torque_scale = ts
        # Per motor (5 arm joints, gripper): its motor model's factor.
        self._ts6 = np.append(ts[JOINT_MOTOR], ts[1])

        from rx150_env.interbotix.sim.checks import ContactMonitor

        self.contact_monitor = ContactMonitor(m)  # what the arm touched (run-script's checks)
        for i in range(6):
            self._configure(i)
        self._sample()

    # ----- time --------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time of the physics (s)."""
        return self._steps * self.dt

    def advance_to(self, t: float) -> None:
        """Run physics until simulated time reaches ``t`` (to the nearest physics step)."""
        with self.lock:
            target = int(math.floor(t / self.dt + 0.5))
            while self._steps < target:
                self._advance(target)

    def _advance(self, target: int) -> None:
        """Step towards ``target`` (a step count) up to the next trajectory point."""
        m, d, dt = self.model, self.data, self.dt
        t = self._steps * dt
        while self._pending and self._pending[0][0] <= t + 0.5 * dt:
            _, idx, goal = self._pending.pop(0)
            self._write_goal(idx, goal, t)
        end = target
        if self._pending:
            next_point = int(math.ceil(self._pending[0][0] / dt - 0.5))
            end = min(end, max(self._steps + 1, next_point))
        prof, act = self._prof_idx, self._prof_act
        full = prof.size == 5 and self._prof_act_is_first
        ctrl, step, profile = d.ctrl, mujoco.mj_step, self.profile
        while self._steps < end:
            k0 = self._steps
            n = min(end - k0, self._log_every - k0 % self._log_every)
            if self._capping and prof.size:
                self._capped_steps(k0, n)
            elif prof.size and k0 * dt < profile.end_time:
                if full:  # the common case: plain lists into a slice, no numpy per step
                    position = profile.position_list
                    for k in range(k0, k0 + n):
                        ctrl[:NUM_ARM_JOINTS] = position(k * dt)
                        step(m, d)
                else:
                    for k in range(k0, k0 + n):
                        ctrl[act] = profile.position(k * dt)[prof]
                        step(m, d)
            else:
                if prof.size:
                    ctrl[act] = profile.goal[prof]
                step(m, d, nstep=n)
            self._steps = k0 + n
            if self._steps % self._log_every == 0:
                if not (np.isfinite(d.qpos).all() and np.abs(d.qvel).max() < STATE_LIMIT):
                    raise SimulationError(
                        f"physics diverged at t = {self.time:.3f} s (robot {self.robot_name!r})"
                    )
                self._sample()

    def _capped_steps(self, k0: int, n: int) -> None:
        """``n`` physics steps from step ``k0`` with each profiled joint's setpoint chasing
        its profile position at no more than the motor's no-load speed.

        The chase is a second-order rate limiter: speed at most the motor's torque-speed line
        (``NO_LOAD_SPEED`` unloaded, less under load), speed changes at most ``_CAP_ACCEL``
        no-load speeds per second, braking in time to stop on the profile. A setpoint that
        jumped to full speed at once would leave the position servo behind and make it
        overshoot the speed it should hold.
        """
        m, d, dt, profile = self.model, self.data, self.dt, self.profile
        prof, act = self._prof_idx, self._prof_act
        vmax, amax = self._vmax[prof], _CAP_ACCEL * self._vmax[prof]
        dv = amax * dt
        capped = [i for i in prof if i in self.capped]
        vel = self._vadr[capped]
        sv = self._setpoint_vel[prof]
        for k in range(k0, k0 + n):
            target = profile.position(k * dt)[prof]
            cur = d.ctrl[act]
            gap = target - cur
            # The speed that still stops on the target, at most vmax; reached at most dv a step.
            # The motor's torque-speed line: driving a load, it turns at most
            # no-load speed * (1 - torque / stall) (never below _CAP_FLOOR of it, so a joint
            # pushing at stall still creeps on instead of locking the model).
            load = np.maximum(0.0, d.actuator_force[act] * np.sign(gap)) / _STALL[prof]
            vlim = vmax * np.maximum(_CAP_FLOOR, 1.0 - load)
            want = np.sign(gap) * np.minimum(vlim, np.sqrt(2.0 * amax * np.abs(gap)))
            sv = np.clip(want, sv - dv, sv + dv)
            step_ = sv * dt
            done = np.abs(gap) <= np.abs(step_)
            # Where the motor keeps up, the exact profile position (no rounding added).
            d.ctrl[act] = np.where(done, target, cur + step_)
            sv = np.where(done, gap / dt, sv)
            mujoco.mj_step(m, d)
            for i, v in zip(capped, np.abs(d.qvel[vel]).tolist(), strict=True):
                if v > self.capped[i][2]:
                    self.capped[i][2] = v
        self._setpoint_vel[prof] = sv
        t = (k0 + n) * dt
        if not profile.moving(t) and np.array_equal(d.ctrl[act], profile.goal[prof]):
            self._capping = False  # every setpoint has caught up: plain stepping again
            self._setpoint_vel[:] = 0.0

    def speed_cap_report(self) -> str | None:
        """One line naming the joints whose moves were capped at the motor's speed, with the
        peak speed their profiles asked for, the limit and the peak reached; None if none."""
        if not self.capped:
            return None
        parts = []
        for i, (moves, asked, reached) in sorted(self.capped.items()):
            what = "a step (profile velocity 0)" if math.isinf(asked) else f"{asked:.3g} rad/s"
            parts.append(
                f"{ARM_JOINT_NAMES[i]} commanded {what} in {int(moves)} move(s), limit "
                f"{self._vmax[i]:.3g} rad/s ({_SERVO_NAME[i]} no-load), reached {reached:.3g} rad/s"
            )
        return (
            f"robot {self.robot_name!r}: moves faster than the motors turn were capped: "
            f"{'; '.join(parts)}. The real arm lags the same way: give them a longer moving_time"
        )

    def _hold(self, t: float, i: int, q: float) -> None:
        """Joint ``i``'s profile and setpoint at rest at ``q`` (torque on, mode change)."""
        self.profile.hold(t, i, q)
        self.data.ctrl[self._act[i]] = q

    # ----- registers and modes -----------------------------------------------------------
    def _motors(self, cmd_type: str, name: str) -> list[int]:
        return motor_indices(cmd_type, name, MOTOR_NAMES)

    def _torque(self, i: int) -> bool:
        return bool(self.registers["Torque_Enable"][i])

    def _configure(self, i: int) -> None:
        """Set actuator ``i``'s MuJoCo parameters for its mode, gain and torque state."""
        m, a = self.model, self._act[i]
        mode = self.modes[i]
        gain = np.zeros(m.actuator_gainprm.shape[1])
        bias = np.zeros(m.actuator_biasprm.shape[1])
        lo, hi = self._ctrlrange0[i]
        force = self._force0[i].copy()
        if not self._torque(i):
            pass  # limp: only the joint's own friction, damping and armature remain
        elif mode in _POSITION_LIKE and i < 5:
            scale = self.registers["Position_P_Gain"][i] / _FACTORY_P[i]
            gain[:] = self._gain0[i]
            bias[:] = self._bias0[i]
            gain[0] *= scale
            bias[1] *= scale
        elif mode in _POSITION_LIKE:  # gripper in position/linear_position: the finger servo
            gain[:] = self._gain0[i]
            bias[:] = self._bias0[i]
        elif mode == "pwm":
            lever = _LEVER if i == 5 else 1.0
            stall = _STALL[i] * self._ts6[i]
            gain[0] = stall / _PWM_MAX / lever
            bias[2] = -_K_EMF[i] / lever**2
            lo, hi = -_PWM_MAX, _PWM_MAX
            force = np.array([-stall, stall]) / lever
        elif mode == "current":
            gain[0] = _K_T * self._ts6[i]
            lo, hi = -_CURRENT_MAX, _CURRENT_MAX
        elif mode == "velocity":
            gain[0] = _VEL_GAIN[i]
            bias[2] = -_VEL_GAIN[i]
            lo, hi = -131 * _VEL_UNIT, 131 * _VEL_UNIT
        m.actuator_gainprm[a] = gain
        m.actuator_biasprm[a] = bias
        m.actuator_ctrlrange[a] = (lo, hi)
        m.actuator_forcerange[a] = force
        prof = [j for j in range(5) if self.modes[j] in _POSITION_LIKE and self._torque(j)]
        self._prof_idx = np.array(prof, dtype=np.intp)
        self._prof_act = self._act[self._prof_idx]
        self._prof_act_is_first = bool(np.array_equal(self._prof_act, np.arange(5)))
        if mode in _POSITION_LIKE and i < 5:
            return  # ctrl comes from the profile
        if mode in _POSITION_LIKE:
            self.data.ctrl[a] = (
                self._goal[i] if self._goal[i] else self.data.qpos[self._finger_q[0]]
            )
        else:
            self.data.ctrl[a] = self._goal[i]

    def set_operating_modes(
        self,
        cmd_type: str,
        name: str,
        mode: str,
        profile_type: str = "velocity",
        profile_velocity: int = 0,
        profile_acceleration: int = 0,
    ) -> None:
        """``set_operating_modes`` service: mode and profile registers of a group or motor.

        Only ``profile_type="time"`` is simulated for position moves; ``"velocity"`` (the
        service's default, what the API's ``robot_set_operating_modes`` sends) is accepted and
        stored, and position moves keep following the time-based profile (see the docs).
        """
        with self.lock:
            motors = self._motors(cmd_type, name)
            if mode not in ALL_MODES:
                raise ConfigError(f"mode must be one of {ALL_MODES}; got {mode!r}")
            if profile_type not in ("time", "velocity"):
                raise ConfigError(
                    f"profile_type must be one of ('time', 'velocity'); got {profile_type!r}"
                )
            check_number(profile_velocity, "profile_velocity", 0, 32767, integer=True, unit="ms")
            check_number(
                profile_acceleration, "profile_acceleration", 0, 32767, integer=True, unit="ms"
            )
            for i in motors:
                allowed = GRIPPER_MODES if i == 5 else ARM_MODES
                if mode not in allowed:
                    raise ConfigError(
                        f"operating mode {mode!r} is not simulated for motor {MOTOR_NAMES[i]!r}; "
                        f"allowed: {allowed}"
                    )
                if mode in ("current", "current_based_position") and MOTOR_NAMES[i] not in _XM430:
                    raise ConfigError(
                        f"operating mode {mode!r} needs current sensing, which the XL430-W250 of "
                        f"motor {MOTOR_NAMES[i]!r} lacks; current modes work on {_XM430}"
                    )
            t = self.time
            q = self.data.qpos[self._qadr]
            for i in motors:
                self.modes[i] = mode
                self.registers["Operating_Mode"][i] = _MODE_CODES[mode]
                self.registers["Profile_Velocity"][i] = int(profile_velocity)
                self.registers["Profile_Acceleration"][i] = int(profile_acceleration)
                self._goal[i] = 0.0
                if i < 5:
                    self.profile.set_times(
                        i, profile_velocity / 1000.0, profile_acceleration / 1000
                    )
                    self._hold(t, i, q[i])  # the servo keeps its present position
                self._configure(i)

    def set_registers(self, cmd_type: str, name: str, reg: str, value: int) -> None:
        """``set_motor_registers`` service: write one register of a group or motor."""
        with self.lock:
            motors = self._motors(cmd_type, name)
            if reg not in self.registers:
                raise ConfigError(f"reg must be one of {sorted(self.registers)}; got {reg!r}")
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ConfigError(f"value of register {reg} must be an integer; got {value!r}")
            lo, hi = _REGISTER_RANGE.get(reg, (-(2**31), 2**31 - 1))
            if not lo <= value <= hi:
                raise ConfigError(f"value of register {reg} must be in [{lo}, {hi}]; got {value}")
            for i in motors:
                self.registers[reg][i] = int(value)
            arm = [i for i in motors if i < 5]
            if reg in ("Profile_Velocity", "Profile_Acceleration") and arm:
                pv = self.registers["Profile_Velocity"][arm] / 1000.0
                pa = self.registers["Profile_Acceleration"][arm] / 1000.0
                self.profile.set_times(arm, pv, pa)
            elif reg == "Torque_Enable":
                self.torque_enable(cmd_type, name, bool(value))
            elif reg in ("Position_P_Gain", "Operating_Mode"):
                for i in motors:
                    self._configure(i)

    def get_registers(self, cmd_type: str, name: str, reg: str) -> list[int]:
        """``get_motor_registers`` service: one register's value per motor."""
        with self.lock:
            motors = self._motors(cmd_type, name)
            if reg not in self.registers:
                raise ConfigError(f"reg must be one of {sorted(self.registers)}; got {reg!r}")
            return [int(self.registers[reg][i]) for i in motors]

    def set_pid_gains(self, cmd_type: str, name: str, kp_pos: int, **gains: int) -> None:
        """``set_motor_pid_gains`` service: stores the gains; ``kp_pos`` scales the stiffness."""
        with self.lock:
            names = {
                "ki_pos": "Position_I_Gain",
                "kd_pos": "Position_D_Gain",
                "k1": "Feedforward_1st_Gain",
                "k2": "Feedforward_2nd_Gain",
                "kp_vel": "Velocity_P_Gain",
                "ki_vel": "Velocity_I_Gain",
            }
            self.set_registers(cmd_type, name, "Position_P_Gain", int(kp_pos))
            for key, value in gains.items():
                self.set_registers(cmd_type, name, names[key], int(value))

    def torque_enable(self, cmd_type: str, name: str, enable: bool) -> None:
        """``torque_enable`` service. Torque on adopts the present position as the goal."""
        with self.lock:
            motors = self._motors(cmd_type, name)
            q = self.data.qpos[self._qadr]
            for i in motors:
                self.registers["Torque_Enable"][i] = int(bool(enable))
                if i < 5:
                    self._hold(self.time, i, q[i])
                self._configure(i)

    def reboot(self, cmd_type: str, name: str, enable: bool, smart_reboot: bool = False) -> None:
        """``reboot_motors`` service: torque off, then on again if ``enable``; modes kept."""
        with self.lock:
            self.torque_enable(cmd_type, name, False)
            if enable:
                self.torque_enable(cmd_type, name, True)

    # ----- commands ----------------------------------------------------------------------
    def _write_goal(self, idx: NDArray[np.intp], values: NDArray, t: float) -> None:
        pos = [i for i in idx if self.modes[i] in _POSITION_LIKE and i < 5]
        if pos:
            sel = [k for k, i in enumerate(idx) if i in pos]
            self.profile.set_goal(t, pos, values[sel])
            if self.speed_limit:
                peak = self.profile.peak_speed(pos)
                for i, v in zip(pos, peak.tolist(), strict=True):
                    if v > self._vmax[i]:
                        self._capping = True
                        c = self.capped.setdefault(int(i), [0, 0.0, 0.0])
                        c[0] += 1
                        c[1] = max(c[1], v)
            if self.record:
                for k, i in zip(sel, pos, strict=True):
                    self._rec.cmd_time.append(t)
                    self._rec.cmd_joint.append(int(i))
                    self._rec.cmd_position.append(float(values[k]))
                    self._rec.cmd_moving.append(float(self.profile.moving_time[i]))
                    self._rec.cmd_accel.append(float(self.profile.accel_time[i]))
        for k, i in enumerate(idx):
            if i in pos:
                continue
            mode = self.modes[i]
            v = float(values[k])
            if mode == "velocity":
                v *= _VEL_UNIT
            elif mode == "position" and i == 5:
                v = horn_to_finger(v)
            self._goal[i] = v
            if self._torque(i):
                self.data.ctrl[self._act[i]] = v

    def _check_values(self, motors: list[int], commands: ArrayLike, what: str) -> NDArray:
        cmd = np.asarray(commands, dtype=np.float64).reshape(-1)
        if cmd.size != len(motors):
            names = tuple(MOTOR_NAMES[i] for i in motors)
            raise ConfigError(f"{what}: got {cmd.size} commands for {len(motors)} joints {names}")
        if not np.isfinite(cmd).all():
            raise ConfigError(f"{what}: commands must be finite; got {commands!r}")
        return cmd

    def write_commands(self, group_name: str, commands: ArrayLike) -> None:
        """``commands/joint_group``: one value per joint of the group, in its mode's units."""
        with self.lock:
            motors = self._motors("group", group_name)
            cmd = self._check_values(motors, commands, f"group {group_name!r}")
            self._write_goal(np.array(motors), cmd, self.time)

    def write_joint_command(self, joint_name: str, command: float) -> None:
        """``commands/joint_single``: one motor's goal in its mode's units."""
        with self.lock:
            motors = self._motors("single", joint_name)
            cmd = self._check_values(motors, [command], f"joint {joint_name!r}")
            self._write_goal(np.array(motors), cmd, self.time)

    def write_trajectory(
        self,
        cmd_type: str,
        name: str,
        traj_type: str,
        points: list[tuple[float, ArrayLike]],
    ) -> None:
        """``commands/joint_trajectory``: write each point's values as a goal at its time.

        Args:
            points: ``(time_from_start, values)`` pairs, times non-decreasing, from now.
        """
        with self.lock:
            motors = self._motors(cmd_type, name)
            if traj_type != "position":
                raise ConfigError(
                    f"trajectory type {traj_type!r} is not simulated; only 'position' is"
                )
            t0 = self.time
            sched = [
                (t0 + tp, np.array(motors), self._check_values(motors, v, f"trajectory point {k}"))
                for k, (tp, v) in enumerate(
                    zip(trajectory_times(points), (p[1] for p in points), strict=True)
                )
            ]
            self._pending = sorted(self._pending + sched, key=lambda p: p[0])

    # ----- state -------------------------------------------------------------------------
    def joint_states(self) -> tuple[tuple[str, ...], list[float], list[float], list[float]]:
        """``(names, position, velocity, effort)`` in ``JOINT_STATE_NAMES`` order.

        Effort is the actuator's torque (N m; finger force in N for the gripper entry), where the
        real driver reports Present_Current (mA) or Present_Load.
        """
        with self.lock:
            d = self.data
            q = d.qpos[self._qadr].tolist()
            v = d.qvel[self._vadr].tolist()
            x_left = float(d.qpos[self._finger_q[0]])
            x_right = float(d.qpos[self._finger_q[1]])
            xv = float(d.qvel[self._finger_v])
            horn = finger_to_horn(x_left)
            force = d.actuator_force[self._act].tolist()
            pos = [*q, horn, x_left, x_right]
            vel = [*v, xv / _LEVER, xv, -xv]
            eff = [*force, 0.0, 0.0]
            return JOINT_STATE_NAMES, pos, vel, eff

    def robot_info(self, cmd_type: str, name: str) -> dict:
        """The ``get_robot_info`` service's answer, as a dict of its response fields."""
        with self.lock:
            return robot_info(self._motors(cmd_type, name), self.modes, name)

    # ----- log ---------------------------------------------------------------------------
    def _sample(self) -> None:
        self.contact_monitor.sample(self.data, self._steps * self.dt)
        if self._obj_adr.size:
            np.maximum(self._obj_max_z, self.data.qpos[self._obj_adr + 2], out=self._obj_max_z)
        if self.record:
            d = self.data
            self._rec.time.append(self._steps * self.dt)
            self._rec.rows.append(d.qpos[self._log_adr])
            torque = d.actuator_force[self._act[:NUM_ARM_JOINTS]]
            self._rec.effort.append(torque_to_effort(torque, self.torque_scale))
            speed = d.qvel[self._vadr]
            self._rec.pwm.append(torque_to_pwm(torque, speed, self.torque_scale))

    def objects(self) -> dict[str, dict[str, Any]]:
        """Every free body of the scene (the table scene's cube): ``position`` (its centre now,
        m) and ``max_z`` (the highest its centre has been, sampled with the joint log)."""
        with self.lock:
            return {
                name: {
                    "position": [float(v) for v in self.data.qpos[a : a + 3]],
                    "max_z": float(max(z, self.data.qpos[a + 2])),
                }
                for name, a, z in zip(
                    self.object_names, self._obj_adr, self._obj_max_z, strict=True
                )
            }

    def joint_log(self, source: str = "rx150 simulated driver") -> JointLog:
        """The 100 Hz joint log so far, with every position goal sent (``rx150_env.logs``)."""
        with self.lock:
            r = self._rec
            rows = np.array(r.rows)  # arm joints, left finger, right finger
            horn = np.array([finger_to_horn(float(x)) for x in rows[:, NUM_ARM_JOINTS]])
            cmds = CommandLog(
                time=np.array(r.cmd_time),
                joint=np.array(r.cmd_joint, dtype=np.int64),
                position=np.array(r.cmd_position),
                moving_time=np.array(r.cmd_moving),
                accel_time=np.array(r.cmd_accel),
            )
            arm, fingers = rows[:, :NUM_ARM_JOINTS], rows[:, NUM_ARM_JOINTS:]
            return JointLog(
                np.array(r.time),
                arm,
                horn,
                fingers,
                cmds,
                source=source,
                effort=np.array(r.effort),
                pwm=np.array(r.pwm),
            )
