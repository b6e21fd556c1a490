"""The robot layer (``RX150Robot``) and the scene a task declares.

The action mapping (absolute and delta), the shared observation blocks, physics recovery,
keyframes, the robot and rendering keywords, and scene composition: a task names its scene
and adds objects through ``MjSpec`` without the robot knowing about them.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from env_helpers import REACH, WAYPOINTS
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rx150_env.arm.kinematics import ARM_JOINT_NAMES, ee_position_single
from rx150_env.envs.env import RX150Env
from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.robot import ROBOT_STATE_LAYOUT, RX150Robot
from rx150_env.envs.tasks.base import Task
from rx150_env.sim.model import asset_path

# --------------------------------------------------------------------------------------------
# Actions


def test_actuator_ranges_are_the_joint_ranges():
    m = RX150Robot().model
    for i, name in enumerate((*ARM_JOINT_NAMES, "left_finger")):
        # inheritrange="1": the same range, up to the compiler's rounding.
        np.testing.assert_allclose(
            m.actuator_ctrlrange[i], m.jnt_range[m.joint(name).id], rtol=0, atol=1e-12
        )


@pytest.fixture(scope="module")
def reach_absolute():
    env = gym.make(REACH).unwrapped  # no TimeLimit: hypothesis may step it many times
    env.reset(seed=0)
    yield env
    env.close()


@settings(max_examples=60, deadline=None)
@given(action=arrays(np.float64, 6, elements=st.floats(-3.0, 3.0)))
def test_absolute_action_maps_linearly_onto_joint_ranges(reach_absolute, action):
    env = reach_absolute
    lo, hi = env.model.actuator_ctrlrange.T
    env.step(action)
    a = np.clip(action, -1.0, 1.0)
    expected = lo + (a + 1.0) / 2.0 * (hi - lo)
    np.testing.assert_allclose(env.data.ctrl, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(env.robot.ctrl_to_action(env.data.ctrl), a, atol=1e-12)


@pytest.mark.parametrize("env_id", [WAYPOINTS, REACH])
def test_absolute_action_corners(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    lo, hi = env.unwrapped.model.actuator_ctrlrange.T
    for a, expected in ((-np.ones(6), lo), (np.ones(6), hi), (np.zeros(6), (lo + hi) / 2)):
        env.step(a.astype(np.float32))
        np.testing.assert_allclose(env.unwrapped.data.ctrl, expected, rtol=0, atol=1e-12)
    env.close()


@pytest.mark.parametrize("env_id", [WAYPOINTS, REACH])
def test_delta_action_adds_to_the_targets_and_clips_at_the_limits(env_id):
    max_delta = 0.2
    env = gym.make(env_id, action_mode="delta", max_delta=max_delta)
    env.reset(seed=0)
    u = env.unwrapped
    lo, hi = u.model.actuator_ctrlrange.T
    # Arm joints move max_delta rad per unit action; the gripper the same share of pi as a
    # fraction of its 22 mm range (robot.py).
    scale = np.full(6, max_delta)
    scale[5] = max_delta / np.pi * (hi[5] - lo[5])
    rng = np.random.default_rng(1)
    for _ in range(20):
        a = rng.uniform(-1, 1, 6)
        before = u.data.ctrl.copy()
        env.step(a)
        np.testing.assert_allclose(u.data.ctrl, np.clip(before + scale * a, lo, hi), atol=1e-12)
    for sign, limit in ((1.0, hi), (-1.0, lo)):
        for _ in range(40):  # 40 * 0.2 rad > any joint range: saturates
            env.step(np.full(6, sign, dtype=np.float32))
        np.testing.assert_array_equal(u.data.ctrl, limit)
    env.close()


# --------------------------------------------------------------------------------------------
# The shared observation blocks


def test_state_block_is_joints_gripper_and_dh_end_effector():
    robot = RX150Robot()
    assert robot.state_layout == ROBOT_STATE_LAYOUT
    assert ROBOT_STATE_LAYOUT.names == ("joint_pos", "joint_vel", "gripper_pos", "ee_pos")
    qpos, ctrl = robot.keyframe("home")
    qpos[:5] = [0.3, -0.4, 0.5, 0.2, -0.1]
    robot.reset(qpos, ctrl)
    robot.step(ctrl)
    out = np.zeros(ROBOT_STATE_LAYOUT.size, np.float32)
    robot.observe_state(out)
    o = ROBOT_STATE_LAYOUT.split(out)
    d = robot.data
    assert np.array_equal(o["joint_pos"], d.qpos[:5].astype(np.float32))
    assert np.array_equal(o["joint_vel"], d.qvel[:5].astype(np.float32))
    assert o["gripper_pos"][0] == np.float32(d.qpos[robot.finger_qpos_adr])
    assert np.array_equal(o["ee_pos"], np.float32(ee_position_single(d.qpos[:5])))


@pytest.mark.parametrize("action_mode", ["absolute", "delta"])
def test_command_block_is_the_action_and_in_delta_mode_the_targets(action_mode):
    robot = RX150Robot(action_mode=action_mode)
    names = robot.command_layout.names
    assert names == (
        ("prev_action",) if action_mode == "absolute" else ("prev_action", "servo_target")
    )
    qpos, ctrl = robot.keyframe("home")
    robot.reset(qpos, ctrl)
    a = np.linspace(-0.5, 0.5, 6)
    robot.step(robot.action_to_ctrl(a))
    out = np.zeros(robot.command_layout.size, np.float32)
    robot.observe_command(out, a)
    o = robot.command_layout.split(out)
    assert np.array_equal(o["prev_action"], a.astype(np.float32))
    if action_mode == "delta":
        target = robot.ctrl_to_action(robot.data.ctrl)
        assert np.array_equal(o["servo_target"], target.astype(np.float32))


def test_recover_puts_back_the_last_finite_state_at_rest():
    robot = RX150Robot()
    qpos, ctrl = robot.keyframe("home")
    robot.reset(qpos, ctrl)
    assert robot.step(ctrl)
    good = robot.data.qpos.copy()
    robot.data.qvel[2] = np.nan
    assert not robot.step(ctrl)
    message = robot.recover()
    assert "diverged" in message
    assert np.array_equal(robot.data.qpos, good) and not robot.data.qvel.any()
    assert robot.ee == ee_position_single(good[:5])


def test_keyframes():
    robot = RX150Robot()
    qpos, ctrl = robot.keyframe("home")
    assert qpos.shape == (robot.model.nq,) and ctrl.shape == (6,)
    with pytest.raises(ValueError, match="keyframe must be one of.*home"):
        robot.keyframe("dance")


# --------------------------------------------------------------------------------------------
# A task chooses its scene


class CubeTask(Task):
    """A minimal task that names a scene and adds a free cube to it (what pick-and-place does)."""

    obs_layout = ObsLayout([("cube_pos", 3, "m")])

    def __init__(self, scene="scene"):
        self.scene = scene
        self.bound = None

    def build_scene(self, spec: mujoco.MjSpec) -> None:
        cube = spec.worldbody.add_body(name="cube", pos=[0.2, 0.0, 0.1])
        cube.add_freejoint()
        cube.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.015] * 3, mass=0.05)

    def bind(self, robot):
        self.bound = robot
        self.cube = robot.model.body("cube").id

    def reset(self, robot, np_random, options):
        qpos, ctrl = robot.keyframe("home")
        qpos[-7:] = [0.2, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]  # the keyframes cover the cube's qpos too
        return qpos, ctrl

    def observe(self, robot, out):
        out[:] = robot.data.xpos[self.cube]

    def evaluate(self, robot, action, prev_action):
        return 0.0, False, False, {}

    def reset_info(self, robot):
        return {}


def test_a_task_adds_objects_to_its_scene_and_observes_them():
    plain = RX150Robot()
    env = RX150Env(CubeTask())
    u = env
    assert u.task.bound is u.robot
    assert u.model.nbody == plain.model.nbody + 1 and u.model.nq == plain.model.nq + 7
    assert u.obs_layout.names == (*ROBOT_STATE_LAYOUT.names, "cube_pos", "prev_action")
    obs, _ = env.reset(seed=0)
    for _ in range(25):  # the cube falls onto the floor
        obs, *_ = env.step(np.zeros(6))
    cube = obs[u.obs_layout["cube_pos"]]
    assert cube[2] == pytest.approx(0.015, abs=2e-3) and np.isfinite(obs).all()
    # The robot layer is unchanged by the task: same arm, same actuators.
    assert np.array_equal(u.robot.kp, plain.kp)


def test_a_task_names_its_scene_file_and_xml_file_overrides_it(tmp_path):
    scene = tmp_path / "scene_lab.xml"
    scene.write_text(
        f'<mujoco><include file="{asset_path("rx150")}"/>'
        '<worldbody><geom name="lab_table" type="box" size="0.3 0.3 0.01" pos="0.2 0 -0.01"/>'
        "</worldbody></mujoco>"
    )
    env = RX150Env(CubeTask(scene=scene))
    assert env.fullpath == scene and env.model.geom("lab_table") is not None
    env = RX150Env(CubeTask(scene=scene), xml_file=asset_path("scene"))
    assert env.fullpath == asset_path("scene")
    assert mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "lab_table") == -1
    assert env.model.body("cube") is not None  # the task's objects are added to either


def test_objects_that_do_not_compile_name_the_task_objects():
    class Broken(CubeTask):
        def build_scene(self, spec):
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[-1.0, 1.0, 1.0])

    with pytest.raises(ValueError, match="does not compile with the task objects"):
        RX150Env(Broken())


def test_the_shipped_scenes_give_the_same_model_as_before_composition():
    """Compiling through MjSpec (so that tasks can add objects) changes no number."""
    composed = RX150Robot().model
    direct = mujoco.MjModel.from_xml_path(str(asset_path("scene")))
    for field in (
        "body_mass",
        "body_inertia",
        "dof_damping",
        "actuator_gainprm",
        "actuator_biasprm",
        "jnt_range",
        "geom_size",
        "opt.timestep",
    ):
        obj_c, obj_d = composed, direct
        for part in field.split("."):
            obj_c, obj_d = getattr(obj_c, part), getattr(obj_d, part)
        assert np.array_equal(obj_c, obj_d), field


# --------------------------------------------------------------------------------------------
# Robot and rendering keywords

NOT_MJCF = "not_mjcf"
NOT_RX150 = "not_rx150"
BAD_KWARGS = [
    ({"frame_skip": 0}, r"frame_skip.*\[1, 1000\]"),
    ({"frame_skip": 2.5}, r"frame_skip.*an integer"),
    ({"frame_skip": True}, r"frame_skip.*got a bool"),
    ({"action_mode": "velocity"}, r"action_mode.*absolute.*delta"),
    ({"max_delta": 0.0}, r"max_delta.*\(0, 1\]"),
    ({"max_delta": 1.5}, r"max_delta.*\(0, 1\]"),
    ({"render_mode": "rgb"}, r"render_mode.*rgb_array"),
    ({"width": 0}, r"width.*\[1, 4096\]"),
    ({"height": 5000}, r"height.*\[1, 4096\]"),
    ({"width": 64.0}, r"width.*an integer"),
    ({"camera_name": "top"}, r"camera_name.*front"),
    ({"xml_file": "/no/such/scene.xml"}, r"xml_file.*does not exist"),
    ({"xml_file": NOT_MJCF}, r"xml_file.*not a valid MJCF"),
    ({"xml_file": NOT_RX150}, r"xml_file.*not an RX150 model.*waist"),
]


# gym.make itself warns about an unknown render_mode before the constructor raises.
@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes:UserWarning")
@pytest.mark.parametrize("env_id", [WAYPOINTS, REACH])
@pytest.mark.parametrize(("kwargs", "match"), BAD_KWARGS)
def test_bad_robot_keywords_raise_value_error(env_id, kwargs, match, tmp_path):
    if kwargs.get("xml_file") == NOT_MJCF:
        kwargs = {"xml_file": tmp_path / "bad.xml"}
        kwargs["xml_file"].write_text("this is not XML")
    elif kwargs.get("xml_file") == NOT_RX150:
        kwargs = {"xml_file": tmp_path / "pendulum.xml"}
        kwargs["xml_file"].write_text(
            '<mujoco><worldbody><body><joint name="hinge"/><geom size="0.1"/></body>'
            "</worldbody></mujoco>"
        )
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)
