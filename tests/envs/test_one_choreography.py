"""One step choreography for one world and many: the pieces the single env (``RX150Env``) and
the batched env (``RX150VectorEnv``) share are one function each, and a row of many worlds is
what one world gives.

* The observation writers (``write_state``, ``write_reach_blocks``, ``write_pick_place_blocks``,
  ``write_waypoints_blocks``), the reset actions (``reset_actions``) and the divergence check
  (``sound_state``) take one world or rows; each row of a call over N worlds equals the call for
  that world alone, bit for bit.
* Each fact of the step is spelled in one module of the package: the divergence message, the
  episode-end infos of Waypoints, the order of a reset's draws.

``tests/envs/test_vector_env.py`` checks that the two envs agree end to end; this file checks
that they agree because they run the same code.
"""

from __future__ import annotations

import ast
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rx150_env.envs.layout import ObsLayout
from rx150_env.envs.robot import ROBOT_STATE_LAYOUT, RX150Robot, reset_actions, write_state
from rx150_env.envs.tasks.pick_place import PICK_PLACE_TASK_LAYOUT, write_pick_place_blocks
from rx150_env.envs.tasks.reach import ReachConfig, ReachTask, write_reach_blocks
from rx150_env.envs.tasks.waypoints import (
    JOINT_REFERENCE_LAYOUT,
    WAYPOINTS_TASK_LAYOUT,
    write_waypoints_blocks,
)
from rx150_env.sim.model import DIVERGENCE_WARNINGS, STATE_LIMIT, divergence_message, sound_state

PACKAGE = Path(__file__).resolve().parents[2] / "rx150_env"
N = 4
finite = st.floats(-10.0, 10.0, allow_nan=False, width=64)


def rows(*shape: int):
    return arrays(np.float64, (N, *shape), elements=finite)


def _ee_floats(ee: np.ndarray) -> tuple[float, float, float]:
    """One world's end effector as the single robot holds it: three Python floats."""
    x, y, z = ee.tolist()
    return x, y, z


@settings(max_examples=25, deadline=None)
@given(q=rows(5), qd=rows(5), finger=rows(), ee=rows(3))
def test_the_robot_state_writer_gives_each_row_what_one_world_gets(q, qd, finger, ee) -> None:
    size = ROBOT_STATE_LAYOUT.size
    many = np.zeros((N, size), np.float32)
    write_state(many, q, qd, finger, ee)
    for i in range(N):
        one = np.zeros(size, np.float32)
        write_state(one, q[i], qd[i], float(finger[i]), _ee_floats(ee[i]))
        np.testing.assert_array_equal(many[i], one)
    assert (
        many[:, ROBOT_STATE_LAYOUT["gripper_pos"]].ravel().tolist()
        == finger.astype(np.float32).tolist()
    )


REACH_TASK = ReachTask(ReachConfig(target_azimuth=True, target_joint=True))


@settings(max_examples=25, deadline=None)
@given(target=rows(3), ee=rows(3), azimuth=rows(), q_target=rows(5), q=rows(5))
def test_the_reach_writer_gives_each_row_what_one_world_gets(target, ee, azimuth, q_target, q):
    size = REACH_TASK.obs_layout.size
    assert size == 17  # target, target - ee, azimuth, target joints and their difference
    many = np.zeros((N, size), np.float32)
    write_reach_blocks(REACH_TASK, many, target, ee, azimuth, q_target, q)
    for i in range(N):
        one = np.zeros(size, np.float32)
        write_reach_blocks(
            REACH_TASK, one, target[i], _ee_floats(ee[i]), float(azimuth[i]), q_target[i], q[i]
        )
        np.testing.assert_array_equal(many[i], one)


@settings(max_examples=25, deadline=None)
@given(qpos=rows(12), qvel=rows(11), ee=rows(3), target=rows(3))
def test_the_pick_place_writer_gives_each_row_what_one_world_gets(qpos, qvel, ee, target):
    size = PICK_PLACE_TASK_LAYOUT.size
    many = np.zeros((N, size), np.float32)
    write_pick_place_blocks(many, qpos, qvel, 5, 5, ee, target)
    for i in range(N):
        one = np.zeros(size, np.float32)
        write_pick_place_blocks(one, qpos[i], qvel[i], 5, 5, _ee_floats(ee[i]), target[i])
        np.testing.assert_array_equal(many[i], one)
    layout = PICK_PLACE_TASK_LAYOUT
    np.testing.assert_array_equal(
        many[:, layout["object_minus_ee"]], (qpos[:, 5:8] - ee).astype(np.float32)
    )


