"""Tests for rx150_env.arm.kinematics: DH forward kinematics against MuJoCo, Interbotix PoE and the
report's closed form.

Reference literals: the Interbotix "Modern Robotics" description (M, Slist) is copied from
Interbotix/interbotix_ros_toolboxes ``mr_descriptions.py`` class rx150 (rolling 4c720477); the
reach geometry from the V2 URDF (interbotix_ros_manipulators @ 04a3506c).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.arm.kinematics import (
    ARM_JOINT_LIMITS,
    RX150_DH,
    SEED_DH,
    dh_fk,
    ee_pose,
    ee_position,
    ee_position_single,
    seed_closed_form_position,
)
from rx150_env.sim.model import load_model

# Interbotix mr_descriptions.py, class rx150: rows are screw axes [w; v] in base_link, and M is
# ee_gripper_link at q = 0.
SLIST = np.array(
    [
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.10457, 0.0, 0.0],
        [0.0, 1.0, 0.0, -0.25457, 0.0, 0.05],
        [0.0, 1.0, 0.0, -0.25457, 0.0, 0.2],
        [1.0, 0.0, 0.0, 0.0, 0.25457, 0.0],
    ]
)
M_HOME = np.array([[1.0, 0, 0, 0.358575], [0, 1.0, 0, 0], [0, 0, 1.0, 0.25457], [0, 0, 0, 1.0]])
SIGN = np.array([1.0, -1.0, -1.0, -1.0, 1.0])  # report: invert q2, q3, q4
N = 1000


def _random_q(n: int, seed: int) -> np.ndarray:
    lo, hi = ARM_JOINT_LIMITS.T
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, 5))


@pytest.fixture(scope="module")
def q_samples() -> np.ndarray:
    return _random_q(N, 7)


@pytest.fixture(scope="module")
def mujoco_site(q_samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ee_gripper site position and rotation from mj_kinematics for every sample."""
    model = load_model("rx150")
    data = mujoco.MjData(model)
    site = model.site("ee_gripper").id
    pos, mat = np.empty((N, 3)), np.empty((N, 3, 3))
    for i, q in enumerate(q_samples):
        data.qpos[:5] = q
        mujoco.mj_kinematics(model, data)
        pos[i] = data.site_xpos[site]
        mat[i] = data.site_xmat[site].reshape(3, 3)
    return pos, mat


def _hat(w: np.ndarray) -> np.ndarray:
    wx, wy, wz = w
    return np.array([[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]])


def _twist_matrix(screw: np.ndarray) -> np.ndarray:
    """The 4x4 se(3) matrix [S] of a screw axis [w; v]."""
    out = np.zeros((4, 4))
    out[:3, :3] = _hat(screw[:3])
    out[:3, 3] = screw[3:]
    return out


