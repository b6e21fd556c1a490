"""rx150-env: a MuJoCo simulator and Gymnasium environments for the ReactorX-150 arm.

Importing the package registers every id of ``ENV_SPECS`` (``RX150Waypoints-v0``,
``RX150Reach-v0``, ``RX150PickPlace-v0``, ``RX150WaypointsResidual-v0``) with Gymnasium when
Gymnasium is installed, so ``gymnasium.make("RX150Reach-v0")`` works after ``import rx150_env``
and ``gymnasium.make("rx150_env:RX150Reach-v0")`` works without it. Registration imports no
env module and no MuJoCo (entry points are strings), so the pure folders (``rx150_env.arm``,
``rx150_env.missions``, ``rx150_env.logs``) import on a machine with neither installed.

The layers, bottom up (``docs/architecture.md``): ``arm`` and ``missions`` (pure NumPy),
``logs`` (no simulator), ``sim`` (the MuJoCo model), ``envs`` (Gymnasium), ``policies``,
``twin`` (real-arm identification), ``interbotix`` (the API mirror), ``hardware`` (the real
arm's bus), ``rl`` (training and evaluation), ``demos`` (datasets, LeRobot, teleoperation) and
``cli``. The version string is ``rx150_env.version.__version__`` (re-exported here).
"""

from __future__ import annotations

import os
import sys
from typing import Any

# MuJoCo picks its OpenGL backend when it is first imported. Without a display, default to EGL
# so offscreen rendering works headless; an explicit MUJOCO_GL (egl, osmesa, glfw) always wins.
if sys.platform.startswith("linux") and not (
    os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
):
    os.environ.setdefault("MUJOCO_GL", "egl")

from rx150_env.registration import ENV_SPECS, register_envs
from rx150_env.version import __version__

try:
    register_envs()
except ImportError:  # no Gymnasium: the pure folders still work
    pass

__all__ = ["__version__", "asset_path", "load_model", "ENV_SPECS", "register_envs"]


def __getattr__(name: str) -> Any:
    # The model loaders import MuJoCo: resolved on first use, not at package import.
    if name in ("asset_path", "load_model"):
        from rx150_env.sim import model

        return getattr(model, name)
    raise AttributeError(f"module 'rx150_env' has no attribute {name!r}")
