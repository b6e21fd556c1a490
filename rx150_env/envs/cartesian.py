"""The Cartesian action mode: end-effector deltas through the arm's closed-form IK.

``action_mode="cartesian"`` takes 5 numbers in [-1, 1]: the end effector's move along the
base frame's x, y and z (``cartesian_step`` metres per unit), the wrist's yaw (wrist_rotate,
``CARTESIAN_YAW_STEP`` rad per unit) and the gripper (absolute, as in the joint modes: -1 closed,
+1 open). As Fetch's and panda-gym's end-effector control, the deltas add to the *commanded*
pose, not the measured one, so a zero action holds the pose (a position servo's gravity droop is
a constant offset, never a drift). The gripper points straight down wherever the IK reaches that
pitch, else the feasible pitch nearest to it.

The commanded pose is clipped to ``CARTESIAN_BOUNDS`` (the desk's workspace in front of the
arm, above the table); a move the IK cannot reach at all is refused (the pose stays where it
was). ``CartesianCommand`` holds one world's commanded pose; the single env owns one, the
batched env one per world, so both run the same float operations row by row.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, NUM_ARM_JOINTS, ee_position_single
from rx150_env.errors import check_number

__all__ = [
    "CARTESIAN_ACTIONS",
    "CARTESIAN_BOUNDS",
    "CARTESIAN_YAW_STEP",
    "CARTESIAN_PITCH",
    "CartesianCommand",
]

#: The Cartesian action's channels.
CARTESIAN_ACTIONS = ("dx", "dy", "dz", "dyaw", "gripper")
#: (low, high) of the commanded end-effector position (m, base frame): in front of the base
#: and above the desk (z = 0 is the desk's top; the fingertips reach 1.6 cm below ee_gripper).
CARTESIAN_BOUNDS = np.array([[-0.05, 0.40], [-0.35, 0.35], [0.005, 0.35]])
#: wrist_rotate change (rad) per unit of the yaw channel.
CARTESIAN_YAW_STEP = 0.1
#: The preferred gripper pitch: straight down (rad, shoulder + elbow + wrist_angle).
CARTESIAN_PITCH = math.pi / 2
_ROLL_LOW, _ROLL_HIGH = (float(v) for v in ARM_JOINT_LIMITS[4])


class CartesianCommand:
    """One world's commanded end-effector pose and its joint targets.

    Args:
        step: End-effector travel per unit action per control step (m).
    """

    def __init__(self, step: float = 0.01) -> None:
        self.step = check_number(step, "cartesian_step", 0.0, 0.05, low_open=True, unit="m")
        self.yaw_step = CARTESIAN_YAW_STEP
        #: Commanded (x, y, z, wrist yaw): what the next delta adds to (observed in the state).
        self.pose = np.zeros(4)
        self.q = np.zeros(5)

    def reset(self, q: NDArray) -> None:
        """Command the pose the arm has at joint angles ``q`` (5,): a zero action holds it."""
        self.q = np.array(q[:NUM_ARM_JOINTS], dtype=np.float64)
        self.pose[:3] = ee_position_single(self.q)
        self.pose[3] = self.q[4]

    def joint_targets(self, action: NDArray) -> NDArray:
        """Move the commanded pose by a (validated, clipped) action (5,); the arm targets (5,).

        The position is clipped to ``CARTESIAN_BOUNDS`` and the yaw to wrist_rotate's range;
        a pose the IK cannot reach is refused (the previous one stays commanded).
        """
        pose = self.pose.copy()
        pose[:3] += self.step * action[:3]
        np.clip(pose[:3], CARTESIAN_BOUNDS[:, 0], CARTESIAN_BOUNDS[:, 1], out=pose[:3])
        pose[3] = min(max(pose[3] + self.yaw_step * action[3], _ROLL_LOW), _ROLL_HIGH)
        if np.array_equal(pose, self.pose):
            return self.q  # nothing moved: hold the last solution exactly
        res = solve_ik(pose[:3], pitch=CARTESIAN_PITCH, roll=pose[3], q_guess=self.q)
        if not res.success:  # straight down is out of reach: the nearest feasible pitch
            guess = self.q.copy()
            guess[1:4] = (0.0, 0.0, CARTESIAN_PITCH)
            res = solve_ik(pose[:3], roll=pose[3], q_guess=guess)
        if res.success:
            self.pose = pose
            self.q = res.q
        return self.q
