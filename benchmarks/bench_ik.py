"""Benchmark of rx150_env.ik: single-call latency and batch throughput against batch FK.

Prints one JSON object. Single calls (``solve_ik``): the median over 2000 timed calls in three
cases; batches (``solve_ik_batch``, 1e5 targets from random joint vectors): the best of 3 runs
in three cases, each next to ``ee_position`` on the same joint vectors, timed in the same run,
so the IK/FK ratio does not depend on the machine's speed. Aims: batch IK within 5x of batch
FK, a single call under 50 us.

Run: ``python benchmarks/bench_ik.py`` (about 10-30 s).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from rx150_env.ik import solve_ik, solve_ik_batch
from rx150_env.kinematics import ARM_JOINT_LIMITS, ee_position
from rx150_env.mission import load_mission

SINGLE_CALLS = 2000
BATCH_SIZE = 100_000
BATCH_REPEATS = 3
SEED = 0
AIM_SINGLE_US = 50.0
AIM_BATCH_RATIO = 5.0


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _machine() -> dict:
    info = {
        "cpu": _cpu_model(),
        "logical_cpus": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    if hasattr(os, "getloadavg"):
        # The box may be shared: a high load average explains noisy numbers.
        info["load_average_1m"] = round(os.getloadavg()[0], 2)
    if hasattr(os, "sched_getaffinity"):
        info["usable_cpus"] = len(os.sched_getaffinity(0))
    return info


def _median_us(calls: list[Callable[[], object]]) -> tuple[float, float]:
    """Median and 90th percentile (us) of individually timed calls, after a short warm-up."""
    for call in calls[:50]:
        call()
    times = []
    clock = time.perf_counter_ns
    for call in calls:
        t0 = clock()
        call()
        times.append(clock() - t0)
    times.sort()
    return statistics.median(times) / 1e3, times[int(0.9 * len(times))] / 1e3


def bench_single(rng: np.random.Generator) -> dict:
    lo, hi = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
    out: dict = {}

    # Warm start: the seed path at 50 Hz, each solve seeded with the previous solution, as a
    # controller would call it (the path repeats to reach SINGLE_CALLS calls).
    mission = load_mission("seed")
    path = mission.reference(np.arange(0.0, mission.duration + 1e-9, 0.02))[0]
    targets = np.resize(path, (SINGLE_CALLS, 3))
    state = {"q": solve_ik(path[0]).q}
    successes = []

    def warm(p: np.ndarray) -> None:
        res = solve_ik(p, q_guess=state["q"])
        state["q"] = res.q
        successes.append(res.success)

    med, p90 = _median_us([lambda p=p: warm(p) for p in targets])
    out["warm_seed_path_50hz"] = {"median_us": med, "p90_us": p90, "all_success": all(successes)}

    q = rng.uniform(lo, hi, size=(SINGLE_CALLS, 5))
    reachable = ee_position(q)
    med, p90 = _median_us([lambda p=p: solve_ik(p) for p in reachable])
    out["cold_random_reachable"] = {"median_us": med, "p90_us": p90}

    pitch = q[:, 1:4].sum(axis=1)
    med, p90 = _median_us(
        [
            lambda p=p, a=float(a): solve_ik(p, pitch=a)
            for p, a in zip(reachable, pitch, strict=True)
        ]
    )
    out["fixed_pitch_random_reachable"] = {"median_us": med, "p90_us": p90}
    for case in out.values():
        case["meets_aim"] = case["median_us"] < AIM_SINGLE_US
    return out


def _best_s(fn: Callable[[], object]) -> float:
    best = np.inf
    for _ in range(BATCH_REPEATS):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_batch(rng: np.random.Generator) -> dict:
    lo, hi = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
    q = rng.uniform(lo, hi, size=(BATCH_SIZE, 5))
    targets = ee_position(q)
    pitch = q[:, 1:4].sum(axis=1)
    cases = {
        "no_guess": {},
        "warm_true_q_guess": {"q_guess": q},
        "fixed_pitch": {"pitch": pitch},
    }
    out = {}
    for name, kwargs in cases.items():
        res = solve_ik_batch(targets, **kwargs)  # warm-up, and the success rate
        ik_s = _best_s(lambda kwargs=kwargs: solve_ik_batch(targets, **kwargs))
        fk_s = _best_s(lambda: ee_position(q))
        out[name] = {
            "ik_s": ik_s,
            "fk_s": fk_s,
            "ik_targets_per_s": BATCH_SIZE / ik_s,
            "fk_per_s": BATCH_SIZE / fk_s,
            "ratio_ik_over_fk": ik_s / fk_s,
            "meets_aim": ik_s / fk_s <= AIM_BATCH_RATIO,
            "success_rate": float(np.mean(res.success)),
        }
    return out


def main() -> None:
    t0 = time.perf_counter()
    rng = np.random.default_rng(SEED)
    result = {
        "benchmark": "rx150_env.ik",
        "machine": _machine(),
        "aims": {"single_call_median_us": AIM_SINGLE_US, "batch_ik_over_fk": AIM_BATCH_RATIO},
        "single": {"calls": SINGLE_CALLS, "cases": bench_single(rng)},
        "batch": {"targets": BATCH_SIZE, "repeats": BATCH_REPEATS, "cases": bench_batch(rng)},
    }
    result["wall_s"] = time.perf_counter() - t0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
