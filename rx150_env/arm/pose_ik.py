"""Pose IK as the Interbotix arm API does it, and our closed form behind the same door.

The real API solves ``T_sd`` (a 4x4 pose of ``ee_gripper_link`` in ``base_link``) with
``modern_robotics.IKinSpace``: Newton-Raphson on the space product of exponentials (``Slist``,
``M``), 20 iterations, success when the error twist is within 0.001 rad / 0.001 m. We call that
same function (the ``modern-robotics`` package) rather than rewriting it. ``closed_form_ik``
answers the same question with ``rx150_env.arm.ik.solve_ik`` (geometric, no iterations) and
accepts a
solution only when it is within the same tolerances (0.001 rad, 0.001 m), so the two are
interchangeable in the arm.

The RX150's PoE description (``Slist`` columns, ``M``) is Interbotix's ``mr_descriptions.rx150``
(identical in ROS 1 and ROS 2), kept here as data. Pure NumPy: no MuJoCo, no Gymnasium.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rx150_env.arm.ik import solve_ik

try:
    import modern_robotics as mr
except ImportError as exc:  # an optional extra: say how to get it
    raise ImportError(
        "the simulated Interbotix API needs the modern-robotics package (the real API's IK): "
        "pip install 'rx150-env[interbotix]'"
    ) from exc

__all__ = [
    "RX150_SLIST",
    "RX150_M",
    "EOMG",
    "EV",
    "fk",
    "pose_error",
    "mr_ik",
    "closed_form_ik",
    "wrap_theta_list",
    "IK_METHODS",
]

#: Screw axes (columns: omega, v) of waist, shoulder, elbow, wrist_angle, wrist_rotate.
RX150_SLIST = np.array(
    [
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.10457, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.25457, 0.0, 0.05],
        [0.0, 1.0, 0.0, -0.25457, 0.0, 0.2],
        [1.0, 0.0, 0.0, 0.0, 0.25457, 0.0],
    ]
).T
#: ``ee_gripper_link`` in ``base_link`` at q = 0.
RX150_M = np.array(
    [
        [1.0, 0.0, 0.0, 0.358575],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.25457],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
RX150_SLIST.setflags(write=False)
RX150_M.setflags(write=False)
#: The API's tolerances: orientation (rad) and position (m) parts of the error twist.
EOMG = 0.001
EV = 0.001
#: Values of the arm's ``ik`` option.
IK_METHODS = ("modern_robotics", "closed_form")


def fk(theta: ArrayLike, slist: NDArray = RX150_SLIST, m: NDArray = RX150_M) -> NDArray:
    """Space-frame forward kinematics ``mr.FKinSpace(M, Slist, theta)`` (4x4)."""
    return mr.FKinSpace(m, slist, np.asarray(theta, dtype=np.float64))


def pose_error(t_sb: NDArray, t_sd: NDArray) -> tuple[float, float]:
    """``(|omega_s|, |v_s|)`` of the space error twist ``Ad(T_sb) log(T_sb^-1 T_sd)``."""
    # MatrixLog6 takes arccos of a trace that rounding can push past -1 near a half-turn
    # error: NaN there (a far-off candidate, which fails the test either way), not a warning.
    with np.errstate(invalid="ignore"):
        vs = mr.Adjoint(t_sb) @ mr.se3ToVec(mr.MatrixLog6(mr.TransInv(t_sb) @ t_sd))
    return float(np.linalg.norm(vs[:3])), float(np.linalg.norm(vs[3:]))


def mr_ik(
    t_sd: NDArray, guess: ArrayLike, slist: NDArray = RX150_SLIST, m: NDArray = RX150_M
) -> tuple[NDArray, bool]:
    """One seed of the real API's IK: ``mr.IKinSpace(Slist, M, T_sd, guess, 0.001, 0.001)``."""
    theta, ok = mr.IKinSpace(slist, m, t_sd, guess, EOMG, EV)
    return theta, bool(ok)


