"""``mr_descriptions``: the product-of-exponentials description of each simulated arm.

Mirrors ``interbotix_xs_modules.(xs_robot.)mr_descriptions``: one class per robot model with
``Slist`` (6 x n screw axes as columns) and ``M`` (``ee_gripper_link`` at q = 0). Only the
simulated model, ``rx150``, is here; the numbers live in ``rx150_env.arm.pose_ik``.
"""

from __future__ import annotations

import numpy as np

from rx150_env.arm.pose_ik import RX150_M, RX150_SLIST

__all__ = ["ModernRoboticsDescription", "rx150"]


class ModernRoboticsDescription:
    """Base of the descriptions (ROS 2 name)."""

    Slist: np.ndarray
    M: np.ndarray


class rx150(ModernRoboticsDescription):  # noqa: N801  (the real module's class name)
    """ReactorX-150 (identical in ROS 1 and ROS 2)."""

    Slist = np.array(RX150_SLIST)
    M = np.array(RX150_M)
