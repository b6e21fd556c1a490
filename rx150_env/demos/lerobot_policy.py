"""A LeRobot policy checkpoint as an SB3-style policy of an RX150 env (``--policy lerobot:PATH``).

``rx150 collect --format lerobot --policy lerobot:agents/pretrained/act_pick_place`` records a
trained LeRobot policy's episodes on chosen seeds (for ``rx150 compare-demos``). The policy sees
exactly what ``lerobot-eval`` gives it through the ``lerobot_env_rx150`` plugin: the env's
observation mapped by ``LeRobotRX150Env``'s conventions, then LeRobot's own
``preprocess_observation`` and the checkpoint's pre- and post-processors; its servo-target
action is mapped back to the env's [-1, 1] action.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.demos.lerobot_dataset import (
    FrameSpec,
    action_from_targets,
    env_state_size,
    task_text,
)
from rx150_env.errors import ConfigError

__all__ = ["LeRobotPolicy", "collect_policy"]


def collect_policy(
    env_id: str, policy: str, *, trust_pickle: bool = False
) -> tuple[Any, str, dict[str, Any]]:
    """``demos.minari_datasets.dataset_policy`` plus ``"lerobot:PATH"`` (a LeRobot checkpoint,
    dataset name ``lerobot``): ``(make_policy, dataset name, env_kwargs)``."""
    if policy.startswith("lerobot:"):
        path = policy.removeprefix("lerobot:")
        return (lambda env: LeRobotPolicy(env, path)), "lerobot", {}
    from rx150_env.demos.minari_datasets import dataset_policy

    return dataset_policy(env_id, policy, trust_pickle=trust_pickle)


class LeRobotPolicy:
    """A LeRobot ``pretrained_model`` folder (``config.json``, ``model.safetensors``, processors).

    Args:
        env: The RX150 env it acts in (absolute action mode).
        path: The checkpoint folder; only local files are read.
    """

    def __init__(self, env: gym.Env, path: str | Path) -> None:
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors

        folder = Path(path)
        if not (folder / "config.json").is_file() or not (folder / "model.safetensors").is_file():
            raise ConfigError(
                f"policy {str(folder)!r} is not a LeRobot checkpoint "
                "(config.json, model.safetensors)"
            )
        cfg = PreTrainedConfig.from_pretrained(str(folder))
        cfg.device = "cpu"
        self.policy = get_policy_class(cfg.type).from_pretrained(str(folder), config=cfg)
        self.policy.eval()
        self.pre, self.post = make_pre_post_processors(
            cfg,
            pretrained_path=str(folder),
            preprocessor_overrides={"device_processor": {"device": "cpu"}},
        )
        cams = [
            k.removeprefix("observation.images.")
            for k in cfg.input_features
            if k.startswith("observation.images.")
        ]
        size = 96
        if cams:
            size = int(cfg.input_features[f"observation.images.{cams[0]}"].shape[-1])
        self.env = env
        env_state = "pose"
        feature = cfg.input_features.get("observation.environment_state")
        if feature is not None and int(feature.shape[0]) == env_state_size("pick_place", "plan"):
            env_state = "plan"
        self.spec = FrameSpec(env, tuple(cams), size, env_state)
        self.task = task_text(env.unwrapped.spec.id if env.unwrapped.spec else env.spec.id)
        self._torch = torch

    def reset(self) -> None:
        """A new episode: the policy's action queue is emptied."""
        self.policy.reset()

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """The env's action (6,) float32 for one observation."""
        from lerobot.envs.utils import preprocess_observation

        o = self.spec.observation(observation)
        raw: dict[str, Any] = {"agent_pos": o["observation.state"][None]}
        if "observation.environment_state" in o:
            raw["environment_state"] = o["observation.environment_state"][None]
        if self.spec.cameras:
            raw["pixels"] = {c: o[f"observation.images.{c}"][None] for c in self.spec.cameras}
        batch = preprocess_observation(raw)
        batch["task"] = [self.task]
        batch = self.pre(batch)
        with self._torch.inference_mode():
            action = self.policy.select_action(batch)
        targets = self.post(action).to("cpu").numpy()[0]
        return action_from_targets(
            self.env,
            np.clip(targets, self.env.unwrapped.robot.ctrl_low, self.env.unwrapped.robot.ctrl_high),
        ), None

    def close(self) -> None:
        self.spec.close()
