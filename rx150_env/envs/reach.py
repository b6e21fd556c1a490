"""``RX150Reach-v0``: bring the end effector to a random target and hold it there."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.envs.robot import RX150Robot
from rx150_env.envs.rx150_env import RX150Env
from rx150_env.envs.task import OBS_LIMIT, StepResult, Task
from rx150_env.ik import solve_ik_batch
from rx150_env.kinematics import GRIPPER_HOME

__all__ = ["ReachTask", "RX150ReachEnv", "REACH_OBS_LAYOUT", "sample_reach_targets"]

REACH_OBS_LAYOUT: tuple[tuple[str, int, str], ...] = (
    ("joint_pos", 5, "rad"),
    ("joint_vel", 5, "rad/s"),
    ("gripper_pos", 1, "m"),
    ("ee_pos", 3, "m"),
    ("target_pos", 3, "m"),
    ("target_minus_ee", 3, "m"),
    ("prev_action", 6, "-"),
)
REWARD_TYPES = ("dense", "sparse")
OBS_MODES = ("state", "goal")
# Target region: away from the waist's +-180 degree seam, above the table, inside the reach.
_AZIMUTH_MAX = np.deg2rad(150.0)
_RADIUS = (0.10, 0.40)
_HEIGHT = (0.05, 0.40)


def sample_reach_targets(rng: np.random.Generator, n: int) -> NDArray:
    """``n`` reachable targets (n, 3), uniform in the target region, by rejection."""
    out = np.empty((0, 3))
    while out.shape[0] < n:
        m = 2 * (n - out.shape[0]) + 8
        az = rng.uniform(-_AZIMUTH_MAX, _AZIMUTH_MAX, m)
        # Uniform in area of the annulus, not in radius.
        r = np.sqrt(rng.uniform(_RADIUS[0] ** 2, _RADIUS[1] ** 2, m))
        z = rng.uniform(*_HEIGHT, m)
        pts = np.stack([r * np.cos(az), r * np.sin(az), z], axis=1)
        out = np.concatenate([out, pts[solve_ik_batch(pts).success]])
    return out[:n]


class ReachTask(Task):
    """Reach a target; see ``RX150ReachEnv``."""

    def __init__(
        self,
        reward_type: str = "dense",
        obs_mode: str = "state",
        distance_threshold: float = 0.005,
        precision_bonus: float = 0.1,
        smoothness_weight: float = 0.05,
        reset_noise_scale: float = 0.05,
    ) -> None:
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {REWARD_TYPES}; got {reward_type!r}")
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {OBS_MODES}; got {obs_mode!r}")
        if not (isinstance(distance_threshold, (int, float)) and 0 < distance_threshold <= 0.1):
            raise ValueError(
                f"distance_threshold must be in (0, 0.1] m; got {distance_threshold!r}"
            )
        for name, v in (
            ("precision_bonus", precision_bonus),
            ("smoothness_weight", smoothness_weight),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0; got {v!r}")
        if not (isinstance(reset_noise_scale, (int, float)) and 0 <= reset_noise_scale <= 0.5):
            raise ValueError(
                f"reset_noise_scale must be in [0, 0.5] rad; got {reset_noise_scale!r}"
            )
        self.reward_type = reward_type
        self.obs_mode = obs_mode
        self.distance_threshold = float(distance_threshold)
        self.precision_bonus = float(precision_bonus)
        self.w_smoothness = float(smoothness_weight)
        self.reset_noise_scale = float(reset_noise_scale)
        size = sum(n for _, n, _ in REACH_OBS_LAYOUT)
        if obs_mode == "state":
            self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (size,), np.float32)
        else:
            goal = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (3,), np.float32)
            # "observation" is indices 0-10 and 20-25 of the state vector: it leaves out the 9
            # entries ee_pos, target_pos and target_minus_ee.
            self.observation_space = spaces.Dict(
                {
                    "observation": spaces.Box(-OBS_LIMIT, OBS_LIMIT, (size - 9,), np.float32),
                    "achieved_goal": goal,
                    "desired_goal": goal,
                }
            )
        self._obs = np.zeros(size, dtype=np.float32)
        self.target = np.array([0.25, 0.0, 0.2])
        self._target32 = self.target.astype(np.float32)

    def reset(self, robot: RX150Robot, np_random: np.random.Generator) -> tuple[NDArray, NDArray]:
        self.target = sample_reach_targets(np_random, 1)[0]
        self._target32 = self.target.astype(np.float32)
        qpos, _ = robot.keyframe("home")
        noise = np_random.uniform(-self.reset_noise_scale, self.reset_noise_scale, 5)
        qpos[:5] = np.clip(qpos[:5] + noise, robot.joint_low, robot.joint_high)
        qpos[robot.finger_qpos_adr : robot.finger_qpos_adr + 2] = (GRIPPER_HOME, -GRIPPER_HOME)
        return qpos, np.append(qpos[:5], GRIPPER_HOME)

    def observe(self, robot: RX150Robot, action: NDArray) -> NDArray | dict[str, NDArray]:
        o = self._obs
        d = robot.data
        ee = robot.ee
        o[0:5] = d.qpos[:5]
        o[5:10] = d.qvel[:5]
        o[10] = d.qpos[robot.finger_qpos_adr]
        o[11:14] = ee
        o[14:17] = self.target
        o[17:20] = self.target - ee
        o[20:26] = action
        if self.obs_mode == "state":
            return o.copy()
        return {
            "observation": np.concatenate([o[0:11], o[20:26]]),
            "achieved_goal": o[11:14].copy(),
            "desired_goal": o[14:17].copy(),
        }

    def _distance_reward(self, d: NDArray | float) -> NDArray | float:
        """Distance term for a distance or an array of them (float64; equal values either way,
        so the step reward and ``compute_reward`` agree bit for bit)."""
        d = np.asarray(d, dtype=np.float64)
        thr = self.distance_threshold
        if self.reward_type == "sparse":
            return -(d > thr).astype(np.float64)
        # Two bonuses sharpen the gradient where plain -d is nearly flat near the target.
        return -d + self.precision_bonus * ((d < 2 * thr).astype(np.float64) + (d < thr))

    def compute_reward(self, achieved_goal: NDArray, desired_goal: NDArray, info: Any) -> NDArray:
        """Vectorised reward for HER: distance terms of the goals plus the logged smoothness."""
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        if isinstance(info, dict):
            smooth = info.get("reward_smoothness", 0.0)
        else:
            smooth = np.array([i.get("reward_smoothness", 0.0) for i in np.ravel(info)]).reshape(
                np.shape(d)
            )
        return self._distance_reward(d) + smooth

    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        # The distance is taken between the float32 goals exactly as the observation reports
        # them, so that compute_reward(obs["achieved_goal"], obs["desired_goal"], info) equals
        # the step reward bit for bit (SB3's check_env and HER relabelling rely on it).
        ee = np.asarray(robot.ee, dtype=np.float32)
        dist = float(np.linalg.norm(ee - self._target32, axis=-1))
        da = action - prev_action
        smooth = -self.w_smoothness * float(da @ da)
        thr = self.distance_threshold
        if self.reward_type == "sparse":
            reward_distance = -float(dist > thr)
        else:  # the scalar form of _distance_reward: the same float64 operations
            reward_distance = -dist + self.precision_bonus * (float(dist < 2 * thr) + (dist < thr))
        info = {
            "distance": dist,
            "is_success": dist < thr,
            "reward_distance": reward_distance,
            "reward_smoothness": smooth,
        }
        return reward_distance + smooth, False, False, info

    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        dist = float(np.linalg.norm(np.array(robot.ee_position()) - self.target))
        return {"distance": dist, "is_success": dist < self.distance_threshold}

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

    | index | meaning | unit |
    |---|---|---|
    | 0-4 | joint angles: waist, shoulder, elbow, wrist_angle, wrist_rotate | rad |
    | 5-9 | joint velocities | rad/s |
    | 10 | left finger position | m |
    | 11-13 | end-effector (ee_gripper) position, DH FK | m |
    | 14-16 | target position | m |
    | 17-19 | target minus end effector | m |
    | 20-25 | previous action | - |

    ``obs_mode="goal"``: ``Dict(observation=(17,) [indices 0-10 and 20-25 above],
    achieved_goal=(3,) ee position, desired_goal=(3,) target)``, with a vectorised
    ``compute_reward(achieved_goal, desired_goal, info)`` for HER.

    ## Rewards (``info["reward_<name>"]``)
    | term | dense | sparse |
    |---|---|---|
    | distance | ``-d + precision_bonus * ([d < 2 thr] + [d < thr])`` | ``-[d > thr]`` |
    | smoothness | ``-smoothness_weight * |a - a_prev|^2`` | same |

    d is the distance (m) from ee_gripper to the target, thr = ``distance_threshold`` (5 mm).
    ``info["is_success"]``: d < thr (SB3 reads it on the final step); ``info["distance"]``.

    ## Starting state
    The ``home`` keyframe plus uniform noise of ``reset_noise_scale`` rad per arm joint.
    Targets are uniform in a region 0.10-0.40 m from the waist axis, 0.05-0.40 m high, within
    +-150 degrees of azimuth (clear of the waist's +-180 degree seam), and reachable.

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
    | action_mode, max_delta, xml_file, frame_skip, default_camera_config, render_mode, width, height, camera_name | as ``RX150Waypoints-v0`` |

    ## Version history
    * v0: initial release.
    """

    def __init__(
        self,
        reward_type: str = "dense",
        obs_mode: str = "state",
        distance_threshold: float = 0.005,
        precision_bonus: float = 0.1,
        smoothness_weight: float = 0.05,
        reset_noise_scale: float = 0.05,
        **kwargs: Any,
    ) -> None:
        """Task keywords as in the table above; ``kwargs`` are the robot and rendering
        keywords of ``RX150Env`` (``action_mode``, ``max_delta``, ``xml_file``, ``frame_skip``,
        ``default_camera_config``, ``render_mode``, ``width``, ``height``, ``camera_name``)."""
        super().__init__(
            lambda robot: ReachTask(
                reward_type,
                obs_mode,
                distance_threshold,
                precision_bonus,
                smoothness_weight,
                reset_noise_scale,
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
