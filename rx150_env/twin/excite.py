"""Excitation for system identification: the command sequence, its Interbotix script, a recorder.

The excitation moves all five arm joints at once, each through its own seeded mix of "chirps"
(alternations of a joint about the centre pose whose half-period shrinks from four goal periods
to one) and random steps, so one log informs every joint's stiffness, damping, friction and
inertia, and the gravity-loaded joints see their load change. It keeps to what a real RX150
may do: goals inside the joint limits, the end effector at least ``MIN_EE_HEIGHT_M`` above the
table for every pose the motion passes through, one profile (``moving_time``/``accel_time``)
for the whole run (a bag does not record the profile registers, so replay needs to know them),
every move finished before the next goal, and peak profile speed at most ``MAX_SPEED``.

* ``excitation_goals``: the goal table (one row of five angles per goal period): the dynamic
  excitation (``kind="dynamic"``) or the static sweep (``kind="static"``, ``static_goals``):
  seeded poses across the gravity-loaded joints' ranges, each approached slowly from above and
  from below on every joint and held until settled, so the efforts at rest give the gravity
  torque (their mean over both directions) and the static friction (half their gap).
* ``excitation_commands``: the ``CommandLog`` a run of the script sends, from a start pose
  (first a slow approach to the centre pose, then the table, then back).
* ``write_script``: the script in the Interbotix API's style that a user runs on the real arm
  while recording a bag; it runs here through ``rx150 run-script`` (and is checked to carry
  the same table).
* ``record``: the simulated "real arm": steps a model (optionally with perturbed parameters and
  a native MuJoCo actuator delay) through a command log, the servos following
  ``ServoProfile`` at every physics step, and logs the joints like ``joint_states``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, ARM_JOINT_NAMES, GRIPPER_HOME, ee_position
from rx150_env.arm.servo_profile import ServoProfile
from rx150_env.errors import ConfigError, check_choice, check_name, check_number
from rx150_env.logs import CommandLog, JointLog
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import load_model
from rx150_env.sim.motors import torque_to_effort
from rx150_env.sim.params import ModelParams

__all__ = [
    "EXCITE_MODELS",
    "ExcitationConfig",
    "CENTER_POSE",
    "AMPLITUDES",
    "MIN_EE_HEIGHT_M",
    "MAX_SPEED",
    "excitation_goals",
    "static_goals",
    "EXCITATION_KINDS",
    "STATIC_APPROACH",
    "approach_goals",
    "excitation_commands",
    "check_safe",
    "write_script",
    "record",
]

#: Centre of the excitation (rad): arm raised, forearm forward and level, wrist pitched down.
CENTER_POSE = (0.0, -0.25, 0.1, 0.3, 0.0)
#: Largest offset from the centre per joint (rad).
AMPLITUDES = (0.5, 0.3, 0.35, 0.45, 0.5)
#: Lowest end-effector height allowed anywhere along the excitation (m, DH FK).
MIN_EE_HEIGHT_M = 0.08
#: Highest peak profile speed allowed (rad/s); the servos reach about 4.8 (XM430) no-load.
MAX_SPEED = 2.5
_N = len(ARM_JOINT_NAMES)
_HALF_PERIODS = (4, 3, 2, 1, 1)
#: The excitations ``rx150 excite`` writes: ``dynamic`` (chirps and steps) or ``static``.
EXCITATION_KINDS = ("dynamic", "static")
#: How far (rad) the static sweep starts its approach to each pose, on every joint.
STATIC_APPROACH = 0.08
#: Goal periods the static sweep holds each pose (a re-sent goal: the servo rests there).
_STATIC_HOLD = 2
#: How far (x AMPLITUDES) the static sweep's poses range about the centre.
_STATIC_RANGE = (0.4, 2.0, 1.8, 1.6, 0.6)


@dataclass(frozen=True)
class ExcitationConfig:
    """How the excitation is timed.

    Attributes:
        duration: Length of the goal table (s), not counting the approach and return.
        seed: Seed of the per-joint block choices and step levels.
        moving_time: Profile moving time of every move (s).
        accel_time: Profile acceleration time (s).
        period: Time between goals (s); at least ``moving_time``, so every move finishes.
        kind: ``"dynamic"`` (chirps and steps) or ``"static"`` (held poses approached from
            both directions; give it a slow profile: ``STATIC_APPROACH`` rad per move).
    """

    duration: float = 60.0
    seed: int = 0
    moving_time: float = 0.6
    accel_time: float = 0.2
    period: float = 0.75
    kind: str = "dynamic"

    def __post_init__(self) -> None:
        check_choice(self.kind, "kind", EXCITATION_KINDS)
        check_number(self.duration, "duration", 0.5, 3600.0, unit="s")
        check_number(self.seed, "seed", 0, 2**32 - 1, integer=True)
        check_number(self.moving_time, "moving_time", 0.1, 10.0, unit="s")
        check_number(self.accel_time, "accel_time", 0.0, self.moving_time / 2, unit="s")
        check_number(self.period, "period", self.moving_time, 60.0, unit="s")

    @property
    def max_step(self) -> float:
        """Largest goal change per move (rad) that keeps the peak speed at ``MAX_SPEED``."""
        return MAX_SPEED * (self.moving_time - self.accel_time)


def _round_goal(q: NDArray) -> NDArray[np.float64]:
    # Millirad (the API's limit check truncates to 3 decimals) as float32 (the topic's type).
    return np.round(np.asarray(q, dtype=np.float64), 3).astype(np.float32).astype(np.float64)


def static_goals(config: ExcitationConfig) -> NDArray[np.float64]:
    """(M, 5) the static sweep's goal table, one row per goal period.

    Per pose (seeded, inside the joint limits and above the table along every move): the pose
    plus ``STATIC_APPROACH`` on every joint (reached through ``approach_goals`` steps from the
    previous goal), the pose (a slow move: friction then holds the joints on the side they came
    from), held ``_STATIC_HOLD`` periods; the same from the pose minus ``STATIC_APPROACH``.
    """
    rng = np.random.default_rng(config.seed)
    center = _round_goal(CENTER_POSE)
    span = np.array(AMPLITUDES) * np.array(_STATIC_RANGE)
    lo = ARM_JOINT_LIMITS[:, 0] + 0.1 + STATIC_APPROACH
    hi = ARM_JOINT_LIMITS[:, 1] - 0.1 - STATIC_APPROACH
    per_pose = 2 * (2 + _STATIC_HOLD) * config.period
    n_poses = max(1, int(round(config.duration / per_pose)))
    rows: list[NDArray] = []
    prev = center
    d = np.full(_N, STATIC_APPROACH)
    poses = 0
    for _ in range(200 * n_poses):
        if poses == n_poses:
            break
        pose = _round_goal(np.clip(center + span * rng.uniform(-1.0, 1.0, _N), lo, hi))
        seq = [pose + d, pose, *[pose] * _STATIC_HOLD, pose - d, pose, *[pose] * _STATIC_HOLD]
        path = [*approach_goals(prev, seq[0], config.max_step), *seq[1:]]
        chain = [prev, *path]
        lowest = min(_move_min_z(a, b) for a, b in zip(chain[:-1], chain[1:], strict=True))
        if lowest < MIN_EE_HEIGHT_M + 0.01:
            continue  # a pose (or the way to it) too near the table: draw another
        rows += [_round_goal(g) for g in path]
        prev = rows[-1]
        poses += 1
    rows += list(approach_goals(prev, center, config.max_step))
    return np.array(rows) if rows else center[None, :]


def excitation_goals(config: ExcitationConfig = ExcitationConfig()) -> NDArray[np.float64]:
    """(M, 5) goal table: row i is sent at ``i * period`` after the approach."""
    if config.kind == "static":
        return static_goals(config)
    rng = np.random.default_rng(config.seed)
    m = max(1, int(round(config.duration / config.period)))
    center = np.array(CENTER_POSE)
    goals = np.empty((m, _N))
    for j in range(_N):
        amp = AMPLITUDES[j]
        seq: list[float] = []
        while len(seq) < m:
            if rng.random() < 0.5:  # chirp: alternations whose half-period shrinks
                a = amp * rng.uniform(0.5, 1.0)
                sign = rng.choice((-1.0, 1.0))
                for h in _HALF_PERIODS:
                    seq += [sign * a] * h
                    sign = -sign
            else:  # steps to random levels, held one to three periods
                for _ in range(3):
                    seq += [rng.uniform(-amp, amp)] * int(rng.integers(1, 4))
        offs = np.array(seq[:m])
        # Keep every move within the speed limit (a chirp's full swing can exceed it).
        prev = 0.0
        for i in range(m):
            offs[i] = prev + np.clip(offs[i] - prev, -config.max_step, config.max_step)
            prev = offs[i]
        goals[:, j] = center[j] + offs
    goals[-1] = center  # end at the centre, at rest
    # Pull a goal towards the centre until the move to it stays above the table margin.
    prev = center
    for i in range(m):
        for _ in range(20):
            goal = _round_goal(goals[i])
            if _move_min_z(prev, goal) >= MIN_EE_HEIGHT_M + 0.005:
                break
            goals[i] = center + 0.8 * (goals[i] - center)
        goals[i] = goal
        prev = goal
    return goals


_PATH = np.linspace(0.0, 1.0, 21)


def _move_min_z(prev: NDArray, goal: NDArray) -> float:
    """Lowest DH end-effector height over a move. All joints get their goals at once with one
    profile (same moving and ramp times), so the move is a straight line in joint space."""
    poses = prev + np.outer(_PATH, goal - prev)
    return float(ee_position(poses)[:, 2].min())


def approach_goals(start: NDArray, target: NDArray, max_step: float) -> NDArray[np.float64]:
    """(K, 5) goals along the straight joint-space line from ``start`` to ``target``, each at
    most ``max_step`` from the previous (the last is ``target``; none if already there)."""
    start = np.asarray(start, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    n = int(math.ceil(np.abs(target - start).max() / max_step - 1e-9))
    if n == 0:
        return np.empty((0, _N))
    return _round_goal(start + np.outer(np.arange(1, n + 1) / n, target - start))


def excitation_commands(
    start: NDArray | None = None, config: ExcitationConfig = ExcitationConfig()
) -> CommandLog:
    """The goals a run of the excitation script sends, timed from its first goal (t = 0).

    Args:
        start: (5,) pose the arm rests at when the script starts (default: the centre pose).
        config: Timing.
    """
    center = _round_goal(CENTER_POSE)
    s = center if start is None else np.asarray(start, dtype=np.float64)
    rows = [
        approach_goals(s, center, config.max_step),
        excitation_goals(config),
        approach_goals(center, s, config.max_step),
    ]
    goals = np.concatenate(rows)
    m = goals.shape[0]
    t = np.repeat(np.arange(m) * config.period, _N)
    return CommandLog(
        time=t,
        joint=np.tile(np.arange(_N), m),
        position=goals.ravel(),
        moving_time=np.full(t.size, config.moving_time),
        accel_time=np.full(t.size, config.accel_time),
    )


def check_safe(commands: CommandLog, start: NDArray) -> None:
    """Refuse a command sequence that leaves the joint limits or dips below the table margin
    (``MIN_EE_HEIGHT_M``, or for a move from or to a lower rest pose, that pose's height).

    Each move runs every joint from its previous goal to the new one, all on one profile: a
    straight joint-space line, checked at 21 points against ``MIN_EE_HEIGHT_M`` (DH FK).

    Raises:
        ConfigError: naming the first goal that fails.
    """
    prev = np.asarray(start, dtype=np.float64).copy()
    lo, hi = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
    for t in np.unique(commands.time):
        sel = commands.time == t
        goal = prev.copy()
        goal[commands.joint[sel]] = commands.position[sel]
        if (goal < lo).any() or (goal > hi).any():
            j = int(np.flatnonzero((goal < lo) | (goal > hi))[0])
            raise ConfigError(
                f"goal at t = {t:g} s: {ARM_JOINT_NAMES[j]} = {goal[j]:.3f} rad is outside "
                f"[{lo[j]:.3f}, {hi[j]:.3f}]"
            )
        z = _move_min_z(prev, goal)
        # A move from or to a low rest pose (the sleep pose is at 0.073 m) may not go lower.
        ends = ee_position(np.stack([prev, goal]))[:, 2]
        floor = min(MIN_EE_HEIGHT_M, float(ends.min()) - 1e-3)
        if z < floor:
            raise ConfigError(
                f"the move to the goal at t = {t:g} s takes the end effector to "
                f"z = {z:.3f} m, below {floor:.3f} m (MIN_EE_HEIGHT_M = {MIN_EE_HEIGHT_M} m, or "
                "the lower end of the move if lower)"
            )
        prev = goal


_SCRIPT = '''#!/usr/bin/env python3
"""RX150 excitation for system identification (written by `rx150 excite`, rx150-env {version}).

Run it on the real arm while recording a bag of the robot's topics, e.g. (ROS 2):

    ros2 launch interbotix_xsarm_control xsarm_control.launch.py robot_model:=rx150
    ros2 bag record -o rx150_excite /{robot}/joint_states /{robot}/commands/joint_group \\
        /{robot}/commands/joint_single /{robot}/commands/joint_trajectory
    python3 {name}

(ROS 1: `roslaunch interbotix_xsarm_control xsarm_control.launch robot_model:=rx150` and
`rosbag record -O rx150_excite.bag` with the same topics.) Then identify the model from it:

    rx150 sysid rx150_excite --moving-time {moving_time} --accel-time {accel_time} --out params.yaml

The arm moves all five joints at once for about {total:.0f} s: first slowly from where it rests
to the centre pose, then {rows} goals {period} s apart, then back. Every goal is inside the joint
limits, the end effector stays at least {min_z} m above the table, and no joint's profile speed
exceeds {vmax} rad/s. Keep the workspace clear and a hand on the e-stop.
"""

import time

try:  # ROS 2 (Galactic and later)
    from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS
except ImportError:  # ROS 1
    from interbotix_xs_modules.arm import InterbotixManipulatorXS

ROBOT_MODEL = {robot_model!r}  # the excitation's goals are the RX150's joint limits
ROBOT_NAME = {robot_name!r}  # the topic namespace
MOVING_TIME = {moving_time!r}  # s, Profile_Velocity of every move (one profile for the whole run)
ACCEL_TIME = {accel_time!r}  # s, Profile_Acceleration
PERIOD = {period!r}  # s between goals (>= MOVING_TIME: every move finishes)
MAX_STEP = {max_step!r}  # rad: the approach moves at most this far per goal
CENTER = {center!r}
# One row per goal: waist, shoulder, elbow, wrist_angle, wrist_rotate (rad).
GOALS = [
{goals}
]


def approach(start, target):
    """Goals along the straight joint-space line from start to target, MAX_STEP apart."""
    n = max(abs(t - s) for s, t in zip(start, target)) / MAX_STEP
    n = int(n) + (n > int(n) + 1e-9)
    return [[round(s + (t - s) * k / n, 3) for s, t in zip(start, target)] for k in range(1, n + 1)]


def main():
    bot = InterbotixManipulatorXS(
        robot_model=ROBOT_MODEL, robot_name=ROBOT_NAME, group_name="arm", gripper_name="gripper"
    )
    try:  # ROS 2 Humble and later start the node explicitly
        from interbotix_common_modules.common_robot.robot import robot_startup
        robot_startup()
    except ImportError:
        pass
    bot.arm.set_trajectory_time(moving_time=MOVING_TIME, accel_time=ACCEL_TIME)
    start = [float(q) for q in bot.arm.get_joint_commands()]
    plan = approach(start, CENTER) + GOALS + approach(CENTER, start)
    for goal in plan:
        if not bot.arm.set_joint_positions(goal, blocking=False):
            raise SystemExit("goal refused by the arm's limit check: %s" % (goal,))
        time.sleep(PERIOD)
    time.sleep(1.0)
    try:
        from interbotix_common_modules.common_robot.robot import robot_shutdown
        robot_shutdown()
    except ImportError:
        pass


if __name__ == "__main__":
    main()
'''


#: Robot models the excitation is written for (its goals respect the RX150's limits).
EXCITE_MODELS = ("rx150",)


def write_script(
    path: str | Path,
    config: ExcitationConfig = ExcitationConfig(),
    robot_model: str = "rx150",
    robot_name: str | None = None,
) -> Path:
    """Write the excitation as an Interbotix-API Python script (see the module docstring).

    ``robot_model`` must be one of ``EXCITE_MODELS`` and ``robot_name`` (default: the model)
    a ROS name (``rx150_env.errors.check_name``); both enter the script as Python literals
    (``repr``), after validation, so no argument text ever becomes code.

    Raises:
        ConfigError: an unknown model or a name that is not a ROS name.
    """
    from rx150_env.version import __version__

    check_choice(robot_model, "robot_model", EXCITE_MODELS)
    robot_name = robot_model if robot_name is None else robot_name
    check_name(robot_name, "robot_name")

    goals = excitation_goals(config)
    commands = excitation_commands(None, config)
    check_safe(commands, np.array(CENTER_POSE))
    rows = ",\n".join("    [" + ", ".join(f"{v:.3f}" for v in row) + "]" for row in goals)
    out = Path(path)
    text = _SCRIPT.format(
        version=__version__,
        robot=robot_name.strip("/"),
        robot_model=robot_model,
        robot_name=robot_name,
        name=out.name,
        moving_time=config.moving_time,
        accel_time=config.accel_time,
        period=config.period,
        max_step=round(config.max_step, 6),
        center=[round(v, 3) for v in _round_goal(CENTER_POSE).tolist()],
        goals=rows,
        rows=goals.shape[0],
        total=goals.shape[0] * config.period + 8.0,
        min_z=MIN_EE_HEIGHT_M,
        vmax=MAX_SPEED,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return out


def record(
    commands: CommandLog,
    duration: float,
    *,
    start: NDArray | None = None,
    params: ModelParams | None = None,
    sample_period: float = 0.01,
    scene: str = "scene",
) -> JointLog:
    """Simulate an arm executing ``commands`` and log it as ``joint_states`` would.

    The model (with ``params``: their stiffness, damping, friction, armature, and their delay
    as MuJoCo's native actuator delay) starts at rest at ``start``, each servo's setpoint where
    it holds that pose; at every physics step the setpoints are the ``ServoProfile`` positions.

    Args:
        commands: Goals and their profile times (NaN times: the Interbotix defaults).
        duration: Logged time (s).
        start: (5,) start angles (default: the centre pose).
        params: Parameters of the simulated arm (None: the shipped model).
        sample_period: Log period (s), a multiple of the 2 ms physics step.
        scene: Shipped model to simulate.

    Returns:
        The log (time from 0, the commands included), with the servos' efforts (xs_sdk
        units, converted with ``params.torque_scale``).
    """
    from rx150_env.twin.replay import DEFAULT_ACCEL_TIME, DEFAULT_MOVING_TIME, equilibrium_reference

    model = load_model(scene, params=params)
    dt = float(model.opt.timestep)
    every = int(round(sample_period / dt))
    if every < 1 or abs(every * dt - sample_period) > 1e-9:
        raise ConfigError(f"sample_period must be a multiple of the {dt} s physics step")
    check_number(duration, "duration", dt * every, 3600.0, unit="s")
    data = mujoco.MjData(model)
    q0 = np.array(CENTER_POSE if start is None else start, dtype=np.float64)
    data.qpos[:_N] = q0
    data.qpos[_N : _N + 2] = GRIPPER_HOME, -GRIPPER_HOME
    ref0 = equilibrium_reference(model, data.qpos.copy())
    data.ctrl[:_N] = ref0
    data.ctrl[_N:] = GRIPPER_HOME
    mujoco.mj_forward(model, data)
    reset_ctrl_history(model, data)
    mujoco.mj_forward(model, data)  # the start's actuator forces from the filled history
    profile = ServoProfile(ref0, DEFAULT_MOVING_TIME, DEFAULT_ACCEL_TIME)
    nstep = int(round(duration / dt))
    act = np.arange(_N)  # the arm actuators come first, in joint order
    ts = (1.0, 1.0) if params is None else params.torque_scale

    def effort_now() -> NDArray:
        # What the servo reports: the actuator force of the last physics step (mA).
        return torque_to_effort(data.actuator_force[act], ts)

    times, rows, efforts = [0.0], [data.qpos.copy()], [effort_now()]
    order = np.argsort(commands.time, kind="stable")
    ci = 0
    for k in range(nstep):
        t = k * dt
        while ci < len(order) and commands.time[order[ci]] <= t + 1e-9:
            i = order[ci]
            j = int(commands.joint[i])
            mt, at = commands.moving_time[i], commands.accel_time[i]
            profile.set_times(
                [j],
                DEFAULT_MOVING_TIME if math.isnan(mt) else mt,
                DEFAULT_ACCEL_TIME if math.isnan(at) else at,
            )
            profile.set_goal(float(commands.time[i]), [j], [commands.position[i]])
            ci += 1
        data.ctrl[:_N] = profile.position(t)
        mujoco.mj_step(model, data)
        if (k + 1) % every == 0:
            times.append((k + 1) * dt)
            rows.append(data.qpos.copy())
            efforts.append(effort_now())
    q = np.array(rows)
    return JointLog(
        time=np.array(times),
        q=q[:, :_N],
        fingers=q[:, _N : _N + 2],
        commands=commands,
        source="<record>",
        effort=np.array(efforts),
    )
