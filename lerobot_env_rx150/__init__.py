"""LeRobot env plugin for the RX150 simulator: ``--env.type=rx150``.

Importing this package registers ``RX150EnvConfig`` as LeRobot's env type ``rx150`` and the
Gymnasium ids ``lerobot_env_rx150/RX150PickPlace-v0`` and ``lerobot_env_rx150/RX150Reach-v0``
(``rx150_env.demos.lerobot_env.LeRobotRX150Env``). LeRobot imports plugins it finds by their
distribution's name; this one ships inside ``rx150-env``, so name it on the command line::

    lerobot-eval --env.discover_packages_path=lerobot_env_rx150 --env.type=rx150 \\
        --env.task=RX150PickPlace-v0 --policy.path=agents/pretrained/act_pick_place ...

``make_env(n_envs, use_async_envs, cfg)`` is the EnvHub-style entry point (``env.py`` of a
Hub repository may re-export it). Needs LeRobot (``.venv-lerobot``, see docs/lerobot.md).
May import ``rx150_env`` (the ``rl`` layer's LeRobot env) and LeRobot; ``rx150_env`` never
imports this package.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

import rx150_env  # noqa: F401  (registers the RX150 ids)
from rx150_env.demos.lerobot_dataset import ENV_STATES, env_state_size
from rx150_env.errors import ConfigError, check_choice

__all__ = [
    "RX150EnvConfig",
    "make_env",
    "TASK_IDS",
    "ENV_STATE_SIZE",
    "PACKAGE",
    "policy_env_state_size",
]

PACKAGE = "lerobot_env_rx150"
#: The ids LeRobot can run, and the size of their ``environment_state`` (``env_state`` pose).
ENV_STATE_SIZE = {"RX150PickPlace-v0": 10, "RX150Reach-v0": 3}
TASK_IDS = tuple(ENV_STATE_SIZE)
_ENTRY = "rx150_env.demos.lerobot_env:LeRobotRX150Env"

for _id in TASK_IDS:
    if f"{PACKAGE}/{_id}" not in gym.registry:
        gym.register(
            f"{PACKAGE}/{_id}",
            entry_point=_ENTRY,
            kwargs={"env_id": _id},
            max_episode_steps=gym.spec(_id).max_episode_steps,
            disable_env_checker=True,
        )


@EnvConfig.register_subclass("rx150")
@dataclass
class RX150EnvConfig(EnvConfig):
    """``--env.type=rx150``: an RX150 task in LeRobot's conventions.

    Attributes:
        task: ``RX150PickPlace-v0`` (default) or ``RX150Reach-v0``.
        fps: The control rate (50 Hz); checked against the env.
        cameras: Scene cameras observed as ``pixels`` (``front``, ``side``); none by default
            (a state-only policy reads ``agent_pos`` and ``environment_state``).
        image_size: Square frame size of the cameras and of the eval videos, pixels.
        success: ``end`` (``is_success`` on the last step: the task's end-of-episode success)
            or ``any``.
        model_params: An identified ``params.yaml`` to run the arm with.
        env_state: ``pose`` (cube pose and target) or ``plan`` (PickPlace: also the time and
            the joint-space grasp and hold goals), as the policy's dataset was recorded.
    """

    task: str | None = "RX150PickPlace-v0"
    fps: int = 50
    cameras: list[str] = field(default_factory=list)
    image_size: int = 96
    success: str = "end"
    model_params: str | None = None
    env_state: str = "pose"
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_choice(self.task, "task", TASK_IDS)
        check_choice(self.success, "success", ("end", "any"))
        check_choice(self.env_state, "env_state", ENV_STATES)
        state_size = env_state_size(
            "pick_place" if self.task == "RX150PickPlace-v0" else "reach", self.env_state
        )
        if self.fps != 50:
            raise ConfigError(f"fps must be 50 (the RX150 envs' control rate); got {self.fps}")
        self.features = {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(6,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(6,)),
            "environment_state": PolicyFeature(type=FeatureType.ENV, shape=(state_size,)),
        }
        self.features_map = {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
        }
        _check_policy_fits(self.task, self.env_state, state_size)
        for cam in self.cameras:
            key = f"pixels/{cam}"
            self.features[key] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3)
            )
            self.features_map[key] = f"{OBS_IMAGES}.{cam}"

    @property
    def package_name(self) -> str:
        return PACKAGE

    @property
    def gym_id(self) -> str:
        return f"{PACKAGE}/{self.task}"

    @property
    def gym_kwargs(self) -> dict[str, Any]:
        env_kwargs = {} if self.model_params is None else {"model_params": self.model_params}
        return {
            "cameras": tuple(self.cameras),
            "image_size": self.image_size,
            "success": self.success,
            "env_kwargs": env_kwargs,
            "env_state": self.env_state,
        }


def policy_env_state_size(policy_dir: str | Path) -> int | None:
    """The ``environment_state`` size a LeRobot policy folder observes (its ``config.json``),
    or None when it observes none or the folder is not a local one (a Hub id)."""
    config = Path(policy_dir) / "config.json"
    if not config.is_file():
        return None
    try:
        features = json.loads(config.read_text()).get("input_features") or {}
        shape = features.get(OBS_ENV_STATE, {}).get("shape")
    except (OSError, ValueError, AttributeError):
        return None  # LeRobot itself reports a folder it cannot read
    return int(shape[0]) if isinstance(shape, list) and len(shape) == 1 else None


def _check_policy_fits(task: str, env_state: str, state_size: int) -> None:
    """Refuse, in one line naming the option, a ``--policy.path`` whose environment_state does
    not fit ``--env.env_state`` (the policy would fail on its first matrix product)."""
    from lerobot.configs.parser import get_path_arg

    path = get_path_arg("policy")  # as lerobot-eval reads it, from the command line
    need = None if path is None else policy_env_state_size(path)
    if need is None or need == state_size:
        return
    kind = "pick_place" if task == "RX150PickPlace-v0" else "reach"
    fits = [s for s in ENV_STATES if env_state_size(kind, s) == need]
    fix = f"pass --env.env_state={fits[0]}" if fits else f"no --env.env_state of {task} gives it"
    raise SystemExit(
        f"{PACKAGE}: --policy.path {path} observes a {need}-value environment_state; "
        f"--env.env_state={env_state} gives {state_size}: {fix}"
    )


def make_env(
    n_envs: int = 1, use_async_envs: bool = False, cfg: RX150EnvConfig | None = None
) -> dict[str, dict[int, gym.vector.VectorEnv]]:
    """EnvHub-style entry point: ``{"rx150": {0: VectorEnv}}`` of ``n_envs`` envs."""
    config = cfg if cfg is not None else RX150EnvConfig()
    return config.create_envs(n_envs=n_envs, use_async_envs=use_async_envs)
