"""The SB3 adapter of the batched env: DummyVecEnv + Monitor semantics, and PPO learns on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3", reason="needs the 'train' extra")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from rx150_env.rl.sb3_vec import make_batch_vec_env  # noqa: E402
from rx150_env.rl.training import is_waypoints, make_env_fn, monitor_keywords, validate_config  # noqa: E402


def _equal(a, b):
    if isinstance(a, dict):
        return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "steps"),
    [
        ("RX150Reach-v0", {}, 205),
        ("RX150Reach-v0", {"obs_mode": "goal"}, 105),
        ("RX150Reach-v0", {"randomize": "default"}, 205),
        ("RX150Waypoints-v0", {"settle_time": 0.0}, 505),
    ],
)
def test_adapter_runs_the_episodes_of_dummy_vec_env_over_monitor(env_id, kwargs, steps):
    n = 3
    dummy = DummyVecEnv([make_env_fn(env_id, kwargs) for _ in range(n)])
    dummy.seed(5)
    batch = make_batch_vec_env(
        env_id, kwargs, n, 5, monitor_keywords(env_id), is_waypoints(env_id), nthread=2
    )
    assert _equal(dummy.reset(), batch.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(steps):
        actions = rng.uniform(-1, 1, (n, 6)).astype(np.float32)
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        obs_b, rew_b, done_b, info_b = batch.step(actions)
        assert _equal(obs_d, obs_b), f"step {t}"
        assert rew_b.dtype == rew_d.dtype == np.float32
        np.testing.assert_allclose(rew_b, rew_d, rtol=0, atol=1e-6)
        assert np.array_equal(done_d, done_b)
        for i in np.flatnonzero(done_d):
            ends += 1
            d, b = info_d[i], info_b[i]
            assert _equal(d["terminal_observation"], b["terminal_observation"])
            assert d["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            ep_d, ep_b = dict(d["episode"]), dict(b["episode"])
            ep_d.pop("t"), ep_b.pop("t")
            assert ep_d == pytest.approx(ep_b, abs=1e-9, nan_ok=True)
            assert set(ep_b) == {"r", "l", *monitor_keywords(env_id)}
    assert ends >= n
    assert (
        batch.env_is_wrapped(__import__("stable_baselines3").common.monitor.Monitor) == [True] * n
    )


def test_a_physics_error_ends_one_episode_with_the_failure_info():
    batch = make_batch_vec_env("RX150Reach-v0", {}, 3, 0, monitor_keywords("RX150Reach-v0"))
    batch.reset()
    batch.venv.robot.qvel[1] = 1e30
    obs, rew, done, info = batch.step(np.zeros((3, 6), dtype=np.float32))
    assert done.tolist() == [False, True, False] and rew[1] == -100.0
    assert "MuJoCo diverged" in info[1]["physics_error"]
    assert info[1]["episode"]["l"] == 1 and info[1]["episode"]["is_success"] is False
    # The recovered state's distance, as the single env reports it on a failure step.
    assert np.isfinite(info[1]["episode"]["distance"]) and info[1]["episode"]["distance"] > 0
    assert np.isfinite(obs).all() and info[0] == {} and info[2] == {}


def test_set_options_reaches_every_world():
    batch = make_batch_vec_env("RX150Reach-v0", {}, 2, 0)
    batch.set_options({"target": [0.25, 0.05, 0.2]})
    obs = batch.reset()
    layout = batch.venv.obs_layout
    np.testing.assert_allclose(obs[:, layout["target_pos"]], [[0.25, 0.05, 0.2]] * 2, atol=1e-7)
    batch.set_options([{"target": [0.25, 0.05, 0.2]}, {}])
    with pytest.raises(ValueError, match="one options dict for every world"):
        batch.reset()


def test_training_config_accepts_batch_and_refuses_ids_without_a_batched_env():
    cfg = validate_config({"env_id": "RX150Reach-v0", "vec_env": "batch"})
    assert cfg["vec_env"] == "batch"
    with pytest.raises(ValueError, match=r"vec_env.*'batch' needs an env_id in"):
        validate_config({"env_id": "RX150WaypointsResidual-v0", "vec_env": "batch"})
    with pytest.raises(ValueError, match=r"vec_env.*batch"):
        validate_config({"vec_env": "gpu"})


def test_ppo_return_improves_on_reach():
    """A few thousand steps of PPO on 16 batched worlds: with n_steps equal to the episode
    length every rollout holds exactly one episode per world, so rollouts compare directly."""
    import torch

    torch.set_num_threads(1)
    venv = make_batch_vec_env("RX150Reach-v0", {}, 16, 0, ("is_success", "distance"), nthread=2)
    returns: list[float] = []

    class PerRollout(BaseCallback):
        def _on_rollout_start(self) -> None:
            self.episodes: list[float] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    self.episodes.append(info["episode"]["r"])
            return True

        def _on_rollout_end(self) -> None:
            returns.append(float(np.mean(self.episodes)))

    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=100,
        batch_size=400,
        n_epochs=4,
        learning_rate=3e-3,
        gamma=0.9,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [32, 32], "log_std_init": -1.0},
    )
    model.learn(4 * 1600, callback=PerRollout())
    assert len(returns) == 4
    # Seeded, so the figures are fixed (here -53.2 -> -37.3); the margin is for other BLAS.
    assert returns[-1] > returns[0] + 8.0, returns


def test_rx150_train_runs_on_the_batched_env(tmp_path):
    """``vec_env: batch`` end to end through training.train: rollouts, the evaluation
    callback, VecNormalize and a Monitor-format CSV with the info keywords."""
    from rx150_env.rl.training import load_config, train

    cfg = load_config(Path(__file__).resolve().parents[2] / "configs" / "ppo_reach_batch.yaml")
    cfg.update(name="batch_smoke", total_timesteps=1024, n_envs=4, checkpoint_freq=0)
    cfg["eval"].update(freq=512, n_episodes=2, n_envs=2)
    cfg["ppo"].update(n_steps=128, batch_size=256, n_epochs=1)
    run = train(cfg, tmp_path, progress_bar=False)
    assert (run / "model.zip").is_file()
    lines = (run / "monitor" / "batch.monitor.csv").read_text().splitlines()
    assert lines[1].split(",") == ["r", "l", "t", "is_success", "distance"]
    assert len(lines) - 2 == 4 * (1024 // 4 // 100)  # every finished 100-step episode
