"""RLlib PPO on the registered ids (``rl.rllib_ppo``, ``agents/train_rllib.py``).

The settings checks need no Ray. The run (a local Ray, ``num_cpus=2``; one remote env runner
of 4 batched worlds; 2 iterations of 400 steps, one episode per world each; 2 held-out
episodes) takes about 40 s on 2 shared cores, so it runs with ``RX150_RUN_SLOW=1`` (``make
test`` sets it).
"""

from __future__ import annotations

import json
import os
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

from rx150_env.errors import ConfigError, LoadError
from rx150_env.rl import rllib_ppo
from rx150_env.rl.comparison import evaluate_policy
from rx150_env.rl.seeds import TEST_SEED_BASE
from rx150_env.yaml_io import OUTPUT_MARKER

REPO = Path(__file__).resolve().parents[2]
TINY = {
    "iterations": 2,
    "num_env_runners": 1,
    "num_envs_per_env_runner": 4,
    "rollout_fragment_length": 100,
    "minibatch_size": 100,
    "num_epochs": 1,
    "fcnet_hiddens": [16],
    "eval_episodes": 2,
}


def test_settings_are_validated_with_the_field_named() -> None:
    s = rllib_ppo.validate_settings({})
    assert s["vectorize_mode"] == "vector_entry_point" and s["env_id"] == "RX150Reach-v0"
    for bad, match in (
        ({"iterations": 0}, "'iterations'"),
        ({"vectorize_mode": "async"}, "'vectorize_mode'"),
        ({"env_id": "CartPole-v1"}, "'env_id'"),
        ({"env_kwargs": {"no_such": 1}}, "'env_kwargs'"),
        ({"fcnet_hiddens": []}, "'fcnet_hiddens'"),
        ({"lr": 2.0}, "'lr'"),
        ({"learning_rate": 1e-3}, "unknown key"),
    ):
        with pytest.raises(ConfigError, match=match):
            rllib_ppo.validate_settings(bad)
    with pytest.raises(LoadError, match="rllib.json"):
        rllib_ppo.load_policy(REPO / "configs")


@pytest.mark.skipif(
    not os.environ.get("RX150_RUN_SLOW"), reason="slow (RLlib): run with RX150_RUN_SLOW=1"
)
def test_short_rllib_run_on_the_batched_env(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="the ray extra (pip install -e .[ray])")
    from rx150_env.rl.sweep import init_ray

    started = init_ray(None, 2)
    try:
        out = tmp_path / "rllib"
        summary = rllib_ppo.train_rllib(out, TINY, progress=False)
    finally:
        if started:
            ray.shutdown()
    # The remote runner built the project's batched env through gymnasium.make_vec.
    assert summary["env_runner_envs"] == ["RX150ReachVectorEnv"]
    assert [h["env_steps"] for h in summary["progress"]] == [400, 800]
    assert all(np.isfinite(h["episode_return_mean"]) for h in summary["progress"])
    for f in ("rllib.json", "module.npz", "evaluate.json", OUTPUT_MARKER):
        assert (out / f).is_file(), f
    assert not list(out.parent.glob(".rllib.*"))  # the staging folder was renamed into place
    ev = json.loads((out / "evaluate.json").read_text())
    assert ev["episodes"] == 2 and ev["first_seed"] == TEST_SEED_BASE
    assert set(ev["results"]) == {"ppo", "baseline"}
    assert ev["results"]["baseline"]["success_rate"] == 1.0
    # The saved weights, reloaded without pickle, act exactly as the evaluated policy did.
    policy, data = rllib_ppo.load_policy(out)
    again = evaluate_policy(
        policy,
        data["settings"]["env_id"],
        data["settings"]["env_kwargs"],
        run=out,
        run_id=None,
        episodes=2,
        out=tmp_path / "again",
        progress=False,
    )
    assert again["results"]["ppo"] == ev["results"]["ppo"]
    obs = np.zeros(26, dtype=np.float32)
    action, _ = policy.predict(obs)
    assert action.shape == (6,) and np.all(np.abs(action) <= 1)
    # A second run refuses to replace the first without --overwrite (checked before training).
    sys_argv = ["train_rllib.py", "--out", str(out), "--iterations", "1"]
    old, sys.argv = sys.argv, sys_argv
    try:
        with pytest.raises(SystemExit) as exc:
            runpy.run_path(str(REPO / "agents" / "train_rllib.py"), run_name="__main__")
    finally:
        sys.argv = old
    assert exc.value.code == 2
