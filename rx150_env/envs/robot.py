"""The robot layer shared by every task: model, servo targets, joint state, physics recovery.

``RX150Robot`` knows nothing about goals, rewards or scenes beyond the MJCF it is given. It
builds the model (a task may add objects through an ``MjSpec`` callback before compilation),
maps normalised joint-position actions onto the position servos, steps the physics, writes
the shared observation blocks (joint state, gripper, DH end effector; the command blocks at
the end), and detects physics divergence and puts back the last finite state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, NUM_ARM_JOINTS, ee_position_single
from rx150_env.envs.cartesian import CARTESIAN_ACTIONS, CartesianCommand
from rx150_env.envs.layout import ObsLayout
from rx150_env.errors import ConfigError, check_choice, check_number
from rx150_env.sim.assets import SCENES, asset_path
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import (
    as_params,
    compile_model,
    divergence_message,
    sound_state,
    warning_counts,
)
from rx150_env.sim.params import ModelParams
from rx150_env.sim.randomization import (
    DomainRandomizer,
    load_recipe,
)
from rx150_env.sim.servos import ProfiledServos, load_profile_settings

__all__ = [
    "RX150Robot",
    "ACTUATOR_NAMES",
    "ACTION_MODES",
    "NUM_ACTIONS",
    "ROBOT_STATE_LAYOUT",
    "COMMAND_LAYOUTS",
    "SceneEditor",
    "action_targets",
    "cartesian_targets",
    "finite_targets",
    "reset_actions",
    "validate_actions",
    "write_state",
]

ACTUATOR_NAMES = (*ARM_JOINT_NAMES, "gripper")
ACTION_MODES = ("absolute", "delta", "relative", "cartesian")
NUM_ACTIONS = len(ACTUATOR_NAMES)
#: The robot's shared block at the start of every observation.
ROBOT_STATE_LAYOUT = ObsLayout(
    [
        (
            "joint_pos",
            NUM_ARM_JOINTS,
            "rad",
            "joint angles: waist, shoulder, elbow, wrist_angle, wrist_rotate",
        ),
        ("joint_vel", NUM_ARM_JOINTS, "rad/s", "joint velocities"),
        ("gripper_pos", 1, "m", "left finger position (gripper opening per finger)"),
        ("ee_pos", 3, "m", "end-effector (ee_gripper) position, DH FK"),
    ]
)
# Its blocks over the last axis, written on every step (prebuilt: no lookup on the hot path).
_JOINT_POS, _JOINT_VEL, _EE_POS = (
    (..., ROBOT_STATE_LAYOUT[name]) for name in ("joint_pos", "joint_vel", "ee_pos")
)
_GRIPPER_POS = (..., ROBOT_STATE_LAYOUT["gripper_pos"].start)  # one entry: a float per world
_PREV_ACTION = (
    "prev_action",
    NUM_ACTIONS,
    "-",
    "previous action (absolute mode: the normalised servo targets; delta mode: the delta)",
)
#: The robot's command block at the end of every observation, per action mode. In delta mode
#: the current targets are observed too: the action adds to them, so without them the
#: observation would not be Markov.
COMMAND_LAYOUTS = {
    "absolute": ObsLayout([_PREV_ACTION]),
    "delta": ObsLayout(
        [
            _PREV_ACTION,
            (
                "servo_target",
                NUM_ACTIONS,
                "-",
                "current servo targets, normalised as an absolute action (delta mode only)",
            ),
        ]
    ),
    # Cartesian mode: the deltas add to the commanded pose, observed for the same reason.
    "cartesian": ObsLayout(
        [
            (
                "prev_action",
                len(CARTESIAN_ACTIONS),
                "-",
                "previous action: dx, dy, dz, dyaw, gripper",
            ),
            ("ee_command", 4, "m, rad", "commanded end-effector x, y, z and wrist yaw (cartesian)"),
        ]
    ),
}
# Relative mode observes only the previous action (the correction): the reference it corrects
# is the task's, and the task observes it.
COMMAND_LAYOUTS["relative"] = ObsLayout([_PREV_ACTION])
#: Adds objects to the scene before it is compiled (``Task.build_scene``).
SceneEditor = Callable[[mujoco.MjSpec], None]


def validate_actions(
    actions: Any, num_worlds: int | None = None, names: tuple[str, ...] = ACTUATOR_NAMES
) -> NDArray:
    """Check an action ((6,), ``num_worlds`` None) or one row per world ((N, 6)) and clip it
    to [-1, 1]: the one check the single and the batched env run before any physics.
    ``names``: the action's channels (``RX150Robot.action_names``; 5 in cartesian mode).

    Raises:
        ConfigError: a wrong shape, or NaN / inf (naming the worlds that sent them).
    """
    a = np.asarray(actions, dtype=np.float64)
    rows = num_worlds is not None
    n = len(names)
    if a.shape != ((num_worlds, n) if rows else (n,)):
        what = f"({num_worlds}, {n}) (one row per world: " if rows else f"({n},) ("
        raise ConfigError(
            f"action{'s' if rows else ''} must have shape {what}{', '.join(names)}); "
            f"got shape {a.shape}"
        )
    # A finite sum proves every entry finite (one reduction on the hot path); an infinite sum
    # of finite entries (overflow) passes the second look.
    if not math.isfinite(a.sum()):
        if not rows and not np.isfinite(a).all():
            raise ConfigError(f"action contains NaN or inf: {a.tolist()}; allowed range [-1, 1]")
        if rows:
            bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
            if bad.size:
                raise ConfigError(
                    f"actions of world(s) {bad.tolist()} contain NaN or inf "
                    f"(world {bad[0]}: {a[bad[0]].tolist()}); allowed range [-1, 1]"
                )
    return a.clip(-1.0, 1.0)


def action_targets(
    robot: RX150Robot, actions: NDArray, relative_base: NDArray, current: Callable[[], NDArray]
) -> NDArray:
    """Servo targets for validated, clipped actions in [-1, 1]^6: one (6,) action or (N, 6)
    rows (the batched env), with the same float64 operations.

    ``absolute``: centre + half range x action; ``relative``: ``relative_base`` (what a zero
    action commands, set by the task) + delta scale x action; ``delta``: the ``current()``
    targets + delta scale x action. Relative and delta targets are clipped to the servo range.
    """
    if robot.action_mode == "absolute":
        return robot.ctrl_center + robot.ctrl_half_range * actions
    base = relative_base if robot.action_mode == "relative" else current()
    target = base + robot.delta_scale * actions
    return np.clip(target, robot.ctrl_low, robot.ctrl_high, out=target)


def cartesian_targets(robot: RX150Robot, q: NDArray, actions: NDArray) -> NDArray:
    """Servo targets in cartesian mode: the IK's arm joints ``q`` and the gripper channel of
    the actions, absolute (centre + half range x action). One (5,) world or (N, 5) rows."""
    grip = robot.ctrl_center[-1] + robot.ctrl_half_range[-1] * actions[..., -1]
    return np.concatenate([q, np.expand_dims(grip, -1)], axis=-1)


def finite_targets(robot: RX150Robot, ctrl: NDArray) -> NDArray:
    """The targets a recovery keeps: ``ctrl`` where finite, the servo centre elsewhere (one
    world or rows). Actions are validated, so they always are; the guard keeps it so."""
    return np.where(np.isfinite(ctrl), ctrl, robot.ctrl_center)


def write_state(out: NDArray, q: Any, qd: Any, finger: Any, ee: Any) -> None:
    """Write the robot's ``state_layout`` blocks: the one observation writer of one world
    (``out`` (size,), ``q``/``qd`` (5,), ``finger`` a float, ``ee`` three floats) and of rows
    (``out`` (n, size), ``q``/``qd`` (n, 5), ``finger`` (n,), ``ee`` (n, 3)). The joint
    blocks are what the encoders report (the true angles without randomisation) and the
    end-effector block is their DH position."""
    out[_JOINT_POS] = q
    out[_JOINT_VEL] = qd
    out[_GRIPPER_POS] = finger
    out[_EE_POS] = ee


def reset_actions(robot: RX150Robot, ctrl: NDArray) -> NDArray:
    """The "previous action" an episode starts with, for the start targets ``ctrl`` of one
    world (6,) or rows (n, 6): the action that holds them. In absolute mode the normalised
    targets; in delta and relative mode zero (so that the first step's smoothness term
    compares like with like); in cartesian mode zero deltas and the absolute gripper channel.
    """
    if robot.action_mode == "absolute":
        return robot.ctrl_to_action(ctrl)
    out = np.zeros((*np.shape(ctrl)[:-1], robot.num_actions))
    if robot.cartesian is not None:
        out[..., -1] = robot.ctrl_to_action(ctrl)[..., -1]
    return out


def _scene_path(scene: str | Path) -> Path:
    """A shipped scene name (``model.SCENES``) or a path to an MJCF file."""
    if isinstance(scene, str) and scene in SCENES:
        return asset_path(scene)
    if isinstance(scene, (str, Path)):
        return Path(scene)
    raise ConfigError(f"scene must be one of {SCENES} or an MJCF path; got {scene!r}")


class RX150Robot:
    """The simulated arm: MuJoCo model and data plus the servo command interface.

    Args:
        xml_file: MJCF path; overrides ``scene`` (Gymnasium's keyword).
        frame_skip: Physics steps per control step (2 ms each).
        action_mode: ``"absolute"`` maps [-1, 1] linearly onto each actuator's range;
            ``"delta"`` adds ``action * max_delta`` to the current targets; ``"relative"``
            adds it to ``relative_base``, the reference targets the task sets every step
            (only tasks with ``supports_relative`` accept it); ``"cartesian"``
            takes 5 numbers (end-effector dx, dy, dz, wrist yaw, gripper) through the IK
            (``rx150_env.envs.cartesian``).
        max_delta: Largest change of a target per control step in delta mode (in relative
            mode: largest correction around the reference), per actuator (rad for the arm
            joints; the gripper's is scaled to its 22 mm range).
        scene: The scene to build when ``xml_file`` is None: a shipped scene name
            (``rx150_env.sim.model.SCENES``) or an MJCF path. Tasks declare theirs.
        edit_scene: Called with the scene's ``mujoco.MjSpec`` before compilation (a task adds
            its objects there); None for none.
        randomize: Domain randomisation (``rx150_env.sim.randomization.load_recipe``): None (off),
            ``"default"``, a mapping or a YAML path. Drawn per episode by ``randomize_episode``.
        servo_profile: The servo-faithful option (``rx150_env.sim.servos``): None (step
            targets), ``"interbotix"`` or ``{"moving_time": s, "accel_time": s}``: the arm's
            targets reach the MuJoCo servos through the Dynamixel time-based profile.
        model_params: Identified parameters (``ModelParams`` or a ``params.yaml`` path from
            ``rx150 sysid``), applied to the compiled model; randomisation varies around them.
        cartesian_step: End-effector travel (m) per unit action per step in cartesian mode.

    Attributes:
        num_actions: 6 (one per actuator) in the joint modes, 5 in cartesian mode.
        state_layout: The observation blocks the robot writes first (``ROBOT_STATE_LAYOUT``).
        command_layout: The blocks it writes last: ``prev_action``, and in delta mode
            ``servo_target`` (the current targets in normalised units, so that the delta
            observation is Markov).
    """

    def __init__(
        self,
        xml_file: str | Path | None = None,
        frame_skip: int = 10,
        action_mode: str = "absolute",
        max_delta: float = 0.05,
        *,
        scene: str | Path = "scene",
        edit_scene: SceneEditor | None = None,
        randomize: Any = None,
        servo_profile: Any = None,
        model_params: Any = None,
        cartesian_step: float = 0.01,
    ) -> None:
        self.recipe = load_recipe(randomize)
        if model_params is not None and not isinstance(
            model_params, (ModelParams, Mapping, str, Path)
        ):
            raise ConfigError(
                f"model_params must be None, a ModelParams, a mapping of its fields or a "
                f"params.yaml path; got {model_params!r}"
            )
        #: Identified parameters (``rx150 sysid``) the model runs with, or None (shipped values).
        self.model_params = None if model_params is None else as_params(model_params)
        profile = load_profile_settings(servo_profile)
        self.frame_skip = check_number(frame_skip, "frame_skip", 1, 1000, integer=True)
        self.action_mode = check_choice(action_mode, "action_mode", ACTION_MODES)
        self.max_delta = check_number(max_delta, "max_delta", 0.0, 1.0, low_open=True, unit="rad")
        step = check_number(cartesian_step, "cartesian_step", 0.0, 0.05, low_open=True, unit="m")
        #: The commanded end-effector pose (cartesian mode only, else None).
        self.cartesian = CartesianCommand(step) if self.action_mode == "cartesian" else None
        #: The action's channels: the actuators, or ``CARTESIAN_ACTIONS`` in cartesian mode.
        self.action_names = CARTESIAN_ACTIONS if self.cartesian is not None else ACTUATOR_NAMES
        self.num_actions = len(self.action_names)
        if xml_file is not None and not isinstance(xml_file, (str, Path)):
            raise ConfigError(f"xml_file must be None or a path; got {xml_file!r}")
        path = Path(xml_file) if xml_file is not None else _scene_path(scene)
        if not path.is_file():
            raise ConfigError(f"xml_file {str(path)!r} does not exist")
        self.xml_file = path
        max_delay = self.recipe.command_delay[1] if self.recipe is not None else 0.0
        self.model = compile_model(
            path, self.model_params, edit_scene=edit_scene, max_delay=max_delay
        )
        self.data = mujoco.MjData(self.model)
        self._check_rx150_model(path)
        self._servo_constants()
        self._keyframes = {self.model.key(i).name: i for i in range(self.model.nkey)}
        self.state_layout = ROBOT_STATE_LAYOUT
        self.command_layout = COMMAND_LAYOUTS[self.action_mode]
        self._good_qpos = self.data.qpos.copy()
        self._good_qvel = self.data.qvel.copy()
        self.ee: tuple[float, float, float] = self.ee_position()
        #: The end effector as the sensors see it (DH of the joint readings), set by
        #: ``observe_state``: the true ``ee`` without randomisation.
        self.ee_sensed: tuple[float, float, float] = self.ee
        #: The joint angles as the sensors see them, set by ``observe_state``.
        self.q_sensed: NDArray = self.data.qpos[:NUM_ARM_JOINTS]
        # Randomised around the model as compiled, identified parameters included: they are
        # the nominal of this arm.
        self.randomizer = (
            DomainRandomizer(self.model, self.recipe, n_joints=NUM_ARM_JOINTS)
            if self.recipe is not None
            else None
        )
        self.servos = ProfiledServos(profile, NUM_ARM_JOINTS) if profile is not None else None
        # Observation noise is drawn from the env's generator (set per episode).
        self._noise_rng = np.random.default_rng(0)

    def _check_rx150_model(self, path: Path) -> None:
        """Look up the RX150's named actuators, joints and site, and check their order."""
        try:
            self._lookup_names()
        except KeyError as exc:  # a model without the RX150's names
            raise ConfigError(
                f"xml_file {str(path)!r} is not an RX150 model: it needs actuators "
                f"{ACTUATOR_NAMES}, joints {ARM_JOINT_NAMES} and left_finger, and the site "
                f"ee_gripper ({exc})"
            ) from exc
        if not np.array_equal(self.actuator_ids, np.arange(NUM_ACTIONS)):
            raise ConfigError(
                f"xml_file {str(path)!r}: actuators must be {ACTUATOR_NAMES} in this order"
            )
        # The observation and the tasks read qpos[:NUM_ARM_JOINTS] and qvel[:NUM_ARM_JOINTS] on
        # the hot path.
        first = np.arange(NUM_ARM_JOINTS)
        if not (
            np.array_equal(self.arm_qpos_adr, first) and np.array_equal(self.arm_dof_adr, first)
        ):
            raise ConfigError(
                f"xml_file {str(path)!r}: the arm joints must come first in qpos and qvel, in "
                f"the order {ARM_JOINT_NAMES}"
            )

    def _servo_constants(self) -> None:
        """The action mapping's constants (servo ranges, delta scale), the servo gains and
        the arm's joint limits, from the compiled model."""
        m = self.model
        lo, hi = m.actuator_ctrlrange.T.copy()
        self.ctrl_low, self.ctrl_high = lo, hi
        self.ctrl_center = 0.5 * (lo + hi)
        self.ctrl_half_range = 0.5 * (hi - lo)
        # Delta mode: the arm joints move max_delta rad; the gripper the same fraction of range.
        self.delta_scale = np.full(NUM_ACTIONS, self.max_delta)
        self.delta_scale[-1] = self.max_delta / np.pi * self.ctrl_half_range[-1] * 2
        #: Relative mode: the targets a zero action commands (the task writes them).
        self.relative_base = self.ctrl_center.copy()
        self.kp = m.actuator_gainprm[:, 0].copy()
        self.kv = -m.actuator_biasprm[:, 2].copy()
        self.joint_low = m.jnt_range[[m.joint(n).id for n in ARM_JOINT_NAMES], 0].copy()
        self.joint_high = m.jnt_range[[m.joint(n).id for n in ARM_JOINT_NAMES], 1].copy()

    def _lookup_names(self) -> None:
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
            raise ConfigError(f"keyframe must be one of {tuple(self._keyframes)}; got {name!r}")
        k = self._keyframes[name]
        return self.model.key_qpos[k].copy(), self.model.key_ctrl[k].copy()

    def randomize_episode(self, np_random: np.random.Generator) -> dict[str, Any]:
        """Draw this episode's randomisation from ``np_random`` and apply it (before ``reset``).

        Returns the values drawn (plain Python, for ``info["randomization"]``); the same
        generator keeps drawing the observation noise during the episode. Only call with a
        recipe (``self.randomizer`` is not None).
        """
        assert self.randomizer is not None, "randomize_episode needs randomize= at construction"
        self._noise_rng = np_random
        return self.randomizer.reset(np_random)

    def reset(self, qpos: NDArray, ctrl: NDArray) -> None:
        """Put the arm at rest at ``qpos`` with servo targets ``ctrl``."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = ctrl
        self._start_servos()
        mujoco.mj_forward(self.model, self.data)
        self.ee = self.ee_position()
        self._save_good_state()
        if self.cartesian is not None:
            self.cartesian.reset(ctrl)

    def set_arm_velocity(self, qvel: NDArray) -> None:
        """Give the arm joints velocities ``qvel`` (rad/s) right after ``reset``."""
        self.data.qvel[:NUM_ARM_JOINTS] = qvel
        mujoco.mj_forward(self.model, self.data)
        self._save_good_state()

    def _start_servos(self) -> None:
        # After mj_resetData: the delayed servos' history and the profiles start on the targets.
        reset_ctrl_history(self.model, self.data)
        if self.servos is not None:
            self.servos.reset(self.data)

    @property
    def targets(self) -> NDArray:
        """The commanded servo targets (with a servo profile: its goals, not its position)."""
        if self.servos is None:
            return self.data.ctrl
        return np.append(self.servos.profile.goal, self.data.ctrl[NUM_ARM_JOINTS:])

    def action_to_ctrl(self, action: NDArray) -> NDArray:
        """Servo targets for a (validated, clipped) action in [-1, 1]^num_actions."""
        if self.cartesian is not None:
            return cartesian_targets(self, self.cartesian.joint_targets(action), action)
        return action_targets(self, action, self.relative_base, lambda: self.targets)

    def ctrl_to_action(self, ctrl: NDArray) -> NDArray:
        """The absolute-mode action that commands ``ctrl`` (inverse of ``action_to_ctrl``)."""
        return (np.asarray(ctrl) - self.ctrl_center) / self.ctrl_half_range

    def step(self, ctrl: NDArray) -> bool:
        """Hold ``ctrl`` for ``frame_skip`` physics steps; False if the physics diverged.

        After a False, call ``recover`` before reading the state.
        """
        if self.servos is None:
            self.data.ctrl[:] = ctrl
            mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        else:
            self.servos.step(self.model, self.data, ctrl, self.frame_skip)
        if not sound_state(self.data.warning.number, self.data.qvel):
            return False
        self.ee = self.ee_position()
        self._save_good_state()
        return True

    def _save_good_state(self) -> None:
        # Saved after reset and after each step that passed the divergence check (not before
        # a step), so a state corrupted between steps is never the one restored.
        np.copyto(self._good_qpos, self.data.qpos)
        np.copyto(self._good_qvel, self.data.qvel)

    def recover(self) -> str:
        """Put back the last finite state, at rest; returns what went wrong (for ``info``)."""
        warnings = warning_counts(self.data.warning.number)
        ctrl = np.array(self.targets)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self._good_qpos
        self.data.qvel[:] = 0.0
        self.data.ctrl[:] = finite_targets(self, ctrl)
        self._start_servos()
        mujoco.mj_forward(self.model, self.data)
        self.ee = self.ee_position()
        return divergence_message(warnings)

    def ee_position(self) -> tuple[float, float, float]:
        """DH position of the ee_gripper point from the current joint angles (m).

        ``reset`` and ``step`` store it in ``self.ee`` once per control step, which is what the
        observation and the tasks read.
        """
        return ee_position_single(self.data.qpos[:NUM_ARM_JOINTS])

    def observe_state(self, out: NDArray) -> None:
        """Write the ``state_layout`` blocks into ``out`` (a float32 view of that size).

        With randomisation the joint blocks are what the encoders report (calibration offsets
        and noise) and the end-effector block is the DH position of those readings; the physics
        and the tasks keep the true state.
        """
        d = self.data
        if self.randomizer is None:
            q, qd = d.qpos[:NUM_ARM_JOINTS], d.qvel[:NUM_ARM_JOINTS]
            self.ee_sensed = self.ee
        else:
            q, qd = self.randomizer.observe_joints(d.qpos, d.qvel, self._noise_rng)
            self.ee_sensed = ee_position_single(q)
        self.q_sensed = q
        write_state(out, q, qd, d.qpos[self.finger_qpos_adr], self.ee_sensed)

    def observe_command(self, out: NDArray, action: NDArray) -> None:
        """Write the ``command_layout`` blocks: the latest action (and the targets in delta)."""
        if self.cartesian is not None:
            out[: self.num_actions] = action
            out[self.num_actions :] = self.cartesian.pose
            return
        out[0:NUM_ACTIONS] = action
        if self.action_mode == "delta":
            out[NUM_ACTIONS:] = self.ctrl_to_action(self.targets)
