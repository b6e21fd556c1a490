"""What RLlib's env runners need from the envs, tested on the envs (no Ray needed).

RLlib 2.60's ``SingleAgentEnvRunner.make_env`` calls
``DictInfoToList(gymnasium.make_vec(config.env, num_envs=..., vectorization_mode=...,
**env_config))`` in every remote runner, with ``config.env`` a string. So:

* ``"rx150_env:<id>"`` must build in a fresh interpreter that has not imported the package
  (the runner's), in both modes: ``vector_entry_point`` (the batched env) and ``sync``;
* both must declare Gymnasium's next-step autoreset in ``metadata["autoreset_mode"]`` (RLlib
  drops the step after a done as a reset step) and behave so (that step: zero reward, no done,
  the reset observation);
* their infos must pass through ``DictInfoToList`` (one dict per world), the batched env's
  the same as ``SyncVectorEnv``'s;
* the spec and the keywords are what RLlib's config pickles for remote runners: they must
  survive pickling and still build the same env.
"""

from __future__ import annotations

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.vector import DictInfoToList

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.registration import ENV_SPECS

BATCHED = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
MODES = ("vector_entry_point", "sync")


def _make(env_id: str, mode: str, n: int = 2, **kwargs):
    return gym.make_vec(f"rx150_env:{env_id}", num_envs=n, vectorization_mode=mode, **kwargs)


def test_module_id_string_builds_in_a_fresh_interpreter() -> None:
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'rx150_env' not in sys.modules\n"
        "for mode in ('vector_entry_point', 'sync'):\n"
        "    env = gym.make_vec('rx150_env:RX150Reach-v0', num_envs=2, vectorization_mode=mode,"
        " smoothness_weight=0.2)\n"
        "    obs, _ = env.reset(seed=0)\n"
        "    print(mode, type(env).__name__, env.metadata['autoreset_mode'].name, obs.shape)\n"
        "    env.close()\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[:2] == [
        "vector_entry_point RX150ReachVectorEnv NEXT_STEP (2, 26)",
        "sync SyncVectorEnv NEXT_STEP (2, 26)",
    ]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env_id", BATCHED)
def test_declares_next_step_autoreset(env_id: str, mode: str) -> None:
    env = _make(env_id, mode)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    env.close()


@pytest.mark.parametrize("mode", MODES)
def test_step_after_a_done_is_the_reset_step(mode: str) -> None:
    env_id = "RX150Reach-v0"
    steps = ENV_SPECS[env_id].max_episode_steps
    env = _make(env_id, mode)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=[10, 11])
    for _ in range(steps):
        obs, reward, term, trunc, _ = env.step(env.action_space.sample())
    assert np.all(term | trunc)
    after, reward, term, trunc, _ = env.step(env.action_space.sample())
    assert np.all(reward == 0.0) and not np.any(term | trunc)
    assert not np.array_equal(after, obs)  # a new episode's first observation
    env.close()


@pytest.mark.parametrize("env_id", BATCHED)
def test_infos_split_per_world_like_sync(env_id: str) -> None:
    kwargs = {"mission": "random"} if "Waypoints" in env_id else {}
    envs = {m: DictInfoToList(_make(env_id, m, 3, **kwargs)) for m in MODES}
    seeds = [3, 4, 5]
    out = {m: e.reset(seed=seeds) for m, e in envs.items()}
    assert all(isinstance(out[m][1], list) and len(out[m][1]) == 3 for m in MODES)
    rng = np.random.default_rng(0)
    for _ in range(5):
        action = rng.uniform(-1, 1, envs["sync"].action_space.shape).astype(np.float32)
        out = {m: e.step(action) for m, e in envs.items()}
        batch, sync = out["vector_entry_point"][4], out["sync"][4]
        assert len(batch) == len(sync) == 3
        for b, s in zip(batch, sync, strict=True):
            assert sorted(b) == sorted(s)
            for key in s:
                np.testing.assert_allclose(
                    np.asarray(b[key], float),
                    np.asarray(s[key], float),
                    rtol=1e-9,
                    atol=1e-12,
                    err_msg=key,
                )
    for e in envs.values():
        e.close()


@pytest.mark.parametrize("env_id", BATCHED)
def test_spec_and_keywords_survive_pickling(env_id: str) -> None:
    kwargs = {"randomize": "default"}
    spec = pickle.loads(pickle.dumps(gym.spec(env_id)))
    assert spec == gym.spec(env_id)
    config = pickle.loads(pickle.dumps({"env": f"rx150_env:{env_id}", "env_config": kwargs}))
    first = {}
    for name, make in (
        (
            "spec",
            lambda: gym.make_vec(
                spec, num_envs=2, vectorization_mode="vector_entry_point", **kwargs
            ),
        ),
        (
            "config",
            lambda: gym.make_vec(
                config["env"],
                num_envs=2,
                vectorization_mode="vector_entry_point",
                **config["env_config"],
            ),
        ),
    ):
        env = make()
        first[name] = env.reset(seed=[7, 8])[0]
        env.close()
    a, b = first["spec"], first["config"]
    for key in a if isinstance(a, dict) else [None]:
        np.testing.assert_array_equal(a if key is None else a[key], b if key is None else b[key])
