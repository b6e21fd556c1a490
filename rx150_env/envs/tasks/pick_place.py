"""``RX150PickPlace-v0``: pick a cube off the desk and bring it to a target, on the table or in
the air (FetchPickAndPlace for the RX150)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.arm.grasp import sample_object_pose, sample_target
from rx150_env.arm.kinematics import GRIPPER_HOME, NUM_ARM_JOINTS
from rx150_env.envs.env import RX150Env
from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.limits import PICK_PLACE_MAX_EPISODE_STEPS
from rx150_env.envs.robot import RX150Robot
from rx150_env.envs.tasks.base import StepResult, Task, goal_distance, goal_observation_space
from rx150_env.errors import ConfigError, Number, check_attributes, check_choice
from rx150_env.sim.table_scene import DEFAULT_CUBE_XY, place_cube

__all__ = [
    "distance_reward",
    "goal_distance",
    "PickPlaceConfig",
    "PickPlaceTask",
    "RX150PickPlaceEnv",
    "PICK_PLACE_TASK_LAYOUT",
    "PICK_PLACE_FRAME_SKIP",
    "PICK_PLACE_CAMERA",
    "PICK_PLACE_MAX_EPISODE_STEPS",
    "write_pick_place_blocks",
]

#: The task's own observation blocks (the robot's state blocks come first, prev_action last).
PICK_PLACE_TASK_LAYOUT = ObsLayout(
    [
        ("object_pos", 3, "m", "cube centre"),
        ("object_quat", 4, "-", "cube orientation, unit quaternion w x y z"),
        ("object_linvel", 3, "m/s", "cube linear velocity (world frame)"),
        ("object_angvel", 3, "rad/s", "cube angular velocity (cube frame)"),
        ("object_minus_ee", 3, "m", "cube centre minus end effector"),
        ("target_pos", 3, "m", "target for the cube centre"),
    ]
)
#: ``desired_goal``: not part of ``observation`` (the goal is given separately, as in Fetch).
GOAL_BLOCKS = ("target_pos",)
REWARD_TYPES = ("sparse", "dense")
#: The table scene steps at 1 ms (see assets/README.md): 20 physics steps per 50 Hz control.
PICK_PLACE_FRAME_SKIP = 20
#: The default view: closer than the other envs', on the desk in front of the arm.
PICK_PLACE_CAMERA: dict[str, Any] = {
    "distance": 0.75,
    "azimuth": 150.0,
    "elevation": -30.0,
    "lookat": np.array([0.15, 0.0, 0.05]),
}
_MAX_WEIGHT = 1e6
# The task's blocks over the last axis (prebuilt: no lookup on the hot path).
_OBJECT_POS, _OBJECT_QUAT, _OBJECT_LINVEL, _OBJECT_ANGVEL, _OBJECT_MINUS_EE, _TARGET_POS = (
    (..., PICK_PLACE_TASK_LAYOUT[name]) for name in PICK_PLACE_TASK_LAYOUT.names
)


def write_pick_place_blocks(
    out: NDArray, qpos: NDArray, qvel: NDArray, qadr: int, vadr: int, ee: Any, target: NDArray
) -> None:
    """Write the task's observation blocks for one world (``out`` (size,), ``qpos`` (nq,),
    ``qvel`` (nv,), ``ee`` three floats, ``target`` (3,)) or rows ((n, size), (n, nq), (n, nv),
    (n, 3), (n, 3)); ``qadr``/``vadr``: the cube's free joint in qpos/qvel. The cube is read
    from qpos/qvel, not xpos: after mj_step, body positions are those of the step's start."""
    a, v = qadr, vadr
    out[_OBJECT_POS] = qpos[..., a : a + 3]
    out[_OBJECT_QUAT] = qpos[..., a + 3 : a + 7]
    out[_OBJECT_LINVEL] = qvel[..., v : v + 3]
    out[_OBJECT_ANGVEL] = qvel[..., v + 3 : v + 6]
    out[_OBJECT_MINUS_EE] = qpos[..., a : a + 3] - ee
    out[_TARGET_POS] = target


