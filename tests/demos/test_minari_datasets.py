"""Demonstration datasets (rx150_env.demos.minari_datasets, ``rx150 collect``): written, then read
back by Minari itself, with the same observations and actions as the episodes that made them."""

from __future__ import annotations

import json
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

minari = pytest.importorskip("minari", reason="the datasets extra (pip install -e .[datasets])")

import rx150_env  # noqa: E402, F401
from rx150_env.cli.app import main  # noqa: E402
from rx150_env.demos.minari_datasets import collect_dataset, load_collected  # noqa: E402
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.policies.pick_place import PickPlaceExpert  # noqa: E402

ENV_ID = "RX150PickPlace-v0"


def _replay(seed: int) -> tuple[dict, np.ndarray, dict]:
    """The episode of ``seed`` run again without recording."""
    env = gym.make(ENV_ID)
    expert = PickPlaceExpert(env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    observations, actions = [obs], []
    done = False
    while not done:
        action, _ = expert.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        done = terminated or truncated
    env.close()
    stacked = {k: np.stack([o[k] for o in observations]) for k in observations[0]}
    return stacked, np.stack(actions), info


def test_dataset_round_trip_through_minari(tmp_path) -> None:
    path = collect_dataset(ENV_ID, PickPlaceExpert, 2, tmp_path, seed=40)
    assert path == tmp_path / "rx150" / "pickplace-scripted-v0"
    # Read back by Minari's own loader, as a user would.
    os.environ["MINARI_DATASETS_PATH"] = str(tmp_path)
    try:
        dataset = minari.load_dataset("rx150/pickplace-scripted-v0")
    finally:
        del os.environ["MINARI_DATASETS_PATH"]
    assert dataset.total_episodes == 2 and dataset.total_steps == 300
    assert dataset.spec.env_spec.id == ENV_ID
    metas = list(dataset.storage.get_episode_metadata([0, 1]))
    for i, episode in enumerate(dataset.iterate_episodes()):
        observations, actions, info = _replay(40 + i)
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(episode.observations[key], observations[key])
        np.testing.assert_array_equal(episode.actions, actions)
        assert episode.rewards.shape == (150,) and episode.truncations[-1]
        assert metas[i]["seed"] == 40 + i
        assert bool(metas[i]["success"]) == info["is_success"] is True
        assert metas[i]["final_distance_m"] == pytest.approx(info["distance"])
        assert np.isnan(metas[i]["dh_rms_error_m"])  # no DH score for pick-and-place
    again = load_collected(path)
    assert again.total_steps == 300


def test_collect_refuses_bad_arguments(tmp_path) -> None:
    with pytest.raises(ConfigError, match="episodes"):
        collect_dataset(ENV_ID, PickPlaceExpert, 0, tmp_path)
    with pytest.raises(ConfigError, match="name"):
        collect_dataset(ENV_ID, PickPlaceExpert, 1, tmp_path, name="a/b")
    with pytest.raises(ConfigError, match="registered"):
        collect_dataset("Nope-v0", PickPlaceExpert, 1, tmp_path)
    with pytest.raises(ConfigError, match="not a Minari dataset"):
        load_collected(tmp_path)


def test_rx150_collect_cli(tmp_path, capsys) -> None:
    args = ["collect", "--env", ENV_ID, "--policy", "scripted", "--episodes", "1", "--out"]
    assert main([*args, str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["episodes"] == 1 and summary["success_rate"] == 1.0
    assert summary["dataset_id"] == "rx150/pickplace-scripted-v0"
    # A second run into the same folder refuses to overwrite, naming the option.
    assert main([*args, str(tmp_path)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main([*args, str(tmp_path), "--overwrite", "--json"]) == 0


def test_rx150_collect_from_a_trained_run(tmp_path, capsys) -> None:
    """``--policy RUN_DIR``: the pretrained Reach PPO policy, recorded with its success."""
    pytest.importorskip("stable_baselines3", reason="the train extra")
    run = Path(__file__).resolve().parents[2] / "agents" / "pretrained" / "ppo_reach"
    argv = ["collect", "--env", "RX150Reach-v0", "--policy", str(run), "--episodes", "2"]
    assert main([*argv, "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["dataset_id"] == "rx150/reach-trained-v0" and summary["steps"] == 200
    # The wrong env for the run is refused, naming both.
    bad = ["collect", "--env", "RX150PickPlace-v0", "--policy", str(run), "--out", str(tmp_path)]
    assert main(bad) == 2
    assert "RX150Reach-v0" in capsys.readouterr().err


def test_images_are_stored_per_step(tmp_path, gl_backend) -> None:
    class Still:
        def predict(self, obs, deterministic=True):
            return np.zeros(6, np.float32), None

    # A 10-step episode: software GL draws a few frames a second.
    kwargs = {"max_episode_steps": 10}
    path = collect_dataset(
        "RX150Reach-v0", lambda env: Still(), 1, tmp_path, images=True, env_kwargs=kwargs
    )
    episode = next(load_collected(path).iterate_episodes())
    frames = np.asarray(episode.infos["image"])
    assert frames.shape == (11, 96, 96, 3) and frames.dtype == np.uint8
    assert frames.std() > 10  # a rendered scene, not a blank buffer
    assert not np.array_equal(frames[0], frames[-1])  # the arm moved to the middle pose


# --- fail safe: every id and every shipped policy collects; nothing is lost or mixed --------

from rx150_env.demos.minari_datasets import CollectionInterrupted, dataset_policy  # noqa: E402
from rx150_env.registration import ENV_SPECS  # noqa: E402

PRETRAINED = Path(__file__).resolve().parents[2] / "agents" / "pretrained"
SHIPPED_RUNS = sorted(p for p in PRETRAINED.iterdir() if (p / "model.zip").is_file())
SCRIPTED_IDS = [i for i, e in ENV_SPECS.items() if e.baseline_id == i]


def _run_env_id(run: Path) -> str:
    from rx150_env.rl.training import read_run_config

    return read_run_config(run)[0]["env_id"]


@pytest.mark.parametrize(
    ("env_id", "policy"),
    [(i, "scripted") for i in SCRIPTED_IDS] + [(_run_env_id(r), str(r)) for r in SHIPPED_RUNS],
    ids=[f"{i}-scripted" for i in SCRIPTED_IDS] + [r.name for r in SHIPPED_RUNS],
)
def test_every_id_and_every_shipped_policy_collects(tmp_path, env_id, policy) -> None:
    """Short episodes (5 steps), two of them in two flushes; the spec's metadata is JSON."""
    if policy != "scripted":
        pytest.importorskip("stable_baselines3", reason="the train extra")
    make_policy, name, env_kwargs = dataset_policy(env_id, policy)
    path = collect_dataset(
        env_id,
        make_policy,
        2,
        tmp_path,
        name=name,
        env_kwargs={**env_kwargs, "max_episode_steps": 5},
        chunk=1,
    )
    dataset = load_collected(path)
    assert dataset.total_episodes == 2 and dataset.total_steps == 10
    assert dataset.spec.env_spec.id == env_id
    assert dataset.storage.metadata["rx150_status"] == "complete"
    for key, value in env_kwargs.items():  # the run's own keywords built the env
        assert dataset.spec.env_spec.kwargs[key] == value
    if "base_policy" in ENV_SPECS[env_id].kwargs:  # a function, recorded by its name
        assert dataset.spec.env_spec.kwargs["base_policy"].endswith(":_compensated_baseline")


def test_collect_from_a_run_uses_the_runs_env_kwargs(tmp_path, capsys) -> None:
    """The randomised Reach run observes the target's azimuth: its env_kwargs build the env."""
    pytest.importorskip("stable_baselines3", reason="the train extra")
    run = PRETRAINED / "ppo_reach_randomized"
    argv = ["collect", "--env", "RX150Reach-v0", "--policy", str(run), "--episodes", "1"]
    assert main([*argv, "--out", str(tmp_path), "--json"]) == 0, capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["steps"] == 100


class _StopAt:
    """A still policy that raises ``error`` at the start of episode ``at`` (0-based)."""

    def __init__(self, at: int, error: BaseException) -> None:
        self.at, self.error, self.episode = at, error, -1

    def reset(self) -> None:
        self.episode += 1
        if self.episode == self.at:
            raise self.error

    def predict(self, obs, deterministic=True):
        return np.zeros(6, np.float32), None


def _still(env):
    return _StopAt(-1, None)


def test_an_interrupted_collection_keeps_the_old_dataset_and_the_finished_episodes(
    tmp_path,
) -> None:
    kwargs = {"max_episode_steps": 3}
    old = collect_dataset("RX150Reach-v0", _still, 1, tmp_path, env_kwargs=kwargs)
    with pytest.raises(CollectionInterrupted, match="3 of 5 episodes") as info:
        collect_dataset(
            "RX150Reach-v0",
            lambda env: _StopAt(3, KeyboardInterrupt()),
            5,
            tmp_path,
            env_kwargs=kwargs,
            overwrite=True,
            chunk=2,
        )
    # The old dataset is untouched (its one episode), ...
    assert load_collected(old).total_episodes == 1
    # ... and the three finished episodes are on disk, marked partial, where the error says.
    partial = tmp_path / ".reach-scripted-v0.partial" / "rx150" / "reach-scripted-v0"
    assert str(partial) in str(info.value)
    dataset = load_collected(partial)
    assert dataset.total_episodes == 3 and dataset.storage.metadata["rx150_status"] == "partial"
    assert [m["seed"] for m in dataset.storage.get_episode_metadata(range(3))] == [0, 1, 2]
    # A new collection neither mixes with nor silently drops the partial one.
    with pytest.raises(ConfigError, match="partial collection"):
        collect_dataset(
            "RX150Reach-v0",
            _still,
            1,
            tmp_path,
            env_kwargs=kwargs,
            name="scripted",
        )
    # --overwrite replaces both, once the new dataset is complete.
    path = collect_dataset(
        "RX150Reach-v0",
        _still,
        2,
        tmp_path,
        env_kwargs=kwargs,
        overwrite=True,
    )
    assert load_collected(path).total_episodes == 2
    assert not partial.exists()


def test_a_crash_before_any_episode_leaves_nothing_that_blocks_a_rerun(tmp_path, capsys) -> None:
    kwargs = {"max_episode_steps": 3}
    with pytest.raises(RuntimeError, match="boom"):
        collect_dataset(
            "RX150Reach-v0",
            lambda env: _StopAt(0, RuntimeError("boom")),
            2,
            tmp_path,
            env_kwargs=kwargs,
        )
    assert not any(tmp_path.iterdir())
    path = collect_dataset("RX150Reach-v0", _still, 1, tmp_path, env_kwargs=kwargs)
    assert load_collected(path).total_episodes == 1


def test_collect_cli_exits_130_on_ctrl_c_keeping_the_finished_episodes(
    tmp_path, capsys, monkeypatch
) -> None:
    import rx150_env.registration as registration

    monkeypatch.setattr(
        registration, "scripted_policy", lambda env_id: lambda env: _StopAt(1, KeyboardInterrupt())
    )
    argv = ["collect", "--env", "RX150Reach-v0", "--episodes", "3", "--out", str(tmp_path)]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "interrupted after 1 of 3 episodes" in err and ".partial" in err
