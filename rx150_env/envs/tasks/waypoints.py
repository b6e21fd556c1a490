"""``RX150Waypoints-v0``: follow a timed Cartesian waypoint mission with the end effector."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import GRIPPER_HOME
from rx150_env.envs.env import RX150Env
from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.limits import WAYPOINTS_MAX_EPISODE_STEPS
from rx150_env.envs.robot import COMMAND_LAYOUTS, ROBOT_STATE_LAYOUT, RX150Robot
from rx150_env.envs.tasks.base import StepResult, Task
from rx150_env.errors import ConfigError, check_number
from rx150_env.missions.mission import Mission, load_mission, random_mission
from rx150_env.missions.scoring import WAYPOINT_TOLERANCE_M, EpisodeScore, score_episode

__all__ = [
    "WaypointsConfig",
    "WaypointsTask",
    "RX150WaypointsEnv",
    "WAYPOINTS_TASK_LAYOUT",
    "WAYPOINTS_OBS_LAYOUT",
    "WAYPOINTS_MAX_EPISODE_STEPS",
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
#: The full observation in absolute mode (delta mode appends ``servo_target``).
WAYPOINTS_OBS_LAYOUT = ROBOT_STATE_LAYOUT + WAYPOINTS_TASK_LAYOUT + COMMAND_LAYOUTS["absolute"]
_LOOKAHEAD_S = (0.1, 0.2, 0.3)
_LIMIT_MARGIN = 0.05  # rad: the joint-limit penalty grows inside this distance from a limit
_MAX_WEIGHT = 1e6  # reward weights above this are typos, and overflow float32 rewards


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

    #: field -> (low, high, low_open, unit)
    RANGES: ClassVar[dict[str, tuple[float, float, bool, str]]] = {
        "settle_time": (0.0, 10.0, False, "s"),
        "waypoint_tolerance": (0.0, 0.1, True, "m"),
        "tracking_weight": (0.0, _MAX_WEIGHT, False, ""),
        "precision_weight": (0.0, _MAX_WEIGHT, False, ""),
        "smoothness_weight": (0.0, _MAX_WEIGHT, False, ""),
        "joint_limit_weight": (0.0, _MAX_WEIGHT, False, ""),
        "waypoint_bonus": (0.0, _MAX_WEIGHT, False, ""),
        "reset_noise_scale": (0.0, 0.5, False, "rad"),
        "failure_penalty": (0.0, _MAX_WEIGHT, False, ""),
    }

    def __post_init__(self) -> None:
        for name, (low, high, low_open, unit) in self.RANGES.items():
            value = check_number(getattr(self, name), name, low, high, low_open=low_open, unit=unit)
            object.__setattr__(self, name, value)


class WaypointsTask(Task):
    """Track ``mission.reference(t)`` with the ee_gripper point; see ``RX150WaypointsEnv``.

    Args:
        mission: ``"seed"``, ``"random"`` (a new mission per reset), a YAML path or a Mission.
        config: The numeric settings; defaults when None.
    """

    obs_layout = WAYPOINTS_TASK_LAYOUT

    def __init__(
        self, mission: str | Path | Mission = "seed", config: WaypointsConfig | None = None
    ) -> None:
        if isinstance(mission, Mission) or (isinstance(mission, str) and mission == "random"):
            self._fixed = mission if isinstance(mission, Mission) else None
        elif isinstance(mission, (str, Path)):
            self._fixed = load_mission(mission)
        else:
            raise ConfigError(
                f"mission must be 'seed', 'random', a YAML path or a Mission; got {mission!r}"
            )
        cfg = WaypointsConfig() if config is None else config
        if not isinstance(cfg, WaypointsConfig):
            raise ConfigError(f"config must be a WaypointsConfig; got {config!r}")
        self.config = cfg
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
        self.mission: Mission = self._fixed if self._fixed is not None else load_mission("seed")
        self.score: EpisodeScore | None = None

    def bind(self, robot: RX150Robot) -> None:
        self.dt = robot.dt
        self._lookahead_steps = [int(round(s / self.dt)) for s in _LOOKAHEAD_S]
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
        extra = max(self._lookahead_steps)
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
        self.joint_log = np.zeros((self.num_steps + 1, 5))
        # Waypoints whose nearest step is each step, looked up per step.
        self._wp_at_step: dict[int, list[int]] = {}
        for i, s in enumerate(self.wp_step):
            self._wp_at_step.setdefault(int(s), []).append(i)
        # Per step, the observation's reference block: ref_pos, ref_vel (absolute), then the
        # five points observed relative to the end effector (ref, 3 lookaheads, next waypoint).
        n = self.num_steps + 1
        k = np.arange(n)
        self._obs_abs = np.concatenate([self.ref_pos[:n], self.ref_vel[:n]], axis=1)
        rel = [self.ref_pos[:n]] + [self.ref_pos[k + s] for s in self._lookahead_steps]
        rel.append(m.waypoints[self.next_wp])
        self._obs_rel = np.stack(rel, axis=1)  # (n, 5, 3)
        self._phase = self.times[:n] / m.duration
        self._ref_list = self.ref_pos[:n].tolist()  # Python floats for the per-step distance

    def reset(
        self, robot: RX150Robot, np_random: np.random.Generator, options: dict[str, Any]
    ) -> tuple[NDArray, NDArray]:
        if self._fixed is None:
            self.mission = random_mission(np_random)
            self._plan()  # a fixed mission was planned once, in __init__
        self._margin_low = (robot.joint_low + _LIMIT_MARGIN).tolist()
        self._margin_high = (robot.joint_high - _LIMIT_MARGIN).tolist()
        self.k = 0
        self.score = None
        start = solve_ik(self.mission.waypoints[0]).q
        noise = np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, 5)
        q0 = np.clip(start + noise, robot.joint_low, robot.joint_high)
        qpos = np.zeros(robot.model.nq)
        qpos[:5] = q0
        qpos[robot.finger_qpos_adr] = GRIPPER_HOME
        qpos[robot.finger_qpos_adr + 1] = -GRIPPER_HOME
        ctrl = np.append(q0, GRIPPER_HOME)
        self.joint_log[0] = q0
        return qpos, ctrl

    def observe(self, robot: RX150Robot, out: NDArray) -> None:
        k = min(self.k, self.num_steps)
        out[0:6] = self._obs_abs[k]
        out[6:21] = (self._obs_rel[k] - robot.ee_sensed).ravel()  # relative to what is sensed
        out[21] = self._phase[k]

    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        if self.k >= self.num_steps:
            raise RuntimeError("the mission is over (the episode was truncated): call reset()")
        self.k += 1
        k = self.k
        q = robot.data.qpos[:5]
        self.joint_log[k] = q
        ex, ey, ez = robot.ee
        rx, ry, rz = self._ref_list[k]
        dist = math.sqrt((ex - rx) ** 2 + (ey - ry) ** 2 + (ez - rz) ** 2)
        da = action - prev_action
        # Penalise only the part of each joint inside the margin next to its limits (scalar
        # math: five joints, on the hot path).
        into_margin = 0.0
        for v, lo, hi in zip(q.tolist(), self._margin_low, self._margin_high, strict=True):
            if v < lo:
                into_margin += lo - v
            elif v > hi:
                into_margin += v - hi
        waypoint = 0.0
        for i in self._wp_at_step.get(k, ()):
            wx, wy, wz = self.mission.waypoints[i]
            if math.dist((ex, ey, ez), (wx, wy, wz)) <= self.waypoint_tolerance:
                waypoint += self.w_waypoint
        terms = {
            "reward_tracking": -self.w_tracking * dist,
            "reward_precision": self.w_precision
            * math.exp(-((dist / self.waypoint_tolerance) ** 2)),
            "reward_smoothness": -self.w_smoothness * float(da @ da),
            "reward_joint_limit": -self.w_limit * into_margin / _LIMIT_MARGIN,
            "reward_waypoint": waypoint,
        }
        reward = sum(terms.values())
        truncated = k >= self.num_steps
        info: dict[str, Any] = {"tracking_error": dist, "time": k * self.dt, **terms}
        if truncated:
            self.score = score_episode(
                self.times[: k + 1], self.joint_log[: k + 1], self.mission, self.waypoint_tolerance
            )
            info["episode_score"] = self.score.to_dict()
            info["is_success"] = self.score.success
        return reward, False, truncated, info

    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        return {
            "mission": self.mission.name,
            "tracking_error": float(
                np.linalg.norm(np.array(robot.ee_position()) - self.ref_pos[0])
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
    0.037 m per finger); ``"delta"`` adds ``action * max_delta`` rad to the current targets.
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

    ``info["tracking_error"]`` (m) every step. On the final step ``info["episode_score"]``
    (``rms_error_m``, ``max_error_m``, ``waypoint_errors_m``, ``waypoints_reached``, ``lag_s``,
    ``success``...), computed by ``rx150_env.missions.scoring.score_episode`` from the logged joint
    angles through DH forward kinematics, and ``info["is_success"]``.

    ## Starting state
    The IK solution of waypoint 1 plus uniform noise of ``reset_noise_scale`` rad per joint, at
    rest, gripper at its home opening (0.0195 m).

    ``reset(options=...)`` accepts no option (None or ``{}``); an unknown key raises.

    ## Episode end
    Truncated when the mission plus ``settle_time`` has elapsed (550 steps for the seed
    mission). Terminated only by a physics error (``info["physics_error"]``). Registration sets
    ``max_episode_steps=3000`` (60 s); a mission that does not fit is refused at construction.

    ## Arguments
    | keyword | default | meaning |
    |---|---|---|
    | mission | ``"seed"`` | ``"seed"``, ``"random"`` (new mission per reset), YAML path, ``Mission`` |
    | settle_time | 1.0 | seconds after the last waypoint |
    | waypoint_tolerance | 0.005 | m |
    | tracking_weight, precision_weight, smoothness_weight, joint_limit_weight, waypoint_bonus | 10, 0.5, 0.1, 1, 5 | reward weights |
    | reset_noise_scale | 0.003 | rad |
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
                ),
            ),
            **kwargs,
        )

    @property
    def mission(self) -> Mission:
        """The mission of the current episode."""
        return self.task.mission
