"""A scripted pick-and-place expert for ``action_mode="cartesian"``, Markov in the observation.

Fetch's scripted demonstrations, for the RX150: open above the cube with the wrist lined up
with its faces, descend, close, then move the cube (not the gripper) to the target. Every
action is computed from the current observation alone (the previous action's gripper channel
says whether it is closing), so it can label any state (DAgger) and its episodes are the
demonstrations the off-policy learners replay. Moves are proportional to the error in the
*measured* end effector, so the commanded pose integrates the servos' droop away.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.grasp import GRASP_HEIGHT, top_down_roll
from rx150_env.errors import ConfigError
from rx150_env.policies.pick_place import quat_yaw

__all__ = ["CartesianPickPlaceExpert", "YAW_BRANCHES"]

_ABOVE = 0.04  # m above the grasp point to line up before descending
_XY_TOL = 0.006  # m: close enough sideways to descend
_YAW_TOL = 0.05  # rad: the wrist lined up with the cube's faces
_Z_TOL = 0.004  # m: at the grasp height
_CLOSED_FINGER = 0.0265  # m: the left finger closed on the default 3 cm cube (it stops at 0.0258)
_HELD = 0.025  # m: cube centre this close to the grasp point counts as held
_CARRY_HEIGHT = 0.05  # m: the cube's centre at least this high while carried sideways
_GAIN = 0.3  # fraction of the error corrected per step (the servos lag the command)
#: How the expert picks among the cube's four equivalent grasp yaws (see the class).
YAW_BRANCHES = ("wrap", "nearest")
_ROLL_MARGIN = 0.3  # rad: "nearest" falls back to "wrap" this close to wrist_rotate's +-pi


def _arc_move(frm: NDArray, to: NDArray) -> NDArray:
    """The displacement from ``frm`` toward ``to`` along the cylinder about the waist axis
    (radius, azimuth, height), so that a long move goes around the base, not through it."""
    r0, r1 = math.hypot(frm[0], frm[1]), math.hypot(to[0], to[1])
    a0, a1 = math.atan2(frm[1], frm[0]), math.atan2(to[1], to[0])
    da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
    er = np.array([math.cos(a0), math.sin(a0), 0.0])
    ea = np.array([-math.sin(a0), math.cos(a0), 0.0])
    return (r1 - r0) * er + r0 * da * ea + (0.0, 0.0, to[2] - frm[2])


class CartesianPickPlaceExpert:
    """Scripted policy for ``RX150PickPlace-v0`` with ``action_mode="cartesian"``.

    The cube's faces repeat every quarter turn, so four wrist yaws grasp it. ``yaw_branch``
    says which one the wrist turns to:

    * ``"wrap"`` (the default): ``top_down_roll``, the one in [-pi/4, pi/4) about the waist.
      It jumps by pi/2 where the waist sweeps the cube's diagonal, so two nearby states can
      ask for opposite turns: a clone of it dithers there (the 45-degree cube).
    * ``"nearest"``: the one nearest the commanded wrist yaw, ``yaw + e`` with ``e`` the
      wrapped remainder (``rx150_env.rl.offpolicy.grasp_yaw_features``' ``e``). Once the
      wrist turns toward a branch it stays on it, so the turn is a continuous function of
      the observation away from the one diagonal point; within ``_ROLL_MARGIN`` of
      wrist_rotate's limits it falls back to ``"wrap"``.

    Args:
        env: The environment (its goal layout and Cartesian step sizes).
        yaw_branch: ``"wrap"`` or ``"nearest"``, as above.
    """

    def __init__(self, env: Any, yaw_branch: str = "wrap") -> None:
        if yaw_branch not in YAW_BRANCHES:
            raise ConfigError(f"yaw_branch must be one of {YAW_BRANCHES}; got {yaw_branch!r}")
        self.yaw_branch = yaw_branch
        u = env.unwrapped
        cart = getattr(u.robot, "cartesian", None)
        if cart is None:
            raise ConfigError(
                f"CartesianPickPlaceExpert needs action_mode='cartesian'; got "
                f"{u.robot.action_mode!r}"
            )
        layout = u.task.goal_layout
        if layout is None:
            raise ConfigError("env has no goal layout: the expert needs RX150PickPlace-v0")
        self.step, self.yaw_step = cart.step, cart.yaw_step
        self._sl = {
            k: layout[k]
            for k in ("joint_pos", "gripper_pos", "ee_pos", "object_pos", "object_quat")
        }
        self._prev = layout["prev_action"]
        self._cmd = layout["ee_command"]

    def reset(self) -> None:
        """Nothing to reset: the policy is a function of the observation."""

    def act(self, flat: NDArray, goal: NDArray) -> NDArray:
        """The action (5,) for one flat ``observation`` vector and its ``desired_goal``."""
        s = self._sl
        q, ee, obj = flat[s["joint_pos"]], flat[s["ee_pos"]], flat[s["object_pos"]]
        finger = float(flat[s["gripper_pos"]][0])
        closing = float(flat[self._prev][-1]) < 0.0
        yaw_now = float(flat[self._cmd][3])
        grasp = np.array([obj[0], obj[1], obj[2] + GRASP_HEIGHT])
        offset = obj - (ee - (0.0, 0.0, GRASP_HEIGHT))
        held = closing and float(np.linalg.norm(offset)) < _HELD
        if held and finger < _CLOSED_FINGER:
            # Carry: the cube's centre to the goal, lifted clear of the desk on the way.
            aim = np.array(goal, dtype=np.float64)
            if float(np.linalg.norm(goal[:2] - obj[:2])) > 0.02:
                aim[2] = max(aim[2], _CARRY_HEIGHT)
            move, grip = _arc_move(obj, aim), -1.0
            yaw_goal = yaw_now
        elif held:
            move, grip, yaw_goal = np.zeros(3), -1.0, yaw_now  # closing: wait for the fingers
        else:
            yaw_goal = self._grasp_yaw(float(q[0]), quat_yaw(flat[s["object_quat"]]), yaw_now)
            side = float(np.linalg.norm(grasp[:2] - ee[:2]))
            if side > _XY_TOL:
                target = grasp + (0.0, 0.0, _ABOVE)
                # Sideways first while far above, never down before lined up.
                target[2] = max(target[2], ee[2]) if side > 3 * _XY_TOL else target[2]
                move, grip = _arc_move(ee, target), 1.0
            elif abs(yaw_goal - yaw_now) > _YAW_TOL:  # line the pads up before descending
                move, grip = grasp + (0.0, 0.0, max(ee[2] - grasp[2], 0.0)) - ee, 1.0
            elif ee[2] - grasp[2] > _Z_TOL:
                move, grip = grasp - ee, 1.0
            else:
                move, grip = grasp - ee, -1.0  # at the grasp point: close
        action = np.empty(5)
        action[:3] = np.clip(_GAIN * move / self.step, -1.0, 1.0)
        action[3] = np.clip((yaw_goal - yaw_now) / self.yaw_step, -1.0, 1.0)
        action[4] = grip
        return action

    def _grasp_yaw(self, waist: float, cube_yaw: float, yaw_now: float) -> float:
        """The wrist yaw (rad) to line the pads up with the cube (``yaw_branch``)."""
        wrapped = top_down_roll(waist, cube_yaw)
        if self.yaw_branch == "wrap":
            return wrapped
        quarter = math.pi / 2
        nearest = yaw_now + (wrapped - yaw_now + math.pi / 4) % quarter - math.pi / 4
        return nearest if abs(nearest) < math.pi - _ROLL_MARGIN else wrapped

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """SB3-style: the action (5,) float32 for one Dict observation (or a batch of them)."""
        flat = np.asarray(observation["observation"], dtype=np.float64)
        goal = np.asarray(observation["desired_goal"], dtype=np.float64)
        if flat.ndim == 2:
            out = np.stack([self.act(f, g) for f, g in zip(flat, goal, strict=True)])
            return out.astype(np.float32), None
        return self.act(flat, goal).astype(np.float32), None
