"""Benchmark: the batched vector env against SyncVectorEnv, a single env and the raw physics.

Prints one JSON object. For each id (RX150Reach-v0, RX150Waypoints-v0) and N = 16, 64, 256,
env-steps per second (N * vector steps / s, autoreset and episode resets included) of:

* ``batch``: ``RX150VectorEnv`` (``rx150_env.envs.vector_env``; ``nthread`` = the usable cores);
* ``sync``: ``gymnasium.make_vec(id, N, vectorization_mode="sync")`` over the single envs;
* ``single``: one ``gym.make(id)`` env (its steps per second);
* ``raw_batch``: ``mujoco.batch`` physics alone on the same model, same N, same threads,
  ``frame_skip`` substeps per call (``BatchPhysics.step``), targets pre-drawn;
* ``raw_loop``: the same physics as a single-threaded loop of ``mj_step`` over N ``MjData``.

Ratios: ``batch_over_sync`` (aim >= 3 on 2 cores), ``batch_over_raw_batch`` (aim >= 0.7),
``raw_batch_over_raw_loop``. All five run interleaved in rounds (the order rotates) and the
medians are reported, so machine load hits them alike; compare numbers within one run.

``randomized``: Reach at N = 64 with ``randomize="default"`` (per-world draws, calibration
offsets, observation noise from each world's generator): the randomised batched env against
the randomised ``SyncVectorEnv`` and against the nominal batched env, interleaved likewise.
``profiled``: the same with ``servo_profile`` (each world's arm targets through its own
Dynamixel time-based profile, one physics step at a time).

``ppo``: SB3 PPO frames per second on Reach with ``vec_env: batch`` against ``dummy``
(``DummyVecEnv`` over ``Monitor``-wrapped envs), same PPO settings, one after the other.

Run: ``python benchmarks/bench_vector_env.py [--quick] [--no-ppo] [--variants-only] [--no-variants]
[--ids ID...]``; pick and place (20 physics steps of the desk scene per env step) runs at N = 16
and 64.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.envs.batch_physics import BatchPhysics, usable_cores
from rx150_env.registration import make_vector_env

IDS = ("RX150Reach-v0", "RX150Waypoints-v0", "RX150PickPlace-v0")
SIZES = (16, 64, 256)
#: Pick and place steps 20 physics steps of the desk scene (contacts) per env step.
SIZES_OF = {"RX150PickPlace-v0": (16, 64)}
AIMS = {"batch_over_sync": 3.0, "batch_over_raw_batch": 0.7}


def _loadavg() -> list[float] | None:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def _vector_block(venv: Any, actions: np.ndarray) -> float:
    step = venv.step
    t0 = time.perf_counter()
    for a in actions:
        step(a)
    return time.perf_counter() - t0


def _single_block(env: gym.Env, actions: np.ndarray) -> float:
    step, reset = env.step, env.reset
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = step(a)
        if term or trunc:
            reset()
    return time.perf_counter() - t0


def _raw_batch_block(physics: BatchPhysics, ctrls: np.ndarray) -> float:
    step = physics.step
    t0 = time.perf_counter()
    for c in ctrls:
        step(c)
    return time.perf_counter() - t0


def _raw_loop_block(model: mujoco.MjModel, datas: list, ctrls: np.ndarray, fs: int) -> float:
    mj_step = mujoco.mj_step
    t0 = time.perf_counter()
    for c in ctrls:
        for d, row in zip(datas, c, strict=True):
            d.ctrl[:] = row
            mj_step(model, d, nstep=fs)
    return time.perf_counter() - t0


def bench_id(env_id: str, n: int, rounds: int, block_worlds: int) -> dict[str, Any]:
    """Median env-steps per second of the five variants for one id and N."""
    k = max(4, block_worlds // n)  # vector steps per block: about block_worlds env steps
    batch = make_vector_env(env_id, n)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync")
    single = gym.make(env_id)
    robot = single.unwrapped.robot
    model, fs = robot.model, robot.frame_skip
    physics = BatchPhysics(model, n, fs, batch.nthread)
    datas = [mujoco.MjData(model) for _ in range(n)]
    for venv in (batch, sync):
        venv.reset(seed=0)
    single.reset(seed=0)
    rng = np.random.default_rng(0)
    lo, hi = robot.ctrl_low, robot.ctrl_high
    for d in datas:
        d.qpos[:] = model.key_qpos[0]
    physics.reset(None, model.key_qpos[0], model.key_ctrl[0])
    rates: dict[str, list[float]] = {
        v: [] for v in ("batch", "sync", "single", "raw_batch", "raw_loop")
    }
    for r in range(rounds + 1):  # round 0 warms up and is dropped
        actions = rng.uniform(-1, 1, (k, n, 6)).astype(np.float32)
        ctrls = robot.ctrl_center + robot.ctrl_half_range * actions.astype(np.float64)
        ctrls = np.clip(ctrls, lo, hi)
        single_actions = actions.reshape(-1, 6)[: max(k * n // 4, 200)]
        jobs: list[tuple[str, Callable[[], float], int]] = [
            ("batch", lambda a=actions: _vector_block(batch, a), k * n),
            ("sync", lambda a=actions: _vector_block(sync, a), k * n),
            ("single", lambda a=single_actions: _single_block(single, a), len(single_actions)),
            ("raw_batch", lambda c=ctrls: _raw_batch_block(physics, c), k * n),
            ("raw_loop", lambda c=ctrls: _raw_loop_block(model, datas, c, fs), k * n),
        ]
        shift = r % len(jobs)
        for name, job, steps in jobs[shift:] + jobs[:shift]:
            seconds = job()
            if r:
                rates[name].append(steps / seconds)
    for venv in (batch, sync, single):
        venv.close()
    med = {name: statistics.median(v) for name, v in rates.items()}
    return {
        "steps_per_s": {name: round(v) for name, v in med.items()},
        "batch_over_sync": round(med["batch"] / med["sync"], 2),
        "batch_over_single": round(med["batch"] / med["single"], 2),
        "batch_over_raw_batch": round(med["batch"] / med["raw_batch"], 2),
        "raw_batch_over_raw_loop": round(med["raw_batch"] / med["raw_loop"], 2),
        "vector_steps_per_block": k,
        "nthread": batch.nthread,
    }


def bench_variant(
    env_id: str, n: int, rounds: int, block_worlds: int, name: str, kwargs: dict[str, Any]
) -> dict[str, Any]:
    """Median env-steps per second of the batch and sync envs with ``kwargs`` (a variant:
    randomisation, the servo profile) and of the nominal batch, for one id and N."""
    k = max(4, block_worlds // n)
    envs = {
        f"batch_{name}": make_vector_env(env_id, n, **kwargs),
        f"sync_{name}": gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs),
        "batch_nominal": make_vector_env(env_id, n),
    }
    for venv in envs.values():
        venv.reset(seed=0)
    rng = np.random.default_rng(0)
    rates: dict[str, list[float]] = {label: [] for label in envs}
    names = list(envs)
    for r in range(rounds + 1):  # round 0 warms up and is dropped
        actions = rng.uniform(-1, 1, (k, n, 6)).astype(np.float32)
        shift = r % len(names)
        for label in names[shift:] + names[:shift]:
            seconds = _vector_block(envs[label], actions)
            if r:
                rates[label].append(k * n / seconds)
    for venv in envs.values():
        venv.close()
    med = {label: statistics.median(v) for label, v in rates.items()}
    return {
        "kwargs": kwargs,
        "steps_per_s": {label: round(v) for label, v in med.items()},
        f"batch_over_sync_{name}": round(med[f"batch_{name}"] / med[f"sync_{name}"], 2),
        f"{name}_over_nominal_batch": round(med[f"batch_{name}"] / med["batch_nominal"], 2),
        "vector_steps_per_block": k,
    }


#: The keyword variants measured at N = 64 on Reach: batch vs sync with the same keywords.
VARIANTS = {
    "randomized": {"randomize": "default"},
    "profiled": {"servo_profile": {"moving_time": 0.1, "accel_time": 0.05}},
}


def ppo_fps(vec_env: str, n_envs: int, timesteps: int) -> float:
    """SB3 PPO frames per second on Reach through the training module's vec env factory."""
    import torch
    from stable_baselines3 import PPO

    from rx150_env.rl.training import make_vec_env, validate_config

    torch.set_num_threads(1)
    cfg = validate_config({"env_id": "RX150Reach-v0", "vec_env": vec_env, "n_envs": n_envs})
    venv = make_vec_env(cfg, n_envs, 0, None)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=128,
        batch_size=512,
        n_epochs=5,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [256, 256]},
    )
    model.learn(n_envs * 128)  # warm-up: first rollout and update
    start = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    fps = timesteps / (time.perf_counter() - start)
    venv.close()
    return fps


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds, smaller blocks")
    parser.add_argument("--no-ppo", action="store_true", help="skip the PPO fps comparison")
    parser.add_argument(
        "--variants-only",
        action="store_true",
        help="only the randomised and servo-profile Reach rows (N = 64)",
    )
    parser.add_argument("--ids", nargs="+", choices=IDS, default=list(IDS), help="ids to measure")
    parser.add_argument("--no-variants", action="store_true", help="skip the keyword variants")
    args = parser.parse_args(argv)
    rounds, block = (2, 1024) if args.quick else (5, 2560)
    t_start = time.perf_counter()
    out: dict[str, Any] = {
        "benchmark": "bench_vector_env",
        "machine": {
            "cpus_usable": usable_cores(),
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "mujoco": mujoco.__version__,
            "gymnasium": gym.__version__,
            "loadavg_before": _loadavg(),
        },
        "settings": {"rounds": rounds, "env_steps_per_block": block, "aims": AIMS},
    }
    if not args.variants_only:
        results: dict[str, Any] = {}
        for env_id in args.ids:
            sizes = SIZES_OF.get(env_id, SIZES)
            results[env_id] = {str(n): bench_id(env_id, n, rounds, block) for n in sizes}
        out["env_steps_per_s"] = results
        out["meets_aims"] = {
            env_id: {n: {key: r[key] >= aim for key, aim in AIMS.items()} for n, r in per_n.items()}
            for env_id, per_n in results.items()
        }
    for name, kwargs in {} if args.no_variants else VARIANTS.items():
        out[name] = {
            "RX150Reach-v0": {"64": bench_variant("RX150Reach-v0", 64, rounds, block, name, kwargs)}
        }
    if not args.no_ppo and not args.variants_only:
        steps = 8192 if args.quick else 32768
        fps = {v: round(ppo_fps(v, 16, steps), 1) for v in ("batch", "dummy")}
        out["ppo"] = {
            "env_id": "RX150Reach-v0",
            "n_envs": 16,
            "timesteps": steps,
            "settings": "n_steps 128, batch_size 512, n_epochs 5, net_arch [256, 256], "
            "1 torch thread",
            "fps": fps,
            "batch_over_dummy": round(fps["batch"] / fps["dummy"], 2),
        }
    out["machine"]["loadavg_after"] = _loadavg()
    out["elapsed_s"] = round(time.perf_counter() - t_start, 1)
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
