"""Benchmark: the batched env on MuJoCo Warp (``backend="warp"``) against ``mujoco.batch``.

Prints one JSON object (and writes it to ``--out``). For each id and world count N:

* ``warp``: env steps per second (N * vector steps / s, autoreset and resets included) of
  ``gymnasium.make_vec(id, N, vectorization_mode="vector_entry_point", backend="warp",
  device=D)``, after a warm-up (kernel compilation and loading excluded, reported apart as
  ``first_step_s``);
* ``mujoco``: the same for the default backend (``mujoco.batch`` on the usable cores), run in
  the same process right after, so ``warp_over_mujoco`` compares like with like (N up to
  16,384, the ``mujoco`` backend's limit; ``--no-baseline`` skips it).

``ppo`` (``--ppo-seconds S`` > 0): SB3 PPO on ``RX150Reach-v0`` over ``--ppo-worlds`` warp
worlds (``BatchVecEnv``, the policy on torch's ``--ppo-device``), the success rate of the last
``--ppo-window`` finished episodes checked as it trains: wall-clock seconds to 95 % and 99 %
(null where not reached within S seconds).

Run on a GPU machine (after ``pip install -e '.[warp,train]'`` with a CUDA torch):

    python benchmarks/bench_warp.py --device cuda:0 --out benchmarks/results_warp_gpu.json

and on a CPU (small counts; Warp's CPU device runs each kernel on one thread):

    python benchmarks/bench_warp.py --device cpu --worlds 64,256 --ppo-seconds 0 \
        --out benchmarks/results_warp_cpu.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np

import rx150_env  # noqa: F401  (registers the ids)
from rx150_env.envs.vector_env import MAX_NUM_ENVS
from rx150_env.envs.warp_setup import cache_dir, import_warp, versions

IDS = ("RX150Reach-v0", "RX150Waypoints-v0", "RX150PickPlace-v0")
GPU_WORLDS = (1024, 4096, 8192, 16384, 32768)


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "cpu"


def device_info(device: str) -> dict[str, Any]:
    """The Warp device's name (the GPU's, or the CPU's model) and kind."""
    wp, _ = import_warp()
    d = wp.get_device(device)
    name = d.name if d.is_cuda else _cpu_name()
    return {
        "warp_device": str(d),
        "name": name,
        "is_cuda": bool(d.is_cuda),
        "cpu_cores": os.cpu_count(),
    }


def env_steps_per_s(
    env_id: str, n: int, steps: int, warmup: int, **kwargs: Any
) -> dict[str, float]:
    """Env steps/s of one batched env (random actions drawn beforehand)."""
    t0 = time.perf_counter()
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (steps + warmup, n, 6))
    env.step(actions[0])
    first = time.perf_counter() - t0
    for a in actions[1:warmup]:
        env.step(a)
    t1 = time.perf_counter()
    for a in actions[warmup:]:
        env.step(a)
    dt = time.perf_counter() - t1
    env.close()
    return {
        "env_steps_per_s": round(n * steps / dt, 1),
        "first_step_s": round(first, 2),
        "steps": steps,
    }