def closed_form_ik(
    t_sd: NDArray, guess: ArrayLike, slist: NDArray = RX150_SLIST, m: NDArray = RX150_M
) -> tuple[NDArray, bool]:
    """The closed-form solution of ``T_sd`` nearest ``guess``, under the API's success test.

    A 5-joint RX150 pose is ``Rz(waist) Ry(shoulder + elbow + wrist_angle) Rx(wrist_rotate)``
    at the ``ee_gripper`` point, so the waist must point at the target (or straight away from
    it, reaching back). For each such waist the pitch and roll are read off the rotation, the
    geometric solver places the point, and the result counts only if its orientation and
    position errors are within the 0.001 rad / 0.001 m tolerances ``IKinSpace`` uses.

    Returns:
        ``(theta, success)``: the first candidate that passes, or the last one tried.
    """
    t = np.asarray(t_sd, dtype=np.float64)
    g = np.asarray(guess, dtype=np.float64)
    x, y, z = t[:3, 3]
    rot = t[:3, :3]
    if math.hypot(x, y) > 1e-9:
        az = math.atan2(y, x)
    else:  # on the waist axis the azimuth comes from the gripper's heading
        az = math.atan2(rot[1, 0], rot[0, 0])
    back = az - math.pi if az > 0 else az + math.pi
    # Nearest to the guessed waist first, as the Newton iterations from that seed would.
    cands = sorted((az, back), key=lambda a: abs(math.remainder(a - g[0], 2 * math.pi)))
    theta = g.copy()
    for waist in cands:
        c, s = math.cos(waist), math.sin(waist)
        r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ rot  # Rz(-waist) R
        pitch = math.atan2(-r[2, 0], r[0, 0])
        roll = math.atan2(-r[1, 2], r[1, 1])
        seed = g.copy()
        seed[0] = waist
        # shoulder + elbow + wrist_angle spans about -5.3..5.5 rad: the same orientation is
        # also reached with the pitch one turn either way.
        for turn in (0.0, -2.0 * math.pi, 2.0 * math.pi):
            res = solve_ik(position=(x, y, z), pitch=pitch + turn, roll=roll, q_guess=seed)
            if not res.success:
                continue
            theta = np.array(res.q, dtype=np.float64)
            if _rotation_error(theta, rot) <= EOMG and res.position_error <= EV:
                return theta, True
    return theta, False


def _rotation_error(theta: NDArray, rot: NDArray) -> float:
    """Angle (rad) between the RX150's gripper rotation at ``theta`` and ``rot``.

    ``Rz(waist) Ry(shoulder + elbow + wrist_angle) Rx(wrist_rotate)``: the orientation part of
    ``fk``, without the product of exponentials (a solution is exact or far off, so this and
    IKinSpace's twist norm agree on success).
    """
    cz, sz = math.cos(theta[0]), math.sin(theta[0])
    p = theta[1] + theta[2] + theta[3]
    cy, sy = math.cos(p), math.sin(p)
    cx, sx = math.cos(theta[4]), math.sin(theta[4])
    r = np.array(
        [
            [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
            [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
            [-sy, cy * sx, cy * cx],
        ]
    )
    c = (float(np.sum(r * rot)) - 1.0) / 2.0  # trace(r^T rot) = 1 + 2 cos(angle)
    return math.acos(max(-1.0, min(1.0, c)))


def wrap_theta_list(
    theta: ArrayLike, lower: ArrayLike, upper: ArrayLike, generation: str = "ros2"
) -> NDArray:
    """The API's wrap of a converged IK solution into the joint limits.

    ROS 2 maps each angle to ``[-pi, pi)``; ROS 1 reduces ``|theta| >= 2 pi`` with Python's
    ``%`` (keeping the sign). Both then add ``2 pi`` to an angle below its lower limit and
    subtract ``2 pi`` from one above its upper limit, comparing rounded to 3 decimals.
    """
    rev = 2.0 * math.pi
    th = np.array(theta, dtype=np.float64)
    if generation == "ros2":
        th = (th + math.pi) % rev - math.pi
    else:
        for i, v in enumerate(th):
            if v <= -rev:
                th[i] = v % -rev
            elif v >= rev:
                th[i] = v % rev
    for i in range(th.size):
        if round(float(th[i]), 3) < round(float(lower[i]), 3):
            th[i] += rev
        elif round(float(th[i]), 3) > round(float(upper[i]), 3):
            th[i] -= rev
    return th
