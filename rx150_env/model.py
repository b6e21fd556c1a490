"""Where the MJCF lives and how to load it, optionally with identified parameters.

The top-level ``assets/`` folder ships inside the wheel as the ``rx150_env.assets`` package, so
an installed (non-editable) package loads the same files as a source checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco

from rx150_env.errors import ConfigError

if TYPE_CHECKING:
    from rx150_env.model_params import ModelParams

__all__ = ["asset_path", "load_model", "compile_model", "SCENES"]

#: Scenes shipped with the package (file names in ``assets/`` without ``.xml``): the robot
#: alone, or the robot in a scene with floor/lights. A task names one as its ``scene``; a new
#: scene is a file in ``assets/`` plus its name here.
SCENES = ("rx150", "scene")
# Linear interpolation of the actuator history: a delay between two physics steps is honoured.
_HISTORY_INTERP = 1


def _assets_dir() -> Path:
    # In a wheel the assets sit inside the package; rx150_env.assets is a namespace package,
    # so resolve it through the parent (resources.files of a namespace is not a plain path).
    installed = Path(str(resources.files("rx150_env") / "assets"))
    if (installed / "rx150.xml").is_file():
        return installed
    # A source tree (editable install or never installed): the top-level assets/ folder.
    return Path(__file__).resolve().parent.parent / "assets"


def asset_path(scene: str = "scene") -> Path:
    """Absolute path of a shipped MJCF file.

    Args:
        scene: One of ``SCENES`` (a file name without ``.xml``).

    Raises:
        ConfigError: unknown scene name (a ``ValueError``).
    """
    if scene not in SCENES:
        raise ConfigError(f"scene must be one of {SCENES}; got {scene!r}")
    return _assets_dir() / f"{scene}.xml"


def _as_params(params: ModelParams | str | Path) -> ModelParams:
    from rx150_env.model_params import ModelParams, load_params

    if isinstance(params, ModelParams):
        return params
    if isinstance(params, (str, Path)):
        return load_params(params).params
    raise TypeError(f"params must be None, a ModelParams or a params.yaml path; got {params!r}")


def compile_model(
    xml_file: str | Path, params: ModelParams | str | Path | None = None
) -> mujoco.MjModel:
    """Compile an RX150 MJCF; with ``params``, apply identified parameters.

    With ``params`` the arm actuators get a history buffer long enough for any command delay
    up to ``MAX_DELAY_S`` (MuJoCo's native ``actuator_delay``), so the delay can be changed
    later with ``apply_model_params`` on the same model.

    Args:
        xml_file: MJCF path.
        params: ``ModelParams``, or a ``params.yaml`` path (``rx150 sysid`` output).
    """
    if params is None:
        return mujoco.MjModel.from_xml_path(str(xml_file))
    from rx150_env.kinematics import ARM_JOINT_NAMES
    from rx150_env.model_params import MAX_DELAY_S, apply_model_params

    p = _as_params(params)
    spec = mujoco.MjSpec.from_file(str(xml_file))
    nsample = int(round(MAX_DELAY_S / spec.option.timestep)) + 2
    for name in ARM_JOINT_NAMES:
        act = spec.actuator(name)
        if act is None:
            raise ValueError(f"{xml_file}: not an RX150 model (no actuator {name!r})")
        act.nsample = nsample
        act.interp = _HISTORY_INTERP
    model = spec.compile()
    return apply_model_params(model, p)


def load_model(
    scene: str = "scene", params: ModelParams | str | Path | None = None
) -> mujoco.MjModel:
    """Compile a shipped MJCF into an ``mujoco.MjModel``.

    Args:
        scene: ``"scene"`` (robot, floor, lights, cameras) or ``"rx150"`` (robot alone).
        params: Identified parameters (``ModelParams`` or a ``params.yaml`` path) to apply;
            None: the shipped values.
    """
    return compile_model(asset_path(scene), params)
