"""Replay a joint log through the simulated servos: "does my simulator move like my arm?".

The logged commands, at their logged times (plus the command delay), drive the same Dynamixel
time-based profile as the Interbotix mirror (``rx150_env.arm.servo_profile``); the profile position
is the position actuators' setpoint at every physics step. The simulation starts at rest at the
logged start angles, each servo's setpoint placed where it holds that pose against gravity (the
equilibrium reference: a real arm at rest sits off its goal by gravity / stiffness). A log with
no commands replays its own measured angles, linearly interpolated, as position goals.

``ReplayPlan`` holds what one log needs (step grid, sample mapping, start state) so that many
parameter sets can be simulated for it in one threaded ``mujoco.rollout`` call: that is what
``rx150_env.twin.sysid`` does with it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, GRIPPER_HOME, ee_position
from rx150_env.arm.servo_profile import ServoProfile
from rx150_env.errors import ConfigError, check_number
from rx150_env.logs import CommandLog, JointLog
from rx150_env.logs.joint_log import check_log_times
from rx150_env.sim.inertia import INERTIAL_FIELDS
from rx150_env.sim.model import load_model
from rx150_env.sim.motors import CURRENT_SENSING, NO_LOAD_SPEED, speed_capped, torque_to_effort
from rx150_env.sim.params import ModelParams, apply_model_params

__all__ = [
    "DEFAULT_MOVING_TIME",
    "DEFAULT_ACCEL_TIME",
    "SETPOINTS",
    "servo_reference",
    "equilibrium_reference",
    "ReplayPlan",
    "ReplayResult",
    "Simulated",
    "simulate",
    "replay",
    "estimate_time_lag",
]

#: Profile times used for goals whose times the log does not know (the Interbotix defaults).
DEFAULT_MOVING_TIME = 2.0
DEFAULT_ACCEL_TIME = 0.3
#: Where a replay's servo setpoints start (see ``ReplayPlan``).
SETPOINTS = ("equilibrium", "logged")
_MAX_BATCH_STEPS = 1_000_000  # simulations x steps per rollout call (its output is ~240 B/step)
_TOL = 1e-9  # s: a goal due within this of a physics step is applied at that step
_LAG_RANGE_S = 0.5
_N = len(ARM_JOINT_NAMES)


def servo_reference(
    commands: CommandLog,
    times: NDArray,
    start: NDArray,
    *,
    delay: float = 0.0,
    moving_time: float = DEFAULT_MOVING_TIME,
    accel_time: float = DEFAULT_ACCEL_TIME,
    capped: list[int] | None = None,
) -> NDArray[np.float64]:
    """The servos' profile positions at ``times`` when ``commands`` arrive ``delay`` late.

    ``ServoProfile`` sequences the goals (where each new trapezoid starts, which profile times
    it latches); between two goals the profile is evaluated for a whole block of times at once.

    Args:
        commands: The goals, with their profile times (NaN: ``moving_time``/``accel_time``).
        times: (K,) increasing evaluation times (s), on the commands' clock.
        start: (5,) profile position before the first goal.
        delay: Command delay (s).
        moving_time, accel_time: Profile times for goals that do not carry their own.
        capped: If a list, the index into ``times`` at which each goal whose profile is
            faster than its motor turns (``NO_LOAD_SPEED``) applies is appended to it.

    Returns:
        (K, 5) profile positions (rad).
    """
    t = np.asarray(times, dtype=np.float64)
    profile = ServoProfile(start, moving_time, accel_time)
    out = np.empty((t.size, _N))
    due = commands.time + delay
    first = np.searchsorted(t, due - _TOL, side="left")  # first step at which each goal applies
    done = 0
    for i in range(len(commands)):
        stop = int(first[i])
        if stop > done:
            out[done:stop] = profile.positions(t[done:stop])
            done = stop
        j = int(commands.joint[i])
        mt, at = commands.moving_time[i], commands.accel_time[i]
        mt = moving_time if math.isnan(mt) else mt
        at = accel_time if math.isnan(at) else at
        if profile.moving_time[j] != mt or profile.accel_time[j] != at:
            profile.set_times([j], mt, at)
        profile.set_goal(float(due[i]), [j], [commands.position[i]])
        if capped is not None and float(profile.peak_speed([j])[0]) > NO_LOAD_SPEED[j]:
            capped.append(stop)
    if done < t.size:
        out[done:] = profile.positions(t[done:])
    return out


def equilibrium_reference(model: mujoco.MjModel, qpos: NDArray) -> NDArray[np.float64]:
    """(5,) servo setpoints that hold the arm at rest at ``qpos`` against gravity."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    kp = model.actuator_gainprm[:_N, 0]
    return qpos[:_N] + data.qfrc_bias[:_N] / kp