def bench_envs(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for env_id in args.ids:
        rows = {}
        for n in args.worlds:
            row: dict[str, Any] = {
                "warp": env_steps_per_s(
                    env_id, n, args.steps, args.warmup, backend="warp", device=args.device
                )
            }
            if not args.no_baseline and n <= MAX_NUM_ENVS:
                row["mujoco"] = env_steps_per_s(env_id, n, args.steps, args.warmup)
                row["warp_over_mujoco"] = round(
                    row["warp"]["env_steps_per_s"] / row["mujoco"]["env_steps_per_s"], 3
                )
            rows[str(n)] = row
            print(f"{env_id} N={n}: {json.dumps(row)}", file=sys.stderr, flush=True)
        out[env_id] = rows
    return out


def bench_ppo(args: argparse.Namespace) -> dict[str, Any]:
    """PPO on Reach over warp worlds: seconds to 95 % / 99 % success of recent episodes."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from rx150_env.rl.sb3_vec import BatchVecEnv

    torch.set_num_threads(max(1, (os.cpu_count() or 1)))
    n = args.ppo_worlds
    venv = gym.make_vec(
        "RX150Reach-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        backend="warp",
        device=args.device,
        smoothness_weight=0.2,
    )
    vec = VecNormalize(BatchVecEnv(venv, info_keywords=("is_success",)), clip_obs=10.0)
    vec.seed(0)
    t0 = time.perf_counter()
    marks: dict[str, float | None] = {"0.95": None, "0.99": None}
    history: list[tuple[float, int, float]] = []

    class Success(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.recent: list[float] = []

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                ep = info.get("episode")
                if ep is not None and "is_success" in ep:
                    self.recent.append(float(ep["is_success"]))
            self.recent = self.recent[-args.ppo_window :]
            elapsed = time.perf_counter() - t0
            if len(self.recent) >= args.ppo_window:
                rate = float(np.mean(self.recent))
                if not history or elapsed - history[-1][0] > 5.0:
                    history.append((round(elapsed, 1), self.num_timesteps, round(rate, 4)))
                for key in marks:
                    if marks[key] is None and rate >= float(key):
                        marks[key] = round(elapsed, 1)
            return marks["0.99"] is None and elapsed < args.ppo_seconds

    n_steps = max(8, args.ppo_batch // n)
    model = PPO(
        "MlpPolicy",
        vec,
        learning_rate=3e-4,
        n_steps=n_steps,
        batch_size=args.ppo_minibatch,
        n_epochs=5,
        gamma=0.97,
        gae_lambda=0.95,
        clip_range=0.2,
        policy_kwargs={
            "net_arch": [256, 256],
            "activation_fn": torch.nn.Tanh,
            "log_std_init": -1.0,
        },
        device=args.ppo_device,
        seed=0,
        verbose=0,
    )
    model.learn(total_timesteps=10**10, callback=Success())
    elapsed = time.perf_counter() - t0
    vec.close()
    return {
        "worlds": n,
        "n_steps": n_steps,
        "minibatch": args.ppo_minibatch,
        "torch_device": args.ppo_device,
        "window_episodes": args.ppo_window,
        "seconds_to_95": marks["0.95"],
        "seconds_to_99": marks["0.99"],
        "timesteps": int(model.num_timesteps),
        "wall_s": round(elapsed, 1),
        "budget_s": args.ppo_seconds,
        "success_curve": history,
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", default="cuda:0", help="Warp device (cpu, cuda:0)")
    parser.add_argument(
        "--worlds", default=None, help="comma-separated world counts (default 1024..32768)"
    )
    parser.add_argument("--ids", nargs="+", choices=IDS, default=list(IDS))
    parser.add_argument("--steps", type=int, default=200, help="timed vector steps")
    parser.add_argument("--warmup", type=int, default=10, help="untimed steps first")
    parser.add_argument("--no-baseline", action="store_true", help="skip the mujoco backend")
    parser.add_argument(
        "--ppo-seconds", type=float, default=600.0, help="PPO wall-clock budget (0: no PPO)"
    )
    parser.add_argument("--ppo-worlds", type=int, default=4096)
    parser.add_argument("--ppo-batch", type=int, default=65536, help="samples per update")
    parser.add_argument("--ppo-minibatch", type=int, default=16384)
    parser.add_argument(
        "--ppo-window",
        type=int,
        default=1000,
        help="finished episodes the success rate is taken over",
    )
    parser.add_argument("--ppo-device", default=None, help="torch device (default: --device)")
    parser.add_argument("--out", default=None, help="also write the JSON here")
    args = parser.parse_args(argv)
    args.worlds = [int(x) for x in args.worlds.split(",")] if args.worlds else list(GPU_WORLDS)
    if args.ppo_device is None:
        args.ppo_device = "cpu" if args.device == "cpu" else args.device
    info = device_info(args.device)
    out: dict[str, Any] = {
        "benchmark": "bench_warp",
        "device": info,
        "label": ("GPU: " if info["is_cuda"] else "CPU (Warp's CPU device, no GPU): ")
        + info["name"],
        "versions": versions(),
        "kernel_cache": str(cache_dir()),
        "loadavg": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "env_steps_per_s": bench_envs(args),
    }
    if args.ppo_seconds > 0:
        out["ppo_reach"] = bench_ppo(args)
    text = json.dumps(out, indent=2)
    print(text)
    if args.out:
        tmp = f"{args.out}.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text + "\n")
        os.replace(tmp, args.out)
    return out


if __name__ == "__main__":
    main()
