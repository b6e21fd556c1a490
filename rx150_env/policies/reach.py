"""The scripted Reach baseline: IK of the target, held, plus gravity compensation."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import GRIPPER_HOME
from rx150_env.policies.controller_model import ControllerModel, require_absolute

__all__ = ["ReachBaseline"]


class ReachBaseline:
    """Scripted policy for ``RX150Reach-v0``: IK of the target plus gravity compensation.

    The target comes from the observation (``target_pos``, or ``desired_goal`` in goal mode).
    Its IK is solved once per target, without a warm start (forward, elbow-up branch first),
    and held: re-solving from the sensed joints every step would let the free pitch follow the
    measured one, and the arm would wander along its null space. The servo targets are the IK
    joints offset by ``g(q) / kp`` so the P servos do not droop.

    Args:
        env: The environment it will act in (its observation layout and action mapping).
        model: What the controller believes about the arm (gains and gravity); the shipped
            nominal arm by default, never the env's live model.
    """

    def __init__(self, env: Any, model: ControllerModel | None = None) -> None:
        require_absolute(env)
        robot = env.unwrapped.robot
        self.robot = robot
        self._target_slice = env.unwrapped.obs_layout["target_pos"]
        self.arm = (model if model is not None else ControllerModel()).build()
        self.kp = self.arm.kp
        self._target: NDArray | None = None
        self._action: NDArray | None = None

    def reset(self) -> None:
        """Forget the held solution (a new target is detected automatically too)."""
        self._target = None

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """SB3-style: the absolute-mode action (6,) float32 for one observation."""
        if isinstance(observation, dict):
            target = np.asarray(observation["desired_goal"], dtype=np.float64)
        else:
            target = np.asarray(observation, dtype=np.float64)[self._target_slice]
        if self._target is None or not np.array_equal(target, self._target):
            q = solve_ik(target).q
            gravity = self.arm.gravity(q)
            ctrl = np.append(q + gravity / self.kp, GRIPPER_HOME)
            self._action = np.clip(self.robot.ctrl_to_action(ctrl), -1, 1).astype(np.float32)
            self._target = target
        return self._action.copy(), None
