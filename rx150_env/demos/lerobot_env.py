"""An RX150 env as LeRobot's policies and ``lerobot-eval`` expect it (``lerobot_env_rx150``).

``LeRobotRX150Env`` wraps a registered id (``RX150PickPlace-v0``, ``RX150Reach-v0``) in the
observation and action conventions of LeRobot's simulated envs and of the datasets that
``demos.lerobot_dataset`` writes, so that a policy trained on such a dataset runs here unchanged:

| key | space | meaning |
|---|---|---|
| ``agent_pos`` | ``Box(6,)`` float32 | waist, shoulder, elbow, wrist_angle, wrist_rotate (rad), gripper finger (m) |
| ``environment_state`` | ``Box(10,)`` / ``Box(3,)`` | cube position and quaternion, target (PickPlace); target (Reach); ``env_state="plan"``: ``Box(21,)``, also the time and the grasp and hold joints |
| ``pixels`` | ``Dict(<camera>: Box(H, W, 3) uint8)`` | one image per scene camera, with ``cameras`` |
| action | ``Box(6,)`` float32 | servo targets in rad (arm) and m (gripper finger), within the actuators' ranges |

``info["is_success"]`` is the task's success. With ``success="end"`` (the default) it is
reported only on the episode's last step, so LeRobot's any-step success rate is the task's
end-of-episode figure (the cube within 2 cm when the 3 s are up); ``success="any"`` reports
every step's. ``metadata["render_fps"]`` is the control rate (50 Hz), ``task_description``
the dataset's task string. No GL context exists before the first ``reset`` (camera
observations) or ``render`` (videos): LeRobot builds its vector envs before it forks workers.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.demos.lerobot_dataset import FrameSpec, action_from_targets, task_text
from rx150_env.errors import ConfigError, check_choice, check_number

__all__ = ["LeRobotRX150Env", "SUCCESS_MODES"]

SUCCESS_MODES = ("end", "any")
_NEW_ROLLOUT_OPTION = "lerobot_new_rollout"  # LeRobot's reset option (lerobot.envs.utils)


class LeRobotRX150Env(gym.Env):
    """A registered RX150 id with LeRobot's observation keys and a servo-target action.

    Args:
        env_id: ``RX150PickPlace-v0`` or ``RX150Reach-v0`` (absolute action mode).
        cameras: Scene cameras observed as ``pixels`` (``front``, ``side``); none by default.
        image_size: Square camera frames and ``render()`` frames, 32 to 480 pixels.
        success: ``"end"`` or ``"any"`` (see the module docstring).
        env_kwargs: Keywords for the wrapped id (``model_params``, ``randomize``...).
        env_state: ``pose`` (default) or ``plan`` (PickPlace: adds the episode time and the
            joint-space grasp and hold goals; ``demos.lerobot_dataset.ENV_STATES``), as the
            policy's dataset was recorded.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        env_id: str = "RX150PickPlace-v0",
        cameras: tuple[str, ...] | list[str] = (),
        image_size: int = 96,
        success: str = "end",
        render_mode: str | None = "rgb_array",
        env_kwargs: dict[str, Any] | None = None,
        env_state: str = "pose",
    ) -> None:
        if env_id not in gym.registry or not env_id.startswith("RX150"):
            raise ConfigError(f"env_id must be a registered RX150 id; got {env_id!r}")
        self.success_mode = check_choice(success, "success", SUCCESS_MODES)
        check_choice(render_mode, "render_mode", (None, "rgb_array"))
        image_size = check_number(image_size, "image_size", 32, 480, integer=True)
        self.render_mode = render_mode
        self.env_id = env_id
        kwargs = dict(env_kwargs or {})
        self._env = gym.make(env_id, **kwargs)
        self._spec = FrameSpec(self._env, tuple(cameras), image_size, env_state)
        self._render_spec: FrameSpec | None = None
        self._image_size = image_size
        robot = self._env.unwrapped.robot
        self.action_space = spaces.Box(
            robot.ctrl_low.astype(np.float32), robot.ctrl_high.astype(np.float32), dtype=np.float32
        )
        feats = self._spec.features()
        obs: dict[str, spaces.Space] = {
            "agent_pos": spaces.Box(-np.inf, np.inf, (6,), np.float32),
        }
        if "observation.environment_state" in feats:
            n = feats["observation.environment_state"]["shape"][0]
            obs["environment_state"] = spaces.Box(-np.inf, np.inf, (n,), np.float32)
        if self._spec.cameras:
            obs["pixels"] = spaces.Dict(
                {
                    c: spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
                    for c in self._spec.cameras
                }
            )
        self.observation_space = spaces.Dict(obs)
        self.metadata = {**self.metadata, "render_fps": self._spec.fps}
        self.task_description = task_text(env_id)
        self.task = self.task_description
        self._max_episode_steps = (
            int(self._env.spec.max_episode_steps or 0) if self._env.spec else 0
        )

    @property
    def state_names(self) -> list[str]:
        """Names of ``agent_pos`` (the real arm's joints)."""
        return list(self._spec.features()["observation.state"]["names"])

    @property
    def action_names(self) -> list[str]:
        """Names of the action's entries (the real arm's joints)."""
        return list(self._spec.features()["action"]["names"])

    def _obs(self, inner: Any) -> dict[str, Any]:
        o = self._spec.observation(inner, render=True)
        out: dict[str, Any] = {"agent_pos": o["observation.state"]}
        if "observation.environment_state" in o:
            out["environment_state"] = o["observation.environment_state"]
        if self._spec.cameras:
            out["pixels"] = {c: o[f"observation.images.{c}"] for c in self._spec.cameras}
        return out

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        opts = {k: v for k, v in (options or {}).items() if k != _NEW_ROLLOUT_OPTION}
        inner, info = self._env.reset(seed=seed, options=opts or None)
        info = dict(info)
        info["is_success"] = False if self.success_mode == "end" else bool(info.get("is_success"))
        return self._obs(inner), info

    def step(self, action: NDArray) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (6,):
            raise ConfigError(
                f"action must have shape (6,) (servo targets of {', '.join(self.action_names)}); "
                f"got shape {a.shape}"
            )
        inner, reward, terminated, truncated, info = self._env.step(
            action_from_targets(self._env, a)
        )
        info = dict(info)
        ended = bool(terminated or truncated)
        if self.success_mode == "end":
            info["is_success"] = bool(info.get("is_success")) and ended
        return self._obs(inner), float(reward), bool(terminated), bool(truncated), info

    def render(self) -> NDArray | None:
        """The ``front`` camera (the first scene camera), ``image_size`` square."""
        if self.render_mode is None:
            return None
        if self._render_spec is None:
            u = self._env.unwrapped
            first = u.model.camera(0).name
            self._render_spec = FrameSpec(self._env, (first,), self._image_size)
        return next(iter(self._render_spec.render().values()))

    def close(self) -> None:
        self._spec.close()
        if self._render_spec is not None:
            self._render_spec.close()
        self._env.close()
