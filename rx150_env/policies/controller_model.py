"""What the scripted controllers believe about the arm: servo gains and a dynamics model.

The scripted policies compensate what a position servo loses (damping drag, gravity droop)
with feed-forward terms computed from a model of the arm. That model is the controller's
belief, configured here and built from the shipped assets, never read from the env's live
``MjModel``: when the simulated arm is perturbed (domain randomisation, identified
parameters), the baseline keeps acting on its nominal belief, as a real controller would,
instead of silently knowing the perturbation.

``ControllerModel()`` (the default) is the shipped nominal arm: the gains and inertias of
``assets/scene.xml``, so the scores are those of a controller that read the live model of an
unperturbed arm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, GRIPPER_HOME, NUM_ARM_JOINTS
from rx150_env.errors import ConfigError, check_number
from rx150_env.sim.model import asset_path

__all__ = ["ControllerModel", "NominalArm", "servo_torque", "require_absolute"]

_GAIN_MAX = 1e4  # N m/rad (kp) or N m s/rad (kv): far above any hobby servo


def require_absolute(env: Any) -> None:
    """Refuse an env in delta mode: the scripted policies output absolute joint targets."""
    mode = env.unwrapped.robot.action_mode
    if mode != "absolute":
        raise ConfigError(f"the scripted baselines need action_mode='absolute'; got {mode!r}")


def servo_torque(
    model: mujoco.MjModel, data: mujoco.MjData, q: NDArray, qd: NDArray, qdd: NDArray
) -> NDArray:
    """Arm joint torques (5,) that produce ``qdd`` at ``(q, qd)`` (``mj_inverse`` on scratch
    ``data``, gripper at home). With zero velocity and acceleration: the gravity torques."""
    data.qpos[:NUM_ARM_JOINTS] = q
    data.qpos[5:7] = (GRIPPER_HOME, -GRIPPER_HOME)
    data.qvel[:] = 0.0
    data.qvel[:NUM_ARM_JOINTS] = qd
    data.qacc[:] = 0.0
    data.qacc[:NUM_ARM_JOINTS] = qdd
    mujoco.mj_inverse(model, data)
    return data.qfrc_inverse[:NUM_ARM_JOINTS].copy()


def _gains(value: Any, name: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    try:
        items = list(np.asarray(value, dtype=object).reshape(-1))
    except (TypeError, ValueError):
        items = []
    if np.ndim(value) != 1 or len(items) != NUM_ARM_JOINTS:
        raise ConfigError(f"{name} must be None or {NUM_ARM_JOINTS} numbers (one per arm joint)")
    return tuple(
        check_number(v, f"{name}[{i}]", 0.0, _GAIN_MAX, low_open=True) for i, v in enumerate(items)
    )


@dataclass(frozen=True)
class ControllerModel:
    """The arm a scripted controller believes it drives.

    Attributes:
        model_file: MJCF of the arm for the gravity and inverse-dynamics terms; None: the
            shipped ``scene.xml`` (the nominal model).
        kp: Position gains of the five arm servos (N m/rad); None: those of ``model_file``.
        kv: Damping gains (N m s/rad); None: those of ``model_file``.
    """

    model_file: str | Path | None = None
    kp: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.model_file is not None:
            if not isinstance(self.model_file, (str, Path)) or not Path(self.model_file).is_file():
                raise ConfigError(
                    f"model_file must be None or an existing MJCF file; got {self.model_file!r}"
                )
        object.__setattr__(self, "kp", _gains(self.kp, "kp"))
        object.__setattr__(self, "kv", _gains(self.kv, "kv"))

    def build(self) -> NominalArm:
        """Compile the model and resolve the gains."""
        return NominalArm(self)


class NominalArm:
    """A built ``ControllerModel``: its own ``MjModel``/``MjData`` and the resolved gains.

    Attributes:
        kp, kv: (5,) arm servo gains the controller uses.
        model: The controller's model (never the env's).
    """

    def __init__(self, config: ControllerModel) -> None:
        path = Path(config.model_file) if config.model_file is not None else asset_path("scene")
        try:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            raise ConfigError(f"model_file {str(path)!r} is not a valid MJCF model: {exc}") from exc
        m = self.model
        try:
            joints = [m.joint(n).id for n in ARM_JOINT_NAMES]
        except KeyError as exc:
            raise ConfigError(f"model_file {str(path)!r} lacks the arm joints: {exc}") from exc
        if not np.array_equal(m.jnt_dofadr[joints], np.arange(NUM_ARM_JOINTS)):
            raise ConfigError(f"model_file {str(path)!r}: the arm joints must come first")
        self.data = mujoco.MjData(m)
        nominal_kp = m.actuator_gainprm[:NUM_ARM_JOINTS, 0].copy()
        nominal_kv = -m.actuator_biasprm[:NUM_ARM_JOINTS, 2].copy()
        self.kp = np.array(config.kp) if config.kp is not None else nominal_kp
        self.kv = np.array(config.kv) if config.kv is not None else nominal_kv
        self.config = config

    def torque(self, q: NDArray, qd: NDArray, qdd: NDArray) -> NDArray:
        """Arm joint torques (5,) the model needs for ``qdd`` at ``(q, qd)``."""
        return servo_torque(self.model, self.data, q, qd, qdd)

    def gravity(self, q: NDArray) -> NDArray:
        """Gravity torques (5,) at rest at ``q``."""
        zero = np.zeros(NUM_ARM_JOINTS)
        return servo_torque(self.model, self.data, q, zero, zero)
