"""``RX150Reach-v0``: bring the end effector to a random target and hold it there."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik, solve_ik_batch
from rx150_env.arm.kinematics import GRIPPER_HOME, NUM_ARM_JOINTS
from rx150_env.envs.env import RX150Env
from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.robot import COMMAND_LAYOUTS, ROBOT_STATE_LAYOUT, RX150Robot
from rx150_env.envs.tasks.base import (
    SCALAR,
    Ops,
    StepResult,
    Task,
    goal_distance,
    goal_observation_space,
)
from rx150_env.errors import ConfigError, Number, check_attributes, check_choice

__all__ = [
    "ReachConfig",
    "ReachTask",
    "RX150ReachEnv",
    "REACH_TASK_LAYOUT",
    "REACH_OBS_LAYOUT",
    "AZIMUTH_LAYOUT",
    "GOAL_BLOCKS",
    "sample_reach_targets",
    "TARGET_JOINT_LAYOUT",
    "reach_reward",
    "reach_distance_reward",
    "reach_kernel_reward",
    "write_reach_blocks",
]

#: The task's own observation blocks.
REACH_TASK_LAYOUT = ObsLayout(
    [
        ("target_pos", 3, "m", "target position"),
        ("target_minus_ee", 3, "m", "target minus end effector"),
    ]
)
#: The block ``target_azimuth=True`` appends to the task's blocks.
AZIMUTH_LAYOUT = ObsLayout(
    [("target_azimuth", 1, "rad", "target azimuth about the waist axis, atan2(y, x)")]
)
#: The blocks ``target_joint=True`` appends to the task's blocks (after the azimuth).
TARGET_JOINT_LAYOUT = ObsLayout(
    [
        (
            "target_joint",
            NUM_ARM_JOINTS,
            "rad",
            "IK solution of the target (the relative action's base)",
        ),
        (
            "target_joint_minus_joint",
            NUM_ARM_JOINTS,
            "rad",
            "IK solution of the target minus joint angles",
        ),
    ]
)
#: The full state observation in absolute mode (delta mode appends ``servo_target``).
REACH_OBS_LAYOUT = ROBOT_STATE_LAYOUT + REACH_TASK_LAYOUT + COMMAND_LAYOUTS["absolute"]
#: Blocks that goal mode moves out of ``observation`` into ``achieved_goal``/``desired_goal``.
GOAL_BLOCKS = ("ee_pos", "target_pos", "target_minus_ee")
REWARD_TYPES = ("dense", "sparse")
#: How targets spread over the annulus: uniform in its area, or in radius (more near the base).
TARGET_SAMPLINGS = ("area", "radius")
OBS_MODES = ("state", "goal")
_MAX_WEIGHT = 1e6  # reward weights above this are typos, and overflow float32 rewards
# Target region: away from the waist's +-180 degree seam, above the table, inside the reach.
_AZIMUTH_MAX = np.deg2rad(150.0)
_RADIUS = (0.10, 0.40)
_HEIGHT = (0.05, 0.40)


def sample_reach_targets(rng: np.random.Generator, n: int, sampling: str = "area") -> NDArray:
    """``n`` reachable targets (n, 3) in the target region, by rejection: uniform in it
    (``sampling="area"``), or uniform in radius (``"radius"``: as many draws per attempt, the
    inner edge, where the arm folds over its base, about twice as dense)."""
    out = np.empty((0, 3))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 8
        az = rng.uniform(-_AZIMUTH_MAX, _AZIMUTH_MAX, m)
        if sampling == "area":  # uniform in area of the annulus, not in radius
            r = np.sqrt(rng.uniform(_RADIUS[0] ** 2, _RADIUS[1] ** 2, m))
        else:
            r = rng.uniform(*_RADIUS, m)
        z = rng.uniform(*_HEIGHT, m)
        pts = np.stack([r * np.cos(az), r * np.sin(az), z], axis=1)
        out = np.concatenate([out, pts[solve_ik_batch(pts).success]])
    return out[:n]


def _check_target(value: Any) -> NDArray:
    """A reset option ``target``: a reachable (3,) point in metres."""
    try:
        target = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        target = np.full(1, np.nan)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ConfigError(f"reset option target must be 3 finite numbers (m); got {value!r}")
    if not solve_ik_batch(target[None]).success[0]:
        raise ConfigError(f"reset option target {target.tolist()} is out of the arm's reach")
    return target


@dataclass(frozen=True)
class ReachConfig:
    """The keywords of the Reach task (see ``RX150ReachEnv`` for each).

    Validated on construction (``check_choice``, ``check_number``); numbers are stored as plain
    Python floats.
    """

    reward_type: str = "dense"
    obs_mode: str = "state"
    distance_threshold: float = 0.005
    precision_bonus: float = 0.1
    smoothness_weight: float = 0.05
    reset_noise_scale: float = 0.05
    failure_penalty: float = 100.0
    target_azimuth: bool = False
    target_joint: bool = False
    kernel_weight: float = 0.0
    kernel_scale: float = 0.001
    target_sampling: str = "area"

    #: field -> its rule (the package's one config grammar, ``rx150_env.errors``)
    RANGES: ClassVar[dict[str, Number]] = {
        "distance_threshold": Number(0.0, 0.1, low_open=True, unit="m"),
        "precision_bonus": Number(0.0, _MAX_WEIGHT),
        "smoothness_weight": Number(0.0, _MAX_WEIGHT),
        "reset_noise_scale": Number(0.0, 0.5, unit="rad"),
        "failure_penalty": Number(0.0, _MAX_WEIGHT),
        "kernel_weight": Number(0.0, _MAX_WEIGHT),
        "kernel_scale": Number(0.0, 0.1, low_open=True, unit="m"),
    }

    def __post_init__(self) -> None:
        check_choice(self.reward_type, "reward_type", REWARD_TYPES)
        check_choice(self.obs_mode, "obs_mode", OBS_MODES)
        check_choice(self.target_sampling, "target_sampling", TARGET_SAMPLINGS)
        if not isinstance(self.target_azimuth, (bool, np.bool_)):
            raise ConfigError(f"target_azimuth must be True or False; got {self.target_azimuth!r}")
        object.__setattr__(self, "target_azimuth", bool(self.target_azimuth))
        if not isinstance(self.target_joint, (bool, np.bool_)):
            raise ConfigError(f"target_joint must be True or False; got {self.target_joint!r}")
        object.__setattr__(self, "target_joint", bool(self.target_joint))
        if self.target_joint and self.obs_mode == "goal":
            raise ConfigError(
                "target_joint must be False with obs_mode='goal' (the IK solution is a function "
                "of desired_goal, which HER relabels)"
            )
        if self.target_azimuth and self.obs_mode == "goal":
            # HER relabels desired_goal; an observation derived from the goal would go stale.
            raise ConfigError(
                "target_azimuth must be False with obs_mode='goal' (the azimuth is a function "
                "of desired_goal, which HER relabels)"
            )
        check_attributes(self, self.RANGES)


def reach_distance_reward(task: ReachTask, dist: Any) -> Any:
    """Reach's distance term for a distance, or an array of them (float64, equal values
    either way): sparse ``-[d > threshold]``, or dense ``-d`` plus two precision bonuses that
    sharpen the gradient where plain ``-d`` is nearly flat near the target."""
    thr = task.distance_threshold
    if task.reward_type == "sparse":
        return -1.0 * (dist > thr)
    return -dist + task.precision_bonus * (1.0 * (dist < 2 * thr) + (dist < thr))


def reach_kernel_reward(task: ReachTask, dist: Any) -> Any:
    """The kernel term ``kernel_weight * exp(-d / kernel_scale)`` (dense rewards only): a
    slope at the sub-millimetre scale, where ``-d`` changes by 0.001 a step per millimetre
    and the precision bonuses are flat inside 5 mm.

    ``np.exp`` for one world and for many alike (not ``Ops.exp``): one world's step, the
    batch's rows and HER's ``compute_reward`` then give the same bits for the same distance."""
    return task.w_kernel * np.exp(-dist / task.kernel_scale)


def reach_reward(task: ReachTask, dist: Any, da: NDArray, ops: Ops) -> tuple[Any, dict[str, Any]]:
    """Reach's step reward and info for one world (``SCALAR``: ``dist`` a float, ``da`` the
    (6,) action difference) or many (``ROWS``: (N,) distances, (N, 6) differences)."""
    reward_distance = reach_distance_reward(task, dist)
    smooth = -task.w_smoothness * ops.dot(da)
    info = {
        "distance": dist,
        "is_success": dist < task.distance_threshold,
        "reward_distance": reward_distance,
        "reward_smoothness": smooth,
    }
    reward = reward_distance + smooth
    if task.w_kernel > 0.0:  # only when enabled: the default infos keep their keys
        info["reward_kernel"] = kernel = reach_kernel_reward(task, dist)
        reward = reward + kernel
    return reward, info


def write_reach_blocks(
    task: ReachTask,
    out: NDArray,
    target: NDArray,
    ee_sensed: Any,
    azimuth: Any,
    q_target: NDArray | None,
    q_sensed: NDArray,
) -> None:
    """Write the task's observation blocks for one world (``out`` (size,), ``target`` (3,),
    ``ee_sensed`` three floats, ``azimuth`` a float, ``q_target`` and ``q_sensed`` (5,)) or
    rows (``out`` (n, size), (n, 3), (n, 3), (n,), (n, 5), (n, 5)): what the policy can know,
    the target relative to the end effector it senses."""
    out[..., 0:3] = target
    out[..., 3:6] = target - ee_sensed
    if task.target_azimuth:
        # The waist angle that faces the target, as an input: the absolute waist action is
        # then a linear function of it, where from the Cartesian target alone the policy
        # must learn a jump of ~300 degrees across the empty wedge behind the arm (targets
        # lie within +-150 degrees). What it buys is measured in the README (PPO, Reach).
        out[..., 6] = azimuth
    if task.target_joint:
        j = task.target_joint_at
        out[..., j : j + NUM_ARM_JOINTS] = q_target
        out[..., j + NUM_ARM_JOINTS : j + 2 * NUM_ARM_JOINTS] = q_target - q_sensed


class ReachTask(Task):
    """Reach a target; see ``RX150ReachEnv``.

    Args:
        config: The task's settings; defaults when None.
    """

    obs_layout = REACH_TASK_LAYOUT
    reset_options = ("target",)
    supports_relative = True

    def __init__(self, config: ReachConfig | None = None) -> None:
        cfg = ReachConfig() if config is None else config
        if not isinstance(cfg, ReachConfig):
            raise ConfigError(f"config must be a ReachConfig; got {config!r}")
        self.config = cfg
        self.reward_type = cfg.reward_type
        self.obs_mode = cfg.obs_mode
        self.distance_threshold = cfg.distance_threshold
        self.precision_bonus = cfg.precision_bonus
        self.w_smoothness = cfg.smoothness_weight
        self.reset_noise_scale = cfg.reset_noise_scale
        self.failure_penalty = cfg.failure_penalty
        # The kernel is a dense-reward term: a sparse reward stays -[d > thr].
        self.w_kernel = cfg.kernel_weight if cfg.reward_type == "dense" else 0.0
        self.kernel_scale = cfg.kernel_scale
        self.target_sampling = cfg.target_sampling
        self.target_azimuth = cfg.target_azimuth
        if cfg.target_azimuth:
            self.obs_layout = REACH_TASK_LAYOUT + AZIMUTH_LAYOUT
        self.target_joint = cfg.target_joint
        if cfg.target_joint:
            self.obs_layout = self.obs_layout + TARGET_JOINT_LAYOUT
        self.target_joint_at = 7 if cfg.target_azimuth else 6  # where the target_joint blocks start
        self._relative = False
        self.target = np.array([0.25, 0.0, 0.2])
        self.target32 = self.target.astype(np.float32)
        self.azimuth = math.atan2(self.target[1], self.target[0])
        self.q_target = solve_ik(self.target).q
        self.goal_layout: ObsLayout | None = None
        self._achieved = np.zeros(3, dtype=np.float32)

    def bind(self, robot: RX150Robot) -> None:
        if robot.action_mode == "relative" and self.obs_mode == "goal":
            raise ConfigError("action_mode='relative' needs obs_mode='state' (HER relabels goals)")
        self._relative = robot.action_mode == "relative"

    def observation_space(self, layout: ObsLayout) -> spaces.Space:
        if self.obs_mode == "state":
            return super().observation_space(layout)
        # "observation" is the state vector without the GOAL_BLOCKS.
        self.goal_layout, self._keep, space = goal_observation_space(layout, GOAL_BLOCKS)
        self._ee, self._goal = layout["ee_pos"], layout["target_pos"]
        return space

    def format_observation(self, flat: NDArray, layout: ObsLayout) -> Any:
        if self.obs_mode == "state":
            return flat.copy()
        return {
            "observation": flat[self._keep],
            "achieved_goal": self._achieved.copy(),
            "desired_goal": flat[self._goal].copy(),
        }

    def reset(
        self, robot: RX150Robot, np_random: np.random.Generator, options: dict[str, Any]
    ) -> tuple[NDArray, NDArray]:
        # The target is drawn even when options give one, so the start noise (and every later
        # draw) is the same with and without the option.
        target = sample_reach_targets(np_random, 1, self.target_sampling)[0]
        if "target" in options:
            target = _check_target(options["target"])
        self.target = target
        self.target32 = self.target.astype(np.float32)
        self.azimuth = math.atan2(target[1], target[0])
        if self.target_joint or self._relative:  # deterministic: no draw
            self.q_target = solve_ik(target).q
            if self._relative:
                robot.relative_base[:NUM_ARM_JOINTS] = self.q_target
                robot.relative_base[NUM_ARM_JOINTS] = GRIPPER_HOME  # the gripper's target
        qpos, _ = robot.keyframe("home")
        noise = np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, NUM_ARM_JOINTS)
        qpos[:NUM_ARM_JOINTS] = np.clip(
            qpos[:NUM_ARM_JOINTS] + noise, robot.joint_low, robot.joint_high
        )
        qpos[robot.finger_qpos_adr : robot.finger_qpos_adr + 2] = (GRIPPER_HOME, -GRIPPER_HOME)
        return qpos, np.append(qpos[:NUM_ARM_JOINTS], GRIPPER_HOME)

    def observe(self, robot: RX150Robot, out: NDArray) -> None:
        write_reach_blocks(
            self, out, self.target, robot.ee_sensed, self.azimuth, self.q_target, robot.q_sensed
        )
        # HER recomputes rewards from the achieved goal, so it is the true end effector (the
        # reward's), which only differs from the sensed one under randomisation.
        self._achieved = np.asarray(robot.ee, dtype=np.float32)

    def compute_reward(self, achieved_goal: NDArray, desired_goal: NDArray, info: Any) -> NDArray:
        """Vectorised reward for HER: distance terms of the goals plus the logged smoothness."""
        d = goal_distance(np.asarray(achieved_goal), np.asarray(desired_goal))
        if isinstance(info, dict):
            smooth = info.get("reward_smoothness", 0.0)
        else:
            smooth = np.array([i.get("reward_smoothness", 0.0) for i in np.ravel(info)]).reshape(
                np.shape(d)
            )
        reward = reach_distance_reward(self, d) + smooth
        if self.w_kernel > 0.0:
            reward = reward + reach_kernel_reward(self, d)
        return reward

    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        # The distance between the float32 goals exactly as the observation reports them
        # (goal_distance): compute_reward on the observation equals the step reward bit for bit.
        dist = float(goal_distance(np.asarray(robot.ee, dtype=np.float32), self.target32))
        reward, info = reach_reward(self, dist, action - prev_action, SCALAR)
        return reward, False, False, info

    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        dist = float(np.linalg.norm(np.array(robot.ee_position()) - self.target))
        return {"distance": dist, "is_success": dist < self.distance_threshold}

    def on_failure(self, robot: RX150Robot) -> tuple[float, dict[str, Any]]:
        # The distance of the recovered (last finite) state: every final step carries the
        # keys a Monitor(info_keywords=("is_success", "distance")) reads.
        reward, info = super().on_failure(robot)
        return reward, {**info, "distance": self.reset_info(robot)["distance"]}

    def markers(self) -> list[dict[str, Any]]:
        import mujoco

        return [
            {
                "pos": self.target,
                "size": np.full(3, 0.01),
                "rgba": np.array([0.1, 0.8, 0.2, 0.7]),
                "type": mujoco.mjtGeom.mjGEOM_SPHERE,
                "label": "",
            }
        ]


class RX150ReachEnv(RX150Env):
    """Bring the RX150's end effector to a random target and keep it there.

    ## Action space
    As ``RX150Waypoints-v0``: ``Box(-1, 1, (6,), float32)`` joint-position targets.

    ## Observation space
    ``obs_mode="state"``: ``Box(-OBS_LIMIT, OBS_LIMIT, (26,), float32)`` (``OBS_LIMIT`` is the
    largest finite float32: unbounded in practice, but finite so that checkers do not warn)

    (32 entries in delta mode). Slice it by name: ``obs[env.unwrapped.obs_layout["target_pos"]]``.

    | index | name | meaning | unit |
    |---|---|---|---|
    | 0-4 | joint_pos | joint angles: waist, shoulder, elbow, wrist_angle, wrist_rotate | rad |
    | 5-9 | joint_vel | joint velocities | rad/s |
    | 10 | gripper_pos | left finger position | m |
    | 11-13 | ee_pos | end-effector (ee_gripper) position, DH FK | m |
    | 14-16 | target_pos | target position | m |
    | 17-19 | target_minus_ee | target minus end effector | m |
    | 20-25 | prev_action | previous action | - |
    | 26-31 | servo_target | delta mode only: the current servo targets, normalised | - |

    ``target_azimuth=True`` inserts one entry after ``target_minus_ee``: ``target_azimuth``,
    the target's azimuth ``atan2(y, x)`` about the waist axis (rad), so 27 entries (33 in delta
    mode) with ``prev_action`` at 21-26: the waist angle that faces the target is then an input,
    not a function with a jump behind the arm that the policy must learn (``ReachTask.observe``).

    ``obs_mode="goal"``: ``Dict(observation=(17,) [the state vector without ee_pos, target_pos
    and target_minus_ee; 23 in delta mode; its layout is ``env.unwrapped.task.goal_layout``],
    achieved_goal=(3,) ee position, desired_goal=(3,) target)``, with a vectorised
    ``compute_reward(achieved_goal, desired_goal, info)`` for HER.

    ## Rewards (``info["reward_<name>"]``)
    | term | dense | sparse |
    |---|---|---|
    | distance | ``-d + precision_bonus * ([d < 2 thr] + [d < thr])`` | ``-[d > thr]`` |
    | smoothness | ``-smoothness_weight * |a - a_prev|^2`` | same |
    | kernel | ``kernel_weight * exp(-d / kernel_scale)``: a slope below a millimetre (only with ``kernel_weight > 0``) | none |
    | failure | ``-failure_penalty`` on a step whose physics diverged (the episode ends; no other term) | same |

    d is the distance (m) from ee_gripper to the target, thr = ``distance_threshold`` (5 mm).
    ``info["is_success"]``: d < thr (SB3 reads it on the final step); ``info["distance"]``.

    ## Starting state
    The ``home`` keyframe plus uniform noise of ``reset_noise_scale`` rad per arm joint.
    Targets are uniform in a region 0.10-0.40 m from the waist axis, 0.05-0.40 m high, within
    +-150 degrees of azimuth (clear of the waist's +-180 degree seam), and reachable.
    ``target_sampling="radius"`` draws the radius uniformly instead of the area: for
    training, twice the targets near the base, where the arm folds; evaluate with the default.

    ``reset(options={"target": xyz})`` puts the target at ``xyz`` (m, reachable) instead of
    drawing it; no other option is accepted.

    ## Episode end
    Never terminates except on a physics error (``info["physics_error"]``); truncated after
    ``max_episode_steps=100`` (2 s) by registration.

    ## Arguments
    | keyword | default |
    |---|---|
    | reward_type | ``"dense"`` (or ``"sparse"``) |
    | obs_mode | ``"state"`` (or ``"goal"``) |
    | distance_threshold | 0.005 m |
    | precision_bonus, smoothness_weight | 0.1, 0.05 |
    | reset_noise_scale | 0.05 rad |
    | failure_penalty | 100 (as being 1 m off for a whole 100-step episode) |
    | target_azimuth | ``False`` (``True``: observe the target's azimuth, see above) |
    | target_joint | ``False`` (``True``: observe ``target_joint``, the IK solution of the target, and ``target_joint_minus_joint``, 10 entries after the azimuth) |
    | kernel_weight, kernel_scale | 0, 0.001 m (the kernel reward term; off by default) |
    | target_sampling | ``"area"`` (or ``"radius"``, see Starting state) |
    | action_mode, max_delta, xml_file, frame_skip, default_camera_config, render_mode, width, height, camera_name, randomize, servo_profile, model_params | as ``RX150Waypoints-v0`` |

    ``action_mode="relative"`` commands ``q_target + action * max_delta`` (rad; the gripper
    around its home opening): a correction around the target's IK solution, so a zero action
    drives the servos to it.

    ## Version history
    * v0: initial release. Since the foundation refactor: a physics error pays
      ``-failure_penalty`` (was 0); delta mode observes the servo targets.
      ``randomize`` and ``servo_profile`` keywords (off by default: unchanged episodes).
      ``target_azimuth`` keyword (off by default: unchanged spaces). ``target_joint`` and
      ``action_mode="relative"`` (off by default). ``kernel_weight``/``kernel_scale`` (off
      by default: unchanged rewards). ``target_sampling`` (``"area"`` by default: unchanged
      targets).
    """

    def __init__(
        self,
        reward_type: str = "dense",
        obs_mode: str = "state",
        distance_threshold: float = 0.005,
        precision_bonus: float = 0.1,
        smoothness_weight: float = 0.05,
        reset_noise_scale: float = 0.05,
        failure_penalty: float = 100.0,
        target_azimuth: bool = False,
        target_joint: bool = False,
        kernel_weight: float = 0.0,
        kernel_scale: float = 0.001,
        target_sampling: str = "area",
        **kwargs: Any,
    ) -> None:
        """Task keywords as in the table above; ``kwargs`` are the robot and rendering
        keywords of ``RX150Env`` (``action_mode``, ``max_delta``, ``xml_file``, ``frame_skip``,
        ``default_camera_config``, ``render_mode``, ``width``, ``height``, ``camera_name``,
        ``randomize``, ``servo_profile``)."""
        super().__init__(
            ReachTask(
                ReachConfig(
                    reward_type=reward_type,
                    obs_mode=obs_mode,
                    distance_threshold=distance_threshold,
                    precision_bonus=precision_bonus,
                    smoothness_weight=smoothness_weight,
                    reset_noise_scale=reset_noise_scale,
                    failure_penalty=failure_penalty,
                    target_azimuth=target_azimuth,
                    target_joint=target_joint,
                    kernel_weight=kernel_weight,
                    kernel_scale=kernel_scale,
                    target_sampling=target_sampling,
                )
            ),
            **kwargs,
        )
        if obs_mode == "goal":
            # Defined only here: SB3's check_env treats any env with compute_reward as a GoalEnv.
            self.compute_reward = self.task.compute_reward

    @property
    def target(self) -> NDArray:
        """The current target position (m)."""
        return self.task.target
