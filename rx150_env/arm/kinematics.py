"""Denavit-Hartenberg forward kinematics of the RX150, in pure NumPy.

The report's Table 1 puts DH frame 5 at the ``ee_gripper`` point (the Interbotix
``ee_gripper_link``). Its joints 2-4 turn about ``-y`` of the base while the URDF's turn about
``+y``, so ``q_dh = sign * q`` with ``sign = (1, -1, -1, -1, 1)``. All functions here take ``q``
in the robot's own convention (MuJoCo ``qpos``, Interbotix API) and apply the signs inside.

Standard DH: ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = sign_i * q_i + theta_offset_i``.

No MuJoCo or Gymnasium import: this module scores logs from anywhere, real arms included.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DHTable",
    "RX150_DH",
    "SEED_DH",
    "DH5_TO_EE",
    "NUM_ARM_JOINTS",
    "ARM_JOINT_NAMES",
    "ARM_JOINT_LIMITS",
    "FINGER_LIMITS",
    "GRIPPER_HOME",
    "horn_to_finger",
    "finger_to_horn",
    "dh_fk",
    "ee_position",
    "ee_position_single",
    "ee_position_rows",
    "ee_pose",
    "seed_closed_form_position",
    "as_joint_array",
]

#: Arm joint names, in qpos order.
ARM_JOINT_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")
#: The arm's joint count (the gripper not included): the one name for it.
NUM_ARM_JOINTS = len(ARM_JOINT_NAMES)

#: Joint limits (rad) from the Interbotix V2 URDF, shape (5, 2): lower, upper.
ARM_JOINT_LIMITS = np.array(
    [
        [-3.1415826536, 3.1415826536],
        [-1.8500490071, 1.7453292520],
        [-1.7802358370, 1.6580627894],
        [-1.7453292520, 2.1467549800],
        [-3.1415826536, 3.1415826536],
    ]
)
ARM_JOINT_LIMITS.setflags(write=False)

#: Finger slide range (m) of left_finger; right_finger is its negative.
FINGER_LIMITS = (0.015, 0.037)

#: left_finger position (m) of the SRDF "Home" gripper opening, where every task starts.
GRIPPER_HOME = 0.0195
# The gripper's crank from its servo horn to the fingers (the motor config's horn_radius and
# arm_length, m): the simulated driver and the real arm's driver both convert with it.
_HORN_R, _HORN_L = 0.014, 0.024
_PHI = float(np.arctan2(0.05, 0.15))  # elbow offset angle, atan(50/150) = 18.435 deg


def horn_to_finger(theta: float) -> float:
    """Finger position (m) for a gripper horn angle (rad): ``r sin t + sqrt(L^2 - (r cos t)^2)``."""
    return _HORN_R * math.sin(theta) + math.sqrt(_HORN_L**2 - (_HORN_R * math.cos(theta)) ** 2)


def finger_to_horn(x: float) -> float:
    """Inverse of ``horn_to_finger`` on the gripper's range."""
    s = (x * x - _HORN_L**2 + _HORN_R**2) / (2.0 * x * _HORN_R)
    return math.asin(max(-1.0, min(1.0, s)))


@dataclass(frozen=True)
class DHTable:
    """A standard DH table for a 5-joint arm, as plain data.

    Attributes:
        name: Short label.
        d: Offsets along the previous z axis (m), one per joint.
        theta_offset: Constant added to the (signed) joint angle (rad).
        a: Link lengths along the new x axis (m).
        alpha: Link twists about the new x axis (rad).
        joint_sign: Multiplier from the robot's joint angles to DH angles.
    """

    name: str
    d: tuple[float, ...]
    theta_offset: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    joint_sign: tuple[float, ...] = (1.0, -1.0, -1.0, -1.0, 1.0)

    def __post_init__(self) -> None:
        for field in ("d", "theta_offset", "a", "alpha", "joint_sign"):
            if len(getattr(self, field)) != NUM_ARM_JOINTS:
                raise ValueError(f"DHTable.{field} must have {NUM_ARM_JOINTS} entries")


