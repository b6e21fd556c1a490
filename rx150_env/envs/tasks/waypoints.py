"""``RX150Waypoints-v0``: follow a timed Cartesian waypoint mission with the end effector."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik, solve_ik_batch
from rx150_env.arm.kinematics import GRIPPER_HOME, NUM_ARM_JOINTS
from rx150_env.envs.env import RX150Env
from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.limits import WAYPOINTS_MAX_EPISODE_STEPS
from rx150_env.envs.robot import COMMAND_LAYOUTS, ROBOT_STATE_LAYOUT, RX150Robot
from rx150_env.envs.tasks.base import SCALAR, Ops, StepResult, Task
from rx150_env.errors import (
    ConfigError,
    LoadError,
    Number,
    check_attributes,
    check_choice,
    check_number,
)
from rx150_env.missions.mission import MISSION_NAMES, Mission, load_mission, random_mission
from rx150_env.missions.scoring import (
    SCORE_WINDOWS,
    WAYPOINT_TOLERANCE_M,
    EpisodeScore,
    score_episode,
)

__all__ = [
    "WaypointsConfig",
    "WaypointsTask",
    "RX150WaypointsEnv",
    "WAYPOINTS_TASK_LAYOUT",
    "WAYPOINTS_OBS_LAYOUT",
    "WAYPOINTS_MAX_EPISODE_STEPS",
    "JOINT_REFERENCE_LAYOUT",
    "LIMIT_MARGIN",
    "tracking_distance",
    "limit_penetration",
    "waypoints_reward_terms",
    "tracking_terminated",
    "episode_end_info",
    "write_waypoints_blocks",
]

#: The task's own observation blocks (t is the time since the mission started).
WAYPOINTS_TASK_LAYOUT = ObsLayout(
    [
        ("ref_pos", 3, "m", "reference position at t"),
        ("ref_vel", 3, "m/s", "reference velocity at t"),
        ("ref_minus_ee", 3, "m", "reference minus end effector"),
        ("lookahead_minus_ee", 9, "m", "reference at t + 0.1, 0.2, 0.3 s, minus end effector"),
        ("next_waypoint_minus_ee", 3, "m", "next waypoint minus end effector"),
        ("phase", 1, "-", "mission phase t / mission duration (exceeds 1 while settling)"),
    ]
)
#: The joint-space reference blocks, appended to the task's blocks with ``joint_reference=True``
#: (the env's own IK of the reference, warm-started along the path; "joint" is what is sensed).
JOINT_REFERENCE_LAYOUT = ObsLayout(
    [
        ("joint_ref", NUM_ARM_JOINTS, "rad", "IK of the reference at t"),
        ("joint_ref_vel", NUM_ARM_JOINTS, "rad/s", "joint velocity of the IK reference at t"),
        ("joint_ref_minus_joint", NUM_ARM_JOINTS, "rad", "IK reference at t minus joint angles"),
        (
            "joint_next_minus_joint",
            5,
            "rad",
            "IK reference at t + dt (the relative action's base) minus joint angles",
        ),
        (
            "joint_lookahead_minus_joint",
            15,
            "rad",
            "IK reference at t + 0.1, 0.2, 0.3 s minus joint angles",
        ),
    ]
)
#: The full observation in absolute mode (delta mode appends ``servo_target``).
WAYPOINTS_OBS_LAYOUT = ROBOT_STATE_LAYOUT + WAYPOINTS_TASK_LAYOUT + COMMAND_LAYOUTS["absolute"]
_LOOKAHEAD_S = (0.1, 0.2, 0.3)
LIMIT_MARGIN = 0.05  # rad: the joint-limit penalty grows inside this distance from a limit
_MAX_WEIGHT = 1e6  # reward weights above this are typos, and overflow float32 rewards
#: Reference state initialisation never starts an episode closer than this to its end (s).
_RSI_MIN_REMAINING_S = 1.0
_IK_JUMP_RAD = 0.1  # a step change of the IK reference larger than this is a branch switch
_MAX_JOINT_SPEED = np.pi  # rad/s: the IK reference's joint velocity is clipped to the servos'


@dataclass(frozen=True)
class WaypointsConfig:
    """The numeric keywords of the Waypoints task (see ``RX150WaypointsEnv`` for each).

    Validated on construction with ``check_number`` and stored as plain Python floats, so a
    NumPy scalar and a float give equal configs.
    """

    settle_time: float = 1.0
    waypoint_tolerance: float = WAYPOINT_TOLERANCE_M
    tracking_weight: float = 10.0
    precision_weight: float = 0.5
    smoothness_weight: float = 0.1
    joint_limit_weight: float = 1.0
    waypoint_bonus: float = 5.0
    reset_noise_scale: float = 0.003
    failure_penalty: float = 100.0
    kernel_weight: float = 0.0
    kernel_scale: float = 0.002
    termination_error: float = 0.0
    termination_penalty: float = 0.0
    reference_init: float = 0.0
    #: What ``episode_score`` covers (``scoring.SCORE_WINDOWS``): the mission (default, the
    #: report's score, as ``rx150 score``) or the whole episode (the settle too).
    score_window: str = "mission"

    #: field -> its rule (the package's one config grammar, ``rx150_env.errors``)
    RANGES: ClassVar[dict[str, Number]] = {
        "settle_time": Number(0.0, 10.0, unit="s"),
        "waypoint_tolerance": Number(0.0, 0.1, low_open=True, unit="m"),
        "tracking_weight": Number(0.0, _MAX_WEIGHT),
        "precision_weight": Number(0.0, _MAX_WEIGHT),
        "smoothness_weight": Number(0.0, _MAX_WEIGHT),
        "joint_limit_weight": Number(0.0, _MAX_WEIGHT),
        "waypoint_bonus": Number(0.0, _MAX_WEIGHT),
        "reset_noise_scale": Number(0.0, 0.5, unit="rad"),
        "failure_penalty": Number(0.0, _MAX_WEIGHT),
        "kernel_weight": Number(0.0, _MAX_WEIGHT),
        "kernel_scale": Number(0.0, 0.1, low_open=True, unit="m"),
        "termination_error": Number(0.0, 1.0, unit="m"),
        "termination_penalty": Number(0.0, _MAX_WEIGHT),
        "reference_init": Number(0.0, 1.0),
    }

    def __post_init__(self) -> None:
        check_attributes(self, self.RANGES)
        check_choice(self.score_window, "score_window", SCORE_WINDOWS)


def tracking_distance(ee: Any, ref: Any, ops: Ops) -> Any:
    """Distance (m) from the end effector to the reference: ``ee`` and ``ref`` are (x, y, z)
    floats for one world (``SCALAR``) or (N, 3) rows / (N,) columns for many (``ROWS``)."""
    ex, ey, ez = (ee[:, 0], ee[:, 1], ee[:, 2]) if ops.rows else ee
    rx, ry, rz = (ref[:, 0], ref[:, 1], ref[:, 2]) if ops.rows else ref
    return ops.sqrt(ops.sq(ex - rx) + ops.sq(ey - ry) + ops.sq(ez - rz))


def limit_penetration(q: Any, margin_low: Any, margin_high: Any, ops: Ops) -> Any:
    """How far (rad, summed over the five arm joints) the joints are inside the margins next
    to their limits: per joint ``low - q`` below ``low``, ``q - high`` above ``high``. ``q`` is
    five floats (``SCALAR``) or (N, 5) rows (``ROWS``); the margins are five values either way.
    Operators only (a float times a bool, or arrays of them): no call on the hot path."""
    cols = q.T if ops.rows else q
    total = 0.0
    for v, lo, hi in zip(cols, margin_low, margin_high, strict=True):
        total = total + ((lo - v) * (v < lo) + (v - hi) * (v > hi))
    return total


def waypoints_reward_terms(
    task: WaypointsTask, dist: Any, da: NDArray, into_margin: Any, waypoint: Any, ops: Ops
) -> dict[str, Any]:
    """The reward's terms (the ``reward_*`` infos; the reward is their sum) for one world or
    many: tracking ``-w d``, precision ``w exp(-(d / tol)^2)``, smoothness ``-w |da|^2``, the
    joint-limit margin, the waypoint bonus and, when enabled, the kernel ``w exp(-d / scale)``
    (slope at the millimetre scale). The early-termination penalty is added where an episode
    ends (``tracking_terminated``)."""
    terms = {
        "reward_tracking": -task.w_tracking * dist,
        "reward_precision": task.w_precision * ops.exp(-ops.sq(dist / task.waypoint_tolerance)),
        "reward_smoothness": -task.w_smoothness * ops.dot(da),
        "reward_joint_limit": -task.w_limit * into_margin / LIMIT_MARGIN,
        "reward_waypoint": waypoint,
    }
    if task.w_kernel > 0.0:  # only when enabled: the default infos keep their keys
        terms["reward_kernel"] = task.w_kernel * ops.exp(-dist / task.kernel_scale)
    return terms


def tracking_terminated(task: WaypointsTask, dist: Any) -> Any:
    """Early termination: the tracking error beyond ``termination_error`` (0: never)."""
    return (task.termination_error > 0.0) & (dist > task.termination_error)


def episode_end_info(
    task: WaypointsTask,
    terminated: bool,
    started_along: bool,
    k: int,
    joints: NDArray,
    mission: Mission,
) -> tuple[dict[str, Any], EpisodeScore | None]:
    """The infos of the step that ends an episode, for one world (the single env and each
    world of the batch that ended), and its score: early termination (no score), a start
    along the path (reference state initialisation: no whole-mission score), or the episode
    score of the ``k + 1`` logged joint rows ``joints`` against ``mission``."""
    if terminated:
        out: dict[str, Any] = {"is_success": False, "early_termination": True}
        if task.termination_penalty > 0.0:
            out["reward_termination"] = -task.termination_penalty
        return out, None
    if started_along:
        return {"is_success": False}, None
    score = score_episode(
        np.arange(k + 1) * task.dt,
        joints[: k + 1],
        mission,
        task.waypoint_tolerance,
        window=task.config.score_window,
    )
    return {"episode_score": score.to_dict(), "is_success": score.success}, score


def write_waypoints_blocks(
    out: NDArray,
    ref_abs: NDArray,
    points: NDArray,
    phase: Any,
    ee5: Any,
    joint: tuple[NDArray, NDArray, NDArray, NDArray, NDArray] | None = None,
) -> None:
    """Write the task's observation blocks for one world (``out`` (size,)) or rows (``out``
    (n, size)), from each world's reference at its step (gathered by the caller: the single
    task from its per-step tables, the batch from each world's plan).

    Args:
        out: The task's blocks of the observation.
        ref_abs: (..., 6) the reference position and velocity.
        points: (..., 15) the reference, its three lookaheads and the next waypoint (x, y, z
            each), each observed minus the sensed end effector.
        phase: The mission phase (a float, or (n,)).
        ee5: The sensed end effector five times over, (..., 15): one world's fifteen floats
            (``ee_sensed * 5``), or rows.
        joint: With ``joint_reference``: the IK reference (..., 5), its velocity (..., 5),
            the next step's (..., 5), the three lookaheads (..., 3, 5) and the sensed joint
            angles (..., 5); None without.
    """
    out[..., 0:6] = ref_abs
    out[..., 6:21] = points - ee5
    out[..., 21] = phase
    if joint is not None:
        q_ref, qd_ref, q_next, q_look, q = joint
        out[..., 22:27] = q_ref
        out[..., 27:32] = qd_ref
        out[..., 32:37] = q_ref - q
        out[..., 37:42] = q_next - q
        for j in range(q_look.shape[-2]):
            out[..., 42 + 5 * j : 47 + 5 * j] = q_look[..., j, :] - q


class WaypointsTask(Task):
    """Track ``mission.reference(t)`` with the ee_gripper point; see ``RX150WaypointsEnv``.

    Args:
        mission: ``"seed"``, ``"random"`` (a new mission per reset), a YAML path or a Mission.
        config: The numeric settings; defaults when None.
        joint_reference: Append the joint-space reference blocks (``JOINT_REFERENCE_LAYOUT``).
    """

    obs_layout = WAYPOINTS_TASK_LAYOUT
    supports_relative = True

    def __init__(
        self,
        mission: str | Path | Mission = "seed",
        config: WaypointsConfig | None = None,
        joint_reference: bool = False,
    ) -> None:
        if isinstance(mission, Mission) or (isinstance(mission, str) and mission == "random"):
            self._fixed = mission if isinstance(mission, Mission) else None
        elif isinstance(mission, (str, Path)):
            if not Path(mission).exists() and str(mission) not in MISSION_NAMES:
                # load_mission knows the named missions; the task adds "random".
                raise LoadError(
                    f"mission {str(mission)!r} is neither 'random' (a new mission per reset), a "
                    f"named mission {MISSION_NAMES} nor an existing YAML file"
                )
            self._fixed = load_mission(mission)
        else:
            raise ConfigError(
                f"mission must be 'seed', 'random', a YAML path or a Mission; got {mission!r}"
            )
        cfg = WaypointsConfig() if config is None else config
        if not isinstance(cfg, WaypointsConfig):
            raise ConfigError(f"config must be a WaypointsConfig; got {config!r}")
        self.config = cfg
        if not isinstance(joint_reference, (bool, np.bool_)):
            raise ConfigError(f"joint_reference must be True or False; got {joint_reference!r}")
        self.joint_reference = bool(joint_reference)
        if self.joint_reference:
            self.obs_layout = WAYPOINTS_TASK_LAYOUT + JOINT_REFERENCE_LAYOUT
        # Plain attributes for the hot path.
        self.settle_time = cfg.settle_time
        self.waypoint_tolerance = cfg.waypoint_tolerance
        self.w_tracking = cfg.tracking_weight
        self.w_precision = cfg.precision_weight
        self.w_smoothness = cfg.smoothness_weight
        self.w_limit = cfg.joint_limit_weight
        self.w_waypoint = cfg.waypoint_bonus
        self.reset_noise_scale = cfg.reset_noise_scale
        self.failure_penalty = cfg.failure_penalty
        self.w_kernel = cfg.kernel_weight
        self.kernel_scale = cfg.kernel_scale
        #: Early termination bound (m), 0 for none; a curriculum may lower it during training
        #: (``set_termination_error``).
        self.termination_error = cfg.termination_error
        self.termination_penalty = cfg.termination_penalty
        self.reference_init = cfg.reference_init
        self.reset_qvel: NDArray | None = None
        self.k0 = 0
        self.mission: Mission = self._fixed if self._fixed is not None else load_mission("seed")
        #: The last episode's score (set on its final step; None while it runs, or when it
        #: ended early or started along the path).
        self.score: EpisodeScore | None = None

    def set_termination_error(self, value: float) -> None:
        """Change the early-termination bound (m; 0 for none) from the next step on."""
        self.termination_error = check_number(value, "termination_error", 0.0, 1.0, unit="m")

    @property
    def random_missions(self) -> bool:
        """True for ``mission="random"``: every reset draws a new mission."""
        return self._fixed is None

    @property
    def needs_joint_plan(self) -> bool:
        """Whether the IK reference is planned (joint blocks or relative actions or RSI)."""
        return self.joint_reference or self._relative or self.reference_init > 0.0

    def bind(self, robot: RX150Robot) -> None:
        self.dt = robot.dt
        self._relative = robot.action_mode == "relative"
        self._gripper_home_ctrl = float(GRIPPER_HOME)
        self.lookahead_steps = [int(round(s / self.dt)) for s in _LOOKAHEAD_S]
        self._plan()  # a fixed mission that cannot fit the time limit fails here, at make()

    def _plan(self) -> None:
        """Precompute everything per control step so that ``step`` only indexes arrays."""
        m = self.mission
        self.num_steps = int(math.ceil((m.duration + self.settle_time) / self.dt - 1e-9))
        if self.num_steps > WAYPOINTS_MAX_EPISODE_STEPS:
            raise ConfigError(
                f"mission '{m.name}' lasts {m.duration} s + settle_time {self.settle_time} s = "
                f"{self.num_steps} steps, beyond the registered limit of "
                f"{WAYPOINTS_MAX_EPISODE_STEPS} steps ({WAYPOINTS_MAX_EPISODE_STEPS * self.dt:g} s)"
            )
        extra = max(self.lookahead_steps)
        self.times = np.arange(self.num_steps + 1 + extra) * self.dt
        self.ref_pos, self.ref_vel, _ = m.reference(self.times)
        # Index of the next waypoint at each step, and the control step nearest each
        # waypoint's time (the bonus is paid there: the sample closest to where the score
        # measures the waypoint error).
        self.next_wp = np.minimum(
            np.searchsorted(m.times, self.times[: self.num_steps + 1], side="right"),
            m.num_waypoints - 1,
        )
        self.wp_step = np.floor(m.times / self.dt + 0.5).astype(int)
        self.joint_log = np.zeros((self.num_steps + 1, NUM_ARM_JOINTS))
        # Waypoints whose nearest step is each step, looked up per step.
        self._wp_at_step: dict[int, list[int]] = {}
        for i, s in enumerate(self.wp_step):
            self._wp_at_step.setdefault(int(s), []).append(i)
        # Per step, the observation's reference block: ref_pos, ref_vel (absolute), then the
        # five points observed relative to the end effector (ref, 3 lookaheads, next waypoint).
        n = self.num_steps + 1
        k = np.arange(n)
        self._obs_abs = np.concatenate([self.ref_pos[:n], self.ref_vel[:n]], axis=1)
        rel = [self.ref_pos[:n]] + [self.ref_pos[k + s] for s in self.lookahead_steps]
        rel.append(m.waypoints[self.next_wp])
        self._obs_rel = np.concatenate(rel, axis=1)  # (n, 15): five points, x y z each
        self._phase = self.times[:n] / m.duration
        self._ref_list = self.ref_pos[:n].tolist()  # Python floats for the per-step distance
        if self.needs_joint_plan:
            self._plan_joints()

    def _plan_joints(self) -> None:
        """The IK of every reference sample, warm-started from the previous one (from the
        start pose's IK, the one ``reset`` uses), and its joint velocity (central differences,
        clipped to the servos' pi rad/s)."""
        rows = self.ref_pos.shape[0]
        start = solve_ik(self.mission.waypoints[0]).q
        # Every sample guessed from the start pose in one vectorised call: along a smooth path
        # this is the sequential warm start's answer (same pitch, same branch) ten times
        # faster; where the path jumps (a branch or pitch switch) the sequential warm start,
        # sample by sample, decides instead.
        q = solve_ik_batch(self.ref_pos, q_guess=np.tile(start, (rows, 1))).q
        if rows > 1 and np.abs(np.diff(q, axis=0)).max() > _IK_JUMP_RAD:
            guess = start
            for i in range(rows):
                guess = solve_ik(self.ref_pos[i], q_guess=guess).q
                q[i] = guess
        self.q_ref = q
        qd = np.gradient(q, self.dt, axis=0)
        self.qd_ref = np.clip(qd, -_MAX_JOINT_SPEED, _MAX_JOINT_SPEED)
        n = self.num_steps + 1
        k = np.arange(n)
        self._q_look = np.stack([q[k + s] for s in self.lookahead_steps], axis=1)  # (n, 3, 5)

    def reset(
        self, robot: RX150Robot, np_random: np.random.Generator, options: dict[str, Any]
    ) -> tuple[NDArray, NDArray]:
        if self._fixed is None:
            self.mission = random_mission(np_random)
            self._plan()  # a fixed mission was planned once, in __init__
        self._margin_low = (robot.joint_low + LIMIT_MARGIN).tolist()
        self._margin_high = (robot.joint_high - LIMIT_MARGIN).tolist()
        self.k = 0
        self.score = None
        self.reset_qvel = None
        # Reference state initialisation: drawn only when enabled (the default draws nothing
        # more, so the random stream is unchanged).
        if self.reference_init > 0.0 and np_random.uniform() < self.reference_init:
            last = max(self.num_steps - int(round(_RSI_MIN_REMAINING_S / self.dt)), 0)
            self.k = int(np_random.integers(0, last + 1))
        self.k0 = self.k
        if self.k > 0:
            start = self.q_ref[self.k]
            self.reset_qvel = self.qd_ref[self.k].copy()
        else:
            start = solve_ik(self.mission.waypoints[0]).q
        noise = np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, NUM_ARM_JOINTS)
        q0 = np.clip(start + noise, robot.joint_low, robot.joint_high)
        qpos = np.zeros(robot.model.nq)
        qpos[:NUM_ARM_JOINTS] = q0
        qpos[robot.finger_qpos_adr] = GRIPPER_HOME
        qpos[robot.finger_qpos_adr + 1] = -GRIPPER_HOME
        ctrl = np.append(q0, GRIPPER_HOME)
        self.joint_log[self.k] = q0
        if self._relative:
            self._set_base(robot)
        return qpos, ctrl

    def _set_base(self, robot: RX150Robot) -> None:
        """Relative mode: a zero action commands the IK reference of the next step."""
        base = robot.relative_base
        base[:NUM_ARM_JOINTS] = self.q_ref[min(self.k + 1, self.q_ref.shape[0] - 1)]
        base[NUM_ARM_JOINTS] = self._gripper_home_ctrl  # the gripper's target

    def observe(self, robot: RX150Robot, out: NDArray) -> None:
        k = min(self.k, self.num_steps)
        joint = None
        if self.joint_reference:
            q_ref = self.q_ref
            joint = (q_ref[k], self.qd_ref[k], q_ref[k + 1], self._q_look[k], robot.q_sensed)
        # Relative to what is sensed.
        write_waypoints_blocks(
            out, self._obs_abs[k], self._obs_rel[k], self._phase[k], robot.ee_sensed * 5, joint
        )

    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        if self.k >= self.num_steps:
            raise RuntimeError("the mission is over (the episode was truncated): call reset()")
        self.k += 1
        k = self.k
        q = robot.data.qpos[:NUM_ARM_JOINTS]
        self.joint_log[k] = q
        ex, ey, ez = robot.ee
        dist = tracking_distance((ex, ey, ez), self._ref_list[k], SCALAR)
        # Scalar math on the hot path: five joints as floats, not arrays.
        into_margin = limit_penetration(q.tolist(), self._margin_low, self._margin_high, SCALAR)
        waypoint = 0.0
        for i in self._wp_at_step.get(k, ()):
            wx, wy, wz = self.mission.waypoints[i]
            if math.dist((ex, ey, ez), (wx, wy, wz)) <= self.waypoint_tolerance:
                waypoint += self.w_waypoint
        terms = waypoints_reward_terms(
            self, dist, action - prev_action, into_margin, waypoint, SCALAR
        )
        terminated = tracking_terminated(self, dist)
        if terminated and self.termination_penalty > 0.0:
            terms["reward_termination"] = -self.termination_penalty
        reward = sum(terms.values())
        truncated = k >= self.num_steps and not terminated
        info: dict[str, Any] = {"tracking_error": dist, "time": k * self.dt, **terms}
        if self._relative:
            self._set_base(robot)
        if terminated or truncated:
            end, self.score = episode_end_info(
                self, terminated, self.k0 > 0, k, self.joint_log, self.mission
            )
            info.update(end)
        return reward, terminated, truncated, info

    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        return {
            "mission": self.mission.name,
            "tracking_error": float(
                np.linalg.norm(np.array(robot.ee_position()) - self.ref_pos[self.k])
            ),
        }

    def markers(self) -> list[dict[str, Any]]:
        import mujoco

        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        out = [
            {
                "pos": p,
                "size": np.full(3, 0.008),
                "rgba": np.array([0.1, 0.8, 0.2, 0.6]),
                "type": sphere,
                "label": "",
            }
            for p in self.mission.waypoints
        ]
        for p in self.ref_pos[: self.num_steps + 1 : 10]:
            out.append(
                {
                    "pos": p,
                    "size": np.full(3, 0.002),
                    "rgba": np.array([1, 1, 1, 0.5]),
                    "type": sphere,
                    "label": "",
                }
            )
        out.append(
            {
                "pos": self.ref_pos[self.k],
                "size": np.full(3, 0.006),
                "rgba": np.array([1.0, 0.2, 0.1, 0.9]),
                "type": sphere,
                "label": "",
            }
        )
        return out

    def on_failure(self, robot: RX150Robot) -> tuple[float, dict[str, Any]]:
        reward, info = super().on_failure(robot)
        return reward, {**info, "tracking_error": float("nan")}


