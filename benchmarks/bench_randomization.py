"""Benchmark: what domain randomisation adds to a reset (the aim is at most 1 ms).

Prints one JSON object:

* ``randomizer_reset_us``: median time of ``DomainRandomizer.reset`` with the default recipe
  (draw, write into the model, the plain-dict copy for ``info``), on the shipped model.
* ``env_reset_us``: for each env id, the median ``reset(seed=...)`` of the unwrapped env with
  ``randomize=None`` and with ``randomize="default"``, interleaved in the same rounds, and
  ``extra_us`` = their difference (present only where the envs take the keyword).
* ``env_step_us``: the same for ``step`` (median of 50-step blocks): the per-step price of
  the sensor model (offsets, noise, the DH position of the readings).
* ``observe_joints_us``: the per-step observation corruption alone (offsets + noise).
* ``machine``: CPU, load average, versions.

Medians over interleaved rounds resist other load on a shared machine; compare numbers within
one run. Run: ``python benchmarks/bench_randomization.py`` (about 20 s).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import rx150_env
from rx150_env.sim.model import asset_path
from rx150_env.sim.randomization import DEFAULT_RECIPE, DomainRandomizer, add_command_history

ROUNDS = 15
PER_ROUND = 200


def _mean_us(fn: Callable[[], Any], n: int = PER_ROUND) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def _interleaved(fns: dict[str, Callable[[], Any]], per_round: int = PER_ROUND) -> dict[str, float]:
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(ROUNDS):
        for k, fn in fns.items():
            times[k].append(_mean_us(fn, per_round))
    return {k: round(statistics.median(v), 2) for k, v in times.items()}


def _resetter(env: Any) -> Callable[[], Any]:
    """Resets ``env`` with seeds 0, 1, 2, ... (the same sequence for every env)."""
    seeds = iter(range(10**9))
    return lambda: env.reset(seed=next(seeds))


def main() -> None:
    load_before = os.getloadavg()
    spec = mujoco.MjSpec.from_file(str(asset_path("scene")))
    add_command_history(spec, DEFAULT_RECIPE.command_delay[1])
    model = spec.compile()
    randomizer = DomainRandomizer(model, DEFAULT_RECIPE)
    rng = np.random.default_rng(0)
    qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
    core = _interleaved(
        {
            "randomizer_reset_us": lambda: randomizer.reset(rng),
            "observe_joints_us": lambda: randomizer.observe_joints(qpos, qvel, rng),
        }
    )
    envs: dict[str, Any] = {}
    steps: dict[str, Any] = {}
    for env_id in ("RX150Reach-v0", "RX150Waypoints-v0"):
        try:
            randomized = gym.make(env_id, randomize="default").unwrapped
        except TypeError:  # an env without the keyword yet
            randomized = None
        nominal = gym.make(env_id).unwrapped
        # The same seed sequence for both: a reset's cost depends on the target it draws.
        fns = {"none": _resetter(nominal)}
        if randomized is not None:
            fns["default"] = _resetter(randomized)
        per = 20 if env_id == "RX150Waypoints-v0" else 50  # a Waypoints reset plans a mission
        res = _interleaved(fns, per)
        entry: dict[str, Any] = {"none_us": res["none"]}
        if "default" in res:
            entry["default_us"] = res["default"]
            entry["extra_us"] = round(res["default"] - res["none"], 2)
        envs[env_id] = entry
        # Steps (inside an episode: 50 steps per block, then a reset outside the timing).
        action = np.zeros(6)
        step_fns = {"none": nominal}
        if randomized is not None:
            step_fns["default"] = randomized
        step_times: dict[str, list[float]] = {k: [] for k in step_fns}
        for _ in range(ROUNDS):
            for k, env in step_fns.items():
                env.reset(seed=0)
                t0 = time.perf_counter()
                for _ in range(50):
                    env.step(action)
                step_times[k].append((time.perf_counter() - t0) / 50 * 1e6)
        steps[env_id] = {f"{k}_us": round(statistics.median(v), 2) for k, v in step_times.items()}
        if randomized is not None:
            steps[env_id]["extra_us"] = round(
                steps[env_id]["default_us"] - steps[env_id]["none_us"], 2
            )
    out = {
        **core,
        "env_reset_us": envs,
        "env_step_us": steps,
        "aim_extra_us": 1000.0,
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": len(os.sched_getaffinity(0)),
            "load_before": [round(x, 2) for x in load_before],
            "load_after": [round(x, 2) for x in os.getloadavg()],
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "rx150_env": rx150_env.__version__,
        },
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