def distance_reward(dist: NDArray, reward_type: str, threshold: float) -> NDArray:
    """The task's reward for distances ``dist`` (any shape): sparse ``-[d > threshold]`` or
    dense ``-d``. One formula for the step, the batched worlds and ``compute_reward``."""
    d = np.asarray(dist, dtype=np.float64)
    if reward_type == "sparse":
        return -(d > threshold).astype(np.float64)
    return -d


@dataclass(frozen=True)
class PickPlaceConfig:
    """The keywords of the PickPlace task (see ``RX150PickPlaceEnv`` for each)."""

    reward_type: str = "sparse"
    distance_threshold: float = 0.02
    air_probability: float = 0.5
    max_target_height: float = 0.15
    object_size: float = 0.03
    reset_noise_scale: float = 0.05
    failure_penalty: float = 150.0

    #: field -> its rule (the package's one config grammar, ``rx150_env.errors``)
    RANGES: ClassVar[dict[str, Number]] = {
        "distance_threshold": Number(0.0, 0.1, low_open=True, unit="m"),
        "air_probability": Number(0.0, 1.0),
        "max_target_height": Number(0.0, 0.25, unit="m"),
        "object_size": Number(0.02, 0.04, unit="m"),
        "reset_noise_scale": Number(0.0, 0.5, unit="rad"),
        "failure_penalty": Number(0.0, _MAX_WEIGHT),
    }

    def __post_init__(self) -> None:
        check_choice(self.reward_type, "reward_type", REWARD_TYPES)
        check_attributes(self, self.RANGES)


