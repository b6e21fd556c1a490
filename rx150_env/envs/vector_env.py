"""``RX150VectorEnv``: N worlds of one task in one process, stepped by ``mujoco.batch``.

A ``gymnasium.vector.VectorEnv`` whose physics runs on a thread pool and whose observation,
reward, termination and reset logic are the tasks' written over arrays
(``rx150_env.envs.tasks.batched``). For the same seeds and actions it returns what
``SyncVectorEnv`` over the single envs returns (``gymnasium.make_vec(id, N,
vectorization_mode="sync")``): observations, rewards, terminations, truncations and infos,
with Gymnasium's default next-step autoreset, the registered time limit, the episode scores
at the end of Waypoints episodes and ``info["physics_error"]`` in a world whose physics
diverged (the other worlds carry on undisturbed).

Every action mode runs, ``action_mode="cartesian"`` included (PickPlace): each world's
commanded end-effector pose moves through the single env's formulas over rows
(``rx150_env.envs.cartesian.BatchCartesianCommand``).

Domain randomisation (``randomize=``) runs per world: each world draws its episode's model
parameters, calibration offsets and observation noise from its own generator, as its single
env would, so the draws differ between worlds and ``info["randomization"]`` at each world's
reset is its single env's. Identified parameters (``model_params=``, a command delay
included) run in every world, and so does the servo profile (``servo_profile=``): each
world's arm targets reach its servos through its own time-based profile.

Made through ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point",
nthread=T, **env_kwargs)``, or directly (``RX150ReachVectorEnv(N)``).

``backend="warp"`` runs the physics on MuJoCo Warp instead (``WarpPhysics``: float32, on a
GPU or Warp's CPU device, ``device=``); everything above the physics (task formulas, resets,
randomisation, identified parameters, the servo profile, infos) is the same code. It equals
the ``mujoco`` backend to float32 accuracy (docs/warp.md states the tolerance), not bit for
bit. ``device_arrays=True`` returns observations, rewards, terminations and truncations as
torch tensors on the physics device (see ``RX150VectorEnv``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from rx150_env.arm.kinematics import NUM_ARM_JOINTS
from rx150_env.envs.batch_robot import BACKENDS, BatchRobot
from rx150_env.envs.env import RX150Env, observation_blocks
from rx150_env.envs.limits import PICK_PLACE_MAX_EPISODE_STEPS
from rx150_env.envs.robot import reset_actions, validate_actions
from rx150_env.envs.tasks.batched import make_batch_task
from rx150_env.envs.tasks.pick_place import RX150PickPlaceEnv
from rx150_env.envs.tasks.reach import RX150ReachEnv
from rx150_env.envs.tasks.waypoints import WAYPOINTS_MAX_EPISODE_STEPS, RX150WaypointsEnv
from rx150_env.envs.vector_info import InfoBuilder
from rx150_env.errors import ConfigError, check_choice, check_keys, check_number

__all__ = [
    "RX150VectorEnv",
    "RX150ReachVectorEnv",
    "RX150WaypointsVectorEnv",
    "RX150PickPlaceVectorEnv",
    "MAX_NUM_ENVS",
    "MAX_NUM_ENVS_WARP",
]

#: Most worlds one vector env accepts (memory: a Waypoints world logs its episode's joints).
MAX_NUM_ENVS = 16384
#: Most worlds with ``backend="warp"`` (a GPU holds them; a world's state is ~20 kB there).
MAX_NUM_ENVS_WARP = 65536


class RX150VectorEnv(VectorEnv):
    """N worlds of one RX150 task, batched.

    Args:
        make_single: The single env class (or factory) of the task; called once with
            ``env_kwargs`` to validate them and to supply the model, the action mapping and
            the task parameters.
        num_envs: Number of worlds, 1 to ``MAX_NUM_ENVS``.
        nthread: Physics threads, 1 to 1024; None (default) for the usable cores
            (``backend="mujoco"`` only).
        max_episode_steps: The registered time limit (``TimeLimit``'s), or None for none.
        backend: ``"mujoco"`` (default: ``mujoco.batch`` on a thread pool, bit for bit the
            single env) or ``"warp"`` (MuJoCo Warp, float32; needs the ``warp`` extra).
        device: Warp device for ``backend="warp"`` (``"cpu"``, ``"cuda:0"``; None: Warp's
            default, the first GPU where there is one).
        device_arrays: Return torch tensors on the physics device instead of NumPy arrays
            (observations, rewards, terminated, truncated; infos stay NumPy) and accept
            torch actions. On Warp's CPU device (and with ``backend="mujoco"``) the tensors
            share the NumPy buffers (no copy); on a GPU each is one host-to-device copy per
            step, as the task formulas run in NumPy. ``physics_state()`` gives the physics
            state itself as device tensors without a copy.
        **env_kwargs: The single env's keywords (task, robot, ``randomize``,
            ``model_params``, ``servo_profile``; ``render_mode`` is refused). The single
            env's model is the randomiser's scratch: after a reset it holds the last drawn
            world's parameters.

    Raises:
        ValueError: a bad ``num_envs``, ``nthread`` or ``max_episode_steps``, a keyword the
            single env refuses, or a task/option without a batched version.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        make_single: Callable[..., RX150Env],
        num_envs: int,
        *,
        nthread: int | None = None,
        max_episode_steps: int | None = None,
        backend: str = "mujoco",
        device: str | None = None,
        device_arrays: bool = False,
        **env_kwargs: Any,
    ) -> None:
        backend = check_choice(backend, "backend", BACKENDS)
        limit = MAX_NUM_ENVS if backend == "mujoco" else MAX_NUM_ENVS_WARP
        n = check_number(num_envs, "num_envs", 1, limit, integer=True)
        if not isinstance(device_arrays, bool):
            raise ConfigError(f"device_arrays must be True or False; got {device_arrays!r}")
        if max_episode_steps is not None:
            max_episode_steps = check_number(
                max_episode_steps, "max_episode_steps", 1, 10**9, integer=True
            )
        if env_kwargs.get("render_mode") is not None:
            raise ConfigError(
                "render_mode must be None for the batched env (render one world through "
                "render_data(i), or use vectorization_mode='sync'); got "
                f"{env_kwargs['render_mode']!r}"
            )
        single = make_single(**env_kwargs)
        self.single_env = single
        self.num_envs = n
        self.robot = BatchRobot(single.robot, n, nthread, backend, device)
        self.backend = backend
        self.device_arrays = device_arrays
        self._torch_device: Any = None
        if device_arrays:
            import torch  # optional: the train extra

            dev = getattr(self.robot.physics, "device", None)
            self._torch_device = torch.device("cpu" if dev is None or dev.is_cpu else str(dev))
        self.task = make_batch_task(single.task, self.robot)
        self.max_episode_steps = max_episode_steps
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = {**self.metadata, "render_fps": single.metadata["render_fps"]}
        self.render_mode = None
        self._rngs: list[np.random.Generator | None] = [None] * n
        # One float32 buffer, written block by block as RX150Env writes its observation:
        # [robot state | task blocks | robot command].
        self.obs_layout = single.obs_layout
        self._obs = np.zeros((n, self.obs_layout.size), dtype=np.float32)
        self._obs_state, self._obs_task, self._obs_command = observation_blocks(
            self._obs, single.robot, single.task
        )
        self._goal_keys = None
        if isinstance(self.single_observation_space, spaces.Dict):  # goal-conditioned tasks
            names = single.task.goal_layout.names
            self._goal_keys = (self.obs_layout.indices(names), self.obs_layout["target_pos"])
        self._options: dict[str, Any] = {}
        self._action = np.zeros((n, self.robot.num_actions))
        self._prev_action = np.zeros((n, self.robot.num_actions))
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._was_reset = False

    @property
    def nthread(self) -> int:
        """Threads of the physics pool."""
        return self.robot.physics.nthread

    @property
    def dt(self) -> float:
        """Control period (s)."""
        return self.robot.dt

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            first = check_number(seed, "seed", 0, integer=True)
            return [first + i for i in range(n)]
        if not isinstance(seed, (list, tuple, np.ndarray)) or len(seed) != n:
            raise ConfigError(f"seed must be None, an int or a list of {n} seeds; got {seed!r}")
        # The project's one validator: no bools, floats, strings or negative seeds.
        return [
            None if s is None else check_number(s, f"seed[{i}]", 0, integer=True)
            for i, s in enumerate(seed)
        ]

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset every world (or those of ``options["reset_mask"]``); seeds as
        ``SyncVectorEnv``: an int seeds world i with ``seed + i``, a list one each. Other
        ``options`` are the task's reset options, the same for every world."""
        seeds = self._seeds(seed)
        ids = self._all
        if options is None:
            options = {}
        elif not isinstance(options, dict):
            raise ConfigError(f"reset options must be None or a dict; got {options!r}")
        options = dict(options)
        if "reset_mask" in options:
            mask = options["reset_mask"]
            if (
                not (
                    isinstance(mask, np.ndarray)
                    and mask.dtype == np.bool_
                    and mask.shape == (self.num_envs,)
                )
                or not mask.any()
            ):
                raise ConfigError(
                    f"options['reset_mask'] must be a bool array of shape ({self.num_envs},) "
                    "with at least one True"
                )
            ids = np.flatnonzero(options.pop("reset_mask"))
        # Every world gets the same options, as SyncVectorEnv passes them to every env; they
        # hold for the episodes this reset starts (autoresets draw without them, as there).
        check_keys(options, self.single_env.task.reset_options, "reset options")
        self._options = options
        for i in ids.tolist():
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
        info = InfoBuilder(self.num_envs)
        info.add_dicts(ids, self._reset_worlds(ids))
        self._options = {}
        self._autoreset[ids] = False
        self._was_reset = True
        # A masked reset observes (draws noise for) only the reset worlds, as SyncVectorEnv.
        obs = self._observation(None if ids is self._all else ids)
        return self._out(obs), info.build()

    def _observation(self, ids: NDArray[np.intp] | None = None) -> Any:
        # Only the worlds ``ids`` (None: all) draw observation noise; the rows of the others
        # are rewritten unchanged.
        self.robot.observe_state(self._obs_state, ids)
        self.task.observe(self._obs_task)
        self.robot.observe_command(self._obs_command, self._action)
        if self._goal_keys is None:
            return self._obs.copy()
        keep, goal = self._goal_keys
        return {
            "observation": self._obs[:, keep],
            "achieved_goal": self.task.achieved_goal(self._obs_task),
            "desired_goal": self._obs[:, goal].copy(),
        }

    def _reset_worlds(
        self, ids: NDArray[np.intp], starts: list[int | None] | None = None
    ) -> list[dict[str, Any]]:
        """New episodes in the worlds ``ids``, each drawn from its own generator, or, where
        ``starts`` holds a seed, from a generator of that seed alone (see ``reset_now``)."""
        nq, nu = self.robot.qpos.shape[1], self.robot.ctrl.shape[1]
        qpos, ctrl = np.empty((len(ids), nq)), np.empty((len(ids), nu))
        infos = []
        randomized = self.robot.randomizer is not None
        for row, world in enumerate(ids.tolist()):
            randomize = partial(self.robot.randomize_world, world) if randomized else None
            start = None if starts is None else starts[row]
            rng = self._rngs[world] if start is None else seeding.np_random(start)[0]
            qpos[row], ctrl[row], info = self.task.reset_world(world, rng, self._options, randomize)
            infos.append(info)
        self.robot.reset(ids, qpos, ctrl)
        qvel = self.task.reset_velocities(ids)
        if qvel is not None:  # reference state initialisation: the arm starts moving
            self.robot.qvel[ids, :NUM_ARM_JOINTS] = qvel
        self.task.after_reset(ids)
        self._action[ids] = reset_actions(self.robot, ctrl)  # as RX150Env.reset
        self._prev_action[ids] = self._action[ids]
        self._elapsed[ids] = 0
        return infos

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Step every world; worlds whose episode ended on the previous step reset instead
        (reward 0, not terminated, not truncated, the reset info)."""
        if not self._was_reset:
            raise ConfigError("call reset() before step()")
        if self._torch_device is not None and hasattr(actions, "detach"):
            actions = actions.detach().cpu().numpy()  # a torch tensor (one copy from a GPU)
        a = validate_actions(actions, self.num_envs, self.robot.action_names)
        n = self.num_envs
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        info = InfoBuilder(n)
        auto = self._autoreset
        if auto.any():
            reset_ids = np.flatnonzero(auto)
            step_ids = np.flatnonzero(~auto)
            info.add_dicts(reset_ids, self._reset_worlds(reset_ids))
            sel: NDArray[np.intp] | None = step_ids
        else:
            step_ids, sel = self._all, None
        if step_ids.size:
            self._step_worlds(a, step_ids, sel, rewards, terminated, truncated, info)
        self._autoreset = terminated | truncated
        obs = self._observation()
        if self._torch_device is None:
            return obs, rewards, terminated, truncated, info.build()
        out = self._out
        return out(obs), out(rewards), out(terminated), out(truncated), info.build()

    def _out(self, x: Any) -> Any:
        """``x`` as handed to the caller: NumPy, or with ``device_arrays`` torch tensors on
        the physics device (``torch.from_numpy``: the same buffer on the CPU)."""
        if self._torch_device is None:
            return x
        import torch

        if isinstance(x, dict):
            return {k: self._out(v) for k, v in x.items()}
        t = torch.from_numpy(x)
        return t if self._torch_device.type == "cpu" else t.to(self._torch_device)

    def physics_state(self) -> dict[str, Any]:
        """The physics state as torch tensors without copies (``backend="warp"``: the MuJoCo
        Warp device arrays through ``warp.to_torch``, float32; ``"mujoco"``: the live float64
        host arrays): ``qpos``, ``qvel``, ``ctrl`` (and ``xpos``, ``sensordata`` on warp)."""
        import torch

        physics = self.robot.physics
        if self.backend == "mujoco":
            return {k: torch.from_numpy(getattr(physics, k)) for k in ("qpos", "qvel", "ctrl")}
        return physics.device_tensors()

    def _step_worlds(
        self,
        a: NDArray,
        ids: NDArray[np.intp],
        sel: NDArray[np.intp] | None,
        rewards: NDArray,
        terminated: NDArray,
        truncated: NDArray,
        info: InfoBuilder,
    ) -> None:
        robot = self.robot
        if sel is None:
            a_ids = a
            np.copyto(self._prev_action, self._action)
            np.copyto(self._action, a)
        else:
            a_ids = a[ids]
            self._prev_action[ids] = self._action[ids]
            self._action[ids] = a_ids
        ok = robot.step(robot.action_to_ctrl(a_ids, sel), sel)
        if ok.all():
            good = ids
        else:
            good, bad = ids[ok], ids[~ok]
            messages = [robot.divergence_message(int(w)) for w in bad]
            robot.recover(bad)
            terminated[bad] = True
            rewards[bad], columns = self.task.on_failure(bad)
            info.add_columns(bad, {"physics_error": messages, **columns})
        if good.size:
            r, te, tr, columns, ends = self.task.evaluate(
                good, self._action[good], self._prev_action[good]
            )
            rewards[good], terminated[good], truncated[good] = r, te, tr
            finals = columns.pop("__final__", None)
            info.add_columns(good, columns)
            if finals is not None:
                info.add_dicts(good[ends], finals)
        self._elapsed[ids] += 1
        if self.max_episode_steps is not None:
            truncated[ids] |= self._elapsed[ids] >= self.max_episode_steps

    def reset_now(
        self, ids: NDArray[np.intp], starts: Sequence[int | None] | None = None
    ) -> tuple[Any, list[dict[str, Any]]]:
        """Start the next episode in the worlds ``ids`` at once, without a step (the
        same-step autoreset Stable-Baselines3 expects): their new observations (n, obs) and
        reset infos, one dict each. Each world draws from its own generator, as an
        autoreset would, except where ``starts`` (one entry per world of ``ids``) holds a seed:
        that episode starts as ``reset(seed=...)`` with it would (the same cube, target and
        pose), and the world's own generator is left where it was, so replaying chosen
        starts (a training curriculum) does not shift the world's later episodes."""
        ids = np.asarray(ids, dtype=np.intp)
        if starts is not None:
            if len(starts) != len(ids):
                raise ConfigError(
                    f"starts must hold one seed or None per world of ids ({len(ids)}); "
                    f"got {len(starts)}"
                )
            starts = [
                None if s is None else check_number(s, f"starts[{i}]", 0, integer=True)
                for i, s in enumerate(starts)
            ]
        infos = self._reset_worlds(ids, starts)
        self._autoreset[ids] = False
        obs = self._observation(ids)
        if isinstance(obs, dict):
            return self._out({k: v[ids] for k, v in obs.items()}), infos
        return self._out(obs[ids]), infos

    def render_data(self, world: int = 0) -> Any:
        """World ``world`` as an ``MjData`` (kinematics computed), e.g. to render it."""
        check_number(world, "world", 0, self.num_envs - 1, integer=True)
        return self.robot.render_data(world)

    def close(self, **kwargs: Any) -> None:
        self.single_env.close()