def _exp_twist(screw: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """exp([S] theta) for a unit-w screw axis, vectorised over theta (Modern Robotics 3.88)."""
    w, v = _hat(screw[:3]), screw[3:]
    s, c = np.sin(theta)[:, None, None], np.cos(theta)[:, None, None]
    out = np.zeros((len(theta), 4, 4))
    out[:, :3, :3] = np.eye(3) + s * w + (1 - c) * (w @ w)
    g = theta[:, None, None] * np.eye(3) + (1 - c) * w + (theta[:, None, None] - s) * (w @ w)
    out[:, :3, 3] = g @ v
    out[:, 3, 3] = 1.0
    return out


def _poe(q: np.ndarray) -> np.ndarray:
    """Space-frame product of exponentials: T = exp([S1] q1) ... exp([S5] q5) M."""
    q = np.atleast_2d(q)
    out = np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
    for i, screw in enumerate(SLIST):
        out = out @ _exp_twist(screw, q[:, i])
    return out @ M_HOME


# --------------------------------------------------------------------------- against MuJoCo


def test_ee_position_matches_mujoco_site(q_samples, mujoco_site) -> None:
    np.testing.assert_allclose(ee_position(q_samples), mujoco_site[0], rtol=0, atol=1e-9)


def test_dh_fk_translation_is_ee_position(q_samples) -> None:
    np.testing.assert_allclose(
        dh_fk(q_samples)[..., :3, 3], ee_position(q_samples), rtol=0, atol=1e-14
    )
    T = dh_fk(q_samples)
    np.testing.assert_allclose(T[..., 3, :], np.broadcast_to([0, 0, 0, 1], (N, 4)), atol=0)


def test_ee_pose_rotation_matches_site_xmat(q_samples, mujoco_site) -> None:
    pose = ee_pose(q_samples)
    np.testing.assert_allclose(pose[..., :3, :3], mujoco_site[1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pose[..., :3, 3], mujoco_site[0], rtol=0, atol=1e-9)


def test_ee_pose_does_not_alias_dh_fk() -> None:
    q = np.array([0.3, -0.4, 0.5, 0.2, 1.0])
    before = dh_fk(q)
    ee_pose(q)
    np.testing.assert_array_equal(dh_fk(q), before)


# --------------------------------------------------------------------------- against Interbotix


def test_poe_helper_is_the_interbotix_home() -> None:
    np.testing.assert_allclose(_poe(np.zeros(5))[0], M_HOME, atol=1e-15)
    # waist +90 deg swings the ee to +y: guards the helper's sign and ordering.
    np.testing.assert_allclose(
        _poe(np.array([np.pi / 2, 0, 0, 0, 0]))[0, :3, 3], (0, 0.358575, 0.25457), atol=1e-12
    )


def test_exp_twist_equals_matrix_exponential() -> None:
    """The closed form used by _poe is the matrix exponential (scipy.linalg.expm)."""
    theta = np.array([-2.5, -0.7, 0.0, 0.4, 3.0])
    for screw in SLIST:
        want = np.array([scipy.linalg.expm(_twist_matrix(screw) * t) for t in theta])
        np.testing.assert_allclose(_exp_twist(screw, theta), want, rtol=0, atol=1e-13)


def test_ee_position_matches_interbotix_poe(q_samples) -> None:
    poe = _poe(q_samples)
    np.testing.assert_allclose(ee_position(q_samples), poe[:, :3, 3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ee_pose(q_samples), poe, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- the report's table


def test_seed_dh_is_about_one_millimetre_off(q_samples) -> None:
    err = np.linalg.norm(ee_position(q_samples, SEED_DH) - ee_position(q_samples), axis=-1)
    # d1 0.66 mm short + a2 0.414 mm short (report's V1/drawing numbers): <= 1.08 mm anywhere.
    assert err.max() < 1.2e-3
    assert err.max() > 0.5e-3  # it is a different (older) table, not a re-parametrisation
    # At q = 0: (-0.136, 0, -1.053) mm, |e| = 1.061 mm.
    e0 = ee_position(np.zeros(5), SEED_DH) - ee_position(np.zeros(5))
    np.testing.assert_allclose(e0, (-0.136e-3, 0, -1.053e-3), atol=1e-6)


def test_seed_closed_form_equals_seed_table(q_samples) -> None:
    closed = seed_closed_form_position(q_samples * SIGN)
    np.testing.assert_allclose(closed, ee_position(q_samples, SEED_DH), rtol=0, atol=1e-12)
    np.testing.assert_allclose(closed, dh_fk(q_samples, SEED_DH)[..., :3, 3], rtol=0, atol=1e-12)


def test_rx150_dh_numbers() -> None:
    # V2 URDF: shoulder 0.06566 + 0.03891; upper arm hypot(0.05, 0.15); 0.065+0.043+0.023+0.027575.
    assert RX150_DH.d[0] == pytest.approx(0.10457, abs=1e-15)
    assert RX150_DH.a[1] == pytest.approx(np.hypot(0.05, 0.15), abs=1e-15)
    assert RX150_DH.d[4] == pytest.approx(0.158575, abs=1e-15)
    assert SEED_DH.d[0] == 0.10391 and SEED_DH.a[1] == 0.1577 and SEED_DH.d[4] == 0.15857


# --------------------------------------------------------------------------- batching


def test_batched_leading_dims_equal_the_loop() -> None:
    q = _random_q(30, 3).reshape(2, 3, 5, 5)[..., 0, :]  # (2, 3, 5)
    T, p = dh_fk(q), ee_position(q)
    assert T.shape == (2, 3, 4, 4) and p.shape == (2, 3, 3)
    for idx in np.ndindex(2, 3):
        np.testing.assert_allclose(T[idx], dh_fk(q[idx]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(p[idx], ee_position(q[idx]), rtol=0, atol=1e-15)
    assert dh_fk(q[0, 0]).shape == (4, 4) and ee_position(q[0, 0]).shape == (3,)


def test_accepts_lists_and_empty_batches() -> None:
    np.testing.assert_allclose(ee_position([0, 0, 0, 0, 0]), (0.358575, 0, 0.25457), atol=1e-15)
    assert ee_position(np.zeros((0, 5))).shape == (0, 3)


def test_ee_position_single_equals_vectorised(q_samples) -> None:
    single = np.array([ee_position_single(q) for q in q_samples])
    np.testing.assert_allclose(single, ee_position(q_samples), rtol=0, atol=1e-15)
    out = ee_position_single(list(q_samples[0]))
    assert isinstance(out, tuple) and all(isinstance(v, float) for v in out)
    np.testing.assert_allclose(
        ee_position_single(q_samples[0], SEED_DH), ee_position(q_samples[0], SEED_DH), atol=1e-15
    )


# --------------------------------------------------------------------------- bad input

BAD_INPUTS = {
    "4 joints": np.zeros(4),
    "6 joints": np.zeros((3, 6)),
    "scalar": 0.0,
    "nan": [0, np.nan, 0, 0, 0],
    "inf": np.array([[0, 0, 0, 0, 0], [0, 0, np.inf, 0, 0]]),
    "-inf": [-np.inf, 0, 0, 0, 0],
    "strings": ["a", "b", "c", "d", "e"],
    "objects": np.array([{}, {}, {}, {}, {}], dtype=object),
    "None": [None] * 5,
    "ragged": [[0, 0, 0, 0, 0], [0, 0]],
}


@pytest.mark.parametrize("func", [dh_fk, ee_position, ee_pose, seed_closed_form_position])
@pytest.mark.parametrize("label", list(BAD_INPUTS))
def test_bad_input_raises_naming_the_shape(func, label: str) -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 5\)"):
        func(BAD_INPUTS[label])


@pytest.mark.parametrize(
    "bad", [np.array(["0.1"] * 5), np.zeros(5, dtype="datetime64[s]")], ids=["numstr", "datetime"]
)
def test_non_numeric_dtypes_are_rejected(bad) -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 5\)"):
        ee_position(bad)


# --------------------------------------------------------------------------- properties

SHOULDER = np.array([0.0, 0.0, 0.10457])  # URDF: 0.06566 + 0.03891 above base_link
MAX_REACH = np.hypot(0.05, 0.15) + 0.15 + 0.158575  # upper arm + forearm + wrist-to-ee
_lo, _hi = ARM_JOINT_LIMITS.T
joint_vectors = st.tuples(
    *[st.floats(float(a), float(b), allow_nan=False) for a, b in zip(_lo, _hi, strict=True)]
)


@settings(max_examples=200, deadline=None)
@given(joint_vectors)
def test_ee_within_max_reach_of_shoulder(q) -> None:
    p = ee_position(np.array(q))
    assert np.linalg.norm(p - SHOULDER) <= MAX_REACH + 1e-12
    # The shoulder-to-ee distance does not depend on waist or wrist_rotate.
    q2 = np.array(q) * (0, 1, 1, 1, 0)
    assert np.linalg.norm(ee_position(q2) - SHOULDER) == pytest.approx(
        np.linalg.norm(p - SHOULDER), abs=1e-12
    )


def test_max_reach_is_attained_when_stretched() -> None:
    # Straight up: elbow undoes the 18.4 deg offset, forearm and wrist continue the upper arm.
    phi = np.arctan2(0.05, 0.15)
    p = ee_position(np.array([0.0, 0.0, -(np.pi / 2 - phi), 0.0, 0.0]))
    assert np.linalg.norm(p - SHOULDER) == pytest.approx(MAX_REACH, abs=1e-12)


def test_ee_position_of_a_table_with_another_structure_falls_back_to_dh_fk() -> None:
    """The closed form covers only the RX150's zero entries; any other table uses dh_fk."""
    import dataclasses

    table = dataclasses.replace(RX150_DH, a=(0.0, RX150_DH.a[1], 0.15, 0.02, 0.0))
    q = np.random.default_rng(3).uniform(-1, 1, (50, 5))
    np.testing.assert_allclose(ee_position(q, table), dh_fk(q, table)[..., :3, 3], atol=1e-15)
    assert np.abs(ee_position(q, table) - ee_position(q)).max() > 0.01
