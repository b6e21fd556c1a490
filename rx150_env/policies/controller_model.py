"""What the scripted controllers believe about the arm: servo gains and a dynamics model.

The scripted policies compensate what a position servo loses (damping drag, gravity droop)
with feed-forward terms computed from a model of the arm. That model is the controller's
belief, kept apart from the simulator the env runs.
"""

from __future__ import annotations

from typing import Any

import mujoco
from numpy.typing import NDArray

from rx150_env.errors import ConfigError
from rx150_env.kinematics import GRIPPER_HOME

__all__ = ["servo_torque", "require_absolute"]


def require_absolute(env: Any) -> None:
    """Refuse an env in delta mode: the scripted policies output absolute joint targets."""
    mode = env.unwrapped.robot.action_mode
    if mode != "absolute":
        raise ConfigError(f"the scripted baselines need action_mode='absolute'; got {mode!r}")


def servo_torque(
    model: mujoco.MjModel, data: mujoco.MjData, q: NDArray, qd: NDArray, qdd: NDArray
) -> NDArray:
    """Arm joint torques (5,) that produce ``qdd`` at ``(q, qd)`` (``mj_inverse`` on scratch
    ``data``, gripper at home). With zero velocity and acceleration: the gravity torques."""
    data.qpos[:5] = q
    data.qpos[5:7] = (GRIPPER_HOME, -GRIPPER_HOME)
    data.qvel[:] = 0.0
    data.qvel[:5] = qd
    data.qacc[:] = 0.0
    data.qacc[:5] = qdd
    mujoco.mj_inverse(model, data)
    return data.qfrc_inverse[:5].copy()