@dataclass(frozen=True)
class ReplayResult:
    """Simulated against logged motion for one log.

    Attributes:
        time: (N,) logged sample times (s, from the log's start).
        logged: (N, 5) logged joint angles (rad).
        simulated: (N, 5) simulated joint angles at the same times (rad).
        commanded: (N, 5) the servos' profile setpoints at those times (rad).
        source: The log's source.
        logged_effort: (N, 5) logged efforts (xs_sdk units; NaN where not measured).
        simulated_effort: (N, 5) the simulated servos' efforts in the same units.
    """

    time: NDArray[np.float64]
    logged: NDArray[np.float64]
    simulated: NDArray[np.float64]
    commanded: NDArray[np.float64]
    source: str = "<memory>"
    logged_effort: NDArray[np.float64] | None = None
    simulated_effort: NDArray[np.float64] | None = None

    @property
    def effort_rms(self) -> NDArray[np.float64]:
        """(5,) per-joint RMS of simulated minus logged effort over the samples where the log
        measured one (mA on the XM430-W350 joints, Present_Load x 2.69 on the XL430-W250
        ones); NaN for a joint without logged efforts."""
        out = np.full(_N, np.nan)
        if self.logged_effort is None or self.simulated_effort is None:
            return out
        d = self.simulated_effort - self.logged_effort
        for j in range(_N):
            ok = np.isfinite(d[:, j])
            if ok.any():
                out[j] = float(np.sqrt(np.mean(d[ok, j] ** 2)))
        return out

    @property
    def effort_rms_ma(self) -> float:
        """RMS effort error over the current-sensing joints (waist, shoulder, elbow; mA), NaN
        if the log has no efforts there."""
        e = self.effort_rms[CURRENT_SENSING]
        e = e[np.isfinite(e)]
        return float(np.sqrt(np.mean(e**2))) if e.size else math.nan

    @property
    def rms_deg(self) -> NDArray[np.float64]:
        """(5,) per-joint RMS of simulated minus logged (deg)."""
        return np.degrees(np.sqrt(np.mean((self.simulated - self.logged) ** 2, axis=0)))

    @property
    def max_deg(self) -> NDArray[np.float64]:
        """(5,) per-joint largest |simulated - logged| (deg)."""
        return np.degrees(np.abs(self.simulated - self.logged).max(axis=0))

    @property
    def rms_all_deg(self) -> float:
        """RMS over all joints and samples (deg): the number sysid minimises."""
        return float(np.degrees(np.sqrt(np.mean((self.simulated - self.logged) ** 2))))

    @property
    def ee_rms_mm(self) -> float:
        """RMS distance between the DH end-effector positions of both (mm)."""
        d = ee_position(self.simulated) - ee_position(self.logged)
        return float(1e3 * np.sqrt(np.mean(np.sum(d**2, axis=1))))

    @property
    def lag_s(self) -> float:
        """How late the logged motion is behind the simulated one (s; negative: early)."""
        return estimate_time_lag(self.time, self.logged, self.simulated)

    def to_dict(self) -> dict[str, Any]:
        """The numbers, JSON-ready: per-joint RMS and max (deg), ee RMS (mm), lag (s)."""
        return {
            "source": self.source,
            "duration_s": float(self.time[-1] - self.time[0]),
            "samples": int(self.time.size),
            "joints": list(ARM_JOINT_NAMES),
            "rms_deg": [float(v) for v in self.rms_deg],
            "max_deg": [float(v) for v in self.max_deg],
            "rms_all_deg": self.rms_all_deg,
            "ee_rms_mm": self.ee_rms_mm,
            "lag_s": self.lag_s,
            # Effort error (simulated - logged) where the log has efforts; None where not.
            "effort_rms": [None if math.isnan(v) else float(v) for v in self.effort_rms],
            "effort_units": [
                "mA" if c else "Present_Load x 2.69 (no unit)" for c in CURRENT_SENSING
            ],
            "effort_rms_ma": None if math.isnan(self.effort_rms_ma) else self.effort_rms_ma,
        }

    def plot(self, path: str | Path, title: str = "") -> Path:
        """One panel per joint: logged, simulated and commanded angle against time (PNG)."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10, 11), dpi=80)
        axes = fig.subplots(_N, 1, sharex=True)
        fig.subplots_adjust(left=0.09, right=0.98, top=0.95, bottom=0.06, hspace=0.12)
        for j, ax in enumerate(axes):
            ax.plot(
                self.time,
                np.degrees(self.commanded[:, j]),
                color="0.6",
                lw=1,
                ls="--",
                label="commanded (profile)",
            )
            ax.plot(self.time, np.degrees(self.logged[:, j]), color="C0", lw=1.5, label="logged")
            ax.plot(
                self.time, np.degrees(self.simulated[:, j]), color="C3", lw=1, label="simulated"
            )
            ax.set_ylabel(f"{ARM_JOINT_NAMES[j]} (deg)")
            ax.text(
                0.01,
                0.92,
                f"rms {self.rms_deg[j]:.2f} deg  max {self.max_deg[j]:.2f} deg",
                transform=ax.transAxes,
                va="top",
                fontsize=8,
            )
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        fig.suptitle(
            title
            or f"replay of {self.source}: ee rms {self.ee_rms_mm:.1f} mm, "
            f"lag {1e3 * self.lag_s:.0f} ms"
        )
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
        return out


def estimate_time_lag(times: NDArray, logged: NDArray, simulated: NDArray) -> float:
    """The shift ``tau`` minimising ``sum |logged(t) - simulated(t - tau)|^2`` (s).

    Grid search over +-0.5 s at 10 ms, refined to 1 ms then 0.1 ms; the simulated path is
    linearly interpolated (held at its ends).
    """
    t = np.asarray(times)

    def cost(tau: float) -> float:
        shifted = np.column_stack([np.interp(t - tau, t, simulated[:, j]) for j in range(_N)])
        return float(np.sum((logged - shifted) ** 2))

    best = 0.0
    for step, span in ((0.01, _LAG_RANGE_S), (0.001, 0.01), (0.0001, 0.001)):
        taus = best + np.arange(-span, span + 1e-12, step)
        best = float(taus[int(np.argmin([cost(x) for x in taus]))])
    return best


class ReplayPlan:
    """What one log needs to be simulated, for any parameter set.

    Args:
        log: The joint log (its time is taken from its first sample).
        model: A compiled RX150 model (for the timestep and the state layout).
        moving_time, accel_time: Profile times for goals the log does not time.
        setpoint: Where the servos' setpoints start: ``"equilibrium"`` (holding the logged
            start pose against gravity, as a real arm at rest) or ``"logged"`` (at the logged
            start pose, as a simulation reset to a keyframe with ``ctrl = qpos``).
        speed_limit: Chase a profile faster than a motor turns at the motor's no-load speed,
            as ``rx150 run-script`` does (``rx150_env.sim.motors.speed_capped``); moves within
            the limit are untouched.
    """

    def __init__(
        self,
        log: JointLog,
        model: mujoco.MjModel,
        moving_time: float = DEFAULT_MOVING_TIME,
        accel_time: float = DEFAULT_ACCEL_TIME,
        setpoint: str = "equilibrium",
        speed_limit: bool = True,
    ) -> None:
        if setpoint not in SETPOINTS:
            raise ConfigError(f"setpoint must be one of {SETPOINTS}; got {setpoint!r}")
        self.setpoint = setpoint
        self.speed_limit = bool(speed_limit)
        # Sized by the log's span (nstep x nq arrays): bound it before allocating anything.
        check_log_times(log, max_gap=math.inf)
        self.log = log.shifted()
        self.moving_time = check_number(moving_time, "moving_time", 0, 60, unit="s")
        self.accel_time = check_number(accel_time, "accel_time", 0, 60, unit="s")
        self.dt = float(model.opt.timestep)
        t = self.log.time
        self.nstep = int(math.ceil(t[-1] / self.dt - 1e-6))
        # ctrl for step k is set at t_k = k dt; sample j is the state after k_j steps.
        self.step_times = np.arange(self.nstep) * self.dt
        k = t / self.dt
        self.lo = np.floor(k + 1e-6).astype(np.int64)
        self.frac = np.clip(k - self.lo, 0.0, 1.0)
        self.frac[np.abs(self.frac) < 1e-6] = 0.0
        self.hi = np.minimum(self.lo + 1, self.nstep)
        qpos = np.zeros(model.nq)
        qpos[:_N] = self.log.q[0]
        fingers = self.log.fingers[0]
        left = float(fingers[0]) if math.isfinite(fingers[0]) else GRIPPER_HOME
        qpos[_N : _N + 2] = left, -left
        self.qpos0 = qpos
        self.gripper_ctrl = left
        self.nq, self.nu = model.nq, model.nu

    def reference(self, delay: float, start: NDArray) -> NDArray[np.float64]:
        """(nstep, 5) setpoints per physics step for a command delay and start setpoint
        (with ``speed_limit``: the capped stretches chased at the motors' speed)."""
        c = self.log.commands
        if not self.speed_limit or c is None or len(c) == 0:
            return self._setpoints(self.step_times, delay, start)
        capped: list[int] = []
        ref = servo_reference(
            c,
            self.step_times,
            start,
            delay=delay,
            moving_time=self.moving_time,
            accel_time=self.accel_time,
            capped=capped,
        )
        return speed_capped(ref, capped, self.dt) if capped else ref

    def commanded(self, delay: float, start: NDArray) -> NDArray[np.float64]:
        """(N, 5) setpoints at the logged sample times."""
        return self._setpoints(self.log.time, delay, start)

    def _setpoints(self, times: NDArray, delay: float, start: NDArray) -> NDArray[np.float64]:
        c = self.log.commands
        if c is None or len(c) == 0:  # no commands: the log's own angles are the goals
            q = self.log.q
            return np.column_stack(
                [np.interp(times - delay, self.log.time, q[:, j]) for j in range(_N)]
            )
        return servo_reference(
            c,
            times,
            start,
            delay=delay,
            moving_time=self.moving_time,
            accel_time=self.accel_time,
        )

    def replay(self, base: mujoco.MjModel, params: ModelParams) -> ReplayResult:
        """Simulate the log on ``base`` with ``params`` and compare it with the logged motion."""
        (sim,) = simulate(self, base, [params])
        return ReplayResult(
            time=self.log.time,
            logged=np.asarray(self.log.q),
            simulated=sim.q,
            commanded=self.commanded(params.delay, sim.start),
            source=self.log.source,
            logged_effort=np.asarray(self.log.effort),
            simulated_effort=sim.effort,
        )

    def at_samples(self, qpos_steps: NDArray) -> NDArray[np.float64]:
        """(N, 5) arm angles at the logged times from (nstep + 1, >= 5) per-step values."""
        a = qpos_steps[self.lo, :_N]
        b = qpos_steps[self.hi, :_N]
        f = self.frac[:, None]
        return np.where(f == 0.0, a, a + (b - a) * f)


class Simulated(NamedTuple):
    """One simulation of a log: angles and efforts at the logged times, and its start."""

    q: NDArray[np.float64]
    """(N, 5) simulated arm angles (rad)."""
    start: NDArray[np.float64]
    """(5,) the servo setpoints it started from."""
    effort: NDArray[np.float64]
    """(N, 5) simulated efforts in xs_sdk units (``rx150_env.sim.motors.torque_to_effort``)."""


def _models_for(
    base: mujoco.MjModel, params: list[ModelParams], pool: list[mujoco.MjModel] | None
) -> list[mujoco.MjModel]:
    pool = [] if pool is None else pool
    while len(pool) < len(params):
        pool.append(copy.copy(base))
    for m, p in zip(pool, params, strict=False):
        # gravity and payload scale the inertials a model has: start each from the base's.
        for name in INERTIAL_FIELDS:
            getattr(m, name)[:] = getattr(base, name)
        apply_model_params(m, p.replace(delay=0.0))  # the delay shifts the setpoints instead
    return pool[: len(params)]


def _actuator_torque(
    model: mujoco.MjModel, ctrl: NDArray, qpos: NDArray, qvel: NDArray
) -> NDArray[np.float64]:
    """(K, 5) the arm's position-actuator torques: ``kp ctrl - kp q - kv qdot`` clamped to the
    force range (the arm actuators drive their joints directly, gear 1)."""
    kp = model.actuator_gainprm[:_N, 0]
    b1, b2 = model.actuator_biasprm[:_N, 1], model.actuator_biasprm[:_N, 2]
    lo, hi = model.actuator_forcerange[:_N, 0], model.actuator_forcerange[:_N, 1]
    u = ctrl
    if model.actuator_ctrllimited[:_N].any():
        c_lo, c_hi = model.actuator_ctrlrange[:_N, 0], model.actuator_ctrlrange[:_N, 1]
        u = np.where(model.actuator_ctrllimited[:_N] == 1, np.clip(ctrl, c_lo, c_hi), ctrl)
    force = kp * u + b1 * qpos + b2 * qvel
    limited = model.actuator_forcelimited[:_N] == 1
    return np.where(limited, np.clip(force, lo, hi), force)


def simulate(
    plan: ReplayPlan,
    base: mujoco.MjModel,
    params: list[ModelParams],
    nthread: int = 1,
    pool: list[mujoco.MjModel] | None = None,
) -> list[tuple[NDArray, NDArray]]:
    """Simulate one log for several parameter sets at once (threaded ``mujoco.rollout``).

    Args:
        plan: The log's plan.
        base: The compiled model the parameter sets modify (not changed).
        params: One ``ModelParams`` per simulation.
        nthread: Threads for the rollout.
        pool: Copies of ``base`` to reuse between calls (grown as needed; each is overwritten
            with its parameter set, so they must all be copies of ``base``).

    Returns:
        Per parameter set, a ``Simulated``: angles and efforts at the logged times, and the
        (5,) setpoint the simulation started from.
    """
    models = _models_for(base, params, pool)
    nb = len(models)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(base, spec)
    data = mujoco.MjData(base)
    init = np.empty((nb, nstate))
    ctrl = np.empty((nb, plan.nstep, plan.nu))
    starts = []
    cache: dict[tuple[float, bytes], NDArray] = {}
    for i, (m, p) in enumerate(zip(models, params, strict=True)):
        if plan.setpoint == "equilibrium":
            start = equilibrium_reference(m, plan.qpos0)
        else:
            start = plan.qpos0[:_N].copy()
        starts.append(start)
        key = (p.delay, start.tobytes())
        if key not in cache:
            cache[key] = plan.reference(p.delay, start)
        ctrl[i, :, :_N] = cache[key]
        ctrl[i, :, _N:] = plan.gripper_ctrl
        mujoco.mj_resetData(m, data)
        data.qpos[:] = plan.qpos0
        data.ctrl[:_N] = start
        data.ctrl[_N:] = plan.gripper_ctrl
        mujoco.mj_forward(m, data)
        mujoco.mj_getState(m, data, init[i], spec)
    datas = [mujoco.MjData(base) for _ in range(max(1, min(nthread, nb)))]
    # rollout returns the whole state of every step: bound its size by chunking the batch.
    chunk = max(1, _MAX_BATCH_STEPS // max(1, plan.nstep))
    out = []
    qpos = np.empty((plan.nstep + 1, plan.nq))
    qpos[0] = plan.qpos0
    qvel = np.zeros((plan.nstep + 1, base.nv))
    nq, nv = plan.nq, base.nv
    # The effort sampled with state k is the actuator force of the step that led there (state
    # k - 1 under control k - 1), as MuJoCo leaves it in data.actuator_force after mj_step and
    # as the simulated driver records it; state 0 reports its own.
    prev = np.maximum(np.arange(plan.nstep + 1) - 1, 0)
    for c0 in range(0, nb, chunk):
        c1 = min(nb, c0 + chunk)
        state, _ = rollout.rollout(models[c0:c1], datas, init[c0:c1], ctrl[c0:c1])
        for i in range(c1 - c0):
            b = c0 + i
            qpos[1:] = state[i, :, 1 : 1 + nq]
            qvel[1:] = state[i, :, 1 + nq : 1 + nq + nv]
            torque = _actuator_torque(
                models[b], ctrl[b, prev, :_N], qpos[prev, :_N], qvel[prev, :_N]
            )
            effort = torque_to_effort(plan.at_samples(torque), params[b].torque_scale)
            out.append(Simulated(plan.at_samples(qpos), starts[b], effort))
    return out


def replay(
    log: JointLog,
    params: ModelParams | None = None,
    *,
    moving_time: float = DEFAULT_MOVING_TIME,
    accel_time: float = DEFAULT_ACCEL_TIME,
    setpoint: str = "equilibrium",
    scene: str = "scene",
    speed_limit: bool = True,
) -> ReplayResult:
    """Replay ``log`` on the shipped model (with ``params`` applied) and compare.

    Args:
        log: The joint log; its commands drive the servos (none: its own angles do).
        params: Identified parameters (None: the shipped model, no delay).
        moving_time, accel_time: Profile times for goals the log does not time.
        setpoint: Where the servo setpoints start (``SETPOINTS``; see ``ReplayPlan``).
        scene: Which shipped model to simulate (``"scene"``: with the floor).
        speed_limit: Cap profiles faster than a motor turns, as ``rx150 run-script`` does.
    """
    base = load_model(scene)
    p = params if params is not None else ModelParams.from_model(base)
    return ReplayPlan(log, base, moving_time, accel_time, setpoint, speed_limit).replay(base, p)
