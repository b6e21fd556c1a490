"""Demonstration datasets in LeRobot's format (LeRobotDataset v3), written by LeRobot's own writer.

A dataset is one folder (LeRobot's ``root``) that ``lerobot.datasets.LeRobotDataset(repo_id,
root=...)`` opens offline. Its ``meta/info.json`` says ``robot_type: rx150`` and ``fps`` equal to
the env's control rate (50 Hz); each frame t holds the observation before step t and the action
of step t:

| feature | shape | names | unit |
|---|---|---|---|
| ``observation.state`` | 6 | waist, shoulder, elbow, wrist_angle, wrist_rotate, gripper | rad x 5, m (left finger position) |
| ``observation.environment_state`` | 10 (PickPlace), 3 (Reach) | object_x..z, object_qw..qz, target_x..z | m, - |
| ``action`` | 6 | waist ... gripper | servo targets: rad x 5, m (finger target) |
| ``observation.images.<camera>`` | H x W x 3 | one video stream per scene camera (``front``, ``side``), with ``cameras`` | uint8 |
| ``next.reward``, ``next.done``, ``next.success`` | 1 | the step's reward, end flag and ``info["is_success"]`` | - |

The action is the servo target the env commanded (``RX150Robot.action_to_ctrl`` of the
normalised action), the unit the real arm takes; ``action_from_targets`` maps it back to the
env's [-1, 1] action, and ``replay_episode`` replays a stored episode from its seed.

``meta/rx150.json`` records what LeRobot has no field for: the env id and keywords, each
episode's seed, success and final distance, the units, the rx150-env version and the
collection's status (``complete`` or ``partial``). Where the env ran with identified parameters
(``model_params``), they are copied to ``meta/params.yaml`` and the recorded keywords point there.

Nothing is lost or mixed: a dataset is written into a staging folder beside the target,
``<out>/rx150/.<stem>-<name>.partial``, and renamed into place only when complete; an existing
dataset is replaced only then, and only with ``overwrite``. An interrupted collection (Ctrl-C,
a crash) finalises the episodes it finished in the staging folder, which then loads as a
dataset (``rx150.json`` says ``partial``); the next collection refuses to start over it
unless ``overwrite``.

Needs LeRobot (``scripts/setup_lerobot.sh`` builds ``.venv-lerobot``; see docs/lerobot.md).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.grasp import plan_joints
from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import ConfigError, LoadError, RX150Error, check_choice, check_number
from rx150_env.policies.pick_place import quat_yaw
from rx150_env.rl.rollout import rollout
from rx150_env.yaml_io import json_safe, read_text, write_json

__all__ = [
    "JOINT_NAMES",
    "STATE_UNITS",
    "ROBOT_TYPE",
    "TASKS",
    "RX150_META",
    "CollectionInterrupted",
    "FrameSpec",
    "DatasetWriter",
    "task_text",
    "step_frame",
    "ENV_STATES",
    "collect_lerobot",
    "convert_minari",
    "load_lerobot",
    "read_rx150_meta",
    "episode_arrays",
    "action_from_targets",
    "env_state_size",
    "replay_episode",
    "require_lerobot",
]

#: The real arm's joint names, in the order of ``observation.state`` and ``action``.
JOINT_NAMES = ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate", "gripper")
STATE_UNITS = ("rad", "rad", "rad", "rad", "rad", "m")
ROBOT_TYPE = "rx150"
#: The task string of each task (``registration`` entry ``task``), as LeRobot stores it.
TASKS = {
    "pick_place": "Pick up the cube and place it at the target.",
    "reach": "Move the gripper to the target and hold it there.",
    "waypoints": "Follow the waypoint mission with the gripper.",
}
#: The environment-state blocks (from the env's observation layout), in this order.
_ENV_BLOCKS = {
    "object_pos": ("object_x", "object_y", "object_z"),
    "object_quat": ("object_qw", "object_qx", "object_qy", "object_qz"),
    "target_pos": ("target_x", "target_y", "target_z"),
}
#: What ``observation.environment_state`` holds: ``pose`` the blocks above; ``plan`` adds the
#: episode time and the joint-space goals of a top-down pick and place
#: (``arm.grasp.plan_joints``), so that a policy maps goals to servo targets instead of
#: learning the arm's inverse kinematics from demonstrations.
ENV_STATES = ("pose", "plan")
_PLAN_NAMES = (
    ("time",)
    + tuple(f"grasp_{j}" for j in ARM_JOINT_NAMES)
    + tuple(f"hold_{j}" for j in ARM_JOINT_NAMES)
)
RX150_META = "rx150.json"


def env_state_size(task: str, env_state: str = "pose") -> int:
    """Length of ``observation.environment_state`` for a task (``pick_place``, ``reach``)."""
    check_choice(env_state, "env_state", ENV_STATES)
    if task == "pick_place":
        return 10 + (len(_PLAN_NAMES) if env_state == "plan" else 0)
    if env_state == "plan":
        raise ConfigError(f"env_state 'plan' is for pick_place only; got task {task!r}")
    return 3


_META_FORMAT = "rx150-lerobot"
_MAX_META_BYTES = 64 * 1024 * 1024
_SHADOW_SIZE = 256  # small frames need no 4096-texel shadow map (its cost under software GL)


class CollectionInterrupted(RX150Error):
    """Ctrl-C during a collection: the finished episodes are kept as a partial dataset."""

    exit_code = 130


def require_lerobot(what: str = "a LeRobot dataset") -> Any:
    """Import LeRobot's dataset class, or say how to get it (it is not in the main venv).

    Args:
        what: What needs it, as the error names it (the CLI names its command or option).
    """
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError as exc:
        raise ConfigError(
            f"{what} needs LeRobot, which lives in its own environment (Python 3.12, "
            "lerobot 0.6.1): run `bash scripts/setup_lerobot.sh` and use "
            f".venv-lerobot/bin/rx150 (see docs/lerobot.md); import failed: {exc}"
        ) from None
    return LeRobotDataset


def task_text(env_id: str) -> str:
    """The task description LeRobot stores with every frame of ``env_id`` (``TASKS``)."""
    from rx150_env.registration import env_entry

    return TASKS[env_entry(env_id).task]


class FrameSpec:
    """How one env's observations become LeRobot features (layout, blocks, cameras).

    Args:
        env: An RX150 env in absolute action mode.
        cameras: Scene cameras to render as video streams (``("all",)``: every one).
        image_size: Square frame size in pixels.
        env_state: ``pose`` or ``plan`` (``ENV_STATES``): what
            ``observation.environment_state`` holds.
    """

    def __init__(
        self, env: gym.Env, cameras: tuple[str, ...], image_size: int, env_state: str = "pose"
    ) -> None:
        u = env.unwrapped
        self.env_state = check_choice(env_state, "env_state", ENV_STATES)
        if getattr(u.robot, "action_mode", "absolute") != "absolute":
            raise ConfigError(
                "action_mode must be 'absolute' for a LeRobot dataset (its action is the servo "
                f"target, rad and m); got {u.robot.action_mode!r}"
            )
        self.env = env
        self.robot = u.robot
        self.dict_obs = isinstance(env.observation_space, gym.spaces.Dict)
        self.layout = u.task.goal_layout if self.dict_obs else u.obs_layout
        present = set(self.layout.names) | ({"target_pos"} if self.dict_obs else set())
        self.env_blocks = [b for b in _ENV_BLOCKS if b in present]
        if self.env_state == "plan" and len(self.env_blocks) != len(_ENV_BLOCKS):
            raise ConfigError(
                "env_state 'plan' needs a cube and a target (RX150PickPlace-v0); this env "
                f"observes {self.env_blocks}"
            )
        model = u.model
        scene_cams = tuple(model.camera(i).name for i in range(model.ncam))
        if tuple(cameras) == ("all",):
            cameras = scene_cams
        for cam in cameras:
            if cam not in scene_cams:
                raise ConfigError(f"cameras: {cam!r} is not a scene camera; allowed {scene_cams}")
        self.cameras = tuple(cameras)
        self.image_size = image_size
        self._renderer: Any = None
        self.fps = int(round(1.0 / u.dt))

    def features(self) -> dict[str, dict[str, Any]]:
        """LeRobot's feature table of the dataset (names, shapes, dtypes)."""
        out: dict[str, dict[str, Any]] = {
            "observation.state": {"dtype": "float32", "shape": (6,), "names": list(JOINT_NAMES)},
        }
        if self.env_blocks:
            names = [n for b in self.env_blocks for n in _ENV_BLOCKS[b]]
            if self.env_state == "plan":
                names += _PLAN_NAMES
            out["observation.environment_state"] = {
                "dtype": "float32",
                "shape": (len(names),),
                "names": names,
            }
        for cam in self.cameras:
            out[f"observation.images.{cam}"] = {
                "dtype": "video",
                "shape": (self.image_size, self.image_size, 3),
                "names": ["height", "width", "channels"],
            }
        out["action"] = {"dtype": "float32", "shape": (6,), "names": list(JOINT_NAMES)}
        for key, dtype in (
            ("next.reward", "float32"),
            ("next.done", "bool"),
            ("next.success", "bool"),
        ):
            out[key] = {"dtype": dtype, "shape": (1,), "names": None}
        return out

    def _block(self, obs: Any, name: str) -> NDArray:
        if self.dict_obs:
            if name == "target_pos":
                return np.asarray(obs["desired_goal"], dtype=np.float32)
            return np.asarray(obs["observation"], dtype=np.float32)[self.layout[name]]
        return np.asarray(obs, dtype=np.float32)[self.layout[name]]

    def observation(
        self, obs: Any, render: bool = True, time: float | None = None
    ) -> dict[str, NDArray]:
        """The frame's observation features from an env observation (and the scene's cameras).

        Call it when ``obs`` arrives, before the next step: the cameras (and the ``plan``
        state's ``time``, the episode's simulated time unless given) show the env as it is now.
        """
        state = np.concatenate([self._block(obs, "joint_pos"), self._block(obs, "gripper_pos")])
        out = {"observation.state": state.astype(np.float32)}
        if self.env_blocks:
            blocks = [self._block(obs, b) for b in self.env_blocks]
            if self.env_state == "plan":
                blocks.append(self._plan(obs, time))
            out["observation.environment_state"] = np.concatenate(blocks).astype(np.float32)
        if render:
            for cam, image in self.render().items():
                out[f"observation.images.{cam}"] = image
        return out

    def _plan(self, obs: Any, time: float | None) -> NDArray:
        t = float(self.env.unwrapped.data.time) if time is None else float(time)
        obj = self._block(obs, "object_pos").astype(np.float64)
        yaw = quat_yaw(self._block(obs, "object_quat"))
        q = self._block(obs, "joint_pos").astype(np.float64)
        grasp, hold = plan_joints(obj, yaw, self._block(obs, "target_pos"), q)
        return np.concatenate([[t], grasp, hold])

    def render(self) -> dict[str, NDArray]:
        """One frame per camera of the scene as it is now."""
        if not self.cameras:
            return {}
        import mujoco

        u = self.env.unwrapped
        if self._renderer is None:  # created at the first frame: no GL context before
            u.model.vis.quality.shadowsize = _SHADOW_SIZE
            self._renderer = mujoco.Renderer(u.model, self.image_size, self.image_size)
        frames = {}
        for cam in self.cameras:
            self._renderer.update_scene(u.data, camera=cam)
            frames[cam] = self._renderer.render().copy()
        return frames

    def targets(self, action: NDArray) -> NDArray:
        """The servo targets (rad, m) the env commands for a normalised action."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        return self.robot.action_to_ctrl(a).astype(np.float32)

    def close(self) -> None:
        """Free the renderer (if a frame was rendered)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def action_from_targets(env: gym.Env, targets: NDArray) -> NDArray:
    """The env's [-1, 1] action that commands the servo targets ``targets`` (rad, m)."""
    return np.asarray(
        env.unwrapped.robot.ctrl_to_action(np.asarray(targets, np.float64)), np.float32
    )


