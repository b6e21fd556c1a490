"""The scripted pick-and-place expert: cubic paths, IK and the gripper.

Approach above the cube (a cubic in joint space to a top-down pose whose wrist_rotate lines
the pads up with the cube's faces), descend, close, lift (cubics in Cartesian space through
IK at the grasp's pitch and roll), then carry (joint space) to 5 cm above where the cube's
centre lands on the target, descend onto it and hold it there. The grasp offset (where the
cube sits in the gripper) is measured after the lift and used to place the cube, not the
gripper, on the target. The servo targets are the path's joints plus gravity / kp.

The phase times are fixed (``ExpertTiming``): the whole sequence takes 2.2 s of the
episode's 3 s. The policy reads only the observation (joint angles, cube pose, goal).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.grasp import (
    grasp_ee_height,
    grasp_joints,
    gripper_rotation,
    hold_ee_position,
)
from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import FINGER_LIMITS, ee_position_single
from rx150_env.arm.trajectory import CubicTrajectory
from rx150_env.errors import ConfigError, check_number
from rx150_env.policies.controller_model import ControllerModel, require_absolute

__all__ = ["ExpertTiming", "PickPlaceExpert", "quat_yaw"]

_OPEN, _CLOSED = FINGER_LIMITS[1], FINGER_LIMITS[0]


def quat_yaw(quat: NDArray) -> float:
    """Rotation (rad) about the vertical of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class ExpertTiming:
    """Durations (s) of the expert's phases and its approach height (m)."""

    approach: float = 0.6
    descend: float = 0.25
    close: float = 0.25
    lift: float = 0.25
    carry: float = 0.6
    place: float = 0.25
    approach_height: float = 0.05

    def __post_init__(self) -> None:
        for f in fields(self):
            high = 0.2 if f.name == "approach_height" else 5.0
            value = check_number(getattr(self, f.name), f.name, 0.0, high, low_open=True)
            object.__setattr__(self, f.name, value)

    @property
    def total(self) -> float:
        """Time (s) from the episode start until the cube is placed."""
        return self.approach + self.descend + self.close + self.lift + self.carry + self.place


Segment = tuple[float, float, Callable[[float], NDArray], float]


