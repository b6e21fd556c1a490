"""``angle_manipulation``: Euler angles, rotation and transformation matrices (``sxyz``).

Mirrors ``interbotix_common_modules.angle_manipulation`` in both spellings: ROS 2's snake_case
(``euler_angles_to_rotation_matrix``, ``rotation_matrix_to_euler_angles``, ``trans_inv``, ...)
and ROS 1's camelCase (``eulerAnglesToRotationMatrix``, ...). Angles are static-frame
x-y-z (roll, pitch, yaw): ``R = Rz(yaw) Ry(pitch) Rx(roll)``, as ``tf.transformations``'
``euler_matrix(..., 'sxyz')``. Pure NumPy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "euler_angles_to_rotation_matrix",
    "rotation_matrix_to_euler_angles",
    "euler_angles_to_transformation_matrix",
    "pose_to_transformation_matrix",
    "trans_inv",
    "yaw_to_rotation_matrix",
    "euler_matrix",
    "euler_from_matrix",
    "quaternion_from_euler",
    "eulerAnglesToRotationMatrix",
    "rotationMatrixToEulerAngles",
    "poseToTransformationMatrix",
    "transInv",
    "yawToRotationMatrix",
]

_EPS4 = np.finfo(float).eps * 4.0


def _check_axes(axes: str) -> None:
    if axes != "sxyz":
        raise ValueError(f"axes must be 'sxyz' (the only convention simulated); got {axes!r}")


def euler_matrix(ai: float, aj: float, ak: float, axes: str = "sxyz") -> np.ndarray:
    """4x4 homogeneous rotation ``Rz(ak) Ry(aj) Rx(ai)`` (``tf.transformations.euler_matrix``)."""
    _check_axes(axes)
    si, sj, sk = math.sin(ai), math.sin(aj), math.sin(ak)
    ci, cj, ck = math.cos(ai), math.cos(aj), math.cos(ak)
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    m = np.identity(4)
    m[0, 0], m[0, 1], m[0, 2] = cj * ck, sj * sc - cs, sj * cc + ss
    m[1, 0], m[1, 1], m[1, 2] = cj * sk, sj * ss + cc, sj * cs - sc
    m[2, 0], m[2, 1], m[2, 2] = -sj, cj * si, cj * ci
    return m


def euler_from_matrix(matrix: np.ndarray, axes: str = "sxyz") -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` of a rotation (``tf.transformations.euler_from_matrix``)."""
    _check_axes(axes)
    m = np.asarray(matrix, dtype=np.float64)[:3, :3]
    cy = math.sqrt(m[0, 0] * m[0, 0] + m[1, 0] * m[1, 0])
    if cy > _EPS4:
        return math.atan2(m[2, 1], m[2, 2]), math.atan2(-m[2, 0], cy), math.atan2(m[1, 0], m[0, 0])
    return math.atan2(-m[1, 2], m[1, 1]), math.atan2(-m[2, 0], cy), 0.0


def quaternion_from_euler(ai: float, aj: float, ak: float, axes: str = "sxyz") -> np.ndarray:
    """Quaternion ``(x, y, z, w)`` of ``euler_matrix(ai, aj, ak)``."""
    _check_axes(axes)
    ci, si = math.cos(ai / 2), math.sin(ai / 2)
    cj, sj = math.cos(aj / 2), math.sin(aj / 2)
    ck, sk = math.cos(ak / 2), math.sin(ak / 2)
    return np.array(
        [
            si * cj * ck - ci * sj * sk,
            ci * sj * ck + si * cj * sk,
            ci * cj * sk - si * sj * ck,
            ci * cj * ck + si * sj * sk,
        ]
    )


def euler_angles_to_rotation_matrix(theta: Sequence[float]) -> np.ndarray:
    """3x3 rotation of ``[roll, pitch, yaw]``."""
    return euler_matrix(theta[0], theta[1], theta[2], axes="sxyz")[:3, :3]


def rotation_matrix_to_euler_angles(R: np.ndarray) -> list[float]:  # noqa: N803
    """``[roll, pitch, yaw]`` of a 3x3 rotation."""
    return list(euler_from_matrix(R, axes="sxyz"))


def euler_angles_to_transformation_matrix(theta: Sequence[float]) -> np.ndarray:
    """4x4 pose of ``[x, y, z, roll, pitch, yaw]``."""
    t = np.identity(4)
    t[:3, :3] = euler_angles_to_rotation_matrix(theta[3:])
    t[:3, 3] = theta[:3]
    return t


pose_to_transformation_matrix = euler_angles_to_transformation_matrix


def trans_inv(T: np.ndarray) -> np.ndarray:  # noqa: N803
    """Inverse of a homogeneous transformation."""
    r, p = T[:3, :3], T[:3, 3]
    out = np.identity(4)
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ p
    return out


def yaw_to_rotation_matrix(yaw: float) -> np.ndarray:
    """3x3 rotation about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ROS 1 spellings.
eulerAnglesToRotationMatrix = euler_angles_to_rotation_matrix  # noqa: N816
rotationMatrixToEulerAngles = rotation_matrix_to_euler_angles  # noqa: N816
poseToTransformationMatrix = pose_to_transformation_matrix  # noqa: N816
transInv = trans_inv  # noqa: N816
yawToRotationMatrix = yaw_to_rotation_matrix  # noqa: N816
