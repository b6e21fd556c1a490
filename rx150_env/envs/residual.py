"""``RX150WaypointsResidual-v0``: the policy corrects the scripted baseline's joint targets.

Residual RL: the action is a bounded offset added to what the compensated scripted baseline
(``rx150_env.baseline.COMPENSATED``) commands, so a zero action reproduces the baseline and the
policy only has to learn what the baseline gets wrong.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.baseline import COMPENSATED, ScriptedBaseline

__all__ = ["ResidualBaselineWrapper", "make_waypoints_residual"]


class ResidualBaselineWrapper(gym.Wrapper):
    """Action ``a`` in [-1, 1]^6 -> baseline action + ``residual_scale`` * a (normalised units).

    With ``residual_scale`` 0.02 the correction reaches 0.02 * pi = 0.063 rad on the waist and
    0.02 * half-range on the other joints.
    """

    def __init__(self, env: gym.Env, residual_scale: float = 0.02) -> None:
        super().__init__(env)
        if not (isinstance(residual_scale, (int, float)) and 0 < residual_scale <= 1):
            raise ValueError(f"residual_scale must be in (0, 1]; got {residual_scale!r}")
        self.residual_scale = float(residual_scale)
        self.baseline = ScriptedBaseline(env, COMPENSATED)
        self._obs: NDArray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.baseline.reset()
        self._obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (6,) or not np.isfinite(a).all():
            raise ValueError(f"action must be 6 finite numbers in [-1, 1]; got {action!r}")
        base, _ = self.baseline.predict(self._obs)
        combined = np.clip(base + self.residual_scale * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(combined)
        self._obs = obs
        return obs, reward, terminated, truncated, info


def make_waypoints_residual(residual_scale: float = 0.02, **kwargs: Any) -> gym.Env:
    """Entry point of ``RX150WaypointsResidual-v0``: Waypoints env + residual wrapper."""
    from rx150_env.envs.waypoints import RX150WaypointsEnv

    return ResidualBaselineWrapper(RX150WaypointsEnv(**kwargs), residual_scale)
