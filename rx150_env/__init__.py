"""rx150-env: a MuJoCo simulator and Gymnasium environments for the ReactorX-150 arm.

Importing the package registers every id of ``ENV_SPECS`` (``RX150Waypoints-v0``,
``RX150Reach-v0``, ``RX150WaypointsResidual-v0``) with Gymnasium, so
``gymnasium.make("RX150Reach-v0")`` works after ``import rx150_env`` and
``gymnasium.make("rx150_env:RX150Reach-v0")`` works without it.
"""

from __future__ import annotations

import os
import sys
from importlib.metadata import PackageNotFoundError, version

# MuJoCo picks its OpenGL backend when it is first imported. Without a display, default to EGL
# so offscreen rendering works headless; an explicit MUJOCO_GL (egl, osmesa, glfw) always wins.
if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("MUJOCO_GL", "egl")

from rx150_env.model import asset_path, load_model
from rx150_env.registration import ENV_SPECS, register_envs

try:
    __version__ = version("rx150-env")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0.0.0+unknown"

register_envs()

__all__ = ["__version__", "asset_path", "load_model", "ENV_SPECS", "register_envs"]
