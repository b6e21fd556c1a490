"""Domain randomisation: each parameter changes the physics by what it says, nothing drifts.

Physics tests run the shipped model (no mocks): the servo's gravity droop against g/kp, the
delayed step response against the undelayed one, the payload's static torque against m g r.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.errors import ConfigError, LoadError
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import asset_path
from rx150_env.sim.randomization import (
    DEFAULT_RECIPE,
    MAX_RECIPE_BYTES,
    RECIPE_LIMITS,
    DomainRandomizer,
    RandomizationRecipe,
    add_command_history,
    load_recipe,
)

# Every model field the randomiser writes.
FIELDS = (
    "actuator_gainprm",
    "actuator_biasprm",
    "dof_damping",
    "dof_frictionloss",
    "dof_armature",
    "body_mass",
    "body_inertia",
    "body_ipos",
    "body_iquat",
    "body_subtreemass",
    "actuator_delay",
)


def _model(max_delay: float = 0.0) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    if max_delay:
        add_command_history(spec, max_delay)
    return spec.compile()


def _snapshot(m: mujoco.MjModel) -> dict[str, bytes]:
    snap = {f: getattr(m, f).tobytes() for f in FIELDS}
    snap["gravity"] = m.opt.gravity.tobytes()
    return snap


def _settle(m: mujoco.MjModel, q: np.ndarray, seconds: float = 3.0) -> np.ndarray:
    """Hold servo targets ``q`` from rest at ``q``; the arm joints where the arm comes to rest."""
    d = mujoco.MjData(m)
    d.qpos[:5] = q
    d.qpos[5:7] = (0.0195, -0.0195)
    d.ctrl[:5] = q
    d.ctrl[5] = 0.0195
    mujoco.mj_forward(m, d)
    reset_ctrl_history(m, d)
    mujoco.mj_step(m, d, nstep=int(seconds / m.opt.timestep))
    return d.qpos[:5].copy()


# ---------------------------------------------------------------------------- the recipe


def test_none_default_mapping_and_yaml_resolve(tmp_path: Path) -> None:
    assert load_recipe(None) is None
    assert load_recipe("default") is DEFAULT_RECIPE
    r = load_recipe({"servo_stiffness": [0.9, 1.1], "payload_mass": 0.05})
    assert r.servo_stiffness == (0.9, 1.1) and r.payload_mass == (0.05, 0.05)
    assert r.link_mass == (1.0, 1.0)  # a key left out does not vary
    assert load_recipe({"base": "default", "qpos_noise": 0.0}) == RandomizationRecipe(
        **{**DEFAULT_RECIPE.to_dict(), "qpos_noise": 0.0}
    )
    path = tmp_path / "recipe.yaml"
    path.write_text("servo_stiffness: [0.9, 1.1]\npayload_mass: 0.05\n")
    assert load_recipe(path) == r == load_recipe(str(path))
    assert RandomizationRecipe.from_mapping(DEFAULT_RECIPE.to_dict()) == DEFAULT_RECIPE
    assert RandomizationRecipe().is_identity and not DEFAULT_RECIPE.is_identity


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ({"stiffness": [0.8, 1.2]}, ["unknown key 'stiffness'", "servo_stiffness"]),
        ({"servo_stiffness": [0.05, 1.2]}, ["servo_stiffness[0]", "[0.1, 10]"]),
        ({"servo_stiffness": [1.2, 0.8]}, ["servo_stiffness", "low <= high"]),
        ({"payload_mass": [0.0, 2.0]}, ["payload_mass[1]", "[0, 0.5] kg"]),
        ({"command_delay": [0.0, 0.2]}, ["command_delay[1]", "[0, 0.05] s"]),
        ({"qpos_noise": -0.001}, ["qpos_noise", "[0, 0.1] rad"]),
        ({"link_mass": [0.9, 1.0, 1.1]}, ["link_mass", "[low, high]"]),
        ({"link_mass": "heavy"}, ["link_mass", "a number"]),
        ({"gravity_tilt": True}, ["gravity_tilt", "bool"]),
        ({"joint_damping": [0.5, float("nan")]}, ["joint_damping[1]", "finite"]),
        ({"base": "wild"}, ["base", "('none', 'default')"]),
        ("wild", ["randomize", "'default'"]),
        (3, ["randomize", "int"]),
    ],
)
def test_bad_recipes_name_the_key_and_the_range(spec: object, words: list[str]) -> None:
    with pytest.raises(ConfigError) as exc:
        load_recipe(spec)
    for w in words:
        assert w in str(exc.value)


def test_bad_recipe_files(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("#" * (MAX_RECIPE_BYTES + 1))
    with pytest.raises(LoadError, match="the limit is"):
        load_recipe(big)
    bad = tmp_path / "bad.yaml"
    bad.write_text("servo_stiffness: [0.8,\n")
    with pytest.raises(LoadError, match="not valid YAML"):
        load_recipe(bad)
    code = tmp_path / "code.yaml"
    code.write_text("!!python/object/apply:os.system ['true']\n")
    with pytest.raises(LoadError):  # safe_load refuses to build Python objects
        load_recipe(code)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_recipe(listing)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("masses: 1.1\n")
    with pytest.raises(ConfigError, match=f"{unknown}: unknown key 'masses'"):
        load_recipe(unknown)


@given(data=st.data())
@settings(max_examples=60, deadline=None)
def test_every_range_inside_the_limits_is_accepted_and_outside_refused(data: st.DataObject) -> None:
    key = data.draw(st.sampled_from(sorted(RECIPE_LIMITS)))
    lo, hi, _ = RECIPE_LIMITS[key]
    a = data.draw(st.floats(lo, hi))
    if key.endswith("_noise"):
        assert getattr(load_recipe({key: a}), key) == a
        bad = data.draw(st.floats(hi, 1e6, exclude_min=True))
    else:
        b = data.draw(st.floats(a, hi))
        assert getattr(load_recipe({key: [a, b]}), key) == (a, b)
        bad = data.draw(
            st.floats(hi, 1e6, exclude_min=True) | st.floats(-1e6, lo, exclude_max=True)
        )
    with pytest.raises(ConfigError, match=key):
        load_recipe({key: bad})


def test_delay_needs_a_history_buffer() -> None:
    with pytest.raises(ConfigError, match="add_command_history"):
        DomainRandomizer(_model(), DEFAULT_RECIPE)
    with pytest.raises(ConfigError, match="ee_site"):
        DomainRandomizer(_model(0.01), DEFAULT_RECIPE, ee_site="nowhere")


# ---------------------------------------------------------------------------- draws


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=20, deadline=None)
def test_same_seed_same_draw_and_draws_inside_the_ranges(seed: int) -> None:
    r = DomainRandomizer(_model(0.01), DEFAULT_RECIPE)
    a = r.sample(np.random.default_rng(seed)).as_dict()
    b = r.sample(np.random.default_rng(seed)).as_dict()
    assert a == b
    for key in ("servo_stiffness", "joint_frictionloss", "link_mass", "calibration_offset"):
        lo, hi = getattr(DEFAULT_RECIPE, key)
        assert all(lo <= v <= hi for v in a[key])
    assert 0.0 <= a["payload_mass"] <= 0.1 and 0.0 <= a["gravity_tilt"] <= 1.0
    steps = a["command_delay"] / 0.002
    assert abs(steps - round(steps)) < 1e-9 and 0 <= round(steps) <= 5  # whole physics steps
    assert r.sample(np.random.default_rng(seed + 1)).as_dict() != a


def test_no_drift_after_10000_resets_and_exact_restore() -> None:
    m = _model(0.01)
    nominal = _snapshot(m)
    r = DomainRandomizer(m, DEFAULT_RECIPE)
    rng = np.random.default_rng(7)
    first = r.sample(rng)
    r.apply(first)
    after_first = _snapshot(m)
    assert after_first != nominal
    for _ in range(10_000):
        r.reset(rng)
    r.apply(first)
    assert _snapshot(m) == after_first  # the same draw writes the same bytes, however late
    r.restore()
    assert _snapshot(m) == nominal
    identity = DomainRandomizer(m, RandomizationRecipe())
    identity.reset(rng)
    assert _snapshot(m) == nominal  # the identity recipe writes the nominal model exactly


def test_nominal_is_the_model_given_identified_parameters_first() -> None:
    m = _model()
    m.actuator_gainprm[:, 0] = 60.0  # as an identified-parameters step would
    m.actuator_biasprm[:, 1] = -60.0
    r = DomainRandomizer(m, RandomizationRecipe(servo_stiffness=(0.5, 0.5)))
    r.reset(np.random.default_rng(0))
    assert np.all(m.actuator_gainprm[:, 0] == 30.0) and np.all(m.actuator_biasprm[:, 1] == -30.0)
    r.restore()
    assert np.all(m.actuator_gainprm[:, 0] == 60.0)


# ---------------------------------------------------------------------------- physics


def test_stiffness_scale_changes_the_gravity_droop_by_g_over_kp() -> None:
    # Forearm horizontal, wrist level: gravity loads shoulder, elbow and wrist_angle. No dry
    # friction, so the arm settles exactly where kp (target - q) balances gravity.
    target = np.array([0.0, 0.3, -0.3, 0.0, 0.0])
    droops, settled = {}, {}
    for scale in (1.0, 0.8):
        m = _model()
        DomainRandomizer(
            m, RandomizationRecipe(servo_stiffness=(scale, scale), joint_frictionloss=(0.0, 0.0))
        ).reset(np.random.default_rng(0))
        settled[scale] = _settle(m, target)
        droops[scale] = target - settled[scale]

    def gravity_at(q: np.ndarray) -> np.ndarray:
        m = _model()
        d = mujoco.MjData(m)
        d.qpos[:5] = q
        mujoco.mj_forward(m, d)
        return d.qfrc_bias[:5].copy()  # qvel = 0: the torque that holds the arm up

    kp = _model().actuator_gainprm[:5, 0]
    gravity = gravity_at(target)
    loaded = np.abs(gravity) > 0.05
    assert loaded[[1, 2, 3]].all()
    # A P servo droops by g / kp: exactly, with g where the arm came to rest ...
    exact = gravity_at(settled[0.8]) / (0.8 * kp)
    assert np.allclose(droops[0.8][loaded], exact[loaded], rtol=1e-3)
    # ... and to first order with g at the target (the droop moves the load a little).
    assert np.allclose(droops[0.8][loaded], gravity[loaded] / (0.8 * kp[loaded]), rtol=0.05)
    assert np.allclose(droops[0.8][loaded] / droops[1.0][loaded], 1 / 0.8, rtol=0.03)


def test_a_10_ms_delay_shifts_the_step_response_by_10_ms() -> None:
    def response(delay: float) -> tuple[np.ndarray, np.ndarray]:
        m = _model(0.01)
        DomainRandomizer(m, RandomizationRecipe(command_delay=(delay, delay))).reset(
            np.random.default_rng(0)
        )
        d = mujoco.MjData(m)
        d.qpos[5:7] = (0.0195, -0.0195)
        d.ctrl[5] = 0.0195
        mujoco.mj_forward(m, d)
        reset_ctrl_history(m, d)
        mujoco.mj_step(m, d, nstep=500)  # settle 1 s
        d.ctrl[0] = 0.3  # waist step
        t, q = [], []
        for _ in range(300):
            mujoco.mj_step(m, d)
            t.append(d.time)
            q.append(d.qpos[0])
        return np.array(t), np.array(q)

    t, q0 = response(0.0)
    _, q10 = response(0.01)

    def t_half(q: np.ndarray) -> float:
        return float(np.interp(0.15, q, t))  # the waist rises monotonically here

    assert t_half(q10) - t_half(q0) == pytest.approx(0.010, abs=2e-4)
    assert np.allclose(q10[5:], q0[:-5], atol=1e-6)  # the same response, 5 steps later


def test_payload_changes_the_static_torque_by_m_g_r() -> None:
    q = np.array([0.4, 0.2, -0.5, 0.3, 0.7])
    payload = 0.1

    def gravity_torque(mass: float) -> tuple[np.ndarray, mujoco.MjData, mujoco.MjModel]:
        m = _model()
        DomainRandomizer(m, RandomizationRecipe(payload_mass=(mass, mass))).reset(
            np.random.default_rng(0)
        )
        d = mujoco.MjData(m)
        d.qpos[:5] = q
        mujoco.mj_forward(m, d)
        return d.qfrc_bias.copy(), d, m

    tau0, d, m = gravity_torque(0.0)
    tau1, d1, m1 = gravity_torque(payload)
    site = m.site("ee_gripper").id
    # Shoulder: m g times the horizontal lever from the shoulder axis to the payload.
    axis = d.xaxis[m.joint("shoulder").id]
    lever = d.site_xpos[site] - d.xanchor[m.joint("shoulder").id]
    expected = payload * 9.81 * float(np.cross(lever, [0.0, 0.0, -1.0]) @ axis)
    assert tau1[1] - tau0[1] == pytest.approx(-expected, rel=1e-9)
    # Every joint: the point mass's weight through the site Jacobian.
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jacp, None, site)
    assert np.allclose(tau1 - tau0, -jacp.T @ (payload * m.opt.gravity), atol=1e-12)
    # And its inertia: a point mass adds m Jp^T Jp to the joint-space mass matrix (this checks
    # the re-diagonalised body inertia and its frame, not only the mass and centre of mass).
    full0, full1 = np.zeros((m.nv, m.nv)), np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full0)
    mujoco.mj_fullM(m1, d1, full1)
    assert np.allclose(full1 - full0, payload * jacp.T @ jacp, atol=1e-12)


def test_link_mass_scale_scales_gravity_and_inertia() -> None:
    q = np.array([0.4, 0.2, -0.5, 0.3, 0.7])
    out = {}
    for scale in (1.0, 1.1):
        m = _model()
        DomainRandomizer(m, RandomizationRecipe(link_mass=(scale, scale))).reset(
            np.random.default_rng(0)
        )
        d = mujoco.MjData(m)
        d.qpos[:5] = q
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        out[scale] = (d.qfrc_bias.copy(), full - np.diag(m.dof_armature))
    assert np.allclose(out[1.1][0], 1.1 * out[1.0][0], rtol=1e-9, atol=1e-12)
    assert np.allclose(out[1.1][1], 1.1 * out[1.0][1], rtol=1e-9, atol=1e-12)


def test_scales_gravity_tilt_and_joint_readings() -> None:
    m = _model()
    nominal = {f: getattr(m, f).copy() for f in FIELDS}
    recipe = RandomizationRecipe(
        servo_damping=(0.7, 0.7),
        joint_damping=(2.0, 2.0),
        joint_frictionloss=(0.5, 0.5),
        joint_armature=(1.2, 1.2),
        gravity_tilt=(1.0, 1.0),
        calibration_offset=(-0.01, 0.01),
    )
    r = DomainRandomizer(m, recipe)
    draw = r.sample(np.random.default_rng(3))
    r.apply(draw)
    assert np.array_equal(m.actuator_biasprm[:, 2], nominal["actuator_biasprm"][:, 2] * 0.7)
    assert np.array_equal(m.dof_damping, nominal["dof_damping"] * 2.0)
    assert np.array_equal(m.dof_frictionloss, nominal["dof_frictionloss"] * 0.5)
    assert np.array_equal(m.dof_armature, nominal["dof_armature"] * 1.2)
    g = m.opt.gravity
    assert np.linalg.norm(g) == pytest.approx(9.81, rel=1e-12)
    assert math.degrees(math.acos(-g[2] / 9.81)) == pytest.approx(1.0, rel=1e-9)
    lean = g[:2] / np.linalg.norm(g[:2])  # gravity leans towards the drawn azimuth
    phi = math.radians(draw.gravity_azimuth)
    assert np.allclose(lean, [math.cos(phi), math.sin(phi)], atol=1e-9)
    qpos, qvel = np.linspace(-1, 1, 7), np.linspace(-2, 2, 7)
    seen_q, seen_qd = r.observe_joints(qpos, qvel, np.random.default_rng(0))
    assert np.array_equal(seen_q, qpos[:5] + draw.calibration_offset)
    assert np.array_equal(seen_qd, qvel[:5])  # no noise in this recipe
    assert np.abs(draw.calibration_offset).max() <= 0.01 and np.ptp(draw.calibration_offset) > 0


def test_observation_noise_has_the_recipe_spread() -> None:
    r = DomainRandomizer(_model(), RandomizationRecipe(qpos_noise=0.001, qvel_noise=0.02))
    r.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    zeros = np.zeros(7)
    samples = np.array([np.concatenate(r.observe_joints(zeros, zeros, rng)) for _ in range(4000)])
    assert samples[:, :5].std() == pytest.approx(0.001, rel=0.05)
    assert samples[:, 5:].std() == pytest.approx(0.02, rel=0.05)
    assert abs(samples.mean(axis=0)).max() < 0.003


def test_the_drawn_delay_adds_to_the_models_own_delay() -> None:
    m = _model(0.02)
    m.actuator_delay[:] = 0.004  # an identified 2-step delay (model_params)
    r = DomainRandomizer(m, RandomizationRecipe(command_delay=(0.006, 0.006)))
    r.reset(np.random.default_rng(0))
    # 2 + 3 steps, stored as 4.5 steps (a zero-order hold reads it as exactly 5).
    assert np.allclose(m.actuator_delay, 0.009)
    r.restore()
    assert np.all(m.actuator_delay == 0.004)
    tight = _model(0.01)
    tight.actuator_delay[:] = 0.004  # 2 steps of its own leave room for 4 more, not 5
    with pytest.raises(ConfigError, match="history"):
        DomainRandomizer(tight, RandomizationRecipe(command_delay=(0.0, 0.01)))
