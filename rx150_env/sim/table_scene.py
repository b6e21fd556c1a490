"""The desk scene with its cube: where the cube starts, and the one place that puts it there.

``assets/scene_table.xml`` stands the arm's base on the desk top, so the top is the base frame's
z = 0 and world, DH and Interbotix API positions are the same numbers. The scene attaches one
cube (``assets/objects/cube.xml``, prefix ``cube0_``). ``place_cube`` edits it on the
``mujoco.MjSpec`` before compilation; ``RX150PickPlace-v0`` (``PickPlaceTask.build_scene``) and
the Interbotix mirror (``SimOptions(scene="scene_table", cube=...)``, ``rx150 run-script
--scene table --cube X Y``) both go through it, so the cube has one definition and one pose rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco

from rx150_env.errors import ConfigError, check_number
from rx150_env.sim.assets import asset_path
from rx150_env.sim.model import compile_model

__all__ = [
    "TABLE_SCENE",
    "TABLE_TOP_Z",
    "TABLE_X",
    "TABLE_Y",
    "CUBE_BODY",
    "CUBE_GEOM",
    "CUBE_SIZE",
    "DEFAULT_CUBE_XY",
    "MIN_CUBE_RADIUS",
    "check_cube_xy",
    "place_cube",
    "compile_table_scene",
]

#: The shipped scene name (``rx150_env.sim.model.SCENES``).
TABLE_SCENE = "scene_table"
#: Height of the desk top in the base frame (m): the base stands on it.
TABLE_TOP_Z = 0.0
#: Extent of the desk top in the base frame (m): the ``table`` box, 0.15 +- 0.45 by 0 +- 0.6.
TABLE_X = (-0.30, 0.60)
TABLE_Y = (-0.60, 0.60)
#: Names of the scene's cube (``objects/cube.xml`` attached with prefix ``cube0_``).
CUBE_BODY = "cube0_cube"
CUBE_GEOM = "cube0_geom"
#: Edge of the shipped cube (m), as in ``objects/cube.xml``.
CUBE_SIZE = 0.03
#: Where the cube rests unless told otherwise: 25 cm in front of the waist axis.
DEFAULT_CUBE_XY = (0.25, 0.0)
#: Closest the cube's centre may be to the waist axis (m): the base plate reaches 0.108 m.
MIN_CUBE_RADIUS = 0.13


def check_cube_xy(xy: Sequence[float], name: str = "cube") -> tuple[float, float]:
    """Validate a cube position (x, y) on the desk, clear of the arm's base.

    Args:
        xy: Cube centre (x, y) in the base frame (m).
        name: The field named in messages (``"cube"``, ``"--cube"``).

    Returns:
        ``(x, y)`` as floats.

    Raises:
        ConfigError: not two numbers, off the desk top, or within ``MIN_CUBE_RADIUS`` of the
            waist axis (inside the base plate).
    """
    try:
        values = tuple(xy)
    except TypeError:
        values = ()
    if len(values) != 2:
        raise ConfigError(f"{name} must be two numbers (x, y) in m; got {xy!r}")
    half = 0.5 * CUBE_SIZE
    x = check_number(values[0], f"{name} x", TABLE_X[0] + half, TABLE_X[1] - half, unit="m")
    y = check_number(values[1], f"{name} y", TABLE_Y[0] + half, TABLE_Y[1] - half, unit="m")
    r = math.hypot(x, y)
    if r < MIN_CUBE_RADIUS:
        raise ConfigError(
            f"{name} ({x:g}, {y:g}) is {r:.3f} m from the waist axis: it must be at least "
            f"{MIN_CUBE_RADIUS} m (the arm's base plate reaches 0.108 m)"
        )
    return float(x), float(y)


def place_cube(
    spec: mujoco.MjSpec,
    xy: Sequence[float] = DEFAULT_CUBE_XY,
    size: float = CUBE_SIZE,
    yaw: float = 0.0,
) -> None:
    """Set the scene cube's edge and rest it on the desk at ``xy`` (before compilation).

    Its mass follows from its density (ABS). The pose is the body's initial pose: the
    compiled model's ``qpos0`` for its free joint.

    Args:
        spec: The table scene's ``mujoco.MjSpec``.
        xy: Cube centre (x, y) in the base frame (m); ``check_cube_xy`` validates it.
        size: Edge length (m), 0.02-0.04 (the gripper's span with room to close).
        yaw: Rotation about the vertical (rad).

    Raises:
        ConfigError: bad ``xy``/``size``/``yaw``, or ``spec`` has no ``cube0_`` cube.
    """
    x, y = check_cube_xy(xy)
    edge = check_number(size, "object_size", 0.02, 0.04, unit="m")
    yaw = check_number(yaw, "yaw")
    geom, body = spec.geom(CUBE_GEOM), spec.body(CUBE_BODY)
    if geom is None or body is None:
        raise ConfigError(f"scene has no cube: it needs body {CUBE_BODY!r} and geom {CUBE_GEOM!r}")
    geom.size = [0.5 * edge] * 3
    body.pos = [x, y, TABLE_TOP_Z + 0.5 * edge]
    body.quat = [math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


def compile_table_scene(
    cube_xy: Sequence[float] = DEFAULT_CUBE_XY, params: Any = None
) -> mujoco.MjModel:
    """The table scene with its cube at ``cube_xy``, compiled (for the simulated driver).

    Args:
        cube_xy: Cube centre (x, y) in the base frame (m).
        params: Identified parameters (``ModelParams`` or a ``params.yaml`` path) to apply, as
            ``rx150_env.sim.model.load_model`` does; None: the shipped values.
    """
    return compile_model(
        asset_path(TABLE_SCENE), params, edit_scene=lambda spec: place_cube(spec, cube_xy)
    )
