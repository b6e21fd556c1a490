"""The robot layer over N worlds: ``RX150Robot``'s servo interface and state, as arrays.

``BatchRobot`` takes its constants (servo ranges, delta scale, keyframes, joint limits) from
one ``RX150Robot`` and runs N copies of its model in a ``BatchPhysics`` (or, with
``backend="warp"``, a ``WarpPhysics`` of the same interface on MuJoCo Warp). It maps (N, 6)
actions to servo targets, steps, reports the DH end effector of every world, keeps each
world's last sound state and puts it back when a world's physics diverges, exactly as
``RX150Env`` does for one world. Like ``RX150Robot`` it knows no task. In cartesian mode each
world's commanded end-effector pose lives in a ``BatchCartesianCommand`` (the single robot's
``CartesianCommand`` formulas over rows).

Domain randomisation runs per world: ``randomize_world`` draws one world's episode with the
single robot's ``DomainRandomizer`` (which writes it into the single model, the scratch) and
copies the written fields into that world (``RANDOMIZED_FIELDS``); the world's calibration
offsets and its generator (the observation noise's) are kept, and ``observe_state`` corrupts
the readings as ``RX150Robot.observe_state`` does, with the same float64 operations. A model
with a control history (a command delay) gets each reset world's history filled as
``reset_ctrl_history`` fills the single robot's.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.kinematics import NUM_ARM_JOINTS, ee_position_rows
from rx150_env.envs.batch_physics import BatchPhysics
from rx150_env.envs.cartesian import BatchCartesianCommand
from rx150_env.envs.robot import (
    RX150Robot,
    action_targets,
    cartesian_targets,
    finite_targets,
    write_state,
)
from rx150_env.errors import ConfigError, check_choice
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import divergence_message
from rx150_env.sim.randomization import RANDOMIZED_FIELDS, corrupt_readings
from rx150_env.sim.servos import BatchProfiledServos

__all__ = ["BatchRobot", "BACKENDS"]

#: Physics backends of the batched worlds.
BACKENDS = ("mujoco", "warp")


class BatchRobot:
    """N RX150 arms of one model.

    Args:
        robot: The single robot whose model, frame skip and action mapping every world uses.
        num_worlds: Number of worlds (see ``BatchPhysics``).
        nthread: Threads; None for the usable cores (``backend="mujoco"`` only).
        backend: ``"mujoco"`` (``BatchPhysics``: ``mujoco.batch`` on a thread pool) or
            ``"warp"`` (``WarpPhysics``: MuJoCo Warp, float32, on a Warp device).
        device: The Warp device of ``backend="warp"`` (None: Warp's default).

    Attributes:
        ee: (N, 3) DH end-effector positions, updated by ``reset`` and ``step`` (m).
        ee_sensed: (N, 3) the end effector as the sensors see it (DH of the joint readings),
            set by ``observe_state``; the same array as ``ee`` without randomisation.
        randomizer: The single robot's ``DomainRandomizer``, or None.
    """

    def __init__(
        self,
        robot: RX150Robot,
        num_worlds: int,
        nthread: int | None = None,
        backend: str = "mujoco",
        device: str | None = None,
    ) -> None:
        self.single = robot
        backend = check_choice(backend, "backend", BACKENDS)
        self.backend = backend
        self.physics: Any
        if backend == "mujoco":
            if device is not None:
                raise ConfigError(f"device is for backend='warp'; got device={device!r}")
            self.physics = BatchPhysics(robot.model, num_worlds, robot.frame_skip, nthread)
        else:
            if nthread is not None:
                raise ConfigError(
                    f"nthread is for backend='mujoco' (Warp schedules its own); got {nthread!r}"
                )
            from rx150_env.envs.warp_physics import WarpPhysics  # optional: mujoco-warp

            self.physics = WarpPhysics(robot.model, num_worlds, robot.frame_skip, device)
        self.num_worlds = self.physics.num_worlds
        self.action_mode = robot.action_mode
        #: The action's channels and their count (5 in cartesian mode, else 6).
        self.action_names = robot.action_names
        self.num_actions = robot.num_actions
        #: Cartesian mode: every world's commanded end-effector pose (else None).
        self.cartesian = (
            BatchCartesianCommand(robot.cartesian.step, self.num_worlds)
            if robot.cartesian is not None
            else None
        )
        self.finger_qpos_adr = robot.finger_qpos_adr
        n = self.num_worlds
        self.ee = np.zeros((n, 3))
        self._good_qpos = np.zeros((n, robot.model.nq))
        self.randomizer = robot.randomizer
        self.ee_sensed = self.ee if self.randomizer is None else np.zeros((n, 3))
        #: (N, 5) the joint angles as sensed (set by ``observe_state`` with randomisation).
        self._q_sensed = np.zeros((n, NUM_ARM_JOINTS))
        #: Relative mode: (N, 6) the targets a zero action commands (the task writes them).
        self.relative_base = np.tile(robot.ctrl_center, (n, 1))
        if self.randomizer is not None:
            self._fields = {name: self.physics.expand(name) for name in RANDOMIZED_FIELDS}
            self._offset = np.zeros((n, NUM_ARM_JOINTS))
            self._noise = self.randomizer.has_noise
            self._noise_rngs: list[np.random.Generator | None] = [None] * n
        # A history buffer (command delay, identified or drawn) is filled at every reset from
        # a scratch MjData, by the function the single robot uses.
        self._scratch = mujoco.MjData(robot.model) if robot.model.nhistory else None
        # The servo profile (servo_profile=): each world's arm targets reach its servos
        # through its own time-based profile, as the single robot's ProfiledServos.
        self.servos = (
            BatchProfiledServos(robot.servos.settings, n, NUM_ARM_JOINTS)
            if robot.servos is not None
            else None
        )
        self._all = np.arange(n)

    @property
    def qpos(self) -> NDArray[np.float64]:
        """(N, nq) joint positions, live."""
        return self.physics.qpos

    @property
    def q_sensed(self) -> NDArray[np.float64]:
        """(N, 5) joint angles as the sensors see them (the true ones without randomisation)."""
        return self.qpos[:, :NUM_ARM_JOINTS] if self.randomizer is None else self._q_sensed

    @property
    def qvel(self) -> NDArray[np.float64]:
        """(N, nv) joint velocities, live."""
        return self.physics.qvel

    @property
    def ctrl(self) -> NDArray[np.float64]:
        """(N, nu) servo targets, live."""
        return self.physics.ctrl

    def targets(self, ids: NDArray[np.intp] | None = None) -> NDArray[np.float64]:
        """(n, nu) commanded servo targets of the worlds ``ids`` (None: all); with a servo
        profile the arm's are its goals, not its position (``RX150Robot.targets``)."""
        rows: slice | NDArray[np.intp] = slice(None) if ids is None else ids
        if self.servos is None:
            return self.ctrl[rows]
        return np.concatenate([self.servos.goal[rows], self.ctrl[rows, NUM_ARM_JOINTS:]], axis=1)

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.single.dt

    def randomize_world(self, world: int, rng: np.random.Generator) -> dict[str, Any]:
        """Draw world ``world``'s episode from ``rng`` and give the world its model fields
        (before ``reset``; ``RX150Robot.randomize_episode``). ``rng`` keeps drawing the world's
        observation noise. Returns the draw as plain Python (``info["randomization"]``).
        Only with a recipe (``self.randomizer`` is not None)."""
        assert self.randomizer is not None, "randomize_world needs randomize= at construction"
        drawn = self.randomizer.reset(rng)  # writes the draw into the single (scratch) model
        m = self.single.model
        for name, values in self._fields.items():
            values[world] = (
                getattr(m.opt, name[4:]) if name.startswith("opt.") else getattr(m, name)
            )
        draw = self.randomizer.last_draw
        assert draw is not None
        self._offset[world] = draw.calibration_offset
        self._noise_rngs[world] = rng
        return drawn

    def _history_rows(self, ctrl: NDArray) -> NDArray | None:
        """The history ``reset_ctrl_history`` gives a freshly reset MjData with each row of
        ``ctrl`` (it depends on the targets and the history layout only, not on the draw)."""
        d = self._scratch
        if d is None:
            return None
        m = self.single.model
        rows = np.empty((len(ctrl), m.nhistory))
        for row, c in enumerate(ctrl):
            mujoco.mj_resetData(m, d)
            d.ctrl[:] = c
            reset_ctrl_history(m, d)
            rows[row] = d.history
        return rows

    def reset(self, ids: NDArray[np.intp], qpos: ArrayLike, ctrl: ArrayLike) -> None:
        """Put the worlds ``ids`` at rest at ``qpos`` (n, nq) with targets ``ctrl`` (n, nu); in
        cartesian mode they command the pose of their arm targets (``RX150Robot.reset``)."""
        ctrl = self._restart(ids, qpos, ctrl)
        if self.cartesian is not None:
            self.cartesian.reset(ids, ctrl)

    def _restart(self, ids: NDArray[np.intp], qpos: ArrayLike, ctrl: ArrayLike) -> NDArray:
        """The physics part of ``reset`` (a recovery keeps the commanded pose)."""
        ctrl = np.asarray(ctrl, dtype=np.float64).reshape(len(ids), -1)
        self.physics.reset(ids, qpos, ctrl, self._history_rows(ctrl))
        if self.servos is not None:
            self.servos.reset(ids, self.physics.time[ids], ctrl)
        self._update(ids)
        return ctrl

    def action_to_ctrl(self, actions: NDArray, ids: NDArray[np.intp] | None = None) -> NDArray:
        """Servo targets for (validated, clipped) actions (n, ``num_actions``) of the worlds
        ``ids`` (``action_targets`` over rows, or in cartesian mode ``cartesian_targets`` of
        the commanded poses, as ``RX150Robot.action_to_ctrl``)."""
        if self.cartesian is not None:
            return cartesian_targets(
                self.single, self.cartesian.joint_targets(actions, ids), actions
            )
        base = self.relative_base if ids is None else self.relative_base[ids]
        return action_targets(self.single, actions, base, lambda: self.targets(ids))

    def ctrl_to_action(self, ctrl: NDArray) -> NDArray:
        """The absolute-mode actions that command ``ctrl`` (rows)."""
        return self.single.ctrl_to_action(ctrl)

    def step(self, ctrl: NDArray, ids: NDArray[np.intp] | None = None) -> NDArray[np.bool_]:
        """Hold ``ctrl`` for ``frame_skip`` physics steps in the worlds ``ids`` (None: all).

        Returns (n,) bool, False where the physics diverged; the end effector of the sound
        worlds is updated, and their state becomes the one ``recover`` puts back.
        """
        if self.servos is None:
            ok = self.physics.step(ctrl, ids)
        else:
            sel = self._all if ids is None else ids
            ok = self.servos.step(self.physics, ctrl, sel, self.physics.frame_skip)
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
        return divergence_message(self.physics.warnings(world), self.physics.last_error.get(world))

    def recover(self, ids: NDArray[np.intp]) -> None:
        """Put the diverged worlds ``ids`` back at their last sound state, at rest, keeping
        their finite targets (``RX150Robot.recover``)."""
        ctrl = finite_targets(self.single, self.targets(ids))
        # As RX150Robot.recover: the world keeps its draw (and its commanded pose); the history
        # and the profile restart on the targets.
        self._restart(ids, self._good_qpos[ids], ctrl)

    def observe_state(self, out: NDArray, ids: NDArray[np.intp] | None = None) -> None:
        """Write the ``state_layout`` blocks of the worlds ``ids`` (None: all) into their rows
        of ``out`` (N, state size).

        With randomisation the joint blocks are the readings (calibration offsets, and noise
        drawn from each observed world's generator, in world order) and the end-effector block
        is ``ee_sensed``, their DH position, as ``RX150Robot.observe_state``; worlds not in
        ``ids`` draw nothing.
        """
        rows: slice | NDArray[np.intp] = slice(None) if ids is None else ids
        q, qd = self.qpos[rows, :NUM_ARM_JOINTS], self.qvel[rows, :NUM_ARM_JOINTS]
        if self.randomizer is not None:
            # DomainRandomizer.observe_joints over rows: one draw per world, one formula.
            q, qd = q.copy(), qd.copy()
            z = None
            if self._noise:
                worlds = range(self.num_worlds) if ids is None else ids.tolist()
                z = np.empty((len(q), 2 * NUM_ARM_JOINTS))
                rngs = self._noise_rngs
                for row, world in enumerate(worlds):
                    z[row] = rngs[world].standard_normal(2 * NUM_ARM_JOINTS)  # type: ignore[union-attr]
            corrupt_readings(q, qd, self._offset[rows], self.randomizer.recipe, z)
            self._q_sensed[rows] = q
            self.ee_sensed[rows] = ee_position_rows(q)
        finger, ee = self.qpos[rows, self.finger_qpos_adr], self.ee_sensed[rows]
        if ids is None:  # the rows of ``out`` are a view: written in place
            write_state(out, q, qd, finger, ee)
        else:  # a fancy index copies: write the worlds' rows, then put them back
            block = out[ids]
            write_state(block, q, qd, finger, ee)
            out[ids] = block

    def observe_command(self, out: NDArray, actions: NDArray) -> None:
        """Write every world's ``command_layout`` blocks: the latest actions (and in delta
        mode the current targets, normalised as ``RX150Robot.observe_command`` does; in
        cartesian mode the commanded poses)."""
        k = self.num_actions
        out[:, 0:k] = actions
        if self.cartesian is not None:
            out[:, k:] = self.cartesian.pose
        elif self.action_mode == "delta":
            out[:, k:] = self.single.ctrl_to_action(self.targets())

    def render_data(self, world: int = 0) -> mujoco.MjData:
        """World ``world`` as an ``MjData`` with its kinematics computed (to render it)."""
        return self.physics.get_data(world)
