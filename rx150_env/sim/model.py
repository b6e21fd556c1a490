"""Loading the RX150 model: a shipped scene or any RX150 MJCF, with identified parameters."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from rx150_env.errors import ConfigError, check_keys
from rx150_env.sim.assets import SCENES, asset_path
from rx150_env.sim.delay import reserve_delay_history
from rx150_env.sim.params import ModelParams, apply_model_params, load_params

__all__ = [
    "asset_path",
    "load_model",
    "compile_model",
    "reserve_delay_history",
    "as_params",
    "SCENES",
    "DIVERGENCE_WARNINGS",
    "STATE_LIMIT",
    "sound_state",
    "warning_counts",
    "divergence_message",
]

#: MuJoCo warnings that mean a state can no longer be trusted: the divergence check of the
#: single env (``RX150Robot``), the batched physics and the mirror's simulated driver.
DIVERGENCE_WARNINGS = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADCTRL),
    ]
)
#: |qvel| beyond this (rad/s) is divergence even if MuJoCo has not noticed.
STATE_LIMIT = 1e6


def sound_state(counts: np.ndarray, qvel: np.ndarray) -> Any:
    """The divergence check of the single env and the batched physics, one formula: True
    where no divergence warning was counted and every ``|qvel|`` is below ``STATE_LIMIT``
    (NaN fails the comparison too, so one reduction covers both).

    One world: ``counts`` is ``MjData.warning.number`` (mjNWARNING,) and ``qvel`` (nv,), and
    the answer a bool; rows: (n, mjNWARNING) and (n, nv), and an (n,) bool array.
    """
    if qvel.ndim == 1:  # one world, on the hot path: Python's short circuit, no array algebra
        warned = counts.any() and counts[DIVERGENCE_WARNINGS].any()
        return not warned and np.abs(qvel).max() < STATE_LIMIT
    warned = counts[..., DIVERGENCE_WARNINGS].any(axis=-1)
    return ~warned & (np.abs(qvel).max(axis=-1) < STATE_LIMIT)


def warning_counts(counts: Any) -> dict[str, int]:
    """The nonzero MuJoCo warning counters of one world (``MjData.warning.number``), by name."""
    return {mujoco.mjtWarning(i).name: int(n) for i, n in enumerate(counts) if n}


def divergence_message(warnings: Mapping[str, int], error: str | None = None) -> str:
    """``info["physics_error"]`` of a world whose physics diverged (one world or one of many):
    its warning counters by name (none: the state went non-finite or huge) and MuJoCo's own
    error, where the step raised one."""
    message = f"MuJoCo diverged (warnings: {dict(warnings) or 'non-finite state'})"
    return message if error is None else f"{message}; MuJoCo error: {error}"


def _as_params(params: ModelParams | Mapping[str, Any] | str | Path) -> ModelParams:
    if isinstance(params, ModelParams):
        return params
    if isinstance(params, (str, Path)):
        return load_params(params).params
    if isinstance(params, Mapping):  # the ``params`` section of a params.yaml, embedded
        fields = tuple(ModelParams.__dataclass_fields__)
        check_keys(params, fields, "model_params")
        # gravity, payload and torque_scale may be left out: their priors (1, 0, 1).
        required = ("kp", "kv", "damping", "frictionloss", "armature", "delay")
        missing = [k for k in required if k not in params]
        if missing:
            raise ConfigError(f"model_params: missing {missing} (a mapping needs {required})")
        return ModelParams(**params)
    raise TypeError(
        f"params must be None, a ModelParams, a mapping of its fields or a params.yaml path; "
        f"got {params!r}"
    )


def as_params(params: ModelParams | Mapping[str, Any] | str | Path) -> ModelParams:
    """``params`` as ``ModelParams`` (a ``params.yaml`` path is loaded safely; a mapping is
    the ``params`` section of one, as a training run's ``config.yaml`` embeds it)."""
    return _as_params(params)


def compile_model(
    xml_file: str | Path,
    params: ModelParams | str | Path | None = None,
    *,
    edit_scene: Callable[[mujoco.MjSpec], None] | None = None,
    max_delay: float = 0.0,
) -> mujoco.MjModel:
    """Compile an RX150 MJCF: the one place a model is built, for every env, tool and driver.

    With ``params`` the arm actuators get a history buffer long enough for any command delay
    up to ``MAX_DELAY_S`` (``reserve_delay_history``), and the identified parameters are
    applied, so the delay can be changed later with ``apply_model_params`` on the same model.

    Args:
        xml_file: MJCF path.
        params: ``ModelParams``, or a ``params.yaml`` path (``rx150 sysid`` output).
        edit_scene: Called on the ``mujoco.MjSpec`` before compilation (a task's objects).
        max_delay: Randomised command delays up to this (s) need a control history too
            (``rx150_env.sim.randomization.add_command_history``).

    Raises:
        ConfigError: the file is not valid MJCF or does not compile (naming the file).
    """
    p = None if params is None else _as_params(params)
    try:
        spec = mujoco.MjSpec.from_file(str(xml_file))
    except ValueError as exc:  # MuJoCo's parse error does not name the keyword
        raise ConfigError(f"xml_file {str(xml_file)!r} is not a valid MJCF model: {exc}") from exc
    if edit_scene is not None:
        edit_scene(spec)
    if p is not None:  # an identified delay (plus any randomised one) needs a history
        reserve_delay_history(spec, xml_file)
    if max_delay > 0.0:  # the command delay needs a control history, sized at compile time
        from rx150_env.sim.randomization import add_command_history

        add_command_history(spec, max_delay)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ConfigError(
            f"xml_file {str(xml_file)!r} does not compile"
            f"{' with the task objects' if edit_scene is not None else ''}: {exc}"
        ) from exc
    return model if p is None else apply_model_params(model, p)


def load_model(
    scene: str = "scene", params: ModelParams | str | Path | None = None
) -> mujoco.MjModel:
    """Compile a shipped MJCF into an ``mujoco.MjModel``.

    Args:
        scene: ``"scene"`` (robot, floor, lights, cameras), ``"rx150"`` (robot alone) or
            ``"scene_table"`` (robot on a desk with a cube and a target marker).
        params: Identified parameters (``ModelParams`` or a ``params.yaml`` path) to apply;
            None: the shipped values.
    """
    return compile_model(asset_path(scene), params)
