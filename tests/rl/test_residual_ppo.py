"""Residual RL on the frozen pick-and-place clone (rx150_env.rl.residual): the untrained residual
is the clone, the saved NumPy residual acts as the trained torch policy, a run folder loads by
``load_policy``, the shaped reward's terms, the config's one-line errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.errors import ConfigError, LoadError
from rx150_env.rl.offpolicy import ActorPolicy
from rx150_env.rl.pretrained import load_policy
from rx150_env.rl.residual import (
    BASE_FILE,
    RESIDUAL_FILE,
    ResidualPolicy,
    ResidualVecEnv,
    combine,
    evaluate_seeds,
    residual_inputs,
    save_residual,
    shaped_reward,
    validate_residual_config,
)
from rx150_env.rl.residual_training import (
    HardStarts,
    residual_ppo_model,
    train_residual,
    zero_last_layer,
)
from rx150_env.rl.sb3_vec import make_batch_vec_env

pytest.importorskip("stable_baselines3")
REPO = Path(__file__).resolve().parents[2]
CLONE = REPO / "agents" / "pretrained" / "bc_dagger_pickplace"
KWARGS = {"action_mode": "cartesian"}
#: A tiny recipe: 2 worlds, one 150-step rollout, 2 validation episodes before and after it.
TINY = {
    "name": "tiny_residual",
    "base": str(CLONE),
    "total_timesteps": 300,
    "n_envs": 2,
    "ppo": {"n_steps": 150, "batch_size": 100, "n_epochs": 1},
    "policy": {"pi": [8], "vf": [8]},
    "eval": {"freq": 300, "episodes": 2, "first_seed": 1_500_000},
}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("residual") / "run"
    record = train_residual(validate_residual_config(TINY), out, progress=False)
    return out, record


def test_a_tiny_run_writes_a_folder_that_load_policy_runs(tiny_run) -> None:
    out, record = tiny_run
    assert (out / RESIDUAL_FILE).is_file() and (out / BASE_FILE).is_file()
    assert (out / BASE_FILE).read_bytes() == (CLONE / "policy.npz").read_bytes()
    assert [r["steps"] for r in record["evaluations"]] == [0, 300]
    policy, cfg = load_policy(out)
    assert isinstance(policy, ResidualPolicy)
    assert cfg["env_id"] == "RX150PickPlace-v0" and cfg["env_kwargs"] == KWARGS
    # The loaded policy scores the validation episodes as the run recorded them.
    best = record["best"]
    again = evaluate_seeds(policy, cfg["env_kwargs"], 1_500_000, 2)
    assert again["success_rate"] == best["success_rate"]
    assert again["mean_final_distance_m"] == pytest.approx(best["mean_final_distance_m"])


def test_the_untrained_residual_is_the_clone(tmp_path) -> None:
    """The residual's last layer starts at zero: its actions are the clone's, bit for bit."""
    cfg = validate_residual_config({**TINY, "total_timesteps": 1})
    from stable_baselines3 import PPO

    base = ActorPolicy(CLONE / "policy.npz")
    venv = ResidualVecEnv(
        make_batch_vec_env("RX150PickPlace-v0", KWARGS, 3, seed=7), base, cfg["residual_scale"]
    )
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=8, device="cpu")
    zero_last_layer(model)
    save_residual(model, tmp_path / RESIDUAL_FILE, cfg["residual_scale"], "t")
    policy = ResidualPolicy(base, tmp_path / RESIDUAL_FILE)
    raw = make_batch_vec_env("RX150PickPlace-v0", KWARGS, 3, seed=7)
    obs = raw.reset()
    for _ in range(20):
        a = policy.act(obs)
        np.testing.assert_array_equal(a, np.clip(base.act(obs), -1, 1))
        obs, *_ = raw.step(a.astype(np.float32))


def test_the_saved_residual_acts_as_the_torch_policy(tmp_path) -> None:
    """A residual with random weights: the NumPy archive's env actions equal the torch PPO
    policy's deterministic action composed with the clone (and differ from the clone's)."""
    import torch
    from stable_baselines3 import PPO

    base = ActorPolicy(CLONE / "policy.npz")
    scale = [0.5, 0.5, 0.5, 0.5, 2.0]
    venv = ResidualVecEnv(make_batch_vec_env("RX150PickPlace-v0", KWARGS, 4, seed=3), base, scale)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=8,
        batch_size=8,
        device="cpu",
        policy_kwargs={"net_arch": {"pi": [16, 16], "vf": [8]}, "activation_fn": torch.nn.Tanh},
    )
    with torch.no_grad():
        model.policy.action_net.weight.normal_(0.0, 1.0)
    save_residual(model, tmp_path / RESIDUAL_FILE, scale, "t")
    policy = ResidualPolicy(base, tmp_path / RESIDUAL_FILE)
    obs = make_batch_vec_env("RX150PickPlace-v0", KWARGS, 4, seed=3).reset()
    feats, a0 = residual_inputs(base, obs)
    r, _ = model.predict(feats, deterministic=True)
    expected = combine(a0, r, np.asarray(scale))
    np.testing.assert_allclose(policy.act(obs), expected, atol=1e-5)
    assert np.abs(policy.act(obs) - np.clip(a0, -1, 1)).max() > 0.05


def test_close_only_never_opens_the_gripper() -> None:
    a0 = np.array([[0.1, 0.0, 0.0, 0.0, -1.0], [0.0, 0.0, 0.0, 0.0, 1.0]])
    r = np.array([[1.0, 1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0, -1.0]])
    scale = np.array([0.5, 0.5, 0.5, 0.5, 2.0])
    np.testing.assert_array_equal(combine(a0, r, scale)[:, -1], [1.0, -1.0])
    np.testing.assert_array_equal(combine(a0, r, scale, close_only=True)[:, -1], [-1.0, -1.0])
    np.testing.assert_array_equal(
        combine(a0, r, scale, close_only=True)[0, :4], [0.6, 0.5, 0.5, 0.5]
    )


def test_shaped_reward_terms() -> None:
    obs = {
        # object_minus_ee is columns 1..3 of this toy observation
        "observation": np.array([[9.0, 0.0, 0.0, 0.0], [9.0, 0.1, 0.0, 0.0]]),
        "achieved_goal": np.array([[0.2, 0.0, 0.015], [0.2, 0.0, 0.015]]),
        "desired_goal": np.array([[0.2, 0.01, 0.015], [0.2, 0.3, 0.015]]),
    }
    w = {"reach": 0.25, "lift": 0.0, "place": 0.5, "success": 1.0}
    r = shaped_reward(obs, slice(1, 4), w, 0.02)
    assert r[0] == pytest.approx(0.25 + 0.5 * (1 - np.tanh(0.1)) + 1.0)
    assert r[1] == pytest.approx(0.25 * (1 - np.tanh(1.0)) + 0.5 * (1 - np.tanh(3.0)))
    # Lifted: 1 cm above the rest height (1.5 cm) with the end effector at the cube.
    obs["achieved_goal"][:, 2] = 0.03
    lifted = shaped_reward(obs, slice(1, 4), {**w, "lift": 0.5}, 0.02)
    base = shaped_reward(obs, slice(1, 4), w, 0.02)
    np.testing.assert_allclose(lifted - base, [0.5, 0.0])  # the second ee is 10 cm away
    # Centring: exp(-|xy| / 5 mm), blind to the height above the cube.
    obs["observation"][:, 1:4] = [[0.0, 0.005, 0.04], [0.003, -0.004, 0.0]]
    aligned = shaped_reward(obs, slice(1, 4), {**w, "align": 2.0}, 0.02)
    np.testing.assert_allclose(
        aligned - shaped_reward(obs, slice(1, 4), w, 0.02), [2.0 * np.exp(-1.0), 2.0 * np.exp(-1.0)]
    )


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"residual_scale": [0.5, 0.5]}, "residual_scale"),
        ({"residual_scale": [0.5, 0.5, 0.5, 0.5, 3.0]}, "residual_scale[4]"),
        ({"env_kwargs": {"action_mode": "delta"}}, "env_kwargs.action_mode"),
        ({"ppo": {"gamma": 1.5}}, "ppo.gamma"),
        ({"ppo": {"gamma_typo": 0.9}}, "gamma_typo"),
        ({"eval": {"episodes": 0}}, "eval.episodes"),
        ({"seed": 1000}, "seed"),
        ({"gripper_residual": "open_only"}, "gripper_residual"),
        ({"reward": {"lift": -1.0}}, "reward.lift"),
        ({"eval": {"first_seed": 6_500_000}}, "validation seeds"),
        ({"replay": {"first_seed": 1_500_000}}, "replay.first_seed"),
        ({"replay": {"first_seed": 999_000, "episodes": 2000}}, "training seeds"),
        ({"replay": {"fraction": 1.5}}, "replay.fraction"),
        ({"ppo": {"use_sde": "yes"}}, "ppo.use_sde"),
    ],
)
def test_config_errors_name_the_field(change, field) -> None:
    with pytest.raises(ConfigError, match=field.replace("[", r"\[")):
        validate_residual_config({**TINY, **change})


def test_a_residual_without_its_base_is_refused(tiny_run, tmp_path) -> None:
    out, _ = tiny_run
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    (bad / BASE_FILE).unlink()
    with pytest.raises(LoadError, match=BASE_FILE):
        load_policy(bad)


def test_the_wrapper_pays_the_shaped_reward_and_the_final_bonus() -> None:
    """Two worlds for a whole episode at the clone's actions, beside the same worlds stepped
    without the wrapper: every step pays the shaped reward of its outcome (the terminal
    observation at the last step), the last one also ``final`` if the episode ends in success,
    and the terminal observation is the residual's view."""
    base = ActorPolicy(CLONE / "policy.npz")
    weights = {"reach": 0.25, "lift": 0.5, "place": 0.5, "success": 1.0, "final": 100.0}
    venv = ResidualVecEnv(
        make_batch_vec_env("RX150PickPlace-v0", KWARGS, 2, seed=11), base, [0.5] * 5, weights
    )
    plain = make_batch_vec_env("RX150PickPlace-v0", KWARGS, 2, seed=11)
    single = plain.get_attr("unwrapped")[0]
    minus_ee, half = single.task.goal_layout["object_minus_ee"], single.task.half
    venv.reset()
    obs = plain.reset()
    for _ in range(150):
        _, rewards, dones, infos = venv.step(np.zeros((2, 5), np.float32))
        obs, _, plain_dones, plain_infos = plain.step(base.act(obs).astype(np.float32))
        np.testing.assert_array_equal(dones, plain_dones)
        outcome = {k: v.copy() for k, v in obs.items()}
        for i in np.flatnonzero(dones):
            for k, v in plain_infos[i]["terminal_observation"].items():
                outcome[k][i] = v
        expected = shaped_reward(outcome, minus_ee, weights, 0.02, half)
        if dones.any():
            expected = expected + [100.0 * plain_infos[i]["is_success"] for i in range(2)]
        np.testing.assert_allclose(rewards, expected, rtol=1e-5)
    assert dones.all()
    assert any(plain_infos[i]["is_success"] for i in range(2))  # the bonus was paid
    for i in range(2):
        assert infos[i]["terminal_observation"].shape == venv.observation_space.shape