def _is_lerobot_dataset(path: Path) -> bool:
    return (path / "meta" / "info.json").is_file() and (path / "meta" / RX150_META).is_file()


class DatasetWriter:
    """A dataset being written in its staging folder beside the target; renamed into place by
    ``commit``. Collection, Minari conversion and teleoperation all write through it::

        writer = DatasetWriter(out, env_id, env_kwargs, spec, name="teleop", source="...")
        with writer.collecting(total):          # Ctrl-C or a crash: a partial dataset
            writer.add_episode(frames, record)  # frames from ``step_frame``
        root = writer.commit()

    Args:
        out: Parent folder; the dataset lands in ``out/rx150/<stem>-<name>``.
        env_id: The registered id the episodes ran on.
        env_kwargs: Its ``gym.make`` keywords; identified parameters the env runs with
            (``model_params``) are copied to ``meta/params.yaml`` and the keywords point there.
        spec: The env's ``FrameSpec`` (features, fps, cameras).
        name: Part of the repo id: letters, digits and ``_``.
        source: What recorded the episodes, for ``meta/rx150.json``.
        overwrite: Replace an existing dataset (or an interrupted one) once this one is
            complete.
        stem: The repo id's first part; default the env's (``pickplace`` for
            ``RX150PickPlace-v0``).
        meta: More ``meta/rx150.json`` entries.

    Raises:
        ConfigError: a bad name or ``out``, or an existing dataset without ``overwrite``.
    """

    def __init__(
        self,
        out: str | Path,
        env_id: str,
        env_kwargs: dict[str, Any],
        spec: FrameSpec,
        *,
        name: str,
        source: str,
        overwrite: bool = False,
        stem: str | None = None,
        meta: dict[str, Any] | None = None,
    ) -> None:
        stem = env_id.removeprefix("RX150").split("-v")[0].lower() if stem is None else stem
        fps, features = spec.fps, spec.features()
        meta = {**_env_meta(env_id, env_kwargs, spec, source), **(meta or {})}
        self.task: str = meta["task"]
        if not (isinstance(name, str) and name.replace("_", "").isalnum()):
            raise ConfigError(f"name must be letters, digits and '_'; got {name!r}")
        root = Path(out).resolve()
        if root.exists() and not root.is_dir():
            raise ConfigError(f"out {str(root)!r} is a file, not a folder")
        self.repo_id = f"{ROBOT_TYPE}/{stem}-{name}"
        self.target = root / self.repo_id
        self.staging = self.target.with_name(f".{self.target.name}.partial")
        if self.staging.exists() and not overwrite:
            raise ConfigError(
                f"out: a partial collection of {self.repo_id} is in {str(self.staging)!r} (an "
                "interrupted run; it loads as a dataset); move it away or pass overwrite=True"
            )
        if self.target.exists() and (not self.target.is_dir() or any(self.target.iterdir())):
            if not _is_lerobot_dataset(self.target):
                raise ConfigError(
                    f"out: {str(self.target)!r} exists and is not an rx150 LeRobot dataset; "
                    "refusing to replace it"
                )
            if not overwrite:
                raise ConfigError(f"out: dataset {str(self.target)!r} exists; pass overwrite=True")
        LeRobotDataset = require_lerobot()
        if self.staging.exists():  # an interrupted collection's partial dataset, as asked
            shutil.rmtree(self.staging)
        self.staging.parent.mkdir(parents=True, exist_ok=True)
        self.dataset = LeRobotDataset.create(
            self.repo_id,
            fps,
            features,
            root=self.staging,
            robot_type=ROBOT_TYPE,
            use_videos=True,
            # Every finished episode's metadata reaches disk at once (an interruption keeps it).
            metadata_buffer_size=1,
        )
        self.meta = {
            "format": _META_FORMAT,
            "version": 1,
            **meta,
            "status": "partial",
            "episodes": [],
        }
        self.meta["env_kwargs"] = json_safe(_copy_params(spec.env, env_kwargs, self.staging))
        self._write_meta()

    def _write_meta(self) -> None:
        write_json(self.staging / "meta" / RX150_META, self.meta)

    def add_episode(self, frames: list[dict[str, Any]], record: dict[str, Any]) -> None:
        """Save one episode's frames; ``record`` (seed, length, success...) goes to the meta."""
        for frame in frames:
            self.dataset.add_frame(frame)
        self.dataset.save_episode(parallel_encoding=False)
        self.meta["episodes"].append(json_safe(record))
        self._write_meta()

    @property
    def done(self) -> int:
        """Episodes saved so far."""
        return len(self.meta["episodes"])

    def abort(self) -> None:
        """Keep the finished episodes as a loadable partial dataset (or nothing if none)."""
        with contextlib.suppress(Exception):
            if self.dataset.has_pending_frames():
                self.dataset.clear_episode_buffer()
        self.dataset.finalize()
        if not self.done:
            shutil.rmtree(self.staging, ignore_errors=True)

    def commit(self) -> Path:
        """Finalise the dataset and rename it into place (replacing an earlier one only now)."""
        self.dataset.finalize()
        self.meta["status"] = "complete"
        self._write_meta()
        old = None
        if self.target.exists():  # complete: only now is the earlier dataset replaced
            old = self.target.with_name(f".{self.target.name}.old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(self.target, old)
        os.replace(self.staging, self.target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return self.target

    @contextlib.contextmanager
    def collecting(self, total: int) -> Iterator[DatasetWriter]:
        """Around the episodes of a collection of ``total``: on Ctrl-C keep the finished
        episodes as a partial dataset and raise ``CollectionInterrupted``; on any other error
        keep them too and let the error through."""
        try:
            yield self
        except KeyboardInterrupt:
            self.abort()
            where = self.staging
            raise CollectionInterrupted(
                f"interrupted after {self.done} of {total} episodes; "
                + (
                    f"the finished ones are kept in {str(where)!r} (partial; "
                    f"LeRobotDataset({self.repo_id!r}, root=...) opens it)"
                    if self.done
                    else "no episode was finished, nothing was written"
                )
                + (f"; {str(self.target)!r} is unchanged" if self.target.exists() else "")
            ) from None
        except BaseException:
            with contextlib.suppress(Exception):  # the crash is what is reported, not this
                self.abort()
            raise


def _env_meta(
    env_id: str, env_kwargs: dict[str, Any], spec: FrameSpec, source: str
) -> dict[str, Any]:
    from rx150_env.version import __version__

    return {
        "env_id": env_id,
        "env_kwargs": json_safe(env_kwargs),
        "task": task_text(env_id),
        "fps": spec.fps,
        "joint_names": list(JOINT_NAMES),
        "state_units": list(STATE_UNITS),
        "action": "servo targets (rad x 5, gripper finger target m); "
        "rx150_env.demos.lerobot_dataset.action_from_targets maps them to the env's [-1, 1] action",
        "cameras": list(spec.cameras),
        "env_state": spec.env_state,
        "source": source,
        "rx150_env_version": __version__,
    }


def _copy_params(env: gym.Env, kwargs: dict[str, Any], staging: Path) -> dict[str, Any]:
    """Identified parameters the env ran with go to ``meta/params.yaml``; kwargs point there."""
    params = getattr(env.unwrapped.robot, "model_params", None)
    if params is None:
        return kwargs
    from rx150_env.sim.params import save_params

    save_params(staging / "meta" / "params.yaml", params)
    return {**kwargs, "model_params": "meta/params.yaml"}


def _make_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    if env_id not in gym.registry:
        raise ConfigError(f"env {env_id!r} is not registered; rx150 ids: see `rx150 info`")
    return gym.make(env_id, **env_kwargs)


def collect_lerobot(
    env_id: str,
    make_policy: Callable[[gym.Env], Any],
    episodes: int,
    out: str | Path,
    *,
    name: str = "scripted",
    seed: int = 0,
    cameras: tuple[str, ...] | list[str] = (),
    image_size: int = 96,
    env_kwargs: dict[str, Any] | None = None,
    overwrite: bool = False,
    env_state: str = "pose",
) -> Path:
    """Run ``episodes`` episodes of a policy and write them as a LeRobotDataset under ``out``.

    Args:
        env_id: A registered id (``RX150PickPlace-v0``...) in absolute action mode.
        make_policy: Builds the policy for the env (SB3-style ``predict(obs, deterministic)``
            and, optionally, ``reset()``).
        episodes: Number of episodes, 1 to 1,000,000; episode i uses seed ``seed + i``.
        out: Parent folder; the dataset lands in ``out/rx150/<stem>-<name>`` (its ``root``).
        name: Part of the repo id (``rx150/<stem>-<name>``): letters, digits, ``_``.
        seed: Seed of the first episode.
        cameras: Scene cameras to record as video streams (``front``, ``side``; ``("all",)``:
            every scene camera).
        image_size: Square frame size in pixels, 32 to 480.
        env_kwargs: Keywords for ``gym.make`` (``model_params`` is copied into the dataset).
        overwrite: Replace an existing dataset (or an interrupted one) once the new one is
            complete.
        env_state: ``pose`` or ``plan``: what ``observation.environment_state`` holds
            (``ENV_STATES``); recorded in ``meta/rx150.json``.

    Returns:
        The dataset's root folder.

    Raises:
        ConfigError: bad arguments, or the dataset exists and ``overwrite`` is False.
        CollectionInterrupted: on Ctrl-C, after finalising the finished episodes.
    """
    episodes = check_number(episodes, "episodes", 1, 1_000_000, integer=True)
    seed = check_number(seed, "seed", 0, 2**32 - episodes, integer=True)
    image_size = check_number(image_size, "image_size", 32, 480, integer=True)
    kwargs = dict(env_kwargs or {})
    env = _make_env(env_id, kwargs)
    spec = None
    try:
        spec = FrameSpec(env, tuple(cameras), image_size, env_state)
        writer = DatasetWriter(
            out,
            env_id,
            kwargs,
            spec,
            name=name,
            source=f"rx150 collect --policy {name}",
            overwrite=overwrite,
        )
        policy = make_policy(env)
        with writer.collecting(episodes):
            for i in range(episodes):
                frames, record = _run_episode(env, spec, policy, seed + i, writer.task)
                writer.add_episode(frames, record)
        return writer.commit()
    finally:
        if spec is not None:
            spec.close()
        env.close()


def step_frame(
    observed: dict[str, Any],
    spec: FrameSpec,
    action: Any,
    reward: float,
    done: bool,
    info: dict,
    task: str,
) -> dict[str, Any]:
    """One LeRobot frame: the observation a step acted on, its action as servo targets, and
    what came of it (``next.*``). Collection and teleoperation both write frames through it.

    ``observed`` is ``spec.observation(obs)`` taken when ``obs`` arrived, before the step: the
    cameras must show the scene the action was chosen from, not the one after it."""
    frame = dict(observed)
    frame.update(
        {
            "action": spec.targets(action),
            "next.reward": np.array([reward], np.float32),
            "next.done": np.array([done]),
            "next.success": np.array([bool(info.get("is_success", False))]),
            "task": task,
        }
    )
    return frame


def _run_episode(
    env: gym.Env, spec: FrameSpec, policy: Any, seed: int, task: str
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    frames: list[dict[str, Any]] = []
    observed: dict[str, Any] = {}
    info: dict[str, Any] = {}
    for step in rollout(env, policy, seed, action_dtype=np.float32):
        if step.index:
            frames.append(
                step_frame(observed, spec, step.action, step.reward, step.done, step.info, task)
            )
        if not step.done:
            observed = spec.observation(step.obs)
        info = step.info
    record = {
        "seed": seed,
        "length": len(frames),
        "success": bool(info.get("is_success", False)),
        "final_distance_m": float(info.get("distance", math.nan)),
    }
    return frames, record


def convert_minari(
    minari_path: str | Path,
    out: str | Path,
    *,
    name: str | None = None,
    cameras: tuple[str, ...] | list[str] = (),
    image_size: int = 96,
    overwrite: bool = False,
) -> Path:
    """Turn a Minari dataset written by ``rx150 collect`` into a LeRobotDataset.

    Each Minari episode becomes a LeRobot episode of the same length: its observations before
    each step, its normalised actions as servo targets, its rewards, end flags and
    ``is_success``. The env id and keywords come from the dataset's env spec. With
    ``cameras``, each episode is replayed from its seed (the env is deterministic) to render
    the scene's cameras; the replay must match the stored observations (checked).

    Args:
        minari_path: The Minari dataset's folder (``datasets/rx150/pickplace-scripted-v0``).
        out: Parent folder of the LeRobot dataset (``out/rx150/<stem>-<name>``).
        name: Part of the repo id; default the Minari dataset's (``scripted``).
        cameras, image_size, overwrite: as ``collect_lerobot``.

    Raises:
        ConfigError: not an rx150 Minari dataset, bad arguments, an existing target.
    """
    from rx150_env.demos.minari_datasets import load_collected

    image_size = check_number(image_size, "image_size", 32, 480, integer=True)
    try:
        source = load_collected(minari_path)
    except Exception as exc:  # minari's own errors name no field
        raise ConfigError(
            f"minari_path {str(minari_path)!r}: not a Minari dataset ({exc})"
        ) from None
    env_spec = source.spec.env_spec
    if env_spec is None or not str(env_spec.id).startswith("RX150"):
        raise ConfigError(
            f"minari_path {str(minari_path)!r}: not an rx150 dataset (env spec {env_spec})"
        )
    env_id = str(env_spec.id)
    kwargs = {
        k: v
        for k, v in (env_spec.kwargs or {}).items()
        if k not in ("render_mode", "width", "height")
    }
    stem_name = Path(minari_path).resolve().name.removesuffix("-v0")
    stem, _, default_name = stem_name.partition("-")
    env = _make_env(env_id, kwargs)
    spec = None
    try:
        spec = FrameSpec(env, tuple(cameras), image_size)
        writer = DatasetWriter(
            out,
            env_id,
            kwargs,
            spec,
            name=name or default_name or "minari",
            source=f"minari {source.spec.dataset_id}",
            overwrite=overwrite,
            stem=stem,
        )
        metas = list(source.storage.get_episode_metadata(range(source.total_episodes)))
        with writer.collecting(source.total_episodes):
            for ep, em in zip(source.iterate_episodes(), metas, strict=True):
                frames = _minari_frames(env, spec, ep, int(em["seed"]), writer.task)
                writer.add_episode(
                    frames,
                    {
                        "seed": int(em["seed"]),
                        "length": len(frames),
                        "success": bool(em["success"]),
                        "final_distance_m": float(em["final_distance_m"]),
                    },
                )
        return writer.commit()
    finally:
        if spec is not None:
            spec.close()
        env.close()


def _minari_frames(
    env: gym.Env, spec: FrameSpec, ep: Any, seed: int, task: str
) -> list[dict[str, Any]]:
    obs_all = ep.observations
    n = len(ep.actions)

    def obs_at(t: int) -> Any:
        if isinstance(obs_all, dict):
            return {k: v[t] for k, v in obs_all.items()}
        return obs_all[t]

    success = np.asarray(ep.infos["is_success"], dtype=bool)
    frames = []
    if spec.cameras:  # replay to render; the stored observations must be what the env gives
        env.reset(seed=seed)
    for t in range(n):
        frame = spec.observation(obs_at(t), render=False)
        if spec.cameras:
            live = spec.observation(env.unwrapped.current_observation(), render=False)
            if not np.allclose(live["observation.state"], frame["observation.state"], atol=1e-4):
                raise ConfigError(
                    f"minari episode with seed {seed}: replaying its actions does not reproduce "
                    f"its observations at step {t} (recorded with another model or version?)"
                )
            frame.update({f"observation.images.{c}": im for c, im in spec.render().items()})
            env.step(ep.actions[t])
        done = bool(ep.terminations[t] or ep.truncations[t])
        frame.update(
            {
                "action": spec.targets(ep.actions[t]),
                "next.reward": np.array([ep.rewards[t]], np.float32),
                "next.done": np.array([done]),
                "next.success": np.array([bool(success[t + 1])]),
                "task": task,
            }
        )
        frames.append(frame)
    return frames


def read_rx150_meta(root: str | Path) -> dict[str, Any]:
    """The dataset's ``meta/rx150.json`` (env id, keywords, episodes' seeds and success)."""
    path = Path(root) / "meta" / RX150_META
    try:
        meta = json.loads(read_text(path, "rx150 dataset metadata", _MAX_META_BYTES))
    except ValueError as exc:
        raise LoadError(f"{str(path)!r} is not valid JSON: {exc}") from None
    if not isinstance(meta, dict) or meta.get("format") != _META_FORMAT:
        raise LoadError(f"{str(path)!r}: format must be {_META_FORMAT!r}")
    return meta


def load_lerobot(root: str | Path, **kwargs: Any) -> Any:
    """Open a dataset written here with ``LeRobotDataset(repo_id, root=root)``, offline.

    ``kwargs`` go to ``LeRobotDataset`` (``video_backend``, ``episodes``...).
    """
    LeRobotDataset = require_lerobot()
    p = Path(root).resolve()
    if not _is_lerobot_dataset(p):
        raise ConfigError(f"root {str(p)!r} is not an rx150 LeRobot dataset (no meta/{RX150_META})")
    info = json.loads(read_text(p / "meta" / "info.json", "LeRobot info.json", _MAX_META_BYTES))
    repo_id = f"{ROBOT_TYPE}/{p.name}" if info.get("robot_type") == ROBOT_TYPE else p.name
    return LeRobotDataset(repo_id, root=p, **kwargs)


def episode_arrays(dataset: Any, episode: int) -> dict[str, NDArray]:
    """One episode's non-image columns as NumPy arrays (frames in order), read from parquet."""
    hf = dataset.hf_dataset.with_format("numpy")
    idx = np.flatnonzero(np.asarray(hf["episode_index"]) == episode)
    if idx.size == 0:
        raise ConfigError(f"episode must be one of the dataset's episodes; got {episode}")
    rows = hf.select(idx.tolist())
    keys = [
        k
        for k, f in dataset.meta.features.items()
        if f["dtype"] not in ("video", "image", "string")
    ]
    return {
        k: np.stack(rows[k]) if np.asarray(rows[k]).dtype == object else np.asarray(rows[k])
        for k in keys
    }


def replay_episode(root: str | Path, episode: int) -> dict[str, NDArray]:
    """Replay a stored episode's actions in the env from its seed.

    Returns the replay's ``observation.state`` (and ``environment_state``) per frame and its
    success flags, to compare with the stored columns.
    """
    p = Path(root)
    meta = read_rx150_meta(p)
    records = meta["episodes"]
    if not 0 <= episode < len(records):
        raise ConfigError(f"episode must be in [0, {len(records) - 1}]; got {episode}")
    kwargs = dict(meta["env_kwargs"])
    if (
        isinstance(kwargs.get("model_params"), str)
        and not Path(kwargs["model_params"]).is_absolute()
    ):
        kwargs["model_params"] = str(p / kwargs["model_params"])
    dataset = load_lerobot(p)
    stored = episode_arrays(dataset, episode)
    env = _make_env(meta["env_id"], kwargs)
    try:
        spec = FrameSpec(env, (), 32, str(meta.get("env_state", "pose")))
        obs, _ = env.reset(seed=int(records[episode]["seed"]))
        states, env_states, success = [], [], []
        for targets in stored["action"]:
            o = spec.observation(obs, render=False)
            states.append(o["observation.state"])
            if "observation.environment_state" in o:
                env_states.append(o["observation.environment_state"])
            obs, _, _, _, info = env.step(action_from_targets(env, targets))
            success.append(bool(info.get("is_success", False)))
    finally:
        env.close()
    out = {"observation.state": np.stack(states), "next.success": np.array(success)}
    if env_states:
        out["observation.environment_state"] = np.stack(env_states)
    return out