class PickPlaceExpert:
    """Scripted policy for ``RX150PickPlace-v0`` (SB3-style ``predict``).

    Args:
        env: The environment it will act in (its observation layout, action mapping, period).
        timing: Phase durations.
        model: What the controller believes about the arm (gains, gravity); the shipped
            nominal arm by default, never the env's live model.
    """

    def __init__(
        self, env: Any, timing: ExpertTiming | None = None, model: ControllerModel | None = None
    ) -> None:
        require_absolute(env)
        u = env.unwrapped
        self.robot = u.robot
        layout = u.task.goal_layout
        if layout is None:
            raise ConfigError("env has no goal layout: the expert needs RX150PickPlace-v0")
        self._q = layout["joint_pos"]
        self._obj = layout["object_pos"]
        self._quat = layout["object_quat"]
        self.dt = float(u.dt)
        self.timing = ExpertTiming() if timing is None else timing
        self.arm = (model if model is not None else ControllerModel()).build()
        self.kp = self.arm.kp
        self.reset()

    def reset(self) -> None:
        """Start a new episode: the next observation is planned afresh."""
        self._k = 0
        self._phase = "plan"
        self._segments: list[Segment] = []
        self._goal: NDArray | None = None

    # Paths -------------------------------------------------------------------------------
    @staticmethod
    def _joint_path(q0: NDArray, q1: NDArray, duration: float) -> Callable[[float], NDArray]:
        path = CubicTrajectory(np.stack([q0, q1]), [0.0, duration])
        return lambda t: path(min(t, duration))[0]

    @staticmethod
    def _cartesian_path(
        p0: NDArray, p1: NDArray, duration: float, pitch: float, roll: float, q0: NDArray
    ) -> Callable[[float], NDArray]:
        path = CubicTrajectory(np.stack([p0, p1]), [0.0, duration])
        last = {"q": q0}

        def joints(t: float) -> NDArray:
            p = path(min(t, duration))[0]
            res = solve_ik(p, pitch=pitch, roll=roll, q_guess=last["q"])
            if not res.success:  # the pitch stops being reachable: the nearest one that is
                res = solve_ik(p, roll=roll, q_guess=last["q"])
            last["q"] = res.q
            return res.q

        return joints

    # Planning ----------------------------------------------------------------------------
    def _plan_pick(self, q: NDArray, obj: NDArray, quat: NDArray) -> None:
        tm = self.timing
        yaw = quat_yaw(quat)
        ee_grasp = np.array([obj[0], obj[1], grasp_ee_height(obj[2])])
        ee_above = ee_grasp + (0.0, 0.0, tm.approach_height)
        grasp = grasp_joints(ee_grasp, yaw)
        above = grasp_joints(ee_above, yaw, q_guess=grasp.q)
        self._pitch, self._roll = float(grasp.pitch), float(grasp.q[4])
        t1 = tm.approach
        t2 = t1 + tm.descend
        t3 = t2 + tm.close
        t4 = t3 + tm.lift
        down = self._cartesian_path(ee_above, ee_grasp, tm.descend, *self._pitch_roll(), above.q)
        up = self._cartesian_path(ee_grasp, ee_above, tm.lift, *self._pitch_roll(), grasp.q)
        self._segments = [
            (0.0, t1, self._joint_path(q, above.q, tm.approach), _OPEN),
            (t1, t2, down, _OPEN),
            (t2, t3, lambda t, q=grasp.q: q, _CLOSED),
            (t3, t4, up, _CLOSED),
        ]
        self._lifted_at = t4
        self._phase = "pick"

    def _pitch_roll(self) -> tuple[float, float]:
        return self._pitch, self._roll

    def _plan_place(self, q: NDArray, obj: NDArray, goal: NDArray, t: float) -> None:
        tm = self.timing
        # Where the cube sits in the gripper, measured now that it is lifted.
        ee = np.array(ee_position_single(q))
        offset = gripper_rotation(q[0], float(q[1:4].sum()), q[4]).T @ (obj - ee)
        ee_hold = hold_ee_position(goal, offset, self._pitch, self._roll)
        hold = solve_ik(ee_hold, pitch=self._pitch, roll=self._roll, q_guess=q)
        if not hold.success:  # too high or far for a top-down hold: the nearest pitch
            hold = solve_ik(ee_hold, roll=self._roll, q_guess=q)
            ee_hold = hold_ee_position(goal, offset, float(hold.pitch), self._roll)
            hold = solve_ik(ee_hold, roll=self._roll, q_guess=hold.q)
        pitch = float(hold.pitch)
        ee_above = ee_hold + (0.0, 0.0, tm.approach_height)
        above = solve_ik(ee_above, pitch=pitch, roll=self._roll, q_guess=hold.q)
        if not above.success:
            above = solve_ik(ee_above, roll=self._roll, q_guess=hold.q)
        start = self._segments[-1]
        q_now = start[2](start[1] - start[0])  # where the lift path ended
        t5 = t + tm.carry
        self._segments = [
            (t, t5, self._joint_path(q_now, above.q, tm.carry), _CLOSED),
            (
                t5,
                t5 + tm.place,
                self._cartesian_path(ee_above, ee_hold, tm.place, pitch, self._roll, above.q),
                _CLOSED,
            ),
        ]
        self._phase = "place"

    # Acting ------------------------------------------------------------------------------
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """The absolute-mode action (6,) float32 for one observation."""
        if episode_start is not None and bool(np.any(episode_start)):
            self.reset()
        flat = np.asarray(observation["observation"], dtype=np.float64)
        goal = np.asarray(observation["desired_goal"], dtype=np.float64)
        if self._goal is not None and not np.array_equal(goal, self._goal):
            self.reset()  # a new episode that nobody announced
        self._goal = goal
        q, obj = flat[self._q], flat[self._obj]
        t = self._k * self.dt
        self._k += 1
        if self._phase == "plan":
            self._plan_pick(q, obj, flat[self._quat])
        if self._phase == "pick" and t >= self._lifted_at - 1e-9:
            self._plan_place(q, obj, goal, t)
        # The segment running at t; after the last one ends, hold its end.
        current = next((seg for seg in self._segments if t < seg[1]), self._segments[-1])
        start, end, joints, grip = current
        q_des = joints(min(t, end) - start)
        ctrl = np.append(q_des + self.arm.gravity(q_des) / self.kp, grip)
        action = np.clip(self.robot.ctrl_to_action(ctrl), -1.0, 1.0)
        return action.astype(np.float32), None
