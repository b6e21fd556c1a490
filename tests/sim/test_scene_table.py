"""The table scene (assets/scene_table.xml) and its contact physics.

What the model card's "Table scene and contacts" section promises: a desk whose top is the base
frame's z = 0, a cube of realistic size and mass, a target marker that never collides, the hand
(and only the hand) touching objects, a grip that holds while the arm moves at full speed, and
random flailing that neither diverges nor pushes the cube into the table.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from rx150_env.arm.grasp import grasp_ee_height, grasp_joints
from rx150_env.arm.ik import solve_ik
from rx150_env.sim.model import asset_path, load_model

HAND_BODIES = (
    "wrist_link",
    "gripper_link",
    "gripper_bar_link",
    "left_finger_link",
    "right_finger_link",
)
ARM_BODIES = ("base_link", "shoulder_link", "upper_arm_link", "forearm_link")
TOP_SPEED = np.pi  # rad/s: Velocity_Limit 131 x 0.229 rpm on every RX150 servo (FACTS §4)
KP_ARM = 50.0
CLOSED = 0.015  # left_finger lower limit (m)
OPEN = 0.037


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_model("scene_table")


def _can_collide(m: mujoco.MjModel, a: int, b: int) -> bool:
    return bool(
        m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a]
    )


def _body_geoms(m: mujoco.MjModel, body: str) -> list[int]:
    bid = m.body(body).id
    return [
        g
        for g in range(m.ngeom)
        if m.geom_bodyid[g] == bid and (m.geom_contype[g] or m.geom_conaffinity[g])
    ]


def test_scene_compiles_with_the_robot_first(model: mujoco.MjModel) -> None:
    assert asset_path("scene_table").is_file()
    # The robot layer needs the arm joints first in qpos/qvel and its six actuators.
    names = [model.joint(i).name for i in range(model.njnt)]
    assert names[:7] == [
        "waist",
        "shoulder",
        "elbow",
        "wrist_angle",
        "wrist_rotate",
        "left_finger",
        "right_finger",
    ]
    assert names[7] == "cube0_joint" and model.jnt_type[7] == mujoco.mjtJoint.mjJNT_FREE
    assert model.nu == 6 and model.nkey == 3 and model.nmocap == 1
    assert model.opt.timestep == pytest.approx(0.001)  # see the model card: grip drift ~ dt


def test_desk_top_is_the_base_frame_plane(model: mujoco.MjModel) -> None:
    table = model.geom("table")
    top = table.pos[2] + table.size[2]
    assert top == pytest.approx(0.0, abs=1e-12)
    floor = model.geom("floor")
    assert 0.72 <= top - floor.pos[2] <= 0.76  # desk height
    # The base stands on the top and the whole reachable annulus in front is table.
    assert table.pos[0] - table.size[0] < -0.2 and table.pos[0] + table.size[0] > 0.5
    assert table.size[1] > 0.5


def test_cube_size_mass_and_contact_parameters(model: mujoco.MjModel) -> None:
    g = model.geom("cube0_geom")
    assert g.type == mujoco.mjtGeom.mjGEOM_BOX
    assert 0.02 <= 2 * g.size[0] <= 0.04 and np.ptp(g.size) == 0
    mass = model.body("cube0_cube").mass[0]
    assert 0.01 <= mass <= 0.1  # tens of grams, well inside the 100 g payload
    assert mass == pytest.approx(1040 * (2 * g.size[0]) ** 3)  # ABS
    assert g.condim == 4  # torsional friction resists spinning in the grip
    assert g.solref[0] == pytest.approx(2 * model.opt.timestep)
    # The object's solver parameters win over the fingers' and the floor's, the desk's over the
    # object's: by priority, which every supported MuJoCo obeys (solmix is ignored from 4.2 on).
    hand = [g for body in HAND_BODIES for g in _body_geoms(model, body)]
    table = model.geom("table")
    assert all(model.geom_priority[i] < g.priority[0] < table.priority[0] for i in hand)
    assert model.geom("floor").priority[0] < g.priority[0]


def test_the_cube_s_own_contact_parameters_decide_its_grip(model: mujoco.MjModel) -> None:
    """Pinched and lifted, each contact of the cube with a pad has the cube's solref, solimp,
    friction and condim, not a mix with the pads' softer ones (on every MuJoCo release)."""
    d = mujoco.MjData(model)
    _grasp_and_lift(model, d)
    g = model.geom("cube0_geom")
    pads = {model.body(f"{s}_finger_link").id for s in ("left", "right")}
    held = [
        c
        for c in d.contact[: d.ncon]
        if g.id in (c.geom1, c.geom2)
        and pads & {model.geom_bodyid[c.geom1], model.geom_bodyid[c.geom2]}
    ]
    assert held, "the cube is not pinched"
    for c in held:
        np.testing.assert_allclose(c.solref, g.solref)
        np.testing.assert_allclose(c.solimp, g.solimp)
        np.testing.assert_allclose(c.friction[[0, 2, 3]], g.friction)
        assert c.dim == g.condim[0]