class RX150WaypointsEnv(RX150Env):
    """Track a timed waypoint mission with the RX150's end effector.

    The reference is the cubic path (MATLAB ``cubicpolytraj`` semantics) through the mission's
    waypoints; the policy sets the five joint servo targets and the gripper every 20 ms.

    ## Action space
    ``Box(-1, 1, (6,), float32)``: waist, shoulder, elbow, wrist_angle, wrist_rotate, gripper.
    ``action_mode="absolute"`` maps [-1, 1] linearly onto each joint's range (gripper: 0.015 to
    0.037 m per finger); ``"delta"`` adds ``action * max_delta`` rad to the current targets;
    ``"relative"`` commands ``q_ref(t + dt) + action * max_delta`` rad, a correction around the
    env's own IK of the reference at the step's end (warm-started along the path; the gripper
    around its home opening): a zero action holds the reference. Relative mode is not
    residual RL: nothing is added to a controller's output, the base is the reference itself.
    Out-of-range values are clipped; NaN/inf or a wrong shape raise ``ValueError``.

    ## Observation space
    ``Box(-OBS_LIMIT, OBS_LIMIT, (42,), float32)`` (``OBS_LIMIT``: the largest finite float32;
    48 entries in delta mode); t is the time since the mission started. Slice it by name:
    ``obs[env.unwrapped.obs_layout["phase"]]`` (``WAYPOINTS_OBS_LAYOUT`` is the absolute-mode
    layout).

    | index | name | meaning | unit |
    |---|---|---|---|
    | 0-4 | joint_pos | joint angles: waist, shoulder, elbow, wrist_angle, wrist_rotate | rad |
    | 5-9 | joint_vel | joint velocities | rad/s |
    | 10 | gripper_pos | left finger position (gripper opening per finger) | m |
    | 11-13 | ee_pos | end-effector (ee_gripper) position, DH FK | m |
    | 14-16 | ref_pos | reference position at t | m |
    | 17-19 | ref_vel | reference velocity at t | m/s |
    | 20-22 | ref_minus_ee | reference minus end effector | m |
    | 23-31 | lookahead_minus_ee | reference at t + 0.1, 0.2, 0.3 s, minus end effector | m |
    | 32-34 | next_waypoint_minus_ee | next waypoint minus end effector | m |
    | 35 | phase | mission phase t / mission duration (exceeds 1 while settling) | - |
    | 36-41 | prev_action | previous action (absolute mode: the normalised servo targets) | - |
    | 42-47 | servo_target | delta mode only: the current servo targets, normalised | - |

    With ``joint_reference=True`` the task blocks gain, after ``phase`` (35 more entries):
    ``joint_ref`` (5, rad: IK of the reference at t), ``joint_ref_vel`` (5, rad/s),
    ``joint_ref_minus_joint`` (5), ``joint_next_minus_joint`` (5: at t + dt, the relative
    action's base) and ``joint_lookahead_minus_joint`` (15: at t + 0.1, 0.2, 0.3 s), all minus
    the sensed joint angles (``JOINT_REFERENCE_LAYOUT``).

    The first four blocks come from the robot layer (``RX150Robot.state_layout``), the last
    one or two too (``RX150Robot.command_layout``); the others are the task's.

    ## Rewards (each reported in ``info`` as ``reward_<name>``)
    | term | value |
    |---|---|
    | tracking | ``-tracking_weight * d``, d = distance ee to reference (m) |
    | precision | ``precision_weight * exp(-(d / waypoint_tolerance)^2)`` |
    | smoothness | ``-smoothness_weight * |a - a_prev|^2`` |
    | joint_limit | ``-joint_limit_weight * sum(depth inside a 0.05 rad margin) / 0.05`` |
    | waypoint | ``waypoint_bonus`` at the control step nearest a waypoint's time (where the episode score measures it), if d_wp <= tolerance (waypoint 1, at t = 0, pays none) |
    | failure | ``-failure_penalty`` on a step whose physics diverged, which ends the episode; that step has no other term |
    | kernel | ``kernel_weight * exp(-d / kernel_scale)``: slope at the millimetre scale (only with ``kernel_weight > 0``) |
    | termination | ``-termination_penalty`` on the step that ends the episode early (``d > termination_error``) |

    ``info["tracking_error"]`` (m) every step. On the final step ``info["episode_score"]``
    (``rms_error_m``, ``max_error_m``, ``waypoint_errors_m``, ``waypoints_reached``, ``lag_s``,
    ``success``...), computed by ``rx150_env.missions.scoring.score_episode`` from the logged joint
    angles through DH forward kinematics, and ``info["is_success"]``.

    ## Starting state
    The IK solution of waypoint 1 plus uniform noise of ``reset_noise_scale`` rad per joint, at
    rest, gripper at its home opening (0.0195 m).

    ``reset(options=...)`` accepts no option (None or ``{}``); an unknown key raises.

    With ``reference_init > 0`` (reference state initialisation), a reset starts, with that
    probability, at a uniformly drawn step along the mission (at least 1 s before its end),
    the arm on the IK reference there (plus the reset noise) and moving at its joint
    velocity; such an episode ends without ``episode_score`` (it does not cover the mission).

    ## Episode end
    Truncated when the mission plus ``settle_time`` has elapsed (550 steps for the seed
    mission). Terminated by a physics error (``info["physics_error"]``), and with
    ``termination_error > 0`` when the tracking error exceeds it (``info["early_termination"]``;
    no ``episode_score``). ``task.set_termination_error`` changes the bound during training
    (a curriculum). Registration sets
    ``max_episode_steps=3000`` (60 s); a mission that does not fit is refused at construction.

    ## Arguments
    | keyword | default | meaning |
    |---|---|---|
    | mission | ``"seed"`` | ``"seed"``, ``"random"`` (new mission per reset), YAML path, ``Mission`` |
    | settle_time | 1.0 | seconds after the last waypoint |
    | waypoint_tolerance | 0.005 | m |
    | tracking_weight, precision_weight, smoothness_weight, joint_limit_weight, waypoint_bonus | 10, 0.5, 0.1, 1, 5 | reward weights |
    | reset_noise_scale | 0.003 | rad |
    | kernel_weight, kernel_scale | 0, 0.002 | the kernel reward term (m) |
    | termination_error, termination_penalty | 0 (off), 0 | early termination bound (m) and its penalty |
    | reference_init | 0 | probability of a reference state initialisation per reset |
    | joint_reference | False | observe the joint-space reference blocks |
    | score_window | ``"mission"`` | what ``info["episode_score"]`` covers: ``"mission"`` (to the last waypoint: the report's score, as ``rx150 score``) or ``"episode"`` (the settle too, as ``rx150 score --end log``) |
    | failure_penalty | 100 | paid on a physics error: more than the rest of a typical episode costs, so breaking the simulation never pays |
    | action_mode, max_delta | ``"absolute"``, 0.05 | see Action space |
    | xml_file, frame_skip, default_camera_config, render_mode, width, height, camera_name | scene.xml, 10, ..., None, 480, 480, None | as Gymnasium's MuJoCo v5 envs |
    | randomize | None | domain randomisation per episode: None, ``"default"``, a mapping or a YAML path (docs/randomization.md); the draw is in ``info["randomization"]`` at reset |
    | servo_profile | None | ``"interbotix"`` or ``{"moving_time", "accel_time"}`` (s): the Dynamixel time-based profile between the action and the servos |
    | model_params | None | identified parameters of a real arm (``rx150 sysid``'s ``params.yaml`` or a ``ModelParams``), applied before randomisation |

    ## Version history
    * v0: initial release. Since the foundation refactor: a physics error pays
      ``-failure_penalty`` (was 0); the waypoint bonus is paid at the step nearest the
      waypoint's time (was the first step at or after it: the same step for missions on the
      20 ms grid, such as the seed mission); delta mode observes the servo targets.
      ``randomize`` and ``servo_profile`` keywords (off by default: unchanged episodes).
      ``joint_reference``, ``action_mode="relative"``, ``reference_init``,
      ``termination_error``/``termination_penalty``, ``kernel_weight``/``kernel_scale``
      (off by default: unchanged episodes).
    """

    def __init__(
        self,
        mission: str | Path | Mission = "seed",
        settle_time: float = 1.0,
        waypoint_tolerance: float = WAYPOINT_TOLERANCE_M,
        tracking_weight: float = 10.0,
        precision_weight: float = 0.5,
        smoothness_weight: float = 0.1,
        joint_limit_weight: float = 1.0,
        waypoint_bonus: float = 5.0,
        reset_noise_scale: float = 0.003,
        failure_penalty: float = 100.0,
        kernel_weight: float = 0.0,
        kernel_scale: float = 0.002,
        termination_error: float = 0.0,
        termination_penalty: float = 0.0,
        reference_init: float = 0.0,
        joint_reference: bool = False,
        score_window: str = "mission",
        **kwargs: Any,
    ) -> None:
        """Task keywords as in the table above; ``kwargs`` are the robot and rendering
        keywords of ``RX150Env`` (``action_mode``, ``max_delta``, ``xml_file``, ``frame_skip``,
        ``default_camera_config``, ``render_mode``, ``width``, ``height``, ``camera_name``,
        ``randomize``, ``servo_profile``)."""
        super().__init__(
            WaypointsTask(
                mission,
                WaypointsConfig(
                    settle_time=settle_time,
                    waypoint_tolerance=waypoint_tolerance,
                    tracking_weight=tracking_weight,
                    precision_weight=precision_weight,
                    smoothness_weight=smoothness_weight,
                    joint_limit_weight=joint_limit_weight,
                    waypoint_bonus=waypoint_bonus,
                    reset_noise_scale=reset_noise_scale,
                    failure_penalty=failure_penalty,
                    kernel_weight=kernel_weight,
                    kernel_scale=kernel_scale,
                    termination_error=termination_error,
                    termination_penalty=termination_penalty,
                    reference_init=reference_init,
                    score_window=score_window,
                ),
                joint_reference=joint_reference,
            ),
            **kwargs,
        )

    @property
    def mission(self) -> Mission:
        """The mission of the current episode."""
        return self.task.mission
