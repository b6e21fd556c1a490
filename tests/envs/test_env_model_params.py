"""Identified parameters in the envs: ``model_params=`` runs the env on the user's own arm."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.errors import ConfigError
from rx150_env.registration import ENV_SPECS
from rx150_env.sim.params import ModelParams, save_params

ARM = slice(0, 5)


def _identified() -> ModelParams:
    nominal = ModelParams.nominal()
    return nominal.replace(
        kp=tuple(0.85 * k for k in nominal.kp),
        frictionloss=tuple(2 * f for f in nominal.frictionloss),
        delay=0.01,
    )


@pytest.mark.parametrize("env_id", sorted(ENV_SPECS))
def test_every_id_runs_on_identified_parameters(env_id, tmp_path):
    params = _identified()
    path = save_params(tmp_path / "params.yaml", params)
    for given in (params, path, str(path)):
        env = gym.make(env_id, model_params=given)
        m = env.unwrapped.model
        np.testing.assert_allclose(m.actuator_gainprm[ARM, 0], params.kp)
        np.testing.assert_allclose(m.dof_frictionloss[ARM], params.frictionloss)
        np.testing.assert_allclose(m.actuator_delay[ARM], params.delay)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()


def test_identified_parameters_move_the_arm_and_none_is_the_shipped_model():
    def tip_path(**kwargs):
        env = gym.make("RX150Reach-v0", **kwargs)
        env.reset(seed=3)
        action = np.full(6, 0.3, dtype=np.float32)
        out = [env.unwrapped.robot.data.qpos[:5].copy() for _ in range(20) if env.step(action)]
        env.close()
        return np.array(out)

    shipped, none = tip_path(), tip_path(model_params=None)
    assert np.array_equal(shipped, none)
    identified = tip_path(model_params=_identified())
    # A softer, delayed, stickier servo: a different motion from the same commands.
    assert np.abs(identified - shipped).max() > 1e-3


def test_randomisation_varies_around_the_identified_arm():
    params = _identified()
    env = gym.make("RX150Reach-v0", model_params=params, randomize="default")
    _, info = env.reset(seed=5)
    drawn = np.asarray(info["randomization"]["servo_stiffness"])[ARM]
    kp = env.unwrapped.model.actuator_gainprm[ARM, 0]
    np.testing.assert_allclose(kp, np.asarray(params.kp) * drawn, rtol=1e-12)
    env.close()


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        (1, "model_params must be None, a ModelParams, a mapping"),
        (["params.yaml"], "model_params must be None, a ModelParams, a mapping"),
        ({"kp": 1}, r"model_params: missing \['kv'"),  # a mapping (as a run embeds it), short
        ({"kp": [50.0] * 5, "gain": 1}, "model_params: unknown key 'gain'"),
    ],
)
def test_a_bad_model_params_is_a_clear_error(bad, words):
    with pytest.raises(ConfigError, match=words):
        gym.make("RX150Reach-v0", model_params=bad)
