"""LeRobot datasets (rx150_env.demos.lerobot_dataset, ``rx150 collect --format lerobot``,
``rx150 convert-dataset``): written by LeRobot's writer, read back offline by LeRobot's own
``LeRobotDataset``, equal to the env's episodes, and never half-overwritten.

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not installed.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = pytest.mark.lerobot
os.environ.setdefault("HF_HUB_OFFLINE", "1")  # everything here is local: no network at run time

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

import rx150_env  # noqa: E402, F401
from rx150_env.arm.grasp import plan_joints  # noqa: E402
from rx150_env.cli.app import main  # noqa: E402
from rx150_env.demos.lerobot_dataset import (  # noqa: E402
    JOINT_NAMES,
    CollectionInterrupted,
    action_from_targets,
    collect_lerobot,
    convert_minari,
    episode_arrays,
    read_rx150_meta,
    replay_episode,
)
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.policies.pick_place import PickPlaceExpert, quat_yaw  # noqa: E402
from rx150_env.sim.params import ModelParams, save_params  # noqa: E402

ENV_ID = "RX150PickPlace-v0"
REPO_ID = "rx150/pickplace-scripted"


def _expert_episode(seed: int, env_kwargs: dict | None = None) -> dict[str, np.ndarray]:
    """The expert's episode of ``seed``, run again without recording: the columns it must give."""
    env = gym.make(ENV_ID, **(env_kwargs or {}))
    expert = PickPlaceExpert(env)
    obs, _ = env.reset(seed=seed)
    expert.reset()
    layout = env.unwrapped.task.goal_layout
    states, env_states, targets, success = [], [], [], []
    done = False
    while not done:
        o = obs["observation"]
        states.append(np.concatenate([o[layout["joint_pos"]], o[layout["gripper_pos"]]]))
        env_states.append(
            np.concatenate([o[layout["object_pos"]], o[layout["object_quat"]], obs["desired_goal"]])
        )
        action, _ = expert.predict(obs)
        ctrl = env.unwrapped.robot.action_to_ctrl(np.clip(np.asarray(action, np.float64), -1, 1))
        targets.append(ctrl.astype(np.float32))
        obs, _, terminated, truncated, info = env.step(action)
        success.append(bool(info["is_success"]))
        done = terminated or truncated
    env.close()
    return {
        "observation.state": np.stack(states),
        "observation.environment_state": np.stack(env_states),
        "action": np.stack(targets),
        "next.success": np.array(success),
    }


