"""Benchmark of replay and system identification on a perturbed "real" arm.

Prints one JSON object:

* ``replay``: logged seconds replayed per wall second (one ``replay`` call on a 60 s log, best
  of 3), next to a bare ``mj_step`` loop over the same number of physics steps timed in the
  same run (``ratio_to_bare_physics``), and the batched rate (27 parameter sets in one
  threaded rollout, as one sysid Jacobian).
* ``sysid``: wall time of ``identify`` on two 60 s excitation logs with 2 threads, its
  iterations, the held-out (a third 60 s log) and fit errors before (shipped model) and after.
* ``recovery``: per parameter the true, nominal and identified value and the relative error;
  also ``kv + damping`` per joint (the combination a log determines best).

The "real" arm: the shipped model with stiffness -15 %, servo and joint damping +30 %,
frictionloss x2, and a 10 ms command delay (native MuJoCo actuator delay), running the
``rx150 excite`` command sequence (``ExcitationConfig`` defaults, seeds 1, 2 fit, 3 held out)
and logged at 100 Hz.

Run: ``python benchmarks/bench_sysid.py [--duration 60] [--max-iter 30]`` (minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import mujoco
import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.sim.model import load_model
from rx150_env.sim.params import ModelParams
from rx150_env.twin.excite import ExcitationConfig, excitation_commands, record
from rx150_env.twin.replay import ReplayPlan, replay, simulate
from rx150_env.twin.sysid import identify

MT, AT = 0.6, 0.2


def _machine() -> dict:
    info = {
        "logical_cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
    }
    if hasattr(os, "getloadavg"):
        info["load_average_1m"] = round(os.getloadavg()[0], 2)
    return info


def _true(nominal: ModelParams) -> ModelParams:
    return nominal.replace(
        kp=np.array(nominal.kp) * 0.85,
        kv=np.array(nominal.kv) * 1.3,
        damping=np.array(nominal.damping) * 1.3,
        frictionloss=np.array(nominal.frictionloss) * 2.0,
        delay=0.010,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per log")
    ap.add_argument("--max-iter", type=int, default=30)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    nominal = ModelParams.nominal()
    true = _true(nominal)
    logs = []
    t0 = time.perf_counter()
    for seed in (1, 2, 3):
        cfg = ExcitationConfig(duration=args.duration, seed=seed)
        cmds = excitation_commands(None, cfg)
        logs.append(record(cmds, float(cmds.time[-1]) + 1.0, params=true))
    record_s = time.perf_counter() - t0

    # Replay speed: one replay of the first log against bare physics of as many steps.
    log = logs[0]
    base = load_model("scene")
    plan = ReplayPlan(log, base, MT, AT)
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        replay(log, true, moving_time=MT, accel_time=AT)
        best = min(best, time.perf_counter() - t)
    data = mujoco.MjData(base)
    bare = np.inf
    for _ in range(3):
        mujoco.mj_resetData(base, data)
        t = time.perf_counter()
        mujoco.mj_step(base, data, nstep=plan.nstep)
        bare = min(bare, time.perf_counter() - t)
    params = [true] * 27
    t = time.perf_counter()
    simulate(plan, base, params, nthread=args.threads)
    batch = time.perf_counter() - t

    result = identify(
        logs[:2],
        holdout=logs[2],
        moving_time=MT,
        accel_time=AT,
        max_iter=args.max_iter,
        nthread=args.threads,
    )
    names = ModelParams.names()
    x_true, x_nom, x_fit = true.to_vector(), nominal.to_vector(), result.params.to_vector()
    recovery = {
        n: {
            "true": float(a),
            "nominal": float(b),
            "identified": float(c),
            "relative_error": float(abs(c - a) / abs(a)) if a else float(abs(c - a)),
        }
        for n, a, b, c in zip(names, x_true, x_nom, x_fit, strict=True)
    }
    kv_plus_b = {
        j: {
            "true": true.kv[i] + true.damping[i],
            "identified": result.params.kv[i] + result.params.damping[i],
        }
        for i, j in enumerate(ARM_JOINT_NAMES)
    }
    out = {
        "machine": _machine(),
        "logs": {
            "count_fit": 2,
            "count_holdout": 1,
            "duration_s": float(log.duration),
            "record_wall_s": record_s,
        },
        "replay": {
            "logged_s_per_wall_s": float(log.duration / best),
            "bare_physics_steps_per_s": float(plan.nstep / bare),
            "ratio_to_bare_physics": float(bare / best),
            "batched_27_logged_s_per_wall_s": float(27 * log.duration / batch),
            "threads": args.threads,
        },
        "sysid": {
            "wall_s": result.wall_s,
            "iterations": result.iterations,
            "threads": args.threads,
            "errors_rms_deg": result.errors,
            "holdout_ratio_after_before": result.errors["holdout"]["after"][0]
            / result.errors["holdout"]["before"][0],
            "delay_error_ms": 1e3 * abs(result.params.delay - true.delay),
        },
        "recovery": recovery,
        "kv_plus_damping": kv_plus_b,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
