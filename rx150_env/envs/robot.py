"""The robot layer shared by every task: model, servo targets, joint state, rendering.

``RX150Robot`` knows nothing about goals or rewards. It maps normalised joint-position actions
onto the position servos, steps the physics, reports joint state and the DH end-effector
position, and flags physics divergence instead of letting NaN escape.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.kinematics import ARM_JOINT_NAMES, ee_position_single
from rx150_env.model import asset_path

__all__ = ["RX150Robot", "ACTUATOR_NAMES", "ACTION_MODES", "NUM_ACTIONS"]

ACTUATOR_NAMES = (*ARM_JOINT_NAMES, "gripper")
ACTION_MODES = ("absolute", "delta")
NUM_ACTIONS = len(ACTUATOR_NAMES)
# MuJoCo warnings that mean the state can no longer be trusted.
_DIVERGENCE_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADCTRL),
    ]
)
_STATE_LIMIT = 1e6  # |qvel| beyond this (rad/s) is divergence even if MuJoCo has not noticed


class RX150Robot:
    """The simulated arm: MuJoCo model and data plus the servo command interface.

    Args:
        xml_file: MJCF path; defaults to the shipped ``scene.xml``.
        frame_skip: Physics steps per control step (2 ms each).
        action_mode: ``"absolute"`` maps [-1, 1] linearly onto each actuator's range;
            ``"delta"`` adds ``action * max_delta`` to the current targets.
        max_delta: Largest change of a target per control step in delta mode, per actuator
            (rad for the arm joints; the gripper's is scaled to its 22 mm range).
    """

    def __init__(
        self,
        xml_file: str | Path | None = None,
        frame_skip: int = 10,
        action_mode: str = "absolute",
        max_delta: float = 0.05,
    ) -> None:
        if not isinstance(frame_skip, (int, np.integer)) or not 1 <= frame_skip <= 1000:
            raise ValueError(f"frame_skip must be an integer in [1, 1000]; got {frame_skip!r}")
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}; got {action_mode!r}")
        if not (isinstance(max_delta, (int, float)) and 0.0 < max_delta <= 1.0):
            raise ValueError(f"max_delta must be in (0, 1] rad per step; got {max_delta!r}")
        path = Path(xml_file) if xml_file is not None else asset_path("scene")
        if not path.is_file():
            raise ValueError(f"xml_file {str(path)!r} does not exist")
        self.xml_file = path
        try:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:  # MuJoCo's parse error does not name the keyword
            raise ValueError(f"xml_file {str(path)!r} is not a valid MJCF model: {exc}") from exc
        self.data = mujoco.MjData(self.model)
        self.frame_skip = int(frame_skip)
        self.action_mode = action_mode
        self.max_delta = float(max_delta)

        m = self.model
        try:
            self._lookup_names(path)
        except KeyError as exc:  # a model without the RX150's names
            raise ValueError(
                f"xml_file {str(path)!r} is not an RX150 model: it needs actuators "
                f"{ACTUATOR_NAMES}, joints {ARM_JOINT_NAMES} and left_finger, and the site "
                f"ee_gripper ({exc})"
            ) from exc
        if not np.array_equal(self.actuator_ids, np.arange(NUM_ACTIONS)):
            raise ValueError(
                f"xml_file {str(path)!r}: actuators must be {ACTUATOR_NAMES} in this order"
            )
        # The tasks read qpos[:5] and qvel[:5] on the hot path.
        first = np.arange(len(ARM_JOINT_NAMES))
        if not (
            np.array_equal(self.arm_qpos_adr, first) and np.array_equal(self.arm_dof_adr, first)
        ):
            raise ValueError(
                f"xml_file {str(path)!r}: the arm joints must come first in qpos and qvel, in the "
                f"order {ARM_JOINT_NAMES}"
            )
        lo, hi = m.actuator_ctrlrange.T.copy()
        self.ctrl_low, self.ctrl_high = lo, hi
        self.ctrl_center = 0.5 * (lo + hi)
        self.ctrl_half_range = 0.5 * (hi - lo)
        # Delta mode: the arm joints move max_delta rad; the gripper the same fraction of range.
        self.delta_scale = np.full(NUM_ACTIONS, self.max_delta)
        self.delta_scale[-1] = self.max_delta / np.pi * self.ctrl_half_range[-1] * 2
        self.kp = m.actuator_gainprm[:, 0].copy()
        self.kv = -m.actuator_biasprm[:, 2].copy()
        self.joint_low = m.jnt_range[[m.joint(n).id for n in ARM_JOINT_NAMES], 0].copy()
        self.joint_high = m.jnt_range[[m.joint(n).id for n in ARM_JOINT_NAMES], 1].copy()
        self._keyframes = {m.key(i).name: i for i in range(m.nkey)}
        self.ee: tuple[float, float, float] = self.ee_position()

    def _lookup_names(self, path: Path) -> None:
        """Ids and addresses of the named actuators, joints and site (KeyError if missing)."""
        m = self.model
        self.actuator_ids = np.array([m.actuator(n).id for n in ACTUATOR_NAMES])
        self.arm_qpos_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in ARM_JOINT_NAMES])
        self.arm_dof_adr = np.array([m.jnt_dofadr[m.joint(n).id] for n in ARM_JOINT_NAMES])
        self.finger_qpos_adr = int(m.jnt_qposadr[m.joint("left_finger").id])
        m.site("ee_gripper")  # required: the end effector the model card documents

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return float(self.model.opt.timestep) * self.frame_skip

    def keyframe(self, name: str) -> tuple[NDArray, NDArray]:
        """(qpos, ctrl) of a named keyframe (``home``, ``sleep``, ``upright``)."""
        if name not in self._keyframes:
            raise ValueError(f"keyframe must be one of {tuple(self._keyframes)}; got {name!r}")
        k = self._keyframes[name]
        return self.model.key_qpos[k].copy(), self.model.key_ctrl[k].copy()

    def reset(self, qpos: NDArray, ctrl: NDArray) -> None:
        """Put the arm at rest at ``qpos`` with servo targets ``ctrl``."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = ctrl
        mujoco.mj_forward(self.model, self.data)
        self.ee = self.ee_position()

    def action_to_ctrl(self, action: NDArray) -> NDArray:
        """Servo targets for a (validated, clipped) action in [-1, 1]^6."""
        if self.action_mode == "absolute":
            return self.ctrl_center + self.ctrl_half_range * action
        target = self.data.ctrl + self.delta_scale * action
        return np.clip(target, self.ctrl_low, self.ctrl_high, out=target)

    def ctrl_to_action(self, ctrl: NDArray) -> NDArray:
        """The absolute-mode action that commands ``ctrl`` (inverse of ``action_to_ctrl``)."""
        return (np.asarray(ctrl) - self.ctrl_center) / self.ctrl_half_range

    def step(self, ctrl: NDArray) -> bool:
        """Hold ``ctrl`` for ``frame_skip`` physics steps; False if the physics diverged."""
        self.data.ctrl[:] = ctrl
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        warnings = self.data.warning.number
        # NaN fails the comparison too, so one reduction covers both.
        if warnings[_DIVERGENCE_WARNINGS].any() or not np.abs(self.data.qvel).max() < _STATE_LIMIT:
            return False
        self.ee = self.ee_position()
        return True

    def ee_position(self) -> tuple[float, float, float]:
        """DH position of the ee_gripper point from the current joint angles (m).

        ``reset`` and ``step`` store it in ``self.ee`` once per control step, which is what the
        tasks read.
        """
        return ee_position_single(self.data.qpos[: self.arm_qpos_adr.size])
