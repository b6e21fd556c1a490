"""Benchmark: raw MuJoCo stepping of the RX150 scene and the DH kinematics against MuJoCo's.

Prints one JSON object:

* ``mj_step_per_s``: raw ``mj_step`` rate of ``scene.xml`` holding the home keyframe (~2 s run).
* ``ee_position_configs_per_s``: batched closed-form DH FK on 1e5 configurations (best of 5);
  ``dh_fk_configs_per_s`` the same for the 4x4-matrix chain.
* ``mj_kinematics_loop_s``: 1e5 ``mj_kinematics`` calls in a Python loop (set qpos, call, read
  the site), the way a script without batched FK would score a log.
* ``ratio_ee_position_over_mj_kinematics``: batched DH time / that loop time (< 1: DH faster).
* ``ee_position_single_us``: per-call time of the scalar version used once per env step.

Run: ``python benchmarks/bench_kinematics.py`` (about 5 s).
"""

from __future__ import annotations

import json
import os
import platform
import time

import mujoco
import numpy as np

from rx150_env.arm.kinematics import (
    ARM_JOINT_LIMITS,
    NUM_ARM_JOINTS,
    dh_fk,
    ee_position,
    ee_position_single,
)
from rx150_env.sim.model import load_model

N_CONFIGS = 100_000
REPEATS = 5


def _best_of(func, repeats: int = REPEATS) -> float:
    """Best wall time of ``repeats`` calls: the least disturbed by other load on the machine."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_mj_step(duration_s: float = 2.0) -> float:
    model = load_model("scene")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for _ in range(200):  # warm-up
        mujoco.mj_step(model, data)
    steps, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < duration_s:
        for _ in range(500):  # check the clock rarely so it does not dominate
            mujoco.mj_step(model, data)
        steps += 500
    return steps / elapsed


def bench_mj_kinematics_loop(q: np.ndarray) -> float:
    model = load_model("rx150")
    data = mujoco.MjData(model)
    site = model.site("ee_gripper").id
    out = np.empty((len(q), 3))
    t0 = time.perf_counter()
    for i in range(len(q)):
        data.qpos[:NUM_ARM_JOINTS] = q[i]
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[site]
    elapsed = time.perf_counter() - t0
    # Same numbers as the DH closed form, or the comparison is meaningless.
    assert np.abs(out - ee_position(q)).max() < 1e-9
    return elapsed


def main() -> dict:
    lo, hi = ARM_JOINT_LIMITS.T
    q = np.random.default_rng(0).uniform(lo, hi, size=(N_CONFIGS, 5))
    rows = q[:10_000].tolist()  # plain lists: what per-step callers pass

    t_ee = _best_of(lambda: ee_position(q))
    t_dh = _best_of(lambda: dh_fk(q))
    t_single = _best_of(lambda: [ee_position_single(r) for r in rows])
    t_mjk = bench_mj_kinematics_loop(q)
    result = {
        "mj_step_per_s": round(bench_mj_step()),
        "ee_position_configs_per_s": round(N_CONFIGS / t_ee),
        "dh_fk_configs_per_s": round(N_CONFIGS / t_dh),
        "n_configs": N_CONFIGS,
        "ee_position_batch_s": round(t_ee, 5),
        "mj_kinematics_loop_s": round(t_mjk, 4),
        "ratio_ee_position_over_mj_kinematics": round(t_ee / t_mjk, 5),
        "ratio_dh_fk_over_mj_kinematics": round(t_dh / t_mjk, 5),
        "ee_position_single_us": round(t_single / len(rows) * 1e6, 3),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
        },
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
