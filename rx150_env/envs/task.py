"""The task interface: what a task adds to the robot (goal, observation, reward, success)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from rx150_env.envs.robot import RX150Robot

__all__ = ["Task", "StepResult", "OBS_LIMIT"]

StepResult = tuple[float, bool, bool, dict[str, Any]]
#: Bound of the Box observation spaces: the largest finite float32. Unbounded in practice (any
#: finite float32 observation lies inside), but finite, because Gymnasium's check_env warns
#: about infinite Box bounds and the envs must pass it without warnings.
OBS_LIMIT = float(np.finfo(np.float32).max)


class Task(ABC):
    """One task for the RX150. ``RX150Env`` calls these in this order every episode:

    ``reset`` once, then per step ``observe`` after ``evaluate``. The robot is already stepped
    when ``evaluate`` runs, so rewards use the post-step state (as Gymnasium's v5 envs do).
    """

    observation_space: spaces.Space

    @abstractmethod
    def reset(self, robot: RX150Robot, np_random: np.random.Generator) -> tuple[NDArray, NDArray]:
        """Draw a new goal; return the start ``(qpos, ctrl)`` for the robot."""

    @abstractmethod
    def observe(self, robot: RX150Robot, action: NDArray) -> Any:
        """Observation after the latest step; ``action`` is the latest (clipped) action."""

    @abstractmethod
    def evaluate(self, robot: RX150Robot, action: NDArray, prev_action: NDArray) -> StepResult:
        """Reward, terminated, truncated and info for the step just taken."""

    @abstractmethod
    def reset_info(self, robot: RX150Robot) -> dict[str, Any]:
        """The info returned by ``reset``."""

    def markers(self) -> list[dict[str, Any]]:
        """Marker dicts (``pos``, ``size``, ``rgba``, ``type``) to draw when rendering."""
        return []

    def failure_info(self, robot: RX150Robot) -> dict[str, Any]:
        """Extra info for an episode ended by a physics error."""
        return {"is_success": False}