def test_a_base_that_is_not_an_actor_run_is_named(tmp_path) -> None:
    with pytest.raises(ConfigError, match="'base'"):
        train_residual(validate_residual_config({**TINY, "base": str(tmp_path)}), tmp_path / "r")
    assert not (tmp_path / "r").exists()  # refused before anything is written


def test_hard_starts_replay_the_pool_at_their_fraction_and_repeat_by_seed() -> None:
    draws = [HardStarts([7, 8, 9], 0.25, seed=3)(np.arange(64)) for _ in range(2)]
    assert draws[0] == draws[1]  # the same run seed, the same replayed starts
    picked = [s for s in draws[0] if s is not None]
    assert set(picked) <= {7, 8, 9} and 8 <= len(picked) <= 24  # 16 expected of 64
    assert HardStarts([], 0.0, seed=0)(np.arange(4)) == [None] * 4
    with pytest.raises(ConfigError, match="set fraction 0"):
        HardStarts([], 0.5, seed=0)


def test_an_autoreset_of_the_batch_env_replays_a_hard_start() -> None:
    """Through SB3's adapter: with every start replayed from one seed, the episodes after the
    first begin as ``reset(seed=that seed)``, in each world."""
    venv = make_batch_vec_env("RX150PickPlace-v0", KWARGS, 2, seed=11)
    venv.start_seeds = HardStarts([777], 1.0, seed=0)
    one = make_batch_vec_env("RX150PickPlace-v0", KWARGS, 1, seed=777)
    want = one.reset()
    venv.reset()
    first = None
    for _ in range(150):  # the env's episode length: every world ends at the last step
        obs, _, dones, infos = venv.step(np.zeros((2, 5), np.float32))
        if first is None:
            first = {k: v.copy() for k, v in obs.items()}
    assert dones.all()
    for k in want:
        for world in range(2):
            np.testing.assert_array_equal(obs[k][world], want[k][0])
            assert not np.array_equal(first[k][world], want[k][0]) or k == "desired_goal"
    assert venv.start_seeds.replayed == 2


def test_gsde_explores_by_state_and_its_deterministic_residual_is_still_the_clone() -> None:
    """With ``ppo.use_sde`` the noise is state-dependent (a matrix of log-stds, the gripper's
    column apart) and held for ``sde_sample_freq`` steps; the untrained mean is still zero."""
    cfg = validate_residual_config(
        {
            **TINY,
            "ppo": {**TINY["ppo"], "use_sde": True, "sde_sample_freq": 4},
            "policy": {**TINY["policy"], "log_std_init": -3.0, "gripper_log_std": -1.0},
        }
    )
    base = ActorPolicy(CLONE / "policy.npz")
    model = residual_ppo_model(cfg, base)
    log_std = model.policy.log_std.detach().numpy()
    assert log_std.shape == (8, 5)  # the policy net's last width x the actions
    assert np.all(log_std[:, :4] == -3.0) and np.all(log_std[:, 4] == -1.0)
    obs = model.get_env().reset()
    model.policy.reset_noise(2)
    held = [model.predict(obs, deterministic=False)[0] for _ in range(2)]
    np.testing.assert_array_equal(held[0], held[1])  # the same noise until it is resampled
    mean, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(mean, np.zeros_like(mean))
    assert np.abs(held[0]).max() > 0
