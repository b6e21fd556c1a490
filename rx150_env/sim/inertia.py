"""Editing a compiled model's inertials: a mass scale over a subtree, a point mass folded in.

``ModelParams.gravity`` and ``payload`` (``rx150_env.sim.params``) and the randomiser's link
masses and payload (``rx150_env.sim.randomization``) change the same ``MjModel`` fields
(``body_mass``, ``body_inertia``, ``body_ipos``, ``body_iquat``, ``body_subtreemass``), in
place, with these functions: an ``MjModel`` cannot gain a body, so a payload is folded into the
body that carries it (lever rule for the centre of mass, parallel-axis theorem for the inertia,
re-diagonalised with MuJoCo's own ``mju_eig3``).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["add_point_mass", "subtree_bodies", "subtree_masses", "INERTIAL_FIELDS"]

#: The body fields an inertial edit writes.
INERTIAL_FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_subtreemass")


def add_point_mass(
    mass: float, ipos: NDArray, iquat: NDArray, inertia: NDArray, m_add: float, p_add: NDArray
) -> tuple[float, NDArray, NDArray, NDArray]:
    """Body inertial after adding a point mass at ``p_add`` (body frame): mass, com, quat, I."""
    total = mass + m_add
    com = (mass * ipos + m_add * p_add) / total
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, iquat)
    r = rot.reshape(3, 3)
    full = (r * inertia) @ r.T  # about the old com, body axes
    for m, d in ((mass, ipos - com), (m_add, p_add - com)):  # parallel-axis theorem
        full -= m * np.outer(d, d)
        full[np.diag_indices(3)] += m * float(d @ d)
    # MuJoCo's own 3x3 eigensolver gives the principal moments and the frame as a quaternion.
    principal, axes, quat = np.empty(3), np.empty(9), np.empty(4)
    mujoco.mju_eig3(principal, axes, quat, full.reshape(-1))
    return total, com, quat, principal


def subtree_bodies(model: mujoco.MjModel, root: int) -> NDArray[np.intp]:
    """Ids of ``root`` and every body below it (bodies are numbered parents first)."""
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root] = True
    for b in range(root + 1, model.nbody):
        inside[b] = inside[model.body_parentid[b]]
    return np.flatnonzero(inside)


def subtree_masses(model: mujoco.MjModel, mass: NDArray) -> NDArray[np.float64]:
    """(nbody,) mass of each body's subtree for body masses ``mass`` (``body_subtreemass``)."""
    out = np.array(mass, dtype=np.float64)
    for b in range(model.nbody - 1, 0, -1):  # children after parents: sum upwards
        out[model.body_parentid[b]] += out[b]
    return out
