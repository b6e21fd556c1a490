"""The SAC + HER config (configs/sac_her_pickplace.yaml) and its validation
(agents/train_sac_her.py): the shipped file loads, and bad fields are refused by name."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

from rx150_env.errors import ConfigError, LoadError

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "configs" / "sac_her_pickplace.yaml"


def _script():
    spec = importlib.util.spec_from_file_location(
        "train_sac_her", REPO / "agents" / "train_sac_her.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_shipped_config_loads() -> None:
    cfg = _script().load_config(CONFIG)
    assert (
        cfg["env_id"] == "RX150PickPlace-v0" and cfg["her"]["goal_selection_strategy"] == "future"
    )
    assert cfg["sac"]["gamma"] == 0.95 and cfg["net_arch"] == [256, 256, 256]


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda c: c["sac"].update(gamma=1.5), "sac.gamma"),
        (lambda c: c["sac"].update(batch_size=True), "sac.batch_size"),
        (lambda c: c["sac"].update(lr=1e-3), "lr"),
        (lambda c: c["her"].update(goal_selection_strategy="past"), "goal_selection_strategy"),
        (lambda c: c.update(env_id="RX150Reach-v0"), "env_id"),
        (lambda c: c.update(net_arch=[256, -1]), "net_arch"),
        (lambda c: c.pop("eval"), "eval"),
        (lambda c: c.update(total_timesteps=0), "total_timesteps"),
        (lambda c: c.update(demos={"episodes": -1}), "demos.episodes"),
        (lambda c: c.update(demos={"episodes": 7000}), r"demos.episodes must be at most"),
    ],
)
def test_bad_fields_are_refused_by_name(tmp_path: Path, edit, field: str) -> None:
    cfg = yaml.safe_load(CONFIG.read_text())
    edit(cfg)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match=field):
        _script().load_config(path)


def test_python_tags_are_not_executed(tmp_path: Path) -> None:
    path = tmp_path / "evil.yaml"
    path.write_text("env_id: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(LoadError, match="evil.yaml"):
        _script().load_config(path)


def test_a_config_without_demos_means_none(tmp_path: Path) -> None:
    cfg = yaml.safe_load(CONFIG.read_text())
    cfg.pop("demos", None)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert _script().load_config(path)["demos"] == {"episodes": 0}


def test_demonstrations_fill_the_her_buffer_with_the_experts_episodes() -> None:
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import SAC, HerReplayBuffer

    script = _script()
    cfg = script.load_config(CONFIG)
    cfg["demos"]["episodes"] = 2
    env = gym.make(cfg["env_id"])
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(cfg["her"]),
        buffer_size=1000,
        learning_starts=0,
        policy_kwargs={"net_arch": [8]},
        device="cpu",
    )
    result = script.add_demonstrations(model, cfg)
    buf = model.replay_buffer
    assert result == {"episodes": 2, "success_rate": 1.0}
    assert buf.size() == 2 * 150 and buf.dones[:300, 0].sum() == 2
    # The expert's episodes end at the target: the stored sparse rewards include successes (0),
    # and the last step of each is a time-limit end, not a terminal state.
    assert (buf.rewards[:300, 0] == 0).sum() > 0 and (buf.rewards[:300, 0] == -1).sum() > 0
    assert buf.timeouts[[149, 299], 0].all()
    # The first stored action is what the expert did on the first demo episode.
    replay = gym.make(cfg["env_id"])
    obs, _ = replay.reset(seed=script.DEMO_SEED)
    from rx150_env.policies.pick_place import PickPlaceExpert

    action, _ = PickPlaceExpert(replay).predict(obs)
    assert np.array_equal(buf.actions[0, 0], action)
    assert np.array_equal(buf.observations["desired_goal"][0, 0], obs["desired_goal"])
    batch = buf.sample(64)  # HER relabelling over the demo episodes works
    assert batch.rewards.shape == (64, 1)