#: The current (Interbotix V2) RX150: shoulder axis 0.10457 m above base_link, upper arm
#: sqrt(0.05^2 + 0.15^2), ee_gripper 0.158575 m beyond the wrist axis. Matches the URDF exactly.
RX150_DH = DHTable(
    name="rx150_v2",
    d=(0.10457, 0.0, 0.0, 0.0, 0.158575),
    theta_offset=(0.0, np.pi / 2 - _PHI, -np.pi / 2 + _PHI, np.pi / 2, 0.0),
    a=(0.0, float(np.hypot(0.05, 0.15)), 0.150, 0.0, 0.0),
    alpha=(np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0),
)

#: The report's Table 1 as printed (2019 drawing / legacy V1 numbers: d1 0.10391, a2 0.1577,
#: d5 0.15857). About 1 mm from the current arm.
SEED_DH = DHTable(
    name="seed_report",
    d=(0.10391, 0.0, 0.0, 0.0, 0.15857),
    theta_offset=(0.0, np.pi / 2 - _PHI, -np.pi / 2 + _PHI, np.pi / 2, 0.0),
    a=(0.0, 0.1577, 0.150, 0.0, 0.0),
    alpha=(np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0),
)

#: Rotation from the URDF ee_gripper_link axes to DH frame 5 axes (columns: DH x5, y5, z5
#: expressed in ee_gripper_link): DH z5 = ee x (approach), DH x5 = ee z, DH y5 = -ee y.
DH5_TO_EE = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def as_joint_array(q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
    """Validate joint angles: a finite float array whose last dimension is 5.

    Raises:
        ValueError: wrong last dimension, non-numeric or non-finite entries.
    """
    try:
        raw = np.asarray(q)
    except ValueError as exc:  # ragged nesting
        raise ValueError(
            f"{name} must be a numeric array of shape (..., {NUM_ARM_JOINTS}); got {q!r}"
        ) from exc
    if raw.dtype.kind not in "biuf":
        # Strings like "0.1" would convert silently; joint angles must be numbers.
        raise ValueError(
            f"{name} must be a numeric array of shape (..., {NUM_ARM_JOINTS}); got dtype "
            f"{raw.dtype}"
        )
    arr = raw.astype(np.float64, copy=False)
    if arr.ndim == 0 or arr.shape[-1] != NUM_ARM_JOINTS:
        raise ValueError(
            f"{name} must have shape (..., {NUM_ARM_JOINTS}) (waist, shoulder, elbow, "
            f"wrist_angle, wrist_rotate); got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} of shape (..., {NUM_ARM_JOINTS}) contains NaN or inf")
    return arr


def dh_fk(q: ArrayLike, table: DHTable = RX150_DH) -> NDArray[np.float64]:
    """Homogeneous transform of DH frame 5 in the base frame.

    Args:
        q: Joint angles (..., 5) in the robot's convention (rad).
        table: DH parameters; ``RX150_DH`` (exact) or ``SEED_DH`` (the report's).

    Returns:
        Array (..., 4, 4). Its translation is the ee_gripper point; its rotation uses DH axes
        (see ``DH5_TO_EE`` for the URDF end-effector axes).
    """
    q = as_joint_array(q)
    theta = q * np.asarray(table.joint_sign) + np.asarray(table.theta_offset)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(np.asarray(table.alpha)), np.sin(np.asarray(table.alpha))
    d, a = np.asarray(table.d), np.asarray(table.a)
    A = np.zeros(q.shape + (4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = d
    A[..., 3, 3] = 1.0
    T = A[..., 0, :, :]
    for i in range(1, NUM_ARM_JOINTS):
        T = T @ A[..., i, :, :]
    return T


def _position_from_angles(q1, t2, t23, t234, table: DHTable, cos, sin):  # noqa: ANN001
    """x, y, z of frame 5 from the waist angle and the cumulative DH pitch angles.

    Generic over ``cos``/``sin`` so NumPy (batches) and ``math`` (one configuration, per
    environment step) share one formula.
    """
    d1, a2, a3, d5 = table.d[0], table.a[1], table.a[2], table.d[4]
    # Frame 5's z axis (the approach direction) lies in the arm plane at angle t234 - pi/2.
    r = a2 * cos(t2) + a3 * cos(t23) + d5 * sin(t234)
    z = d1 + a2 * sin(t2) + a3 * sin(t23) - d5 * cos(t234)
    return r * cos(q1), r * sin(q1), z


def _has_rx150_structure(table: DHTable) -> bool:
    """True when the closed form applies: the RX150's zero entries and twists (only d1, a2, a3,
    d5 and the offsets free)."""
    return (
        table.a[0] == table.a[3] == table.a[4] == 0.0
        and table.d[1] == table.d[2] == table.d[3] == 0.0
        and np.allclose(table.alpha, (np.pi / 2, 0.0, 0.0, np.pi / 2, 0.0), rtol=0, atol=1e-15)
    )


def ee_position(q: ArrayLike, table: DHTable = RX150_DH) -> NDArray[np.float64]:
    """Position (..., 3) of the ee_gripper point in the base frame (m).

    A closed form of ``dh_fk(q, table)[..., :3, 3]`` (same numbers, no 4x4 products), which
    is what scoring long logs needs; a table of another structure falls back to ``dh_fk``.
    """
    q = as_joint_array(q)
    if not _has_rx150_structure(table):
        return dh_fk(q, table)[..., :3, 3]
    qd = q * np.asarray(table.joint_sign) + np.asarray(table.theta_offset)
    t2 = qd[..., 1]
    t23 = t2 + qd[..., 2]
    t234 = t23 + qd[..., 3]
    x, y, z = _position_from_angles(qd[..., 0], t2, t23, t234, table, np.cos, np.sin)
    out = np.empty(q.shape[:-1] + (3,))
    out[..., 0], out[..., 1], out[..., 2] = x, y, z
    return out


def ee_position_single(q: Sequence[float], table: DHTable = RX150_DH) -> tuple[float, float, float]:
    """``ee_position`` for one joint vector, unvalidated, in scalar math (per-step use).

    Only for tables with the RX150's structure (``RX150_DH``, ``SEED_DH``)."""
    s, o = table.joint_sign, table.theta_offset
    t2 = s[1] * q[1] + o[1]
    t23 = t2 + s[2] * q[2] + o[2]
    t234 = t23 + s[3] * q[3] + o[3]
    return _position_from_angles(s[0] * q[0] + o[0], t2, t23, t234, table, math.cos, math.sin)


def ee_pose(q: ArrayLike, table: DHTable = RX150_DH) -> NDArray[np.float64]:
    """Transform (..., 4, 4) of the end effector with URDF ``ee_gripper_link`` axes."""
    T = dh_fk(q, table)
    T[..., :3, :3] = T[..., :3, :3] @ DH5_TO_EE.T
    return T


def seed_closed_form_position(q_dh: ArrayLike) -> NDArray[np.float64]:
    """The report's closed-form ``0T5`` position, transcribed verbatim.

    Args:
        q_dh: Joint angles (..., 5) in the **DH convention** (q2, q3, q4 already negated), as
            the report writes them.

    Returns:
        (..., 3) position (m) with the report's numbers (d1 0.10391, a2 0.1577, d5 0.15857).
    """
    q = as_joint_array(q_dh, "q_dh")
    q1, q2, q3, q4 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    phi = 5796142707547873 / 18014398509481984  # as printed; equals atan(1/3) in binary64
    reach = (
        15857 * np.cos(q2 + q3 + q4) + 15000 * np.cos(q2 + q3) - 15770 * np.sin(q2 - phi)
    ) / 100000
    x = np.cos(q1) * reach
    y = np.sin(q1) * reach
    z = (
        15857 * np.sin(q2 + q3 + q4) / 100000
        + 3 * np.sin(q2 + q3) / 20
        + 1577 * np.cos(q2 - phi) / 10000
        + 10391 / 100000
    )
    return np.stack([x, y, z], axis=-1)


def ee_position_rows(q: NDArray[np.float64], table: DHTable = RX150_DH) -> NDArray[np.float64]:
    """``ee_position_single`` over the rows of an (N, >= 5) array, bit for bit, unvalidated.

    The same float64 operations in the same order as the scalar version (``ee_position``
    groups the angle sums differently and can differ in the last bit), so a batch of worlds
    reports exactly what N single environments report. Only for tables with the RX150's
    structure. Returns (N, 3).
    """
    s, o = table.joint_sign, table.theta_offset
    t2 = s[1] * q[:, 1] + o[1]
    t23 = t2 + s[2] * q[:, 2] + o[2]
    t234 = t23 + s[3] * q[:, 3] + o[3]
    x, y, z = _position_from_angles(s[0] * q[:, 0] + o[0], t2, t23, t234, table, np.cos, np.sin)
    return np.stack([x, y, z], axis=1)
