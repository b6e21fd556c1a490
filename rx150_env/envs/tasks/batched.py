"""The tasks over N worlds: per-world bookkeeping around the single tasks' formulas.

Each batch task wraps the single task object of the same keywords (``ReachTask``,
``WaypointsTask``, ``PickPlaceTask``) and takes every parameter from its public attributes, so
the two can never disagree on a weight or a threshold. The formulas (rewards, their terms,
success, termination, distances) are written once in each task's module as functions of
arrays and an ``Ops`` namespace (``reach_reward``, ``waypoints_reward_terms``,
``tracking_terminated``, ``pick_place.distance_reward``, ``base.goal_distance``): the single
env calls them with ``SCALAR`` on floats, the batch here with ``ROWS`` on (N,) columns, and
both get the same float64 results bit for bit (the one exception: NumPy's ``exp`` and
``math.exp`` differ in the last bit now and then, so Waypoints' precision term and reward
agree to about 1e-16). What stays here is what only a batch has: per-world plan slots, the
gather of each world's reference row, and the episode-end columns. Resets reuse the single
task's ``reset`` world by world (each world draws from its own random stream, so the draws
are the single env's, in its order).

Infos are columns: ``{key: (values, mask)}`` over the worlds of a call, assembled into
Gymnasium's vector-info dicts by ``RX150VectorEnv``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.kinematics import NUM_ARM_JOINTS
from rx150_env.envs.batch_robot import BatchRobot
from rx150_env.envs.env import draw_episode
from rx150_env.envs.robot import RX150Robot
from rx150_env.envs.tasks.base import ROWS, goal_distance
from rx150_env.envs.tasks.pick_place import (
    PICK_PLACE_TASK_LAYOUT,
    PickPlaceTask,
    distance_reward,
    write_pick_place_blocks,
)
from rx150_env.envs.tasks.reach import ReachTask, reach_reward, write_reach_blocks
from rx150_env.envs.tasks.waypoints import (
    LIMIT_MARGIN,
    WaypointsTask,
    episode_end_info,
    limit_penetration,
    tracking_distance,
    tracking_terminated,
    waypoints_reward_terms,
    write_waypoints_blocks,
)

__all__ = [
    "BatchTask",
    "BatchReachTask",
    "BatchWaypointsTask",
    "BatchPickPlaceTask",
    "make_batch_task",
]

#: An info column: the values for the worlds of a call (an array, or a list of objects).
Column = Any


class BatchTask:
    """Common part: the single task, its robot, and per-world bookkeeping."""

    def __init__(self, task: Any, robot: BatchRobot) -> None:
        self.task = task
        self.robot = robot
        self.num_worlds = robot.num_worlds

    def reset_world(
        self,
        world: int,
        rng: np.random.Generator,
        options: dict[str, Any],
        randomize: Callable[[np.random.Generator], dict[str, Any]] | None = None,
    ) -> tuple[NDArray, NDArray, dict[str, Any]]:
        """Draw world ``world``'s new episode with its generator (and the reset ``options``,
        already checked), in the single env's order (``draw_episode``; ``randomize`` draws
        the world's randomisation): ``(qpos, ctrl, reset info)``."""
        single: RX150Robot = self.robot.single
        qpos, ctrl, drawn = draw_episode(self.task, single, rng, dict(options), randomize)
        # The single env's reset info reads the end effector of the reset state from qpos.
        single.data.qpos[:] = qpos
        info = self.task.reset_info(single)
        if drawn is not None:
            info["randomization"] = drawn
        self._store_world(world)
        return qpos, ctrl, info

    def _store_world(self, world: int) -> None:
        """Copy what the single task drew at its reset into world ``world``'s slots."""
        raise NotImplementedError

    def after_reset(self, ids: NDArray[np.intp]) -> None:  # noqa: B027 (optional hook)
        """Called after the worlds ``ids`` were reset (markers, say); default: nothing."""

    def observe(self, out: NDArray[np.float32]) -> None:
        """Write every world's ``obs_layout`` blocks into ``out`` (N, task block size)."""
        raise NotImplementedError

    def reset_velocities(self, ids: NDArray[np.intp]) -> NDArray | None:
        """Joint velocities (n, 5) the reset worlds ``ids`` start with, or None (at rest)."""
        return None

    def evaluate(
        self, ids: NDArray[np.intp], actions: NDArray, prev_actions: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, dict[str, Column], NDArray[np.intp]]:
        """Reward, terminated, truncated and info columns for the worlds ``ids`` just
        stepped (``actions``, ``prev_actions``: their (n, 6) rows). The last item lists the
        positions (into ``ids``) whose episode-end infos are in the ``"__final__"`` column."""
        raise NotImplementedError

    def on_failure(self, ids: NDArray[np.intp]) -> tuple[NDArray, dict[str, Column]]:
        """Reward and info columns for worlds whose physics diverged (``Task.on_failure``)."""
        reward, single = self.task.on_failure(self.robot.single)
        return np.full(len(ids), reward), {k: [v] * len(ids) for k, v in single.items()}

    def achieved_goal(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Goal observations: each world's ``achieved_goal`` (N, 3), given the task blocks of
        the float32 observation ``obs`` (N, task block size), as the single task's
        ``format_observation`` returns it."""
        raise NotImplementedError(f"{type(self.task).__name__} has no goal observations")


class BatchReachTask(BatchTask):
    """``ReachTask`` over N worlds."""

    def __init__(self, task: ReachTask, robot: BatchRobot) -> None:
        super().__init__(task, robot)
        self.target = np.zeros((self.num_worlds, 3))
        self.target32 = np.zeros((self.num_worlds, 3), dtype=np.float32)
        self.azimuth = np.zeros(self.num_worlds) if task.target_azimuth else None
        self.q_target = np.zeros((self.num_worlds, NUM_ARM_JOINTS)) if task.target_joint else None
        self.relative = robot.action_mode == "relative"

    def _store_world(self, world: int) -> None:
        self.target[world] = self.task.target
        self.target32[world] = self.task.target32
        if self.azimuth is not None:
            self.azimuth[world] = self.task.azimuth  # the single task's math.atan2, bit for bit
        if self.q_target is not None:
            self.q_target[world] = self.task.q_target
        if self.relative:
            self.robot.relative_base[world] = self.robot.single.relative_base

    def observe(self, out: NDArray[np.float32]) -> None:
        r = self.robot
        write_reach_blocks(
            self.task, out, self.target, r.ee_sensed, self.azimuth, self.q_target, r.q_sensed
        )

    def achieved_goal(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        # The true end effector, as ReachTask (the ee_pos block is the sensed one).
        return self.robot.ee.astype(np.float32)

    def on_failure(self, ids: NDArray[np.intp]) -> tuple[NDArray, dict[str, Column]]:
        # As ReachTask.on_failure: the recovered state's distance, world by world with the
        # single env's float64 operations (diverged worlds are rare: a loop is fine).
        reward, columns = super().on_failure(ids)
        columns["distance"] = [
            float(np.linalg.norm(self.robot.ee[w] - self.target[w])) for w in ids
        ]
        return reward, columns

    def evaluate(
        self, ids: NDArray[np.intp], actions: NDArray, prev_actions: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, dict[str, Column], NDArray[np.intp]]:
        ee = self.robot.ee[ids].astype(np.float32)
        dist = goal_distance(ee, self.target32[ids])
        reward, info = reach_reward(self.task, dist, actions - prev_actions, ROWS)
        no = np.zeros(len(ids), dtype=bool)
        return reward, no, no.copy(), info, np.zeros(0, dtype=np.intp)


class BatchWaypointsTask(BatchTask):
    """``WaypointsTask`` over N worlds: one shared plan for a fixed mission, one plan per
    world for ``mission="random"``."""

    def __init__(self, task: WaypointsTask, robot: BatchRobot) -> None:
        super().__init__(task, robot)
        n = self.num_worlds
        self.random = task.random_missions
        self._lookahead = np.array(task.lookahead_steps)
        self._extra = int(self._lookahead.max())
        # Plan slots: slot 0 shared by every world (fixed mission), or slot i for world i.
        slots = n if self.random else 1
        self.plan_of = np.arange(n) if self.random else np.zeros(n, dtype=np.intp)
        self.joints = task.needs_joint_plan
        self.relative = robot.action_mode == "relative"
        self._alloc(slots, task.num_steps, task.mission.num_waypoints)
        self.missions: list[Any] = [task.mission] * slots
        if not self.random:
            self._write_plan(0)
        self.k = np.zeros(n, dtype=np.intp)
        self.k0 = np.zeros(n, dtype=np.intp)
        self._qvel0 = np.zeros((n, NUM_ARM_JOINTS))
        self._moving = np.zeros(n, dtype=bool)
        self.joint_log = np.zeros((n, self._length, NUM_ARM_JOINTS))
        lo, hi = robot.single.joint_low, robot.single.joint_high
        self._margin_low = lo + LIMIT_MARGIN
        self._margin_high = hi - LIMIT_MARGIN

    def _alloc(self, slots: int, num_steps: int, num_wp: int) -> None:
        self._length = num_steps + 1  # rows of a plan: steps 0..num_steps
        rows = self._length + self._extra
        self.ref_pos = np.zeros((slots, rows, 3))
        self.ref_vel = np.zeros((slots, rows, 3))
        self.wp = np.zeros((slots, num_wp, 3))
        self.wp_times = np.full((slots, num_wp), np.inf)
        self.wp_step = np.full((slots, num_wp), -1, dtype=np.intp)
        self.num_wp = np.zeros(slots, dtype=np.intp)
        self.num_steps = np.zeros(slots, dtype=np.intp)
        self.duration = np.ones(slots)
        if self.joints:
            self.q_ref = np.zeros((slots, rows, NUM_ARM_JOINTS))
            self.qd_ref = np.zeros((slots, rows, NUM_ARM_JOINTS))

    def _grow(self, num_steps: int, num_wp: int) -> None:
        """Make room for a longer plan (random missions differ in length)."""
        old = (self.ref_pos, self.ref_vel, self.wp, self.wp_times, self.wp_step)
        if self.joints:
            old = (*old, self.q_ref, self.qd_ref)
        old_meta = (self.num_wp, self.num_steps, self.duration, self.joint_log)
        slots = self.ref_pos.shape[0]
        self._alloc(slots, max(num_steps, self._length - 1), max(num_wp, self.wp.shape[1]))
        arrays = (self.ref_pos, self.ref_vel, self.wp, self.wp_times, self.wp_step)
        if self.joints:
            arrays = (*arrays, self.q_ref, self.qd_ref)
        for new, prev in zip(arrays, old, strict=True):
            new[:, : prev.shape[1]] = prev
        self.num_wp, self.num_steps, self.duration = old_meta[0], old_meta[1], old_meta[2]
        log = np.zeros((self.num_worlds, self._length, NUM_ARM_JOINTS))
        log[:, : old_meta[3].shape[1]] = old_meta[3]
        self.joint_log = log

    def _write_plan(self, slot: int) -> None:
        t = self.task
        m = t.mission
        if t.num_steps + 1 > self._length or m.num_waypoints > self.wp.shape[1]:
            self._grow(t.num_steps, m.num_waypoints)
        rows = t.num_steps + 1 + self._extra
        self.ref_pos[slot, :rows] = t.ref_pos
        self.ref_vel[slot, :rows] = t.ref_vel
        if self.joints:
            self.q_ref[slot, :rows] = t.q_ref
            self.qd_ref[slot, :rows] = t.qd_ref
        w = m.num_waypoints
        self.wp[slot, :w] = m.waypoints
        self.wp_times[slot] = np.inf
        self.wp_times[slot, :w] = m.times
        self.wp_step[slot] = -1
        self.wp_step[slot, :w] = t.wp_step
        self.num_wp[slot] = w
        self.num_steps[slot] = t.num_steps
        self.duration[slot] = m.duration
        self.missions[slot] = m

    def _store_world(self, world: int) -> None:
        if self.random:
            self._write_plan(world)
        t = self.task
        self.k[world] = t.k
        self.k0[world] = t.k
        self.joint_log[world, t.k] = t.joint_log[t.k]
        self._moving[world] = t.reset_qvel is not None
        if t.reset_qvel is not None:
            self._qvel0[world] = t.reset_qvel
        if self.relative:
            self.robot.relative_base[world] = self.robot.single.relative_base

    def reset_velocities(self, ids: NDArray[np.intp]) -> NDArray | None:
        if not self._moving[ids].any():
            return None
        return np.where(self._moving[ids, None], self._qvel0[ids], 0.0)

    def observe(self, out: NDArray[np.float32]) -> None:
        # Each world's rows of the single task's per-step tables, gathered from its plan
        # (the tables themselves, five points per step, would cost every random-mission
        # world five times its plan's memory).
        slot = self.plan_of
        k = np.minimum(self.k, self.num_steps[slot])
        ref = self.ref_pos[slot, k]
        ref_abs = np.concatenate([ref, self.ref_vel[slot, k]], axis=1)
        look = self._lookahead
        # Next waypoint: the first whose time is after t (searchsorted, side="right"), capped.
        t_k = k * self.task.dt
        nxt = np.minimum((self.wp_times[slot] <= t_k[:, None]).sum(axis=1), self.num_wp[slot] - 1)
        points = np.concatenate(
            [ref, *(self.ref_pos[slot, k + s] for s in look), self.wp[slot, nxt]], axis=1
        )
        joint = None
        if self.task.joint_reference:
            q_ref = self.q_ref
            q_look = np.stack([q_ref[slot, k + s] for s in look], axis=1)
            qr = q_ref[slot, k]
            joint = (qr, self.qd_ref[slot, k], q_ref[slot, k + 1], q_look, self.robot.q_sensed)
        # Relative to what is sensed, as WaypointsTask.
        ee5 = np.tile(self.robot.ee_sensed, 5)
        write_waypoints_blocks(out, ref_abs, points, t_k / self.duration[slot], ee5, joint)

    def evaluate(
        self, ids: NDArray[np.intp], actions: NDArray, prev_actions: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, dict[str, Column], NDArray[np.intp]]:
        t = self.task
        r = self.robot
        slot = self.plan_of[ids]
        if (self.k[ids] >= self.num_steps[slot]).any():
            raise RuntimeError("the mission is over (the episode was truncated): call reset()")
        self.k[ids] += 1
        k = self.k[ids]
        q = r.qpos[ids, :NUM_ARM_JOINTS]
        self.joint_log[ids, k] = q
        ee = r.ee[ids]
        dist = tracking_distance(ee, self.ref_pos[slot, k], ROWS)
        into_margin = limit_penetration(q, self._margin_low, self._margin_high, ROWS)
        waypoint = np.zeros(len(ids))
        hit_step = self.wp_step[slot] == k[:, None]  # (n, W)
        if hit_step.any():
            wd = self.wp[slot] - ee[:, None, :]
            near = np.sqrt((wd * wd).sum(axis=2)) <= t.waypoint_tolerance
            for j in range(hit_step.shape[1]):
                waypoint = waypoint + np.where(hit_step[:, j] & near[:, j], t.w_waypoint, 0.0)
        terms = waypoints_reward_terms(t, dist, actions - prev_actions, into_margin, waypoint, ROWS)
        reward = sum(terms.values())
        terminated = tracking_terminated(t, dist)
        truncated = (k >= self.num_steps[slot]) & ~terminated
        info: dict[str, Column] = {"tracking_error": dist, "time": k * t.dt, **terms}
        if t.termination_penalty > 0.0 and terminated.any():
            reward = reward - t.termination_penalty * terminated
        if self.relative:
            rows = self.q_ref.shape[1]
            self.robot.relative_base[ids, :NUM_ARM_JOINTS] = self.q_ref[
                slot, np.minimum(k + 1, rows - 1)
            ]
        ends = np.flatnonzero(truncated | terminated)
        if ends.size:
            info["__final__"] = [
                self._final(int(ids[e]), int(k[e]), bool(terminated[e])) for e in ends
            ]
        return reward, terminated, truncated, info, ends

    def _final(self, world: int, k: int, terminated: bool) -> dict[str, Any]:
        """The single task's episode-end info (early termination, RSI start, or a score)."""
        mission = self.missions[self.plan_of[world]]
        started_along = bool(self.k0[world] > 0)
        info, _ = episode_end_info(
            self.task, terminated, started_along, k, self.joint_log[world], mission
        )
        return info


class BatchPickPlaceTask(BatchTask):
    """``PickPlaceTask`` over N worlds: the cube, its target and the distance reward, with
    the single task's formulas (``goal_distance``, ``distance_reward``) over rows."""

    def __init__(self, task: PickPlaceTask, robot: BatchRobot) -> None:
        super().__init__(task, robot)
        self.target = np.zeros((self.num_worlds, 3))
        self.target32 = np.zeros((self.num_worlds, 3), dtype=np.float32)
        self._qadr, self._vadr = task.object_qpos_adr, task.object_dof_adr
        self._mocap = task.target_mocap
        self._object = PICK_PLACE_TASK_LAYOUT["object_pos"]

    def _store_world(self, world: int) -> None:
        self.target[world] = self.task.target
        self.target32[world] = self.task.target32

    def after_reset(self, ids: NDArray[np.intp]) -> None:
        """Move each reset world's target marker (rendering), as ``reset_info`` does."""
        mocap = self.robot.physics.mocap_pos
        if mocap is not None:
            mocap[ids, self._mocap] = self.target[ids]

    def observe(self, out: NDArray[np.float32]) -> None:
        r = self.robot
        write_pick_place_blocks(out, r.qpos, r.qvel, self._qadr, self._vadr, r.ee, self.target)

    def achieved_goal(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        return obs[:, self._object].copy()

    def on_failure(self, ids: NDArray[np.intp]) -> tuple[NDArray, dict[str, Column]]:
        reward, columns = super().on_failure(ids)
        self.after_reset(ids)  # the recovery reset the marker (PickPlaceTask.on_failure)
        return reward, columns

    def evaluate(
        self, ids: NDArray[np.intp], actions: NDArray, prev_actions: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, dict[str, Column], NDArray[np.intp]]:
        t = self.task
        a = self._qadr
        obj32 = self.robot.qpos[ids, a : a + 3].astype(np.float32)
        dist = goal_distance(obj32, self.target32[ids])
        reward = distance_reward(dist, t.reward_type, t.distance_threshold)
        info = {"distance": dist, "is_success": dist < t.distance_threshold}
        no = np.zeros(len(ids), dtype=bool)
        return reward, no, no.copy(), info, np.zeros(0, dtype=np.intp)


def make_batch_task(task: Any, robot: BatchRobot) -> BatchTask:
    """The batch counterpart of a single task object."""
    if isinstance(task, ReachTask):
        return BatchReachTask(task, robot)
    if isinstance(task, WaypointsTask):
        return BatchWaypointsTask(task, robot)
    if isinstance(task, PickPlaceTask):
        return BatchPickPlaceTask(task, robot)
    raise ValueError(
        f"no batched version of the task {type(task).__name__}; batched tasks: ReachTask, "
        "WaypointsTask, PickPlaceTask (use vectorization_mode='sync' for other ids)"
    )