def _tree_digest(path: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(path.rglob("*")):
        if p.is_file():
            h.update(str(p.relative_to(path)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="module")
def collected(tmp_path_factory, gl_backend) -> Path:
    """Two expert episodes (seeds 40, 41) with the front camera as a 32-pixel video stream."""
    out = tmp_path_factory.mktemp("lerobot")
    return collect_lerobot(
        ENV_ID, PickPlaceExpert, 2, out, seed=40, cameras=("front",), image_size=32
    )


def test_dataset_loads_offline_with_lerobot(collected: Path) -> None:
    assert collected.name == "pickplace-scripted" and collected.parent.name == "rx150"
    dataset = LeRobotDataset(REPO_ID, root=collected)  # LeRobot's own reader, from disk
    meta = dataset.meta
    assert meta.robot_type == "rx150"
    assert meta.fps == 50 == gym.make(ENV_ID).unwrapped.metadata["render_fps"]
    assert meta.info.codebase_version.startswith("v3")
    assert dataset.num_episodes == 2 and dataset.num_frames == 300
    assert meta.features["observation.state"]["names"] == list(JOINT_NAMES)
    assert meta.features["action"]["names"] == list(JOINT_NAMES)
    assert meta.features["observation.environment_state"]["shape"] == (10,)
    assert meta.video_keys == ["observation.images.front"]
    assert list(meta.tasks.index) == ["Pick up the cube and place it at the target."]
    frame = dataset[149]
    assert frame["observation.images.front"].shape == (3, 32, 32)
    assert (
        0.0
        <= float(frame["observation.images.front"].min())
        < float(frame["observation.images.front"].max())
        <= 1.0
    )  # a real picture, not a blank frame
    assert frame["task"] == "Pick up the cube and place it at the target."
    assert bool(frame["next.done"]) and int(frame["episode_index"]) == 0
    rx = read_rx150_meta(collected)
    assert rx["status"] == "complete" and rx["env_id"] == ENV_ID
    assert [e["seed"] for e in rx["episodes"]] == [40, 41]
    assert all(e["success"] for e in rx["episodes"])  # the expert places the cube
    assert rx["state_units"] == ["rad"] * 5 + ["m"]


def test_frames_equal_the_env_episode(collected: Path) -> None:
    dataset = LeRobotDataset(REPO_ID, root=collected)
    for episode, seed in ((0, 40), (1, 41)):
        stored = episode_arrays(dataset, episode)
        expected = _expert_episode(seed)
        for key, value in expected.items():
            np.testing.assert_array_equal(stored[key].reshape(value.shape), value, err_msg=key)
        assert np.array_equal(stored["frame_index"], np.arange(150))


def test_replaying_actions_from_the_seed_reproduces_the_episode(collected: Path) -> None:
    dataset = LeRobotDataset(REPO_ID, root=collected)
    stored = episode_arrays(dataset, 1)
    replay = replay_episode(collected, 1)
    # The stored targets are float32 servo targets: mapped back to the env's action they differ
    # from the expert's own action by rounding, so the replay matches to float32 precision.
    np.testing.assert_allclose(replay["observation.state"], stored["observation.state"], atol=1e-5)
    np.testing.assert_allclose(
        replay["observation.environment_state"], stored["observation.environment_state"], atol=1e-5
    )
    np.testing.assert_array_equal(replay["next.success"], stored["next.success"].reshape(-1))
    env = gym.make(ENV_ID)
    back = action_from_targets(env, stored["action"])
    assert back.shape == (150, 6) and np.all(np.abs(back) <= 1.0 + 1e-6)


def test_plan_env_state_is_the_time_and_the_joint_goals_when_each_frame_was_seen(
    tmp_path: Path,
) -> None:
    root = collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, seed=42, env_state="plan")
    dataset = LeRobotDataset(REPO_ID, root=root)
    names = dataset.meta.features["observation.environment_state"]["names"]
    assert len(names) == 21 and names[10] == "time"
    assert names[11:16] == [f"grasp_{j}" for j in JOINT_NAMES[:5]]
    assert names[16:] == [f"hold_{j}" for j in JOINT_NAMES[:5]]
    assert read_rx150_meta(root)["env_state"] == "plan"
    stored = episode_arrays(dataset, 0)
    state = stored["observation.environment_state"]
    expected = _expert_episode(42)  # the plan state changes nothing else
    np.testing.assert_array_equal(stored["action"], expected["action"])
    np.testing.assert_array_equal(state[:, :10], expected["observation.environment_state"])
    # Each frame is observed when its observation arrives, before the step it acts on.
    np.testing.assert_allclose(state[:, 10], stored["frame_index"] / 50.0, atol=1e-6)
    for k in (0, 60, 149):  # before the grasp, lifting, placed
        s = state[k].astype(np.float64)
        q = stored["observation.state"][k, :5].astype(np.float64)
        grasp, hold = plan_joints(s[:3], quat_yaw(s[3:7]), s[7:10], q)
        np.testing.assert_allclose(s[11:16], grasp, atol=2e-4)
        np.testing.assert_allclose(s[16:21], hold, atol=2e-4)
    replayed = replay_episode(root, 0)
    np.testing.assert_allclose(replayed["observation.environment_state"], state, atol=1e-4)


def test_plan_env_state_needs_a_cube_and_a_target(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="env_state 'plan'"):
        collect_lerobot("RX150Reach-v0", PickPlaceExpert, 1, tmp_path, env_state="plan")
    with pytest.raises(ConfigError, match="env_state"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, env_state="goals")
    assert not any(tmp_path.iterdir())


def test_an_existing_dataset_is_not_overwritten(collected: Path) -> None:
    before = _tree_digest(collected)
    with pytest.raises(ConfigError, match="exists; pass overwrite=True"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, collected.parent.parent, seed=40)
    assert _tree_digest(collected) == before
    # A folder that is not an rx150 LeRobot dataset is refused even with overwrite.
    foreign = collected.parent.parent / "other" / "rx150" / "pickplace-scripted"
    foreign.mkdir(parents=True)
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not an rx150 LeRobot dataset"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, foreign.parent.parent, overwrite=True)
    assert (foreign / "notes.txt").read_text() == "mine"


def test_overwrite_replaces_only_when_complete(tmp_path: Path) -> None:
    first = collect_lerobot(ENV_ID, PickPlaceExpert, 2, tmp_path, seed=3)
    before = _tree_digest(first)

    class Crashes(PickPlaceExpert):
        calls = 0

        def predict(self, obs, deterministic=True):  # type: ignore[override]
            Crashes.calls += 1
            if Crashes.calls > 200:  # inside the second episode
                raise RuntimeError("policy crashed")
            return super().predict(obs, deterministic)

    with pytest.raises(RuntimeError, match="policy crashed"):
        collect_lerobot(ENV_ID, Crashes, 2, tmp_path, seed=7, overwrite=True)
    assert _tree_digest(first) == before  # the old dataset is untouched
    partial = first.with_name(".pickplace-scripted.partial")
    assert LeRobotDataset(REPO_ID, root=partial).num_episodes == 1
    again = collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, seed=9, overwrite=True)
    assert again == first and not partial.exists()
    assert LeRobotDataset(REPO_ID, root=again).num_episodes == 1
    assert read_rx150_meta(again)["episodes"][0]["seed"] == 9


