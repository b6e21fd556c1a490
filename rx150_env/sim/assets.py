"""Where the shipped MJCF scenes live, in a source tree and in an installed wheel.

The top-level ``assets/`` folder ships inside the wheel as the ``rx150_env.assets`` package, so
an installed (non-editable) package loads the same files as a source checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from rx150_env.errors import ConfigError

__all__ = ["SCENES", "asset_path"]

#: Scenes shipped with the package (file names in ``assets/`` without ``.xml``): the robot
#: alone, the robot on the floor with lights and cameras, or the robot on a desk with a cube
#: and a target marker (``scene_table``). A task names one as its ``scene``; a new scene is a
#: file in ``assets/`` plus its name here.
SCENES = ("rx150", "scene", "scene_table")


def _assets_dir() -> Path:
    # In a wheel the assets sit inside the package; rx150_env.assets is a namespace package,
    # so resolve it through the parent (resources.files of a namespace is not a plain path).
    installed = Path(str(resources.files("rx150_env") / "assets"))
    if (installed / "rx150.xml").is_file():
        return installed
    # A source tree (editable install or never installed): the top-level assets/ folder.
    return Path(__file__).resolve().parents[2] / "assets"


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