def test_target_marker_never_collides(model: mujoco.MjModel) -> None:
    body = model.body("target").id
    assert model.body_mocapid[body] == 0
    assert not any(model.geom_bodyid[g] == body for g in range(model.ngeom))
    assert model.site("target").bodyid == body


def test_hand_touches_objects_and_table_rest_of_arm_only_table(model: mujoco.MjModel) -> None:
    cube, table, floor = model.geom("cube0_geom").id, model.geom("table").id, model.geom("floor").id
    for body in HAND_BODIES:
        geoms = _body_geoms(model, body)
        assert geoms, body
        assert all(_can_collide(model, g, cube) and _can_collide(model, g, table) for g in geoms)
    for body in ARM_BODIES:
        for g in _body_geoms(model, body):
            assert not _can_collide(model, g, cube), body
            assert _can_collide(model, g, table) and _can_collide(model, g, floor)
    assert _can_collide(model, cube, table) and _can_collide(model, cube, floor)
    robot = [
        g for g in range(model.ngeom) if 0 < model.geom_bodyid[g] < model.body("cube0_cube").id
    ]
    assert not any(_can_collide(model, a, b) for a in robot for b in robot)


def test_cube_rests_on_the_table(model: mujoco.MjModel) -> None:
    d = mujoco.MjData(model)
    mujoco.mj_step(model, d, 2000)
    half = model.geom("cube0_geom").size[2]
    assert d.body("cube0_cube").xpos[2] == pytest.approx(half, abs=2e-5)
    assert np.abs(d.qvel[7:]).max() < 1e-4


def _gravity_ctrl(m: mujoco.MjModel, d: mujoco.MjData, q: np.ndarray, grip: float) -> np.ndarray:
    """Servo targets holding the arm at q: q + gravity torque / kp (position servos, no I term)."""
    scratch = mujoco.MjData(m)
    scratch.qpos[:] = d.qpos
    scratch.qpos[:5] = q
    mujoco.mj_forward(m, scratch)
    return np.append(q + scratch.qfrc_bias[:5] / KP_ARM, grip)


def _grasp_and_lift(
    m: mujoco.MjModel, d: mujoco.MjData, lift: float = 0.12, yaw: float = 0.0, xy=(0.25, 0.0)
) -> None:
    """Top-down grasp (pick_place.grasp_joints) of the cube at ``xy`` with ``yaw``, and a 1 s
    lift to ``lift`` m."""
    half = m.geom("cube0_geom").size[0]
    centre = np.array([xy[0], xy[1], half])
    d.qpos[7:10] = centre
    d.qpos[10:14] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    q = grasp_joints([xy[0], xy[1], grasp_ee_height(half)], yaw).q
    d.qpos[:5] = q
    d.qpos[5:7] = (OPEN, -OPEN)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = _gravity_ctrl(m, d, q, OPEN)
    mujoco.mj_step(m, d, 300)
    d.ctrl[5] = CLOSED
    mujoco.mj_step(m, d, 1000)
    for i in range(50):
        target = centre + [0, 0, 0.005 + (lift - 0.005) * (i + 1) / 50]
        q = solve_ik(target, q_guess=q).q
        d.ctrl[:] = _gravity_ctrl(m, d, q, CLOSED)
        mujoco.mj_step(m, d, 20)
    mujoco.mj_step(m, d, 200)


@pytest.mark.parametrize(
    ("yaw", "xy"), [(0.6, (0.2, 0.1)), (-1.3, (0.15, -0.2)), (2.5, (0.27, 0.05))]
)
def test_yawed_cube_is_pinched_square_and_lifted(model: mujoco.MjModel, yaw: float, xy) -> None:
    m, d = model, mujoco.MjData(model)
    _grasp_and_lift(m, d, lift=0.1, yaw=yaw, xy=xy)
    cube = d.body("cube0_cube")
    assert cube.xpos[2] > 0.08  # lifted with the hand
    closing = d.body("left_finger_link").xmat.reshape(3, 3)[:, 1]
    faces = cube.xmat.reshape(3, 3)
    # The closing axis is a face normal of the cube (to within 2 degrees after the lift).
    assert np.abs(faces.T @ closing).max() > np.cos(np.radians(2))


def _cube_in_gripper(d: mujoco.MjData) -> np.ndarray:
    bar = d.body("gripper_bar_link")
    return bar.xmat.reshape(3, 3).T @ (d.body("cube0_cube").xpos - bar.xpos)


