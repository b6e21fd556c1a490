"""Off-policy learning with demonstrations (rx150_env.rl.offpolicy): the demonstration share of
every batch, the config's validation, the LayerNorm critic, the NumPy actor archive."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.errors import ConfigError
from rx150_env.rl.offpolicy import (
    OFFPOLICY_DEFAULTS,
    ActorPolicy,
    collect_episodes,
    is_actor_run,
    layer_norm_policy,
    save_actor,
    validate_offpolicy_config,
)

pytest.importorskip("sb3_contrib")
PICK = "RX150PickPlace-v0"
DEMO_ACTION, OWN_ACTION = 0.75, -0.25  # markers: a row's action says which buffer it came from


def _marked(env, value: float, seeds: list[int], steps: int = 150) -> list:
    out = collect_episodes(env, lambda o: np.full(5, value, np.float32), seeds)
    return out["episodes"]


@pytest.fixture(scope="module")
def model():
    from sb3_contrib import TQC

    from rx150_env.rl.offpolicy import DemoShareReplayBuffer

    env = gym.make(PICK, action_mode="cartesian")
    m = TQC(
        layer_norm_policy(),
        env,
        replay_buffer_class=DemoShareReplayBuffer,
        replay_buffer_kwargs=dict(
            n_sampled_goal=4, goal_selection_strategy="future", demo_fraction=0.5, demo_size=1000
        ),
        policy_kwargs=dict(net_arch=[32, 32]),
        buffer_size=2000,
        learning_starts=0,
        seed=0,
    )
    m.replay_buffer.add_demonstrations(_marked(env, DEMO_ACTION, [0, 1]))
    from rx150_env.rl.offpolicy import add_episodes

    add_episodes(m.replay_buffer, _marked(env, OWN_ACTION, [2, 3]))
    return m


@pytest.mark.parametrize("batch", [2, 64, 255, 256])
def test_demo_share_of_every_batch(model, batch: int) -> None:
    for _ in range(3):
        sample = model.replay_buffer.sample(batch)
        actions = sample.actions.cpu().numpy()
        n_demo = int(np.isclose(actions[:, 0], DEMO_ACTION).sum())
        n_own = int(np.isclose(actions[:, 0], OWN_ACTION).sum())
        assert n_demo == round(0.5 * batch) and n_demo + n_own == batch
        assert sample.observations["observation"].shape[0] == batch
        # HER relabels the demos too: their rewards match the relabelled goals.
        r = model.env.env_method(
            "compute_reward",
            sample.next_observations["achieved_goal"].cpu().numpy(),
            sample.next_observations["desired_goal"].cpu().numpy(),
            None,
            indices=[0],
        )[0]
        np.testing.assert_allclose(sample.rewards.cpu().numpy()[:, 0], r)


@pytest.mark.parametrize("fraction", [0.0, 0.25, 1.0])
def test_demo_fraction_is_exact(model, fraction: float) -> None:
    buf = model.replay_buffer
    old = buf.demo_fraction
    buf.demo_fraction = fraction
    try:
        a = buf.sample(100).actions.cpu().numpy()[:, 0]
        assert int(np.isclose(a, DEMO_ACTION).sum()) == round(100 * fraction)
    finally:
        buf.demo_fraction = old


def test_critic_has_layer_norm(model) -> None:
    from torch import nn

    for net in model.policy.critic.q_networks:
        norms = [m for m in net if isinstance(m, nn.LayerNorm)]
        assert len(norms) == 2  # one per hidden layer
    params = {id(p) for g in model.policy.critic.optimizer.param_groups for p in g["params"]}
    assert all(id(p) in params for p in model.policy.critic.parameters())


def test_actor_archive_acts_like_the_actor(model, tmp_path) -> None:
    save_actor(model, tmp_path / "policy.npz", "abc")
    pol = ActorPolicy(tmp_path / "policy.npz")
    assert pol.run_id == "abc"
    env = gym.make(PICK, action_mode="cartesian")
    obs, _ = env.reset(seed=9)
    ours, _ = pol.predict(obs)
    theirs, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(ours, theirs, atol=1e-5)
    with np.load(tmp_path / "policy.npz", allow_pickle=False) as data:  # no pickle inside
        assert "header" in data


def test_actor_archive_bad_file(tmp_path) -> None:
    p = tmp_path / "policy.npz"
    np.savez(p, header=np.frombuffer(b'{"format": "other"}', dtype=np.uint8))
    with pytest.raises(ConfigError, match="format"):
        ActorPolicy(p)
    assert is_actor_run(tmp_path)


def test_config_defaults_validate() -> None:
    cfg = validate_offpolicy_config({})
    assert cfg["tqc"]["gamma"] == 0.95 and cfg["her"]["n_sampled_goal"] == 4
    assert set(cfg) == set(OFFPOLICY_DEFAULTS)


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"demos": {"fraction": 1.5}}, "demos.fraction"),
        ({"demos": {"fractoin": 0.5}}, "fractoin"),
        ({"tqc": {"gamma": 2}}, "tqc.gamma"),
        ({"tqc": {"batch_size": 0}}, "tqc.batch_size"),
        ({"tqc": {"ent_coef": "auto_x"}}, "tqc.ent_coef"),
        ({"tqc": {"n_quantiles": 5, "top_quantiles_to_drop_per_net": 5}}, "top_quantiles"),
        ({"her": {"goal_selection_strategy": "past"}}, "goal_selection_strategy"),
        ({"net_arch": []}, "net_arch"),
        ({"critic_layer_norm": "yes"}, "critic_layer_norm"),
        ({"bc": {"epochs": -1}}, "bc.epochs"),
        ({"actor_warmup": 1.5}, "actor_warmup"),
        ({"demos": {"episodes": 0, "fraction": 0.5}}, "demos.fraction"),
        ({"algorithm": "ppo"}, "algorithm"),
        ({"env_id": "Nope-v0"}, "env_id"),
        ({"env_kwargs": {"action_mode": "sideways"}}, "action_mode"),
        ({"unknown": 1}, "unknown"),
        ({"normalize_obs": 1}, "normalize_obs"),
        ({"demos": {"episodes": 0, "fraction": 0.0}}, "normalize_obs"),
        ({"grasp_yaw_features": "no"}, "grasp_yaw_features"),
        ({"env_kwargs": {}}, "grasp_yaw_features"),
        ({"normalize_obs": False}, "grasp_yaw_features"),
        ({"expert": {"yaw_branch": "closest"}}, "expert.yaw_branch"),
    ],
)
def test_config_errors_name_the_field(config, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        validate_offpolicy_config(config)


def test_rx150_evaluate_runs_an_actor_run(model, tmp_path) -> None:
    import yaml

    from rx150_env.rl.comparison import evaluate_run

    run = tmp_path / "run"
    run.mkdir()
    cfg = validate_offpolicy_config({})
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    save_actor(model, run / "policy.npz", "rid")
    result = evaluate_run(run, episodes=2, out=tmp_path / "eval", progress=False)
    assert result["run_id"] == "rid" and result["env_id"] == PICK
    assert result["results"]["ppo"]["episodes"] == 2
    # The baseline of a Cartesian run is the Cartesian expert: it places the cube.
    assert result["results"]["baseline"]["success_rate"] == 1.0
    assert result["results"]["baseline"]["within_20mm_rate"] == 1.0


def test_normalised_actor_with_goal_and_yaw_features(tmp_path) -> None:
    """The extractor's statistics, goal delta and grasp-yaw features travel in policy.npz and
    the NumPy actor computes what the torch actor does."""
    from sb3_contrib import TQC

    from rx150_env.rl.offpolicy import (
        grasp_yaw_index,
        normalizing_extractor,
        set_observation_stats,
    )

    env = gym.make(PICK, action_mode="cartesian")
    m = TQC(
        layer_norm_policy(),
        env,
        learning_starts=0,
        buffer_size=1000,
        seed=1,
        policy_kwargs=dict(
            net_arch=[32, 32],
            features_extractor_class=normalizing_extractor(),
            features_extractor_kwargs=dict(yaw_index=grasp_yaw_index(env)),
        ),
    )
    rng = np.random.default_rng(0)
    eps = collect_episodes(env, lambda o: rng.uniform(-0.1, 0.1, 5), [0, 1])["episodes"]
    set_observation_stats(m, eps)
    fe = m.policy.actor.features_extractor
    assert fe.features_dim == env.observation_space["observation"].shape[0] + 3 + 3 + 3 + 3
    assert not np.allclose(fe.obs_std.numpy(), 1.0)
    save_actor(m, tmp_path / "policy.npz", "r")
    pol = ActorPolicy(tmp_path / "policy.npz")
    for seed in (3, 4):
        obs, _ = env.reset(seed=seed)
        np.testing.assert_allclose(
            pol.predict(obs)[0], m.predict(obs, deterministic=True)[0], atol=1e-5
        )


def test_grasp_yaw_feature_is_the_experts_turn() -> None:
    """e / 0.1 is the expert's (unclipped) yaw action where the wrist targets the cube's face."""
    import torch

    from rx150_env.arm.grasp import top_down_roll
    from rx150_env.policies.pick_place import quat_yaw
    from rx150_env.rl.offpolicy import grasp_yaw_features, grasp_yaw_index

    env = gym.make(PICK, action_mode="cartesian")
    idx = grasp_yaw_index(env)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        flat = obs["observation"].astype(np.float64)[None]
        ours = grasp_yaw_features(flat, idx, np)
        theirs = grasp_yaw_features(torch.as_tensor(flat), idx, torch).numpy()
        np.testing.assert_allclose(ours, theirs, atol=1e-9)
        goal = top_down_roll(flat[0, idx[1]], quat_yaw(flat[0, idx[0] : idx[0] + 4]))
        turn = goal - flat[0, idx[2]]
        wrapped = (turn + np.pi / 4) % (np.pi / 2) - np.pi / 4
        assert ours[0, 0] == pytest.approx(wrapped / 0.1, abs=1e-6)


def test_dagger_stores_the_experts_label_of_the_state_the_learner_acted_in() -> None:
    """collect_episodes(label=...): the learner's actions drive the env, the stored action is
    the label of each transition's own (pre-step) observation, and transitions chain."""
    env = gym.make("RX150Reach-v0")
    seen = []

    def label(obs):
        seen.append(obs.copy())
        return np.full(6, float(len(seen)), np.float32)

    learner = lambda o: np.zeros(6, np.float32)  # noqa: E731
    (steps,) = collect_episodes(env, learner, [4], label=label)["episodes"]
    first, _ = env.reset(seed=4)
    assert np.array_equal(steps[0][0], first)  # the reset observation is the first state
    for k, (obs, stored, _, nxt, *_rest) in enumerate(steps):
        assert np.array_equal(obs, seen[k]) and stored[0] == k + 1
        if k + 1 < len(steps):
            assert np.array_equal(nxt, steps[k + 1][0])
    # The learner (zeros) drove the env, not the labels: same episode as zeros alone.
    (plain,) = collect_episodes(env, learner, [4])["episodes"]
    assert all(np.array_equal(a[3], b[3]) for a, b in zip(steps, plain, strict=True))


