"""``RX150Env``: a Gymnasium environment composed of the robot layer and one task.

The task declares its scene and objects, the robot is built from them, and every observation
is ``[robot state blocks | task blocks | robot command blocks]`` with a named layout
(``env.obs_layout``). Follows the conventions of Gymnasium's MuJoCo v5 family: ``xml_file``,
``frame_skip``, ``default_camera_config``, ``render_mode``, ``width``, ``height``,
``camera_name`` keywords, and the unwrapped env exposes ``model``, ``data``, ``frame_skip``
and ``dt``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.robot import RX150Robot, reset_actions, validate_actions
from rx150_env.envs.tasks.base import Task
from rx150_env.errors import ConfigError, check_keys, check_number

__all__ = [
    "RX150Env",
    "DEFAULT_CAMERA_CONFIG",
    "CAMERA_KEYS",
    "check_camera_config",
    "observation_blocks",
    "draw_episode",
]

DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 1.1,
    "azimuth": 140.0,
    "elevation": -25.0,
    "lookat": np.array([0.05, -0.05, 0.15]),
}
_RENDER_MODES = ["human", "rgb_array", "depth_array"]
#: The ``mujoco.MjvCamera`` fields a ``default_camera_config`` may set, as Gymnasium's renderer
#: applies them.
CAMERA_KEYS = (
    "type",
    "fixedcamid",
    "trackbodyid",
    "lookat",
    "distance",
    "azimuth",
    "elevation",
    "orthographic",
)


def check_camera_config(config: Any, model: mujoco.MjModel) -> dict[str, Any]:
    """Validate a ``default_camera_config`` now (not at the first render); returns a copy.

    Raises:
        ConfigError: not a mapping, an unknown key, or a value outside its range.
    """
    if not isinstance(config, dict):
        raise ConfigError(f"default_camera_config must be a dict; got {config!r}")
    check_keys(config, CAMERA_KEYS, "default_camera_config")
    out: dict[str, Any] = {}
    name = "default_camera_config"
    for key, value in config.items():
        if key == "lookat":
            try:
                arr = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                arr = np.full(1, np.nan)
            if arr.shape != (3,) or not np.isfinite(arr).all() or np.abs(arr).max() > 100:
                raise ConfigError(
                    f"{name}['lookat'] must be 3 finite numbers within 100 m; got {value!r}"
                )
            out[key] = arr
        elif key == "distance":
            out[key] = check_number(value, f"{name}['distance']", 0, 100, low_open=True, unit="m")
        elif key in ("azimuth", "elevation"):
            out[key] = check_number(value, f"{name}[{key!r}]", -360, 360, unit="deg")
        elif key == "type":
            out[key] = check_number(value, f"{name}['type']", 0, 3, integer=True)
        elif key == "orthographic":
            out[key] = check_number(value, f"{name}['orthographic']", 0, 1, integer=True)
        else:  # fixedcamid, trackbodyid: -1 (none) or an id of this model
            count = model.ncam if key == "fixedcamid" else model.nbody
            out[key] = check_number(value, f"{name}[{key!r}]", -1, count - 1, integer=True)
    return out


def observation_blocks(obs: NDArray, robot: Any, task: Any) -> tuple[NDArray, NDArray, NDArray]:
    """The three views of an observation buffer that the robot, the task and the robot again
    write, ``[state | task blocks | command]``, over its last axis: one world's (size,) buffer
    or N worlds' (N, size) (``robot``: an ``RX150Robot`` or the single robot of a batch).
    Written block by block on the hot path through these fixed views."""
    n_state, n_task = robot.state_layout.size, task.obs_layout.size
    return obs[..., :n_state], obs[..., n_state : n_state + n_task], obs[..., n_state + n_task :]


def draw_episode(
    task: Task,
    robot: RX150Robot,
    rng: np.random.Generator,
    options: dict[str, Any],
    randomize: Callable[[np.random.Generator], dict[str, Any]] | None,
) -> tuple[NDArray, NDArray, dict[str, Any] | None]:
    """A world's new episode, drawn from its generator in the one order the single env and
    every world of the batch keep: the task's draws (goal, mission, start pose:
    ``task.reset``), then the randomisation's (``randomize``, None without a recipe), so the
    same seed gives the same targets and missions with and without randomisation, and
    ``randomize=None`` draws nothing (the stream is unchanged).

    Returns the start ``(qpos, ctrl)`` and the randomisation drawn (for
    ``info["randomization"]``), or None.
    """
    qpos, ctrl = task.reset(robot, rng, options)
    return qpos, ctrl, None if randomize is None else randomize(rng)


def check_human_render() -> None:
    """Refuse ``render_mode="human"`` where no window can open, before GLFW aborts the process.

    GLFW without a display calls abort() (exit 134) inside the first render; the only safe
    place to say so is construction.
    """
    gl = os.environ.get("MUJOCO_GL", "").lower()
    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )
    if headless or gl not in ("", "glfw"):
        why = (
            "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
            if headless
            else f"MUJOCO_GL={gl} cannot open windows (human rendering needs glfw)"
        )
        raise ConfigError(
            f"render_mode='human' needs a window, but {why}. Headless, use "
            "render_mode='rgb_array' (or 'depth_array') with MUJOCO_GL=egl or osmesa; for a "
            "window, run with a display and MUJOCO_GL unset or glfw."
        )


class RX150Env(gym.Env):
    """Joint-position control of the RX150 on a task (see the task-specific subclasses).

    Actions are ``Box(-1, 1, (6,), float32)``: waist, shoulder, elbow, wrist_angle,
    wrist_rotate and gripper. Values outside [-1, 1] are clipped; NaN, inf or a wrong shape
    raise ``ValueError``. If the physics diverges, the episode terminates with
    ``info["physics_error"]`` set and the last finite state in the observation.

    Args:
        task: The task (an instance belongs to one env); its ``scene`` and ``build_scene``
            decide the model.
        action_mode, max_delta, cartesian_step, xml_file, frame_skip: see ``RX150Robot`` (``xml_file``
            replaces the task's scene file; the task's objects are still added).
        default_camera_config, render_mode, width, height, camera_name: as Gymnasium's
            MuJoCo v5 environments.
        randomize: Domain randomisation, drawn at every reset from the env's ``np_random``
            (after the task's own draws) and reported in ``info["randomization"]``: None (off,
            the default), ``"default"``, a mapping or a YAML path (docs/randomization.md).
        servo_profile: None (step targets, the default), ``"interbotix"`` or
            ``{"moving_time": s, "accel_time": s}``: the Dynamixel time-based profile between
            the action and the MuJoCo servos (``rx150_env.sim.servos``).
        model_params: Identified parameters of a real arm (``rx150 sysid``'s ``params.yaml``
            or a ``ModelParams``): servo gains, joint damping/friction/armature and command
            delay, applied to the model before anything else (randomisation varies around
            them). None: the shipped values.

    ``reset(options=...)`` accepts only the keys of ``task.reset_options`` (documented per
    task); any other key raises ``ValueError``.

    ``render_mode="human"`` needs a display and ``MUJOCO_GL`` unset or ``glfw``; without them
    construction raises (instead of GLFW aborting the interpreter at the first frame).
    ``default_camera_config`` is checked at construction: keys from ``CAMERA_KEYS``.

    Attributes:
        obs_layout: The named layout of the flat observation vector.
    """

    metadata = {"render_modes": _RENDER_MODES, "render_fps": 50}

    def __init__(
        self,
        task: Task,
        *,
        action_mode: str = "absolute",
        max_delta: float = 0.05,
        xml_file: str | Path | None = None,
        frame_skip: int = 10,
        default_camera_config: dict[str, Any] | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = None,
        randomize: Any = None,
        servo_profile: Any = None,
        model_params: Any = None,
        cartesian_step: float = 0.01,
    ) -> None:
        if not isinstance(task, Task):
            raise ConfigError(f"task must be a Task instance; got {task!r}")
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ConfigError(
                f"render_mode must be None or one of {_RENDER_MODES}; got {render_mode!r}"
            )
        if render_mode == "human":
            check_human_render()
        if camera_name is not None and not isinstance(camera_name, str):
            raise ConfigError(f"camera_name must be None or a string; got {camera_name!r}")
        self.width = check_number(width, "width", 1, 4096, integer=True)
        self.height = check_number(height, "height", 1, 4096, integer=True)
        robot = RX150Robot(
            xml_file,
            frame_skip,
            action_mode,
            max_delta,
            scene=task.scene,
            edit_scene=task.build_scene,
            randomize=randomize,
            servo_profile=servo_profile,
            model_params=model_params,
            cartesian_step=cartesian_step,
        )
        if robot.action_mode == "relative" and not task.supports_relative:
            raise ConfigError(
                f"action_mode='relative' needs a task with a joint reference (Waypoints); "
                f"{type(task).__name__} has none: use 'absolute' or 'delta'"
            )
        task.bind(robot)
        if (
            camera_name is not None
            and mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_CAMERA, camera_name) < 0
        ):
            cams = [robot.model.camera(i).name for i in range(robot.model.ncam)]
            raise ConfigError(f"camera_name must be None or one of {cams}; got {camera_name!r}")
        self.robot = robot
        self.task = task
        self.render_mode = render_mode
        self.camera_name = camera_name
        self.default_camera_config = check_camera_config(
            DEFAULT_CAMERA_CONFIG if default_camera_config is None else default_camera_config,
            robot.model,
        )
        self.obs_layout: ObsLayout = robot.state_layout + task.obs_layout + robot.command_layout
        self.action_space = spaces.Box(-1.0, 1.0, (robot.num_actions,), np.float32)
        self.observation_space = task.observation_space(self.obs_layout)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / robot.dt))}
        self._renderer: Any = None
        self._action = np.zeros(robot.num_actions)
        self._prev_action = np.zeros(robot.num_actions)
        self._obs = np.zeros(self.obs_layout.size, dtype=np.float32)
        self._obs_state, self._obs_task, self._obs_command = observation_blocks(
            self._obs, robot, task
        )

    # Gymnasium MujocoEnv-compatible attributes.
    @property
    def model(self) -> mujoco.MjModel:
        return self.robot.model

    @property
    def data(self) -> mujoco.MjData:
        return self.robot.data

    @property
    def frame_skip(self) -> int:
        return self.robot.frame_skip

    @property
    def dt(self) -> float:
        return self.robot.dt

    @property
    def fullpath(self) -> Path:
        return self.robot.xml_file

    def _observation(self) -> Any:
        robot = self.robot
        robot.observe_state(self._obs_state)
        self.task.observe(robot, self._obs_task)
        robot.observe_command(self._obs_command, self._action)
        return self.task.format_observation(self._obs, self.obs_layout)

    def current_observation(self) -> Any:
        """The observation the last ``reset`` or ``step`` returned (a fresh copy), without
        observing again (no new observation noise is drawn)."""
        return self.task.format_observation(self._obs, self.obs_layout)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        if options is None:
            options = {}
        elif not isinstance(options, dict):
            raise ConfigError(f"reset options must be None or a dict; got {options!r}")
        check_keys(options, self.task.reset_options, "reset options")
        robot = self.robot
        randomize = robot.randomize_episode if robot.randomizer is not None else None
        qpos, ctrl, drawn = draw_episode(self.task, robot, self.np_random, dict(options), randomize)
        self.robot.reset(qpos, ctrl)
        qvel = getattr(self.task, "reset_qvel", None)
        if qvel is not None:  # the task starts the arm moving (reference state initialisation)
            self.robot.set_arm_velocity(qvel)
        self._action[:] = reset_actions(self.robot, ctrl)
        self._prev_action[:] = self._action
        obs = self._observation()
        if self.render_mode == "human":
            self.render()
        info = self.task.reset_info(self.robot)
        if drawn is not None:
            info["randomization"] = drawn
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = validate_actions(action, names=self.robot.action_names)
        robot = self.robot
        self._prev_action, self._action = self._action, a
        ctrl = robot.action_to_ctrl(a)
        if not robot.step(ctrl):
            return self._physics_failure()
        reward, terminated, truncated, info = self.task.evaluate(robot, a, self._prev_action)
        obs = self._observation()
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _physics_failure(self) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        message = self.robot.recover()
        reward, info = self.task.on_failure(self.robot)
        info = {"physics_error": message, **info}
        return self._observation(), reward, True, False, info

    def render(self) -> NDArray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        if self._renderer is None:
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self._renderer = MujocoRenderer(
                self.model,
                self.data,
                self.default_camera_config,
                self.width,
                self.height,
                camera_name=self.camera_name,
            )
        viewer = self._renderer._get_viewer(self.render_mode)
        # Gymnasium's renderer makes its GL context current only when it is created (or when it
        # holds several viewers): with two envs rendering in one thread (a sync vector env) the
        # first would draw through the second's context.
        viewer.make_context_current()
        for marker in self.task.markers():
            viewer.add_marker(**marker)
        return self._renderer.render(self.render_mode)

    def close(self) -> None:
        if self._renderer is not None:
            # Free each viewer's MjrContext while its own GL context is current. Left to the
            # garbage collector, mjr_freeContext runs in whatever context is current then and
            # deletes another live env's GL objects (same ids), whose frames go blank.
            for viewer in self._renderer._viewers.values():
                viewer.make_context_current()
                viewer.con.free()
            self._renderer.close()
            self._renderer = None

    def __del__(self) -> None:
        # An env dropped without close() must not free its GL objects in another's context.
        if getattr(self, "_renderer", None) is not None:
            try:
                self.close()
            except Exception:  # interpreter shutdown: EGL/GLFW may already be gone
                pass

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts do not pickle; a copy renders afresh
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        # Pickle copies the buffer and its views separately: point the views at the new buffer.
        self._obs_state, self._obs_task, self._obs_command = observation_blocks(
            self._obs, self.robot, self.task
        )
