"""Benchmark: the environments' step time against the raw MuJoCo physics they wrap.

Prints one JSON object:

* ``step_vs_raw``: for RX150Waypoints-v0, RX150Reach-v0 and Gymnasium's Reacher-v5, and for
  the unwrapped env and the ``gym.make``'d one (TimeLimit, OrderEnforcing, PassiveEnvChecker):
  the median time of one ``env.step`` and of the raw physics it stands for, measured side by
  side in one run (interleaved blocks on the same model, fed the same servo targets, so both
  follow the same trajectory: ``same_trajectory`` checks it bit for bit).

  - ``raw_loop_us``: ``frame_skip`` separate ``mj_step`` calls (10 for the RX150, 2 for
    Reacher-v5); ``ratio`` = ``env_step_us / raw_loop_us`` (the aim is <= 1.3).
  - ``raw_nstep_us``: one ``mj_step(model, data, nstep=frame_skip)`` call, the way the envs
    step; ``ratio_vs_nstep`` is the stricter ratio against it.
  - ``overhead_us``: ``env_step_us - raw_nstep_us``, the env's own Python work per step.

* ``single_env_steps_per_s``: 1 / median step time, unwrapped and made.
* ``vector_env_steps_per_s``: ``gymnasium.make_vec`` sync and async with 2 and 8 envs,
  counted per env-step (num_envs * vector steps / s), autoreset included.
* ``machine``: CPU, cores usable, load average before and after, versions.

Actions are pre-sampled (``action_space.sample()`` costs ~19 us, as much as a tenth of a step);
episode resets fall outside the timed blocks. Medians over interleaved rounds resist the other
load on a shared machine; compare numbers only within one run.

Run: ``python benchmarks/bench_env.py [--quick]`` (about 25 s; ``--quick`` about 10 s).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import statistics
import sys
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import rx150_env

RX150_IDS = ("RX150Waypoints-v0", "RX150Reach-v0")
REACHER = "Reacher-v5"
AIM_RATIO = 1.3
#: Steps per timed block: under each env's episode length, so no reset falls inside a block.
BLOCK_STEPS = {"RX150Waypoints-v0": 500, "RX150Reach-v0": 99, REACHER: 49}
#: Blocks per round, so that a round is about the same number of steps for every env.
BLOCKS_PER_ROUND = {"RX150Waypoints-v0": 1, "RX150Reach-v0": 5, REACHER: 10}


def machine_info() -> dict[str, Any]:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        usable = os.cpu_count()
    return {
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "rx150_env": rx150_env.__version__,
        "loadavg_before": _loadavg(),
    }


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _ctrl_of(env: gym.Env, actions: np.ndarray) -> np.ndarray:
    """The servo targets that the env commands for these (absolute-mode) actions."""
    u = env.unwrapped
    if hasattr(u, "robot"):
        return u.robot.ctrl_center + u.robot.ctrl_half_range * np.clip(actions, -1.0, 1.0)
    return actions.astype(np.float64)  # MujocoEnv: data.ctrl[:] = action


def _time_env(env: gym.Env, actions: np.ndarray) -> float:
    step = env.step
    t0 = time.perf_counter()
    for a in actions:
        step(a)
    return time.perf_counter() - t0


def _time_raw_loop(model, data, ctrls: np.ndarray, frame_skip: int) -> float:
    mj_step, ctrl = mujoco.mj_step, data.ctrl
    t0 = time.perf_counter()
    for c in ctrls:
        ctrl[:] = c
        for _ in range(frame_skip):
            mj_step(model, data)
    return time.perf_counter() - t0


def _time_raw_nstep(model, data, ctrls: np.ndarray, frame_skip: int) -> float:
    mj_step, ctrl = mujoco.mj_step, data.ctrl
    t0 = time.perf_counter()
    for c in ctrls:
        ctrl[:] = c
        mj_step(model, data, nstep=frame_skip)
    return time.perf_counter() - t0


def bench_step_vs_raw(env_id: str, wrapped: bool, rounds: int, seed: int = 0) -> dict[str, Any]:
    """Median per-step times of env.step and of the raw physics, interleaved round by round."""
    env = gym.make(env_id) if wrapped else gym.make(env_id).unwrapped
    u = env.unwrapped
    model, fs = u.model, u.frame_skip
    k, blocks = BLOCK_STEPS[env_id], BLOCKS_PER_ROUND[env_id]
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    per_step: dict[str, list[float]] = {"env": [], "loop": [], "nstep": []}
    same = True
    for r in range(rounds + 1):  # round 0 warms up and is dropped
        totals = dict.fromkeys(per_step, 0.0)
        for b in range(blocks):
            actions = rng.uniform(low, high, (k, *env.action_space.shape)).astype(np.float32)
            ctrls = _ctrl_of(env, actions)
            env.reset(seed=seed + r * blocks + b)
            start_loop, start_nstep = copy.copy(u.data), copy.copy(u.data)
            # Rotate the order inside a round so that no variant always runs first.
            jobs = [
                ("env", lambda a=actions: _time_env(env, a)),
                ("loop", lambda d=start_loop, c=ctrls: _time_raw_loop(model, d, c, fs)),
                ("nstep", lambda d=start_nstep, c=ctrls: _time_raw_nstep(model, d, c, fs)),
            ]
            shift = (r + b) % 3
            for name, job in jobs[shift:] + jobs[:shift]:
                totals[name] += job()
            same &= bool(
                np.array_equal(u.data.qpos, start_loop.qpos)
                and np.array_equal(u.data.qpos, start_nstep.qpos)
            )
        if r:
            for name, total in totals.items():
                per_step[name].append(total / (k * blocks))
    env.close()
    med = {name: statistics.median(v) * 1e6 for name, v in per_step.items()}
    return {
        "frame_skip": fs,
        "env_step_us": round(med["env"], 2),
        "raw_loop_us": round(med["loop"], 2),
        "raw_nstep_us": round(med["nstep"], 2),
        "ratio": round(med["env"] / med["loop"], 3),
        "ratio_vs_nstep": round(med["env"] / med["nstep"], 3),
        "overhead_us": round(med["env"] - med["nstep"], 2),
        "env_step_us_spread": [
            round(min(per_step["env"]) * 1e6, 1),
            round(max(per_step["env"]) * 1e6, 1),
        ],
        "steps_timed": rounds * k * blocks,
        "same_trajectory": same,
    }


def bench_vector(env_id: str, mode: str, num_envs: int, seconds: float) -> float:
    """Env-steps per second of a make_vec'd env over about ``seconds`` of stepping."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)
    try:
        venv.reset(seed=0)
        rng = np.random.default_rng(0)
        low, high = venv.single_action_space.low, venv.single_action_space.high
        chunk = 50
        actions = rng.uniform(low, high, (chunk, num_envs, *low.shape)).astype(np.float32)
        for a in actions[:10]:  # warm-up
            venv.step(a)
        steps, t0 = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - t0) < seconds:
            for a in actions:
                venv.step(a)
            steps += chunk
        return steps * num_envs / elapsed
    finally:
        venv.close()


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds, shorter vector runs")
    args = parser.parse_args(argv)
    rounds, vec_seconds = (5, 0.5) if args.quick else (15, 1.5)
    t_start = time.perf_counter()
    out: dict[str, Any] = {"benchmark": "bench_env", "machine": machine_info()}
    out["settings"] = {
        "rounds": rounds,
        "block_steps": BLOCK_STEPS,
        "blocks_per_round": BLOCKS_PER_ROUND,
        "actions": "pre-sampled uniform in the action space (absolute mode)",
        "statistic": "median over rounds of the per-step time",
        "aim_ratio": AIM_RATIO,
    }
    step_vs_raw: dict[str, Any] = {}
    for env_id in (*RX150_IDS, REACHER):
        step_vs_raw[env_id] = {
            "unwrapped": bench_step_vs_raw(env_id, wrapped=False, rounds=rounds),
            "make": bench_step_vs_raw(env_id, wrapped=True, rounds=rounds),
        }
    out["step_vs_raw"] = step_vs_raw
    out["meets_aim"] = {
        env_id: {v: res[v]["ratio"] <= AIM_RATIO for v in ("unwrapped", "make")}
        for env_id, res in step_vs_raw.items()
        if env_id in RX150_IDS
    }
    out["single_env_steps_per_s"] = {
        env_id: {v: round(1e6 / res[v]["env_step_us"]) for v in ("unwrapped", "make")}
        for env_id, res in step_vs_raw.items()
    }
    vector: dict[str, Any] = {}
    for env_id in RX150_IDS:
        vector[env_id] = {
            f"{mode}_{n}": round(bench_vector(env_id, mode, n, vec_seconds))
            for mode in ("sync", "async")
            for n in (2, 8)
        }
    out["vector_env_steps_per_s"] = vector
    out["machine"]["loadavg_after"] = _loadavg()
    out["elapsed_s"] = round(time.perf_counter() - t_start, 1)
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