# Many worlds: the batched env as the collection env -------------------------------------------
@pytest.mark.parametrize(
    ("config", "gradient_steps", "utd"),
    [
        ({}, 1, 1.0),  # the defaults: one world, one update per step
        ({"vec_env": "batch", "n_envs": 64, "utd_ratio": 1 / 64}, 1, 1 / 64),
        ({"vec_env": "batch", "n_envs": 8, "utd_ratio": 0.5, "tqc": {"train_freq": 2}}, 8, 0.5),
        ({"n_envs": 4, "utd_ratio": 2}, 8, 2.0),
        ({"vec_env": "batch", "n_envs": 16, "tqc": {"gradient_steps": 4}}, 4, 0.25),
    ],
)
def test_utd_ratio_sets_the_gradient_steps(config, gradient_steps: int, utd: float) -> None:
    from rx150_env.rl.offpolicy import update_to_data_ratio

    cfg = validate_offpolicy_config(config)
    assert cfg["tqc"]["gradient_steps"] == gradient_steps
    assert update_to_data_ratio(cfg) == pytest.approx(utd)


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"utd_ratio": 0}, "utd_ratio.*0"),
        ({"utd_ratio": 65}, "utd_ratio.*64"),
        ({"utd_ratio": "1"}, "utd_ratio"),
        ({"n_envs": 64, "utd_ratio": 0.01}, r"utd_ratio.*whole number.*1/64"),
        ({"n_envs": 3, "utd_ratio": 0.5}, r"utd_ratio.*1\.5 must be a whole number"),
        ({"utd_ratio": 1, "tqc": {"gradient_steps": 2}}, "utd_ratio.*not both"),
        ({"n_envs": 0}, "n_envs"),
        (
            {
                "n_envs": 8,
                "demos": {"episodes": 0, "fraction": 0.0},
                "normalize_obs": False,
                "grasp_yaw_features": False,
            },
            r"learning_starts.*>= n_envs x the episode length = 1200",
        ),
        ({"vec_env": "subproc"}, "vec_env"),
        ({"physics_threads": 2}, "physics_threads.*batch"),
        ({"vec_env": "batch", "physics_threads": 0}, "physics_threads"),
        (
            {
                "vec_env": "batch",
                "env_id": "RX150WaypointsResidual-v0",
                "grasp_yaw_features": False,
            },
            "vec_env.*batch",
        ),
    ],
)
def test_collection_fields_are_refused_by_name(config, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        validate_offpolicy_config(config)


def test_batched_collection_relabels_through_the_envs_compute_reward() -> None:
    """TQC + HER collecting from 3 batched worlds in Cartesian mode (through two episode ends):
    the buffer holds every world's transitions, and each HER-relabelled reward of a sampled
    batch is the env's ``compute_reward`` of its goals (the one reward formula)."""
    from rx150_env.rl.offpolicy import make_offpolicy_env, make_tqc
    from rx150_env.rl.sb3_vec import BatchVecEnv

    cfg = validate_offpolicy_config(
        {
            "vec_env": "batch",
            "n_envs": 3,
            "physics_threads": 1,
            "utd_ratio": 1 / 3,
            "net_arch": [16],
            "demos": {"episodes": 1},
            "tqc": {"batch_size": 32, "learning_starts": 0, "buffer_size": 3000},
        }
    )
    env, single = make_offpolicy_env(cfg)
    assert isinstance(env, BatchVecEnv) and env.num_envs == 3
    model = make_tqc(cfg, env, single)
    model.replay_buffer.add_demonstrations(_marked(single, DEMO_ACTION, [0]))
    model.learn(3 * 155)
    buf = model.replay_buffer
    assert buf.pos == 155 and np.all(buf.ep_length[:150] == 150)  # each world's first episode
    assert model._n_updates == 155  # utd 1/3: one gradient step per batched step of 3 worlds
    sample = buf.sample(64)
    reward = single.unwrapped.compute_reward(
        sample.next_observations["achieved_goal"].cpu().numpy(),
        sample.next_observations["desired_goal"].cpu().numpy(),
        None,
    )
    np.testing.assert_array_equal(sample.rewards.cpu().numpy()[:, 0], reward.astype(np.float32))
    achieved, desired = np.zeros((2, 3)), np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.03]])
    rows = env.env_method("compute_reward", achieved, desired, None)
    assert len(rows) == 3
    for row in rows:
        np.testing.assert_array_equal(row, [0.0, -1.0])
    with pytest.raises(AttributeError, match="compute_reward"):
        env.env_method("reset")
    env.close()
