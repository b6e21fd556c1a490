"""Tests for the RX150 MJCF (assets/rx150.xml, assets/scene.xml) against the Interbotix V2 URDF.

Every reference number is a literal copied from the project's reference notes, cited where it is
used: "URDF" is Interbotix/interbotix_ros_manipulators ``rx150.urdf.xacro`` @ 04a3506c (expanded
``rx150.urdf``), "FACTS" the project's reference fact sheet (section numbers given), "SRDF" and
"MOTOR" the Interbotix named poses and driver config, "ROBOTIS" the servo datasheets. No test
reads the reference files at run time.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rx150_env.sim.model import SCENES, asset_path, load_model

ARM = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")
KP_ARM = 50.0  # N m/rad, the model card's servo stiffness
FRICTIONLOSS = 0.1  # N m, URDF <dynamics friction="0.1"> on every arm joint

# URDF V2 joints (FACTS §1): MJCF child body, type, origin xyz in the parent link, axis, range.
# The limits are the URDF strings verbatim (waist/wrist_rotate are +-(pi - 1e-5)).
URDF_JOINTS = {
    "waist": (
        "shoulder_link",
        "hinge",
        (0, 0, 0.06566),
        (0, 0, 1),
        (-3.141582653589793, 3.141582653589793),
    ),
    "shoulder": (
        "upper_arm_link",
        "hinge",
        (0, 0, 0.03891),
        (0, 1, 0),
        (-1.8500490071139892, 1.7453292519943295),
    ),
    "elbow": (
        "forearm_link",
        "hinge",
        (0.05, 0, 0.15),
        (0, 1, 0),
        (-1.7802358370342162, 1.6580627893946132),
    ),
    "wrist_angle": (
        "wrist_link",
        "hinge",
        (0.15, 0, 0),
        (0, 1, 0),
        (-1.7453292519943295, 2.1467549799530254),
    ),
    "wrist_rotate": (
        "gripper_link",
        "hinge",
        (0.065, 0, 0),
        (1, 0, 0),
        (-3.141582653589793, 3.141582653589793),
    ),
    # fingers_link sits 0.023 (ee_bar) beyond gripper_bar_link; both fingers start there.
    "left_finger": ("left_finger_link", "slide", (0.023, 0, 0), (0, 1, 0), (0.015, 0.037)),
    "right_finger": ("right_finger_link", "slide", (0.023, 0, 0), (0, 1, 0), (-0.037, -0.015)),
}

# MJCF body tree: parent and position in the parent. The fixed URDF joints are merged:
# gripper_bar_link = ee_arm (0.043) + gripper_bar (0); gripper_prop_link = ee_arm (0.043) +
# gripper horn origin (0.0055). URDF joint origins, FACTS §1/§1a.
BODY_TREE = {
    "base_link": ("world", (0, 0, 0)),
    "shoulder_link": ("base_link", (0, 0, 0.06566)),
    "upper_arm_link": ("shoulder_link", (0, 0, 0.03891)),
    "forearm_link": ("upper_arm_link", (0.05, 0, 0.15)),
    "wrist_link": ("forearm_link", (0.15, 0, 0)),
    "gripper_link": ("wrist_link", (0.065, 0, 0)),
    "gripper_prop_link": ("gripper_link", (0.0485, 0, 0)),
    "gripper_bar_link": ("gripper_link", (0.043, 0, 0)),
    "left_finger_link": ("gripper_bar_link", (0.023, 0, 0)),
    "right_finger_link": ("gripper_bar_link", (0.023, 0, 0)),
}

# URDF <inertial> verbatim: mass, COM (link frame), origin rpy, and ixx iyy izz ixy ixz iyz in
# the ROTATED inertial frame (FACTS §2: every inertial has a rotated origin).
H = np.pi / 2
URDF_INERTIALS = {
    "base_link": (
        0.766135,
        (-0.0354501, -0.00335813, 0.0253418),
        (0, 0, H),
        (3.354e-3, 1.357e-3, 4.111e-3, -1.247e-4, 1.105e-5, 2.102e-4),
    ),
    "shoulder_link": (
        0.257774,
        (-0.000127549, -0.000184747, 0.0079473),
        (0, 0, H),
        (2.195e-4, 2.226e-4, 2.898e-4, -4.5e-9, 1.0964e-6, 1.746e-7),
    ),
    "upper_arm_link": (
        0.283759,
        (0.0125618, -0.000124017, 0.106762),
        (0, 0, H),
        (8.609e-4, 7.957e-4, 1.568e-4, -9.758e-7, 1.5061e-6, 1.518e-4),
    ),
    "forearm_link": (
        0.23568,
        (0.08509, 0.000404824, 0),
        (0, 0, H),
        (4.693e-4, 6.242e-5, 4.895e-4, -1.355e-6, 0, 0),
    ),
    "wrist_link": (
        0.084957,
        (0.04236, -1.0411e-5, 0.010577),
        (0, 0, H),
        (3.082e-5, 2.822e-5, 3.152e-5, 1.91e-8, 2.3e-9, 2.5481e-6),
    ),
    "gripper_link": (
        0.072885,
        (0.02163, 0, 0.01141),
        (0, 0, H),
        (2.537e-5, 1.836e-5, 1.674e-5, 0, 0, 4.34e-7),
    ),
    "gripper_prop_link": (
        0.00434,
        (0.000846, -1.933e-6, 4.2e-5),
        (0, 0, H),
        (5.923e-7, 1.1156e-6, 5.743e-7, 0, 3.195e-7, -4e-10),
    ),
    "gripper_bar_link": (
        0.034199,
        (0.009687, 5.66e-7, 0.004962),
        (0, 0, H),
        (7.4125e-6, 2.843e-5, 2.86e-5, -8e-10, -6e-10, -1.3889e-6),
    ),
    "left_finger_link": (
        0.016246,
        (0.013816, 0, 0),
        (np.pi, np.pi, H),
        (4.731e-6, 1.5506e-6, 3.7467e-6, -4.56e-7, 0, 0),
    ),
    "right_finger_link": (
        0.016246,
        (0.013816, 0, 0),
        (0, np.pi, H),
        (4.731e-6, 1.5506e-6, 3.7467e-6, 4.56e-7, 0, 0),
    ),
}

# FACTS §2 "link-frame fullinertia" column (ixx iyy izz ixy ixz iyz), i.e. the URDF tensor
# rotated into the link frame. This is what the MJCF must hold.
LINK_FRAME_INERTIA = {
    "base_link": (1.357e-3, 3.354e-3, 4.111e-3, 1.247e-4, -2.102e-4, 1.105e-5),
    "shoulder_link": (2.226e-4, 2.195e-4, 2.898e-4, 4.5e-9, -1.746e-7, 1.0964e-6),
    "upper_arm_link": (7.957e-4, 8.609e-4, 1.568e-4, 9.758e-7, -1.518e-4, 1.5061e-6),
    "forearm_link": (6.242e-5, 4.693e-4, 4.895e-4, 1.355e-6, 0, 0),
    "wrist_link": (2.822e-5, 3.082e-5, 3.152e-5, -1.91e-8, -2.5481e-6, 2.3e-9),
    "gripper_link": (1.836e-5, 2.537e-5, 1.674e-5, 0, -4.34e-7, 0),
    "gripper_prop_link": (1.1156e-6, 5.923e-7, 5.743e-7, 0, 4e-10, 3.195e-7),
    "gripper_bar_link": (2.843e-5, 7.4125e-6, 2.86e-5, 8e-10, 1.3889e-6, -6e-10),
    "left_finger_link": (1.5506e-6, 4.731e-6, 3.7467e-6, 4.56e-7, 0, 0),
    "right_finger_link": (1.5506e-6, 4.731e-6, 3.7467e-6, 4.56e-7, 0, 0),
}
TOTAL_MASS = 1.772221  # kg, physical links only (FACTS §2; 1.775221 with the 1 g dummies)

# Keyframes: SRDF Home/Upright; "sleep" uses the driver's sleep_positions (MOTOR), not the
# SRDF's -1.85 shoulder. Gripper at the SRDF "Home" opening 0.0195 m.
KEYFRAMES = {
    "home": (0, 0, 0, 0, 0),
    "sleep": (0, -1.80, 1.55, 0.8, 0),
    "upright": (0, 0, -1.5708, 0, 0),
}


def _full(i6) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = i6
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def _quat_mat(quat) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_model("scene")


def _qadr(model: mujoco.MjModel, joint: str) -> int:
    return int(model.jnt_qposadr[model.joint(joint).id])


def _arm_qadr(model: mujoco.MjModel) -> np.ndarray:
    return np.array([_qadr(model, j) for j in ARM])


# --------------------------------------------------------------------------- loading


@pytest.mark.parametrize("scene", ["scene", "rx150"])
def test_mjcf_compiles_from_file_and_load_model(scene: str) -> None:
    path = asset_path(scene)
    assert path.is_file() and path.name == f"{scene}.xml"
    direct = mujoco.MjModel.from_xml_path(str(path))
    loaded = load_model(scene)
    assert scene in SCENES
    assert loaded.nbody == direct.nbody and loaded.nu == direct.nu == 6
    assert loaded.njnt == 7 and loaded.nkey == 3


def test_scene_adds_floor_robot_only_has_none() -> None:
    scene, robot = load_model("scene"), load_model("rx150")
    assert mujoco.mj_name2id(scene, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0
    assert mujoco.mj_name2id(robot, mujoco.mjtObj.mjOBJ_GEOM, "floor") == -1
    assert scene.nbody == robot.nbody  # the scene adds geoms, lights and cameras, no bodies


@pytest.mark.parametrize("bad", ["floor", "", "rx150.xml", "../scene"])
def test_bad_scene_name_raises(bad: str) -> None:
    with pytest.raises(ValueError, match="scene"):
        load_model(bad)
    with pytest.raises(ValueError):
        asset_path(bad)


# --------------------------------------------------------------------------- stability


@pytest.mark.parametrize("key", list(KEYFRAMES))
def test_random_control_stress_no_warnings(model: mujoco.MjModel, key: str) -> None:
    """Menagerie-style: 2 s of random in-range targets from each keyframe stay warning-free."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
    rng = np.random.default_rng(1234 + model.key(key).id)
    lo, hi = model.actuator_ctrlrange.T
    hold = round(0.02 / model.opt.timestep)  # resample every 20 ms
    for _ in range(round(2.0 / model.opt.timestep) // hold):
        data.ctrl[:] = rng.uniform(lo, hi)
        for _ in range(hold):
            mujoco.mj_step(model, data)
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    # NB: data.warning["number"] segfaults in the bindings; the attribute form is safe.
    assert np.all(data.warning.number == 0), dict(
        zip(
            [mujoco.mjtWarning(i).name for i in range(len(data.warning))],
            data.warning.number,
            strict=True,
        )
    )
    assert data.time == pytest.approx(2.0)


# --------------------------------------------------------------------------- kinematic tree


def test_joint_names_types_axes_ranges_match_urdf(model: mujoco.MjModel) -> None:
    names = [model.joint(j).name for j in range(model.njnt)]
    assert names == list(URDF_JOINTS)  # qpos order: arm, then left, right finger
    kinds = {"hinge": mujoco.mjtJoint.mjJNT_HINGE, "slide": mujoco.mjtJoint.mjJNT_SLIDE}
    for name, (body, kind, _, axis, rng) in URDF_JOINTS.items():
        jnt = model.joint(name)
        assert model.jnt_type[jnt.id] == kinds[kind], name
        assert model.body(int(model.jnt_bodyid[jnt.id])).name == body, name
        # jnt_axis/jnt_pos are in the child body frame, which is the URDF child link frame.
        np.testing.assert_allclose(model.jnt_axis[jnt.id], axis, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(model.jnt_pos[jnt.id], 0, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(model.jnt_range[jnt.id], rng, rtol=0, atol=1e-9, err_msg=name)
        assert model.jnt_limited[jnt.id], name


def test_body_tree_positions_match_urdf_origins(model: mujoco.MjModel) -> None:
    robot = [model.body(b).name for b in range(1, model.nbody)]
    assert robot == list(BODY_TREE)
    for name, (parent, pos) in BODY_TREE.items():
        body = model.body(name)
        assert model.body(int(body.parentid[0])).name == parent, name
        np.testing.assert_allclose(body.pos, pos, atol=1e-12, err_msg=name)
        # All URDF joint origins have rpy = 0: every body frame is parallel to its parent.
        np.testing.assert_allclose(body.quat, (1, 0, 0, 0), atol=1e-12, err_msg=name)


def test_total_mass_is_physical_links_only(model: mujoco.MjModel) -> None:
    total = float(model.body_mass.sum())
    assert total == pytest.approx(TOTAL_MASS, rel=0.01)
    assert abs(total - TOTAL_MASS) < 1e-6


def test_dummy_links_are_absent(model: mujoco.MjModel) -> None:
    names = {model.body(b).name for b in range(model.nbody)}
    assert names.isdisjoint({"ee_arm_link", "fingers_link", "ee_gripper_link"})
    # The URDF dummies are 1 g with 1e-3 kg m^2: nothing that light (or that inert) may remain.
    assert not np.any(np.isclose(model.body_mass[1:], 0.001, atol=1e-4))
    assert model.body_inertia[1:].max() < 1e-2


def test_link_frame_table_is_the_rotated_urdf_tensor() -> None:
    """Guards the transcription: R I_urdf R^T with R from the inertial rpy gives the table."""
    for name, (_, _, rpy, i6) in URDF_INERTIALS.items():
        rot = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy: fixed-axis x, y, z
        np.testing.assert_allclose(
            rot @ _full(i6) @ rot.T,
            _full(LINK_FRAME_INERTIA[name]),
            rtol=0,
            atol=1e-15,
            err_msg=name,
        )


@pytest.mark.parametrize("name", list(URDF_INERTIALS))
def test_body_mass_com_inertia_match_urdf(model: mujoco.MjModel, name: str) -> None:
    mass, com, _, _ = URDF_INERTIALS[name]
    body = model.body(name)
    assert body.mass[0] == pytest.approx(mass, rel=1e-12)
    np.testing.assert_allclose(body.ipos, com, rtol=0, atol=1e-12)
    # MuJoCo stores principal moments + the principal-frame quaternion; rebuild the tensor.
    rot = _quat_mat(body.iquat)
    tensor = rot @ np.diag(body.inertia) @ rot.T
    want = _full(LINK_FRAME_INERTIA[name])
    np.testing.assert_allclose(tensor, want, rtol=0, atol=1e-9 * np.abs(want).max())


# --------------------------------------------------------------------------- site, actuators


def test_ee_gripper_site_at_zero_pose(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    data.qpos[:] = 0
    mujoco.mj_kinematics(model, data)
    site = model.site("ee_gripper")
    # FACTS §1a: ee_gripper_link at q=0 is (0.358575, 0, 0.25457) = the PoE M matrix.
    np.testing.assert_allclose(data.site("ee_gripper").xpos, (0.358575, 0, 0.25457), atol=1e-12)
    np.testing.assert_allclose(data.site("ee_gripper").xmat.reshape(3, 3), np.eye(3), atol=1e-12)
    assert model.body(int(site.bodyid[0])).name == "gripper_bar_link"


def test_actuators_names_targets_forceranges(model: mujoco.MjModel) -> None:
    names = [model.actuator(a).name for a in range(model.nu)]
    assert names == [*ARM, "gripper"]
    # Stall torque at 12 V (ROBOTIS): XM430-W350 4.1 N m (waist/shoulder/elbow), XL430-W250
    # 1.5 N m (wrist joints); fingers +-10 N (model card).
    force = {
        "waist": 4.1,
        "shoulder": 4.1,
        "elbow": 4.1,
        "wrist_angle": 1.5,
        "wrist_rotate": 1.5,
        "gripper": 10.0,
    }
    joint_of = dict(zip(names, [*ARM, "left_finger"], strict=True))
    for name in names:
        act = model.actuator(name)
        assert act.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        jid = int(act.trnid[0])
        assert model.joint(jid).name == joint_of[name]
        assert model.actuator_forcelimited[act.id] and model.actuator_ctrllimited[act.id]
        np.testing.assert_allclose(act.forcerange, (-force[name], force[name]), atol=1e-12)
        np.testing.assert_allclose(act.ctrlrange, model.jnt_range[jid], atol=1e-12)
        # Position servo: force = kp (ctrl - q) - kv qdot.
        kp = 300.0 if name == "gripper" else KP_ARM
        assert act.gainprm[0] == pytest.approx(kp) and act.biasprm[1] == pytest.approx(-kp)
        assert act.biasprm[2] < 0


def test_servo_damping_is_critical_at_qpos0(model: mujoco.MjModel) -> None:
    """dampratio 1: kv = 2 sqrt(kp m), m = 1/(M^-1)_ii, the inertia a joint sees at qpos0."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    m_eff = 1.0 / np.diag(np.linalg.inv(mass))
    dof = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    kp, kv = model.actuator_gainprm[:, 0], -model.actuator_biasprm[:, 2]
    np.testing.assert_allclose(kv, 2.0 * np.sqrt(kp * m_eff[dof]), rtol=1e-9)


def test_joint_dynamics_as_documented(model: mujoco.MjModel) -> None:
    """URDF <dynamics damping=0.1 friction=0.1>; armature 0.012 (XM430) / 0.004 (XL430)."""
    dof = np.array([model.jnt_dofadr[model.joint(j).id] for j in ARM])
    np.testing.assert_allclose(model.dof_damping[dof], 0.1)
    np.testing.assert_allclose(model.dof_frictionloss[dof], FRICTIONLOSS)
    np.testing.assert_allclose(model.dof_armature[dof], (0.012, 0.012, 0.012, 0.004, 0.004))
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == pytest.approx(10)


def test_robot_collides_with_floor_but_not_itself(model: mujoco.MjModel) -> None:
    def can_collide(a: int, b: int) -> bool:
        return bool(
            model.geom_contype[a] & model.geom_conaffinity[b]
            or model.geom_contype[b] & model.geom_conaffinity[a]
        )

    floor = model.geom("floor").id
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] > 0]
    colliders = [g for g in robot if can_collide(g, floor)]
    assert len(colliders) >= 8  # base, shoulder, upper arm, forearm, wrist, gripper, bar, fingers
    assert {int(model.geom_bodyid[g]) for g in colliders} >= {
        model.body(b).id for b in BODY_TREE if b != "gripper_prop_link"
    }
    assert not any(can_collide(a, b) for a in robot for b in robot)


# --------------------------------------------------------------------------- keyframes, holding


def test_keyframes(model: mujoco.MjModel) -> None:
    assert [model.key(k).name for k in range(model.nkey)] == list(KEYFRAMES)
    arm = _arm_qadr(model)
    left, right = _qadr(model, "left_finger"), _qadr(model, "right_finger")
    for name, q in KEYFRAMES.items():
        key = model.key(name)
        np.testing.assert_allclose(key.qpos[arm], q, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(key.ctrl[:5], q, atol=1e-12, err_msg=name)
        assert key.qpos[left] == pytest.approx(0.0195) and key.qpos[right] == pytest.approx(-0.0195)
        assert key.ctrl[5] == pytest.approx(0.0195)
        lo, hi = model.jnt_range[:5].T
        assert np.all((lo <= key.qpos[arm]) & (key.qpos[arm] <= hi)), name


# A P+D servo with no integral term settles where kp (target - q) balances gravity, so the arm
# droops by (gravity torque)/kp. The largest static gravity torque over the workspace is
# 1.74 N m at the shoulder (FACTS §5), i.e. 1.74/50 = 0.035 rad; 0.04 rad adds a margin.
HOLD_TOL = 0.04
# Beyond the gravity droop, dry friction can hold the joint anywhere within frictionloss/kp
# (0.002 rad) of that equilibrium; 0.5 mrad more covers the residual damping at rest.
DROOP_TOL = FRICTIONLOSS / KP_ARM + 5e-4


@pytest.mark.parametrize("key", list(KEYFRAMES))
def test_hold_keyframe_droop_matches_gravity_over_kp(model: mujoco.MjModel, key: str) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
    target = np.array(KEYFRAMES[key])
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)  # qfrc_bias at the final state
    arm = _arm_qadr(model)
    dof = np.array([model.jnt_dofadr[model.joint(j).id] for j in ARM])
    err = data.qpos[arm] - target
    assert np.all(np.abs(err) < HOLD_TOL), err
    # At rest kp (target - q) = qfrc_bias (gravity), so q - target = -qfrc_bias / kp.
    predicted = -data.qfrc_bias[dof] / KP_ARM
    np.testing.assert_allclose(err, predicted, rtol=0, atol=DROOP_TOL)
    assert np.all(np.abs(data.qvel) < 1e-3), data.qvel
    left, right = _qadr(model, "left_finger"), _qadr(model, "right_finger")
    assert abs(data.qpos[right] + data.qpos[left]) < 1e-4


def test_home_droop_is_visible_at_the_shoulder(model: mujoco.MjModel) -> None:
    """The P servo droops ~0.02 rad at home (model card): a stiffer or integral servo breaks it."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert 0.015 < data.qpos[_qadr(model, "shoulder")] < 0.025


def test_gripper_opens_and_closes_full_range(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    left, right = _qadr(model, "left_finger"), _qadr(model, "right_finger")
    for goal in (0.037, 0.015):  # URDF finger limits: open, closed
        data.ctrl[5] = goal
        for _ in range(round(1.0 / model.opt.timestep)):
            mujoco.mj_step(model, data)
        assert abs(data.qpos[left] - goal) < 5e-4, (goal, data.qpos[left])
        assert abs(data.qpos[right] + data.qpos[left]) < 1e-4  # coupled: right = -left