def test_interrupted_collection_leaves_a_loadable_dataset(tmp_path: Path) -> None:
    class Interrupted(PickPlaceExpert):
        calls = 0

        def predict(self, obs, deterministic=True):  # type: ignore[override]
            Interrupted.calls += 1
            if Interrupted.calls > 320:  # inside the third episode
                raise KeyboardInterrupt
            return super().predict(obs, deterministic)

    with pytest.raises(CollectionInterrupted, match="interrupted after 2 of 5 episodes"):
        collect_lerobot(ENV_ID, Interrupted, 5, tmp_path, seed=0)
    partial = tmp_path / "rx150" / ".pickplace-scripted.partial"
    dataset = LeRobotDataset(REPO_ID, root=partial)
    assert dataset.num_episodes == 2 and dataset.num_frames == 300
    assert read_rx150_meta(partial)["status"] == "partial"
    np.testing.assert_array_equal(
        episode_arrays(dataset, 1)["action"], _expert_episode(1)["action"]
    )
    assert not (tmp_path / "rx150" / "pickplace-scripted").exists()
    with pytest.raises(ConfigError, match="partial collection"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path)


def test_identified_params_travel_with_the_dataset(tmp_path: Path) -> None:
    nominal = ModelParams.nominal()
    params = nominal.replace(damping=tuple(2.0 * d for d in nominal.damping))
    params_file = save_params(tmp_path / "params.yaml", params)
    kwargs = {"model_params": str(params_file)}
    path = collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path / "out", seed=5, env_kwargs=kwargs)
    meta = read_rx150_meta(path)
    assert meta["env_kwargs"]["model_params"] == "meta/params.yaml"
    assert (path / "meta" / "params.yaml").read_text() == params_file.read_text()
    stored = episode_arrays(LeRobotDataset(REPO_ID, root=path), 0)
    np.testing.assert_array_equal(stored["action"], _expert_episode(5, kwargs)["action"])
    replay = replay_episode(path, 0)  # with the dataset's own copy of the parameters
    np.testing.assert_allclose(replay["observation.state"], stored["observation.state"], atol=1e-5)


def test_minari_dataset_converts_to_lerobot(tmp_path: Path, gl_backend) -> None:
    pytest.importorskip("minari")
    from rx150_env.demos.minari_datasets import collect_dataset, load_collected

    source = collect_dataset(ENV_ID, PickPlaceExpert, 2, tmp_path / "minari", seed=12)
    path = convert_minari(source, tmp_path / "lerobot", cameras=("side",), image_size=32)
    assert path == tmp_path / "lerobot" / "rx150" / "pickplace-scripted"
    dataset = LeRobotDataset(REPO_ID, root=path)
    assert dataset.num_episodes == 2 and dataset.meta.video_keys == ["observation.images.side"]
    minari_ds = load_collected(source)
    for i, episode in enumerate(minari_ds.iterate_episodes()):
        stored = episode_arrays(dataset, i)
        expected = _expert_episode(12 + i)
        np.testing.assert_array_equal(stored["action"], expected["action"])
        np.testing.assert_array_equal(stored["observation.state"], expected["observation.state"])
        np.testing.assert_array_equal(
            stored["next.success"].reshape(-1), episode.infos["is_success"][1:]
        )
    assert read_rx150_meta(path)["source"] == "minari rx150/pickplace-scripted-v0"
    with pytest.raises(ConfigError, match="exists; pass overwrite=True"):
        convert_minari(source, tmp_path / "lerobot")
    with pytest.raises(ConfigError, match="not a Minari dataset"):
        convert_minari(tmp_path, tmp_path / "x")


def test_rx150_collect_format_lerobot_cli(tmp_path: Path, capsys) -> None:
    argv = ["collect", "--env", ENV_ID, "--format", "lerobot", "--episodes", "1"]
    argv += ["--seed", "2", "--out", str(tmp_path), "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["repo_id"] == REPO_ID and summary["episodes"] == 1 and summary["frames"] == 150
    assert summary["success_rate"] == 1.0 and summary["fps"] == 50
    assert main(argv) == 2  # exists: refused, naming the option
    assert "pass --overwrite" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0


def test_bad_arguments_name_the_field(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="episodes"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 0, tmp_path)
    with pytest.raises(ConfigError, match="cameras"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, cameras=("top",))
    with pytest.raises(ConfigError, match="image_size"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, image_size=4)
    with pytest.raises(ConfigError, match="action_mode"):
        collect_lerobot(ENV_ID, PickPlaceExpert, 1, tmp_path, env_kwargs={"action_mode": "delta"})
    assert not any(tmp_path.iterdir())