@settings(max_examples=25, deadline=None)
@given(
    ref_abs=rows(6),
    points=rows(5, 3),
    phase=rows(),
    ee=rows(3),
    q_ref=rows(5),
    qd_ref=rows(5),
    q_next=rows(5),
    q_look=rows(3, 5),
    q=rows(5),
    joint_reference=st.booleans(),
)
def test_the_waypoints_writer_gives_each_row_what_one_world_gets(
    ref_abs, points, phase, ee, q_ref, qd_ref, q_next, q_look, q, joint_reference
) -> None:
    layout: ObsLayout = WAYPOINTS_TASK_LAYOUT
    if joint_reference:
        layout = layout + JOINT_REFERENCE_LAYOUT
    joint = (q_ref, qd_ref, q_next, q_look, q) if joint_reference else None
    many = np.zeros((N, layout.size), np.float32)
    flat = points.reshape(N, 15)
    write_waypoints_blocks(many, ref_abs, flat, phase, np.tile(ee, 5), joint)
    for i in range(N):
        one = np.zeros(layout.size, np.float32)
        joint_i = None if joint is None else tuple(x[i] for x in joint)
        write_waypoints_blocks(
            one, ref_abs[i], flat[i], float(phase[i]), _ee_floats(ee[i]) * 5, joint_i
        )
        np.testing.assert_array_equal(many[i], one)
    # The blocks are the documented ones: the reference minus the end effector, by name.
    np.testing.assert_array_equal(
        many[:, layout["ref_minus_ee"]], (points[:, 0] - ee).astype(np.float32)
    )
    if joint_reference:
        np.testing.assert_array_equal(
            many[:, layout["joint_lookahead_minus_joint"]],
            (q_look - q[:, None, :]).reshape(N, 15).astype(np.float32),
        )


@pytest.mark.parametrize("action_mode", ["absolute", "delta", "relative", "cartesian"])
def test_reset_actions_of_rows_are_those_of_each_world(action_mode: str) -> None:
    robot = RX150Robot(action_mode=action_mode)
    rng = np.random.default_rng(3)
    ctrl = robot.ctrl_low + (robot.ctrl_high - robot.ctrl_low) * rng.uniform(size=(N, 6))
    many = reset_actions(robot, ctrl)
    assert many.shape == (N, robot.num_actions)
    for i in range(N):
        np.testing.assert_array_equal(many[i], reset_actions(robot, ctrl[i]))
    if action_mode == "absolute":  # the action that holds the start targets
        np.testing.assert_allclose(robot.action_to_ctrl(many[0]), ctrl[0], atol=1e-12)
    else:  # nothing added to the start targets (cartesian: the gripper is absolute)
        assert not many[:, : 4 if action_mode == "cartesian" else 6].any()


def test_the_divergence_check_of_rows_is_that_of_each_world() -> None:
    counts = np.zeros((6, int(mujoco.mjtWarning.mjNWARNING)), dtype=np.int32)
    qvel = np.zeros((6, 7))
    counts[1, DIVERGENCE_WARNINGS[0]] = 1  # MuJoCo noticed
    qvel[2, 3] = np.nan  # a non-finite state
    qvel[3, 0] = -STATE_LIMIT  # a huge one
    counts[4, mujoco.mjtWarning.mjWARN_CONTACTFULL] = 3  # a warning that is not divergence
    qvel[5, 6] = 0.5 * STATE_LIMIT
    many = sound_state(counts, qvel)
    assert many.tolist() == [True, False, False, False, True, True]
    assert [bool(sound_state(c, v)) for c, v in zip(counts, qvel, strict=True)] == many.tolist()
    assert divergence_message({}) == "MuJoCo diverged (warnings: non-finite state)"
    assert divergence_message({"mjWARN_BADQACC": 2}, "nan in qacc").endswith(
        "{'mjWARN_BADQACC': 2}); MuJoCo error: nan in qacc"
    )


def _code_strings(path: Path) -> list[str]:
    """The string constants of a module's code (docstrings and comments left out)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [
        node.value
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs
    ]


#: A fact of the step -> the one module that spells it.
WRITTEN_ONCE = {
    "MuJoCo diverged": "sim/model.py",  # the physics error's message
    "early_termination": "envs/tasks/waypoints.py",  # Waypoints' episode end
}


@pytest.mark.parametrize("fact", sorted(WRITTEN_ONCE))
def test_each_fact_of_the_step_is_spelled_in_one_module(fact: str) -> None:
    spelled = sorted(
        path.relative_to(PACKAGE).as_posix()
        for path in PACKAGE.rglob("*.py")
        if any(fact in s for s in _code_strings(path))
    )
    assert spelled == [WRITTEN_ONCE[fact]], f"{fact!r} is spelled in {spelled}"


def test_the_batch_draws_an_episode_through_the_single_envs_function() -> None:
    # The order of a reset's draws (the task's, then the randomisation's) is what keeps a seed's
    # episodes the same in one world and in many: both envs call ``draw_episode``, which alone
    # calls a task's ``reset``; the randomisations are handed to it, never called beside it.
    calls: dict[str, set[str]] = {}
    for path in (PACKAGE / "envs").rglob("*.py"):
        where = path.relative_to(PACKAGE).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            if isinstance(func, ast.Name):
                calls.setdefault(func.id, set()).add(where)
            elif isinstance(func, ast.Attribute):
                owner = func.value
                is_task = (isinstance(owner, ast.Name) and owner.id == "task") or (
                    isinstance(owner, ast.Attribute) and owner.attr == "task"
                )
                name = "task.reset" if is_task and func.attr == "reset" else func.attr
                calls.setdefault(name, set()).add(where)
    assert calls["draw_episode"] == {"envs/env.py", "envs/tasks/batched.py"}
    assert calls["task.reset"] == {"envs/env.py"}  # inside draw_episode
    assert not calls.get("randomize_episode", set()) | calls.get("randomize_world", set())
