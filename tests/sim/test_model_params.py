"""ModelParams: apply to a model, load_model(params=...), the versioned params.yaml."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.errors import ConfigError, LoadError
from rx150_env.sim.delay import reset_ctrl_history
from rx150_env.sim.model import load_model
from rx150_env.sim.params import (
    ModelParams,
    apply_model_params,
    load_params,
    save_params,
)

NOMINAL = ModelParams.nominal()


def _perturbed(delay: float = 0.01) -> ModelParams:
    return NOMINAL.replace(
        kp=np.array(NOMINAL.kp) * 0.85,
        kv=np.array(NOMINAL.kv) * 1.3,
        damping=np.array(NOMINAL.damping) * 1.3,
        frictionloss=np.array(NOMINAL.frictionloss) * 2,
        delay=delay,
    )


def test_nominal_is_the_shipped_model():
    m = load_model("rx150")
    assert NOMINAL.kp == (50.0,) * 5 and NOMINAL.delay == 0.0
    np.testing.assert_array_equal(NOMINAL.kv, -m.actuator_biasprm[:5, 2])
    np.testing.assert_array_equal(NOMINAL.armature, m.dof_armature[:5])


def test_load_model_with_params_carries_them_and_delays_commands():
    p = _perturbed()
    m = load_model("rx150", params=p)
    assert ModelParams.from_model(m) == p
    np.testing.assert_array_equal(m.actuator_biasprm[:5, 1], -m.actuator_gainprm[:5, 0])
    # The delay is real: a step in ctrl moves the joint only 5 physics steps (10 ms) later.
    d = mujoco.MjData(m)
    d.qpos[0] = d.ctrl[0] = 0.3
    mujoco.mj_forward(m, d)
    reset_ctrl_history(m, d)  # without it the servo would chase 0 for 10 ms
    d.ctrl[0] = 0.8
    forces = []
    for _ in range(8):
        mujoco.mj_step(m, d)
        forces.append(d.actuator_force[0])
    assert max(abs(f) for f in forces[:5]) < 0.1 and forces[5] > 4.0  # clamped at 4.1


def test_apply_refuses_a_delay_the_model_cannot_hold():
    m = load_model("rx150")
    with pytest.raises(ConfigError, match="actuator history.*load_model\\(params=...\\)"):
        apply_model_params(m, _perturbed())
    apply_model_params(m, _perturbed(delay=0.0))  # everything else applies
    assert m.actuator_gainprm[0, 0] == pytest.approx(42.5)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.1, 2.9), min_size=30, max_size=30))
def test_vector_and_yaml_round_trip_exactly(tmp_path_factory, values):
    x = np.array(values)
    x[25] = x[25] / 100.0  # the delay stays within 0.05 s
    x[27] = x[27] / 10.0  # payload (kg)
    p = ModelParams.from_vector(x)
    np.testing.assert_array_equal(p.to_vector(), x)
    path = save_params(
        tmp_path_factory.mktemp("p") / "params.yaml",
        p,
        bounds={n: (0.0, 10.0) for n in ModelParams.names()},
        fit={"logs": ["a.bag"], "errors_rms_deg": {"fit": {"before": [1.0]}}},
    )
    back = load_params(path)
    assert back.params == p and back.bounds["delay"] == (0.0, 10.0)
    assert back.fit["logs"] == ["a.bag"]
    # A model cannot tell gravity, payload and torque constants: they come back at the priors.
    priors = p.replace(gravity=1.0, payload=0.0, torque_scale=(1.0, 1.0))
    assert ModelParams.from_model(load_model("rx150", params=path)) == priors


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(version=2), "version must be 1"),
        (lambda d: d.update(format="other"), "format must be"),
        (lambda d: d["params"].update(kp=[50, 50, 50, 50]), "kp must have 5 values"),
        (
            lambda d: d["params"].update(frictionloss=[0.1, -1, 0.1, 0.1, 0.1]),
            "frictionloss of shoulder must be in",
        ),
        (lambda d: d["params"].update(delay=0.5), r"delay must be in \[0, 0.1\] s"),
        (lambda d: d["params"].pop("armature"), r"missing \['armature'\]"),
        (lambda d: d["params"].update(stiffness=1), "unknown key 'stiffness'"),
        (lambda d: d.update(extra=1), "unknown key 'extra'"),
    ],
)
def test_bad_params_file_names_the_field(tmp_path, edit, match):
    path = save_params(tmp_path / "p.yaml", NOMINAL)
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(LoadError, match=match):
        load_params(path)


def test_params_file_runs_no_code_and_has_a_size_limit(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("!!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(LoadError, match="tag not allowed"):
        load_params(path)
    path.write_text("#" * (1024 * 1024 + 1))
    with pytest.raises(LoadError, match=r"bytes.*limit"):
        load_params(path)
    with pytest.raises(LoadError, match="does not exist"):
        load_params(tmp_path / "none.yaml")
