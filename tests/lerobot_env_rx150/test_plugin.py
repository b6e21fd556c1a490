"""The LeRobot env plugin (``lerobot_env_rx150``): ``--env.type=rx150`` registered, the
EnvHub-style ``make_env``, and LeRobot's own ``lerobot-train`` and ``lerobot-eval`` end to end
on a dataset collected here (2 evaluation episodes).

Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = [pytest.mark.lerobot, pytest.mark.xdist_group("lerobot_heavy")]  # see the follower's

import gymnasium as gym  # noqa: E402
from lerobot.envs.configs import EnvConfig  # noqa: E402
from lerobot.envs.factory import make_env_config  # noqa: E402

import lerobot_env_rx150  # noqa: E402
from lerobot_env_rx150 import RX150EnvConfig, make_env  # noqa: E402
from rx150_env.demos.lerobot_dataset import collect_lerobot, read_rx150_meta  # noqa: E402
from rx150_env.demos.lerobot_policy import collect_policy  # noqa: E402
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.policies.pick_place import PickPlaceExpert  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def test_env_type_rx150_is_registered() -> None:
    assert EnvConfig.get_choice_class("rx150") is RX150EnvConfig
    cfg = make_env_config("rx150", cameras=["front"], image_size=48)
    assert cfg.type == "rx150" and cfg.fps == 50
    assert cfg.gym_id == "lerobot_env_rx150/RX150PickPlace-v0" and cfg.gym_id in gym.registry
    assert cfg.features["agent_pos"].shape == (6,)
    assert cfg.features["environment_state"].shape == (10,)
    assert cfg.features["pixels/front"].shape == (48, 48, 3)
    assert cfg.features_map["pixels/front"] == "observation.images.front"
    assert make_env_config("rx150", task="RX150Reach-v0").features["environment_state"].shape == (
        3,
    )
    plan = make_env_config("rx150", env_state="plan")
    assert plan.features["environment_state"].shape == (21,)
    assert plan.gym_kwargs["env_state"] == "plan"
    with pytest.raises(ConfigError, match="env_state"):
        make_env_config("rx150", task="RX150Reach-v0", env_state="plan")
    with pytest.raises(ConfigError, match="task"):
        make_env_config("rx150", task="RX150Waypoints-v0")
    with pytest.raises(ConfigError, match="fps"):
        make_env_config("rx150", fps=30)


def test_make_env_is_the_envhub_entry_point() -> None:
    envs = make_env(n_envs=2)
    assert list(envs) == ["rx150"] and list(envs["rx150"]) == [0]
    vec = envs["rx150"][0]
    obs, info = vec.reset(seed=[0, 1], options={"lerobot_new_rollout": True})
    assert obs["agent_pos"].shape == (2, 6) and obs["environment_state"].shape == (2, 10)
    assert not np.array_equal(obs["environment_state"][0], obs["environment_state"][1])
    assert vec.call("_max_episode_steps") == (150, 150)
    assert vec.metadata["render_fps"] == 50
    mid = 0.5 * (vec.single_action_space.low + vec.single_action_space.high)
    obs, reward, terminated, truncated, info = vec.step(np.stack([mid, mid]))
    assert reward.shape == (2,) and not info["is_success"].any()
    vec.close()


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "OMP_NUM_THREADS": "1",
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"{cmd[0]} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return proc


def test_lerobot_train_and_lerobot_eval_run_on_the_plugin(tmp_path: Path, gl_backend) -> None:
    root = collect_lerobot("RX150PickPlace-v0", PickPlaceExpert, 2, tmp_path / "data", seed=0)
    train_out = tmp_path / "train"
    _run(
        [
            str(BIN / "lerobot-train"),
            "--dataset.repo_id=rx150/pickplace-scripted",
            f"--dataset.root={root}",
            "--policy.type=act",
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--policy.dim_model=32",
            "--policy.n_heads=2",
            "--policy.dim_feedforward=64",
            "--policy.n_encoder_layers=1",
            "--policy.use_vae=false",
            "--policy.chunk_size=10",
            "--policy.n_action_steps=10",
            "--batch_size=8",
            "--steps=2",
            "--num_workers=0",
            "--save_freq=2",
            f"--output_dir={train_out}",
            "--wandb.enable=false",
        ],
        tmp_path,
    )
    policy = train_out / "checkpoints" / "last" / "pretrained_model"
    assert (policy / "config.json").is_file() and (policy / "model.safetensors").is_file()
    eval_out = tmp_path / "eval"
    _run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={policy}",
            "--policy.device=cpu",
            "--env.discover_packages_path=lerobot_env_rx150",
            "--env.type=rx150",
            "--env.task=RX150PickPlace-v0",
            "--env.image_size=32",
            "--eval.n_episodes=2",
            "--eval.batch_size=1",
            "--eval.use_async_envs=false",
            f"--output_dir={eval_out}",
            "--seed=2000000",
        ],
        tmp_path,
    )
    info = json.loads((eval_out / "eval_info.json").read_text())
    overall = info["overall"]
    assert overall["n_episodes"] == 2
    assert 0.0 <= overall["pc_success"] <= 100.0
    videos = sorted((eval_out / "videos").rglob("*.mp4"))
    assert len(videos) == 2 and all(v.stat().st_size > 0 for v in videos)
    assert lerobot_env_rx150.PACKAGE == "lerobot_env_rx150"
    # The same checkpoint records its own episodes (rx150 collect --policy lerobot:PATH).
    make_policy, name, _ = collect_policy("RX150PickPlace-v0", f"lerobot:{policy}")
    path = collect_lerobot(
        "RX150PickPlace-v0", make_policy, 1, tmp_path / "rec", name=name, seed=2000000
    )
    assert (
        path.name == "pickplace-lerobot" and read_rx150_meta(path)["episodes"][0]["length"] == 150
    )
    with pytest.raises(ConfigError, match="not a LeRobot checkpoint"):
        collect_policy("RX150PickPlace-v0", f"lerobot:{tmp_path}")[0](gym.make("RX150PickPlace-v0"))


def test_lerobot_eval_refuses_a_policy_whose_env_state_does_not_fit(tmp_path: Path) -> None:
    """The shipped ACT policy observes the 21-value ``plan`` state: without
    ``--env.env_state=plan`` lerobot-eval is refused in one line naming the option (it was a
    ``mat1 and mat2 shapes cannot be multiplied`` traceback, issue 30 §4)."""
    policy = REPO / "agents" / "pretrained" / "act_pick_place"
    assert lerobot_env_rx150.policy_env_state_size(policy) == 21
    cmd = [
        str(BIN / "lerobot-eval"),
        "--env.discover_packages_path=lerobot_env_rx150",
        "--env.type=rx150",
        "--env.task=RX150PickPlace-v0",
        f"--policy.path={policy}",
        "--policy.device=cpu",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        f"--output_dir={tmp_path / 'eval'}",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode != 0
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    last = done.stderr.strip().splitlines()[-1]
    assert "observes a 21-value environment_state" in last and "--env.env_state=plan" in last