class RX150ReachVectorEnv(RX150VectorEnv):
    """``RX150Reach-v0`` over ``num_envs`` batched worlds (keywords: ``RX150ReachEnv``'s,
    plus ``nthread``)."""

    def __init__(
        self,
        num_envs: int = 1,
        *,
        nthread: int | None = None,
        max_episode_steps: int | None = 100,
        **env_kwargs: Any,
    ) -> None:
        super().__init__(
            RX150ReachEnv,
            num_envs,
            nthread=nthread,
            max_episode_steps=max_episode_steps,
            **env_kwargs,
        )


class RX150WaypointsVectorEnv(RX150VectorEnv):
    """``RX150Waypoints-v0`` over ``num_envs`` batched worlds (keywords:
    ``RX150WaypointsEnv``'s, plus ``nthread``)."""

    def __init__(
        self,
        num_envs: int = 1,
        *,
        nthread: int | None = None,
        max_episode_steps: int | None = WAYPOINTS_MAX_EPISODE_STEPS,
        **env_kwargs: Any,
    ) -> None:
        super().__init__(
            RX150WaypointsEnv,
            num_envs,
            nthread=nthread,
            max_episode_steps=max_episode_steps,
            **env_kwargs,
        )


class RX150PickPlaceVectorEnv(RX150VectorEnv):
    """``RX150PickPlace-v0`` over ``num_envs`` batched worlds, contacts included (keywords:
    ``RX150PickPlaceEnv``'s, plus ``nthread``)."""

    def __init__(
        self,
        num_envs: int = 1,
        *,
        nthread: int | None = None,
        max_episode_steps: int | None = PICK_PLACE_MAX_EPISODE_STEPS,
        **env_kwargs: Any,
    ) -> None:
        super().__init__(
            RX150PickPlaceEnv,
            num_envs,
            nthread=nthread,
            max_episode_steps=max_episode_steps,
            **env_kwargs,
        )