class PickPlaceTask(Task):
    """Pick the cube and bring its centre to the target; see ``RX150PickPlaceEnv``."""

    scene = "scene_table"
    obs_layout = PICK_PLACE_TASK_LAYOUT

    def __init__(self, config: PickPlaceConfig | None = None) -> None:
        cfg = PickPlaceConfig() if config is None else config
        if not isinstance(cfg, PickPlaceConfig):
            raise ConfigError(f"config must be a PickPlaceConfig; got {config!r}")
        self.config = cfg
        self.reward_type = cfg.reward_type
        self.distance_threshold = cfg.distance_threshold
        self.failure_penalty = cfg.failure_penalty
        self.half = 0.5 * cfg.object_size
        self.target = np.array([0.2, 0.0, self.half])
        self._target32 = self.target.astype(np.float32)
        self.goal_layout: ObsLayout | None = None

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        """Resize the scene's cube to ``object_size`` (its mass follows from its density)."""
        place_cube(spec, DEFAULT_CUBE_XY, self.config.object_size)

    def bind(self, robot: RX150Robot) -> None:
        m = robot.model
        joint = m.joint("cube0_joint").id
        self._qadr = int(m.jnt_qposadr[joint])
        self._vadr = int(m.jnt_dofadr[joint])
        self._mocap = int(m.body_mocapid[m.body("target").id])

    def observation_space(self, layout: ObsLayout) -> spaces.Space:
        self.goal_layout, self._keep, space = goal_observation_space(layout, GOAL_BLOCKS)
        self._achieved, self._desired = layout["object_pos"], layout["target_pos"]
        return space

    def format_observation(self, flat: NDArray, layout: ObsLayout) -> Any:
        return {
            "observation": flat[self._keep],
            "achieved_goal": flat[self._achieved].copy(),
            "desired_goal": flat[self._desired].copy(),
        }

    def reset(
        self, robot: RX150Robot, np_random: np.random.Generator, options: dict[str, Any]
    ) -> tuple[NDArray, NDArray]:
        cfg = self.config
        qpos, _ = robot.keyframe("home")
        noise = np_random.uniform(-cfg.reset_noise_scale, cfg.reset_noise_scale, NUM_ARM_JOINTS)
        qpos[:NUM_ARM_JOINTS] = np.clip(
            qpos[:NUM_ARM_JOINTS] + noise, robot.joint_low, robot.joint_high
        )
        qpos[robot.finger_qpos_adr : robot.finger_qpos_adr + 2] = (GRIPPER_HOME, -GRIPPER_HOME)
        pos, yaw = sample_object_pose(np_random, self.half)
        a = self._qadr
        qpos[a : a + 3] = pos
        qpos[a + 3 : a + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self.target = sample_target(
            np_random,
            pos,
            self.half,
            air_probability=cfg.air_probability,
            max_height=cfg.max_target_height,
        )
        self._target32 = self.target.astype(np.float32)
        return qpos, np.append(qpos[:NUM_ARM_JOINTS], GRIPPER_HOME)

    def observe(self, robot: RX150Robot, out: NDArray) -> None:
        d = robot.data
        write_pick_place_blocks(out, d.qpos, d.qvel, self._qadr, self._vadr, robot.ee, self.target)

    @property
    def target32(self) -> NDArray:
        """The target as the observation reports it (float32): rewards are measured to it."""
        return self._target32

    @property
    def object_qpos_adr(self) -> int:
        """Address of the cube's free joint in ``qpos`` (position, then quaternion)."""
        return self._qadr

    @property
    def object_dof_adr(self) -> int:
        """Address of the cube's free joint in ``qvel`` (linear, then angular velocity)."""
        return self._vadr

    @property
    def target_mocap(self) -> int:
        """Mocap index of the target marker."""
        return self._mocap

    def _object32(self, robot: RX150Robot) -> NDArray:
        return robot.data.qpos[self._qadr : self._qadr + 3].astype(np.float32)

    def compute_reward(self, achieved_goal: NDArray, desired_goal: NDArray, info: Any) -> NDArray:
        """Vectorised reward for HER (the step reward equals it bit for bit)."""
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return distance_reward(d, self.reward_type, self.distance_threshold)

    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        # Between the float32 goals exactly as the observation reports them (HER relabelling).
        dist = float(goal_distance(self._object32(robot), self._target32))
        reward = float(distance_reward(dist, self.reward_type, self.distance_threshold))
        info = {"distance": dist, "is_success": dist < self.distance_threshold}
        return reward, False, False, info

    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        d = robot.data
        d.mocap_pos[self._mocap] = self.target  # the marker site, for rendering
        mujoco.mj_kinematics(robot.model, d)
        dist = float(goal_distance(self._object32(robot), self._target32))
        return {"distance": dist, "is_success": dist < self.distance_threshold}

    def markers(self) -> list[dict[str, Any]]:
        return []  # the scene's target site is the marker

    def on_failure(self, robot: RX150Robot) -> tuple[float, dict[str, Any]]:
        robot.data.mocap_pos[self._mocap] = self.target  # the recovery reset the marker
        reward, info = super().on_failure(robot)
        return reward, {**info, "distance": math.nan}


class RX150PickPlaceEnv(RX150Env):
    """Pick the cube off the desk and hold its centre at a target (FetchPickAndPlace style).

    ## Scene
    ``assets/scene_table.xml``: the arm on a desk whose top is the base frame's z = 0, a cube
    (``object_size``, ABS), a target marker. 1 ms physics steps, ``frame_skip`` 20 (50 Hz).

    ## Action space
    As the other RX150 envs: ``Box(-1, 1, (6,), float32)``: joint-position targets for waist,
    shoulder, elbow, wrist_angle, wrist_rotate and the gripper (``action_mode`` absolute or
    delta). The gripper channel's -1 closes the fingers (0.015 m), +1 opens them (0.037 m).

    ## Observation space
    ``Dict(observation, achieved_goal, desired_goal)`` (float32). ``observation`` is the state
    vector without ``target_pos``; slice it by name with ``env.unwrapped.task.goal_layout``:

    | name | size | meaning | unit |
    |---|---|---|---|
    | joint_pos | 5 | joint angles | rad |
    | joint_vel | 5 | joint velocities | rad/s |
    | gripper_pos | 1 | left finger position | m |
    | ee_pos | 3 | end effector (ee_gripper), DH FK | m |
    | object_pos | 3 | cube centre | m |
    | object_quat | 4 | cube orientation (w, x, y, z) | - |
    | object_linvel | 3 | cube velocity (world frame) | m/s |
    | object_angvel | 3 | cube angular velocity (cube frame) | rad/s |
    | object_minus_ee | 3 | cube centre minus end effector | m |
    | prev_action | 6 | previous action | - |
    | servo_target | 6 | delta mode only: current servo targets, normalised | - |

    ``achieved_goal`` is the cube centre, ``desired_goal`` the target (3 each). Object values
    are read from ``qpos``/``qvel`` after the step, so they are current (MuJoCo's body
    positions after ``mj_step`` are those of the step's start).

    ## Rewards
    ``reward_type="sparse"`` (default): ``-[d > distance_threshold]``; ``"dense"``: ``-d``,
    with d the distance (m) from the cube centre to the target. ``compute_reward(achieved,
    desired, info)`` is vectorised (HER) and equals the step reward. A step whose physics
    diverged pays ``-failure_penalty`` and ends the episode. ``info["is_success"]``: d < 2 cm
    (``distance_threshold``); ``info["distance"]``.

    ## Starting state
    The ``home`` keyframe plus uniform noise of ``reset_noise_scale`` rad per arm joint, the
    gripper at its home opening. The cube lies on the desk 0.13-0.28 m from the waist axis,
    within +-90 degrees of azimuth, with a uniform yaw. The target is drawn in the same
    region, on the desk or (probability ``air_probability``) up to ``max_target_height``
    above it, at least 5 cm from the cube.

    ## Episode end
    Never terminates except on a physics error; truncated after 150 steps (3 s).

    ## Arguments
    | keyword | default |
    |---|---|
    | reward_type | ``"sparse"`` (or ``"dense"``) |
    | distance_threshold | 0.02 m |
    | air_probability | 0.5 |
    | max_target_height | 0.15 m |
    | object_size | 0.03 m (0.02-0.04) |
    | reset_noise_scale | 0.05 rad |
    | failure_penalty | 150 (every step of an episode failed) |
    | frame_skip | 20 (50 Hz on the 1 ms table scene) |
    | action_mode, max_delta, default_camera_config, render_mode, width, height, camera_name | as ``RX150Reach-v0`` |

    ## Version history
    * v0: initial release.
    """

    def __init__(
        self,
        reward_type: str = "sparse",
        distance_threshold: float = 0.02,
        air_probability: float = 0.5,
        max_target_height: float = 0.15,
        object_size: float = 0.03,
        reset_noise_scale: float = 0.05,
        failure_penalty: float = 150.0,
        frame_skip: int = PICK_PLACE_FRAME_SKIP,
        **kwargs: Any,
    ) -> None:
        """Task keywords as in the table above; ``kwargs`` are the robot and rendering
        keywords of ``RX150Env``."""
        kwargs.setdefault("default_camera_config", PICK_PLACE_CAMERA)
        super().__init__(
            PickPlaceTask(
                PickPlaceConfig(
                    reward_type=reward_type,
                    distance_threshold=distance_threshold,
                    air_probability=air_probability,
                    max_target_height=max_target_height,
                    object_size=object_size,
                    reset_noise_scale=reset_noise_scale,
                    failure_penalty=failure_penalty,
                )
            ),
            frame_skip=frame_skip,
            **kwargs,
        )
        self.compute_reward = self.task.compute_reward

    @property
    def target(self) -> NDArray:
        """The current target of the cube centre (m)."""
        return self.task.target
