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
was). The formulas are written once, as functions of arrays: ``command_poses`` moves commanded
poses (one (4,) pose or (N, 4) rows) by actions, ``solve_pose`` solves one pose's joints (the
scalar IK with its pitch fallback). ``CartesianCommand`` holds one world's commanded pose (the
single env), ``BatchCartesianCommand`` N worlds' as (N, 4) and (N, 5) arrays (the batched env);
both call the same two functions, so each world's joint targets are its single env's.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import (
    ARM_JOINT_LIMITS,
    NUM_ARM_JOINTS,
    ee_position_rows,
    ee_position_single,
)
from rx150_env.errors import check_number

__all__ = [
    "CARTESIAN_ACTIONS",
    "CARTESIAN_BOUNDS",
    "CARTESIAN_YAW_STEP",
    "CARTESIAN_PITCH",
    "CartesianCommand",
    "BatchCartesianCommand",
    "command_poses",
    "solve_pose",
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


def command_poses(pose: NDArray, action: NDArray, step: float) -> NDArray:
    """The commanded poses after (validated, clipped) actions, as a new array.

    ``pose``: one (4,) pose or (N, 4) rows of (x, y, z, wrist yaw); ``action``: the matching
    (5,) or (N, 5) actions. The position moves ``step`` m per unit and is clipped to
    ``CARTESIAN_BOUNDS``; the yaw moves ``CARTESIAN_YAW_STEP`` rad per unit, clipped to
    wrist_rotate's range. One world and rows run the same float64 operations.
    """
    new = np.array(pose, dtype=np.float64)
    xyz = new[..., :3]
    xyz += step * action[..., :3]
    np.clip(xyz, CARTESIAN_BOUNDS[:, 0], CARTESIAN_BOUNDS[:, 1], out=xyz)
    yaw = new[..., 3] + CARTESIAN_YAW_STEP * action[..., 3]
    new[..., 3] = np.clip(yaw, _ROLL_LOW, _ROLL_HIGH)
    return new


def solve_pose(pose: NDArray, q_guess: NDArray) -> tuple[NDArray, bool]:
    """Joint angles (5,) placing the end effector at ``pose`` (4,), and whether the IK did.

    The gripper points straight down (``CARTESIAN_PITCH``) where it can, else at the feasible
    pitch nearest to it; ``q_guess`` (5,) is the previous solution (the IK's warm start).
    """
    res = solve_ik(pose[:3], pitch=CARTESIAN_PITCH, roll=pose[3], q_guess=q_guess)
    if not res.success:  # straight down is out of reach: the nearest feasible pitch
        guess = np.array(q_guess, dtype=np.float64)
        guess[1:4] = (0.0, 0.0, CARTESIAN_PITCH)
        res = solve_ik(pose[:3], roll=pose[3], q_guess=guess)
    return res.q, bool(res.success)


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
        self.q = np.zeros(NUM_ARM_JOINTS)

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
        pose = command_poses(self.pose, action, self.step)
        if np.array_equal(pose, self.pose):
            return self.q  # nothing moved: hold the last solution exactly
        q, ok = solve_pose(pose, self.q)
        if ok:
            self.pose = pose
            self.q = q
        return self.q


class BatchCartesianCommand:
    """N worlds' commanded end-effector poses and joint targets, as arrays.

    ``CartesianCommand`` over rows: ``command_poses`` moves every world's pose at once, and
    each world whose pose moved solves its joints with ``solve_pose`` (the scalar IK, tens of
    microseconds: small beside a world's physics step).

    Args:
        step: End-effector travel per unit action per control step (m).
        num_worlds: Number of worlds.
    """

    def __init__(self, step: float, num_worlds: int) -> None:
        self.step = check_number(step, "cartesian_step", 0.0, 0.05, low_open=True, unit="m")
        #: (N, 4) every world's commanded (x, y, z, wrist yaw).
        self.pose = np.zeros((num_worlds, 4))
        #: (N, 5) the joint angles solving each world's commanded pose.
        self.q = np.zeros((num_worlds, NUM_ARM_JOINTS))
        self._worlds = np.arange(num_worlds)

    def reset(self, ids: NDArray[np.intp], q: NDArray) -> None:
        """Command, in the worlds ``ids``, the poses of the arms at joint angles ``q`` (n, 5+)."""
        q = np.array(q[:, :NUM_ARM_JOINTS], dtype=np.float64)
        self.q[ids] = q
        self.pose[ids, :3] = ee_position_rows(q)
        self.pose[ids, 3] = q[:, 4]

    def joint_targets(self, actions: NDArray, ids: NDArray[np.intp] | None = None) -> NDArray:
        """Move the commanded poses of the worlds ``ids`` (None: all) by their (validated,
        clipped) actions (n, 5); returns their arm targets (n, 5). A world whose pose the IK
        cannot reach keeps its previous one, as in ``CartesianCommand``."""
        worlds = self._worlds if ids is None else ids
        old = self.pose[worlds]
        new = command_poses(old, actions, self.step)
        for r in np.flatnonzero((new != old).any(axis=1)).tolist():
            w = int(worlds[r])
            q, ok = solve_pose(new[r], self.q[w])
            if ok:
                self.pose[w] = new[r]
                self.q[w] = q
        return self.q[worlds]
