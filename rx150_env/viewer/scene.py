"""The arm as the browser draws it: the compiled MuJoCo model's visible geoms and kinematic tree.

The page gets the model once (``scene_json``): every visible geom (group 0-2, as MuJoCo's own
viewer shows by default) with its shape, size, colour and pose in its body, and every body with
its parent, its pose in the parent and its joints. Each frame then needs only ``qpos``: the page
runs MuJoCo's forward kinematics itself (``viewer.js``: ``kinematics``, the same steps as
``mj_kinematics``: body pose in the parent, then each hinge/slide/ball joint about its anchor; a
free joint sets the pose), so a 10-minute log costs ``nq`` floats a frame, not a pose per body.
The browser test checks the page's body positions against ``mj_kinematics``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = ["scene_json", "VISIBLE_GROUPS", "body_positions"]

#: Geom groups drawn (MuJoCo's viewer shows groups 0, 1 and 2; the RX150's collision geoms are
#: group 3).
VISIBLE_GROUPS = (0, 1, 2)
_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
_JOINTS = {
    int(mujoco.mjtJoint.mjJNT_FREE): "free",
    int(mujoco.mjtJoint.mjJNT_BALL): "ball",
    int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
    int(mujoco.mjtJoint.mjJNT_HINGE): "hinge",
}


def _round(a: Any, digits: int = 6) -> list[float]:
    return [round(float(v), digits) for v in np.ravel(a)]


def _mesh(model: mujoco.MjModel, mesh_id: int) -> dict[str, list[float] | list[int]]:
    v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
    f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
    return {
        "vertices": _round(model.mesh_vert[v0 : v0 + nv], 5),
        "faces": [int(i) for i in np.ravel(model.mesh_face[f0 : f0 + nf])],
    }


def scene_json(model: mujoco.MjModel, mocap_pos: Any = None) -> dict[str, Any]:
    """The model as the page draws it, JSON-ready.

    Args:
        model: The compiled model the frames' ``qpos`` belong to.
        mocap_pos: (nmocap, 3) positions of the mocap bodies (None: the model's own).

    Returns:
        ``{"nq", "qpos0", "bodies": [{name, parent, pos, quat, mocap, joints: [{type, qposadr,
        pos, axis}]}], "geoms": [{name, body, type, size, pos, quat, rgba, mesh?}], "extent",
        "center"}``.
    """
    bodies = []
    for b in range(model.nbody):
        joints = []
        for j in range(int(model.body_jntadr[b]), int(model.body_jntadr[b] + model.body_jntnum[b])):
            joints.append(
                {
                    "name": model.joint(j).name,
                    "type": _JOINTS[int(model.jnt_type[j])],
                    "qposadr": int(model.jnt_qposadr[j]),
                    "pos": _round(model.jnt_pos[j]),
                    "axis": _round(model.jnt_axis[j]),
                }
            )
        pos = model.body_pos[b]
        mocap = int(model.body_mocapid[b])
        if mocap >= 0 and mocap_pos is not None:
            pos = np.asarray(mocap_pos)[mocap]
        bodies.append(
            {
                "name": model.body(b).name,
                "parent": int(model.body_parentid[b]),
                "pos": _round(pos),
                "quat": _round(model.body_quat[b]),
                "joints": joints,
            }
        )
    geoms = []
    for g in range(model.ngeom):
        kind = _TYPES.get(int(model.geom_type[g]))
        if kind is None or int(model.geom_group[g]) not in VISIBLE_GROUPS:
            continue
        if model.geom_rgba[g, 3] == 0:
            continue
        mat = int(model.geom_matid[g])
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        geom: dict[str, Any] = {
            "name": model.geom(g).name,
            "body": int(model.geom_bodyid[g]),
            "type": kind,
            "size": _round(model.geom_size[g]),
            "pos": _round(model.geom_pos[g]),
            "quat": _round(model.geom_quat[g]),
            "rgba": _round(rgba, 3),
        }
        if kind == "mesh":
            geom["mesh"] = _mesh(model, int(model.geom_dataid[g]))
        geoms.append(geom)
    return {
        "nq": int(model.nq),
        "qpos0": _round(model.qpos0),
        "bodies": bodies,
        "geoms": geoms,
        "extent": float(model.stat.extent),
        "center": _round(model.stat.center),
    }


def body_positions(model: mujoco.MjModel, qpos: Any) -> np.ndarray:
    """(nbody, 3) world positions of every body at ``qpos`` (``mj_kinematics``): what the page's
    own kinematics must reproduce."""
    data = mujoco.MjData(model)
    data.qpos[:] = np.asarray(qpos, dtype=np.float64)
    mujoco.mj_kinematics(model, data)
    return data.xpos.copy()
