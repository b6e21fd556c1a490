"""Loading the RX150 model: a shipped scene or any RX150 MJCF, with identified parameters."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco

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
]


def _as_params(params: ModelParams | Mapping[str, Any] | str | Path) -> ModelParams:
    if isinstance(params, ModelParams):
        return params
    if isinstance(params, (str, Path)):
        return load_params(params).params
    if isinstance(params, Mapping):  # the ``params`` section of a params.yaml, embedded
        fields = tuple(ModelParams.__dataclass_fields__)
        check_keys(params, fields, "model_params")
        missing = [k for k in fields if k not in params]
        if missing:
            raise ConfigError(f"model_params: missing {missing} (a mapping needs all of {fields})")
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
    xml_file: str | Path, params: ModelParams | str | Path | None = None
) -> mujoco.MjModel:
    """Compile an RX150 MJCF; with ``params``, apply identified parameters.

    With ``params`` the arm actuators get a history buffer long enough for any command delay
    up to ``MAX_DELAY_S`` (``reserve_delay_history``), so the delay can be changed later with
    ``apply_model_params`` on the same model.

    Args:
        xml_file: MJCF path.
        params: ``ModelParams``, or a ``params.yaml`` path (``rx150 sysid`` output).
    """
    if params is None:
        return mujoco.MjModel.from_xml_path(str(xml_file))
    p = _as_params(params)
    spec = mujoco.MjSpec.from_file(str(xml_file))
    reserve_delay_history(spec, xml_file)
    return apply_model_params(spec.compile(), p)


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
