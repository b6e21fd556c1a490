"""The robot layer over N worlds: ``RX150Robot``'s servo interface and state, as arrays.

``BatchRobot`` takes its constants (servo ranges, delta scale, keyframes, joint limits) from
one ``RX150Robot`` and runs N copies of its model in a ``BatchPhysics``. It maps (N, 6)
actions to servo targets, steps, reports the DH end effector of every world, keeps each
world's last sound state and puts it back when a world's physics diverges, exactly as
``RX150Env`` does for one world. Like ``RX150Robot`` it knows no task.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.envs.robot import NUM_ACTIONS, RX150Robot
from rx150_env.kinematics import ee_position_rows
from rx150_env.vector.batch_physics import BatchPhysics

__all__ = ["BatchRobot"]


class BatchRobot:
    """N RX150 arms of one model.

    Args:
        robot: The single robot whose model, frame skip and action mapping every world uses.
        num_worlds: Number of worlds (see ``BatchPhysics``).
        nthread: Threads; None for the usable cores.

    Attributes:
        ee: (N, 3) DH end-effector positions, updated by ``reset`` and ``step`` (m).
    """

    def __init__(self, robot: RX150Robot, num_worlds: int, nthread: int | None = None) -> None:
        self.single = robot
        self.physics = BatchPhysics(robot.model, num_worlds, robot.frame_skip, nthread)
        self.num_worlds = self.physics.num_worlds
        self.action_mode = robot.action_mode
        self.finger_qpos_adr = robot.finger_qpos_adr
        n = self.num_worlds
        self.ee = np.zeros((n, 3))
        self._good_qpos = np.zeros((n, robot.model.nq))

    @property
    def qpos(self) -> NDArray[np.float64]:
        """(N, nq) joint positions, live."""
        return self.physics.qpos

    @property
    def qvel(self) -> NDArray[np.float64]:
        """(N, nv) joint velocities, live."""
        return self.physics.qvel

    @property
    def ctrl(self) -> NDArray[np.float64]:
        """(N, nu) servo targets, live."""
        return self.physics.ctrl

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.single.dt

    def reset(self, ids: NDArray[np.intp], qpos: ArrayLike, ctrl: ArrayLike) -> None:
        """Put the worlds ``ids`` at rest at ``qpos`` (n, nq) with targets ``ctrl`` (n, nu)."""
        self.physics.reset(ids, qpos, ctrl)
        self._update(ids)

    def action_to_ctrl(self, actions: NDArray, ids: NDArray[np.intp] | None = None) -> NDArray:
        """Servo targets for (validated, clipped) actions (n, 6) of the worlds ``ids``
        (``RX150Robot.action_to_ctrl`` row by row: the same operations)."""
        r = self.single
        if self.action_mode == "absolute":
            return r.ctrl_center + r.ctrl_half_range * actions
        current = self.ctrl if ids is None else self.ctrl[ids]
        target = current + r.delta_scale * actions
        return np.clip(target, r.ctrl_low, r.ctrl_high, out=target)

    def ctrl_to_action(self, ctrl: NDArray) -> NDArray:
        """The absolute-mode actions that command ``ctrl`` (rows)."""
        return self.single.ctrl_to_action(ctrl)

    def step(self, ctrl: NDArray, ids: NDArray[np.intp] | None = None) -> NDArray[np.bool_]:
        """Hold ``ctrl`` for ``frame_skip`` physics steps in the worlds ``ids`` (None: all).

        Returns (n,) bool, False where the physics diverged; the end effector of the sound
        worlds is updated, and their state becomes the one ``recover`` puts back.
        """
        ok = self.physics.step(ctrl, ids)
        if ok.all():
            self._update(ids)
        else:
            self._update((np.arange(self.num_worlds) if ids is None else ids)[ok])
        return ok

    def _update(self, ids: NDArray[np.intp] | None) -> None:
        # Saved after reset and after each sound step (as RX150Env._save_good_state).
        rows: slice | NDArray[np.intp] = slice(None) if ids is None else ids
        q = self.qpos[rows]
        self._good_qpos[rows] = q
        self.ee[rows] = ee_position_rows(q)

    def divergence_message(self, world: int) -> str:
        """``info["physics_error"]`` of a diverged world (as ``RX150Env``), before ``recover``."""
        warnings = self.physics.warnings(world)
        message = f"MuJoCo diverged (warnings: {warnings or 'non-finite state'})"  # as recover()
        error = self.physics.last_error.get(world)
        return message if error is None else f"{message}; MuJoCo error: {error}"

    def recover(self, ids: NDArray[np.intp]) -> None:
        """Put the diverged worlds ``ids`` back at their last sound state, at rest, keeping
        their finite targets (``RX150Robot.recover``)."""
        r = self.single
        ctrl = self.ctrl[ids]
        self.physics.reset(
            ids, self._good_qpos[ids], np.where(np.isfinite(ctrl), ctrl, r.ctrl_center)
        )
        self._update(ids)

    def observe_state(self, out: NDArray) -> None:
        """Write every world's ``state_layout`` blocks into ``out`` (N, state size)."""
        out[:, 0:5] = self.qpos[:, :5]
        out[:, 5:10] = self.qvel[:, :5]
        out[:, 10] = self.qpos[:, self.finger_qpos_adr]
        out[:, 11:14] = self.ee

    def observe_command(self, out: NDArray, actions: NDArray) -> None:
        """Write every world's ``command_layout`` blocks: the latest actions (and in delta
        mode the current targets, normalised as ``RX150Robot.observe_command`` does)."""
        out[:, 0:NUM_ACTIONS] = actions
        if self.action_mode == "delta":
            r = self.single
            out[:, NUM_ACTIONS:] = (self.ctrl - r.ctrl_center) / r.ctrl_half_range

    def render_data(self, world: int = 0) -> mujoco.MjData:
        """World ``world`` as an ``MjData`` with its kinematics computed (to render it)."""
        return self.physics.get_data(world)