def test_grip_holds_while_the_arm_moves_at_top_speed(model: mujoco.MjModel) -> None:
    """5 s of waist +-1 rad, shoulder/elbow +-0.3 rad (opposed) and wrist_rotate +-1 rad, each a
    sinusoid peaking at the servos' 3.14 rad/s, wrist_angle holding the pitch: the cube moves
    less than 5 mm in the gripper frame and never touches the table."""
    m, d = model, mujoco.MjData(model)
    _grasp_and_lift(m, d)
    assert d.body("cube0_cube").xpos[2] > 0.08  # lifted
    start, q0 = _cube_in_gripper(d), d.qpos[:5].copy()
    amp = np.array([1.0, 0.3, 0.3, 1.0])
    table = m.geom("table").id
    cube = m.geom("cube0_geom").id
    slip, vmax = 0.0, np.zeros(5)
    for i in range(250):  # 50 Hz targets, 5 s
        t = (i + 1) * 0.02
        ramp = min(1.0, t / 0.5)
        ramp = ramp * ramp * (3 - 2 * ramp)  # smooth start from rest
        s = amp * np.sin(TOP_SPEED / amp * t) * ramp  # peak speed TOP_SPEED each
        q = q0 + np.array([s[0], s[1], -s[2], 0.0, s[3]])
        q[3] -= s[1] - s[2]  # keep shoulder + elbow + wrist_angle constant
        d.ctrl[:] = _gravity_ctrl(m, d, q, CLOSED)
        for _ in range(10):  # speeds sampled every 2 ms (the servos' velocity is a sawtooth)
            mujoco.mj_step(m, d, 2)
            vmax = np.maximum(vmax, np.abs(d.qvel[:5]))
        for c in d.contact[: d.ncon]:
            assert table not in (c.geom1, c.geom2) or cube not in (c.geom1, c.geom2)
        slip = max(slip, float(np.linalg.norm(_cube_in_gripper(d) - start)))
    # The servos lag and overshoot: measured peaks are 2.96-4.1 rad/s.
    assert vmax[[0, 1, 2, 4]].min() >= 0.9 * TOP_SPEED  # the motion really is at top speed
    assert slip < 0.005
    assert d.qpos[5] > CLOSED + 0.005  # still pinching the cube, not closed on nothing


def test_ten_thousand_random_steps_neither_diverge_nor_tunnel(model: mujoco.MjModel) -> None:
    """10,000 control steps (frame_skip 10, 10 s of physics) of uniform random servo targets;
    every 200 steps the cube is dropped from up to 20 cm somewhere in front of the arm. A cube
    that the flailing knocks off the desk's edge is no longer checked until its next drop."""
    m, d = model, mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange.T
    half = m.geom("cube0_geom").size[2]
    table = m.geom("table")
    lowest = np.inf
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for step in range(10_000):
        if step % 200 == 0:
            on_desk = True  # dropped over the desk top
            r, az = rng.uniform(0.12, 0.4), rng.uniform(-2.5, 2.5)
            d.qpos[7:10] = (r * np.cos(az), r * np.sin(az), rng.uniform(half, 0.2))
            quat = rng.normal(size=4)
            d.qpos[10:14] = quat / np.linalg.norm(quat)
            d.qvel[7:] = 0.0
        d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d, 10)
        assert np.isfinite(d.qpos).all() and np.abs(d.qvel).max() < 1e3, step
        x, y, z = d.qpos[7:10]
        # Over the desk, and not knocked off its edge since the drop (a cube that fell past the
        # edge can bounce back under the desk top on the floor: below it, not through it).
        on_desk &= bool(abs(x - table.pos[0]) < table.size[0] and abs(y) < table.size[1])
        if on_desk:
            lowest = min(lowest, z)
            assert z > half - 0.002, (step, z)  # no face of the cube sinks 2 mm into the top
    bad = [
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS,
    ]
    assert all(d.warning[int(w)].number == 0 for w in bad)
    assert lowest < half + 0.001  # the cube did land flat on the table


@pytest.mark.parametrize("grip", [OPEN, CLOSED])
def test_hand_pressing_the_cube_into_the_table_at_full_torque(
    model: mujoco.MjModel, grip: float
) -> None:
    """The servos drive the hand 6 cm below the table top onto the cube (the shoulder saturates
    at 4.1 N m): the cube sinks less than 1 mm into the table and does not pass through."""
    m, d = model, mujoco.MjData(model)
    half = m.geom("cube0_geom").size[2]
    centre = np.array([0.25, 0.0, half])
    d.qpos[7:10] = centre
    d.qpos[:5] = solve_ik(centre + [0, 0, 0.06], pitch=np.pi / 2).q
    d.qpos[5:7] = (grip, -grip)
    d.ctrl[:] = np.append(solve_ik(centre + [0, 0, -0.06], pitch=np.pi / 2).q, grip)
    cube, table = m.geom("cube0_geom").id, m.geom("table").id
    deepest, lowest = 0.0, np.inf
    for _ in range(2000):
        mujoco.mj_step(m, d)
        lowest = min(lowest, d.qpos[9])
        for c in d.contact[: d.ncon]:
            if {c.geom1, c.geom2} == {cube, table}:
                deepest = max(deepest, -c.dist)
    assert abs(d.actuator_force[1]) == pytest.approx(4.1)  # pressing as hard as it can
    assert deepest < 0.001 and lowest > half - 0.001
