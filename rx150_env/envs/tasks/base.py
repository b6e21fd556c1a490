"""The task interface: what a task adds to the robot (scene, goal, observation, reward, success).

A task declares the scene it runs in (``scene``: a shipped scene name or an MJCF path) and may
add its own objects to it (``build_scene``, on the ``mujoco.MjSpec`` before compilation, the
way panda-gym's ``Task._create_scene`` does). It declares its own observation blocks
(``obs_layout``); the environment puts the robot's state blocks before them and the robot's
command blocks after them::

    observation = [robot.state_layout | task.obs_layout | robot.command_layout]

A pick-and-place task, for example::

    class PickTask(Task):
        scene = "scene_table"                       # a file in assets/, listed in model.SCENES
        obs_layout = ObsLayout([("cube_pos", 3, "m")])

        def build_scene(self, spec):
            cube = spec.worldbody.add_body(name="cube", pos=[0.2, 0, 0.02])
            cube.add_freejoint()
            cube.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.015] * 3)
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.robot import RX150Robot

__all__ = [
    "Task",
    "StepResult",
    "OBS_LIMIT",
    "goal_observation_space",
    "goal_distance",
    "Ops",
    "SCALAR",
    "ROWS",
]

StepResult = tuple[float, bool, bool, dict[str, Any]]
#: Bound of the Box observation spaces: the largest finite float32. Unbounded in practice (any
#: finite float32 observation lies inside), but finite, because Gymnasium's check_env warns
#: about infinite Box bounds and the envs must pass it without warnings.
OBS_LIMIT = float(np.finfo(np.float32).max)


@dataclass(frozen=True)
class Ops:
    """The handful of numeric operations a task's formulas need, for one world or many.

    A task writes its reward and termination once, as a function of distances, actions and
    joint angles that takes an ``Ops``: the single env passes ``SCALAR`` (Python floats and
    ``math``: a step is a few microseconds of scalar work), the batched env ``ROWS`` (NumPy over
    (N,) columns). Both give the same float64 results bit for bit, except ``exp``: NumPy's and
    C's differ in the last bit now and then (about 1e-16).
    """

    rows: bool  # False: one world of Python floats; True: (N,) columns
    exp: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    sq: Callable[[Any], Any]  # x ** 2 as Python computes it (C pow)
    dot: Callable[[Any], Any]  # d @ d of an action difference (row-wise for rows)


#: One world: Python floats and ``math`` (a step's task arithmetic stays a few microseconds).
SCALAR = Ops(
    rows=False,
    exp=math.exp,
    sqrt=math.sqrt,
    sq=lambda x: x**2,
    dot=lambda d: float(d @ d),
)
#: Many worlds: (N,) float64 columns. ``float_power`` is C ``pow`` (NumPy's ``**`` multiplies,
#: which differs in the last bit now and then); ``vecdot`` runs the same dot as ``@``.
ROWS = Ops(
    rows=True,
    exp=np.exp,
    sqrt=np.sqrt,
    sq=lambda x: np.float_power(x, 2.0),
    dot=lambda d: np.vecdot(d, d),
)


def goal_distance(achieved32: NDArray, desired32: NDArray) -> NDArray:
    """Distance (m) between float32 goals, over the last axis (one world or N): the step
    reward, ``info["distance"]`` and HER's relabelled rewards all use it, so that
    ``compute_reward(achieved_goal, desired_goal, info)`` equals the step reward bit for bit."""
    return np.linalg.norm(achieved32 - desired32, axis=-1).astype(np.float64)


def goal_observation_space(
    layout: ObsLayout, goal_blocks: tuple[str, ...]
) -> tuple[ObsLayout, NDArray[np.intp], spaces.Dict]:
    """The goal-conditioned form of a flat layout (Fetch / panda-gym style).

    Returns the layout of ``observation`` (every block but ``goal_blocks``), the flat indices
    that select it, and ``Dict(observation, achieved_goal, desired_goal)`` with 3-vector goals.
    """
    goal_layout = layout.subset(n for n in layout.names if n not in goal_blocks)
    goal = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (3,), np.float32)
    space = spaces.Dict(
        {
            "observation": spaces.Box(-OBS_LIMIT, OBS_LIMIT, (goal_layout.size,), np.float32),
            "achieved_goal": goal,
            "desired_goal": goal,
        }
    )
    return goal_layout, layout.indices(goal_layout.names), space


class Task(ABC):
    """One task for the RX150. ``RX150Env`` calls these in this order:

    ``build_scene`` (once, before the model compiles), ``bind`` (once, with the built robot),
    then per episode ``reset`` and per step ``evaluate`` before ``observe``. The robot is
    already stepped when ``evaluate`` runs, so rewards use the post-step state (as Gymnasium's
    v5 envs do).

    Attributes:
        scene: The scene the task runs in: a name in ``rx150_env.sim.model.SCENES`` or an MJCF path.
        obs_layout: The task's own observation blocks (between the robot's blocks).
        reset_options: The keys ``reset(options=...)`` accepts; anything else is refused.
        failure_penalty: Paid (as ``-failure_penalty``, ``info["reward_failure"]``) on the
            step whose physics diverged; tasks set it from their keyword.
    """

    scene: ClassVar[str | Path] = "scene"
    reset_options: ClassVar[tuple[str, ...]] = ()
    obs_layout: ObsLayout
    failure_penalty: float = 0.0
    #: True for tasks that set ``robot.relative_base`` (``action_mode="relative"``).
    supports_relative: ClassVar[bool] = False

    def build_scene(self, spec: mujoco.MjSpec) -> None:  # noqa: B027 (optional hook)
        """Add the task's objects to the scene before it is compiled (default: none)."""

    def bind(self, robot: RX150Robot) -> None:  # noqa: B027 (optional hook)
        """Called once with the compiled robot (control period, ids of the task's objects)."""

    def observation_space(self, layout: ObsLayout) -> spaces.Space:
        """The space of ``format_observation``'s output for the full ``layout``."""
        return spaces.Box(-OBS_LIMIT, OBS_LIMIT, (layout.size,), np.float32)

    def format_observation(self, flat: NDArray, layout: ObsLayout) -> Any:
        """What ``step`` returns, from the full float32 vector (default: a copy of it)."""
        return flat.copy()

    @abstractmethod
    def reset(
        self, robot: RX150Robot, np_random: np.random.Generator, options: dict[str, Any]
    ) -> tuple[NDArray, NDArray]:
        """Draw a new goal; return the start ``(qpos, ctrl)`` for the robot.

        ``options`` holds only keys from ``reset_options`` (the env refuses others).
        """

    @abstractmethod
    def observe(self, robot: RX150Robot, out: NDArray) -> None:
        """Write the ``obs_layout`` blocks into ``out`` (a float32 view of that size)."""

    @abstractmethod
    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        """Reward, terminated, truncated and info for the step just taken."""

    @abstractmethod
    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        """The info returned by ``reset``."""

    def markers(self) -> list[dict[str, Any]]:
        """Marker dicts (``pos``, ``size``, ``rgba``, ``type``) to draw when rendering."""
        return []

    def on_failure(self, robot: RX150Robot) -> tuple[float, dict[str, Any]]:
        """Reward and extra info for a step whose physics diverged (the episode terminates).

        The penalty keeps "break the simulation" from being a way out of a bad episode: with
        a reward of 0 the rest of an episode of negative rewards would be skipped for free.
        """
        reward = -self.failure_penalty
        return reward, {"is_success": False, "reward_failure": reward}
