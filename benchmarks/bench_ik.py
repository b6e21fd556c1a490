"""Benchmark of rx150_env.arm.ik: single-call latency and batch throughput against batch FK.

Prints one JSON object. Single calls (``solve_ik``): the median (and 90th percentile) over
individually timed calls, per case; batches (``solve_ik_batch``, 1e5 targets from random joint
vectors): the best of 5 interleaved runs, each next to ``ee_position`` on the same joint
vectors, so the IK/FK ratio does not depend on the machine's speed. Every case is also timed
with the implementation before the speed work (``benchmarks/before_tree.py``, read from git) in
the same process: ``before`` / ``after`` / ``speedup``.

Cases: a warm start along the seed path (the baseline controller's call), a cold random
reachable target (no guess, free pitch), a fixed pitch, and an unreachable target (the default
fast failure; the old code searched for the nearest point, now ``nearest=True``).

Aims: a cold single call under 100 us, an unreachable one under 1 ms, batch IK within 5x of
batch FK.

Run: ``python benchmarks/bench_ik.py`` (about 30-60 s).
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from before_tree import BEFORE_REV, before  # noqa: E402

from rx150_env.arm import ik  # noqa: E402
from rx150_env.arm.kinematics import ARM_JOINT_LIMITS, RX150_DH, ee_position  # noqa: E402
from rx150_env.missions.mission import load_mission  # noqa: E402

SINGLE_CALLS = 2000
UNREACHABLE_CALLS_BEFORE = 5  # about 0.25 s each before
BATCH_SIZE = 100_000
BATCH_REPEATS = 5
SEED = 0
AIM_SINGLE_COLD_US = 100.0
AIM_UNREACHABLE_US = 1000.0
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


def _median_us(fn: Callable, args: list) -> tuple[float, float]:
    """Median and 90th percentile (us) of individually timed calls, after a short warm-up."""
    for x in args[:20]:
        fn(x)
    times = []
    clock = time.perf_counter_ns
    for x in args:
        t0 = clock()
        fn(x)
        times.append(clock() - t0)
    times.sort()
    return statistics.median(times) / 1e3, times[int(0.9 * (len(times) - 1))] / 1e3


def _single_case(
    new: Callable,
    old: Callable | None,
    args: list,
    old_args: list | None = None,
    aim_us: float | None = None,
) -> dict:
    med, p90 = _median_us(new, args)
    out: dict = {"after": {"median_us": med, "p90_us": p90, "calls": len(args)}}
    if old is not None:
        old_args = args if old_args is None else old_args
        bmed, bp90 = _median_us(old, old_args)
        out["before"] = {"median_us": bmed, "p90_us": bp90, "calls": len(old_args)}
        out["speedup"] = bmed / med
    if aim_us is not None:
        out["aim_us"] = aim_us
        out["meets_aim"] = med < aim_us
    return out


def bench_single(rng: np.random.Generator, old) -> dict:
    lo, hi = ARM_JOINT_LIMITS[:, 0], ARM_JOINT_LIMITS[:, 1]
    out: dict = {}

    # Warm start: the seed path at 50 Hz, each solve seeded with the previous solution, as a
    # controller would call it (the path repeats to reach SINGLE_CALLS calls).
    mission = load_mission("seed")
    path = mission.reference(np.arange(0.0, mission.duration + 1e-9, 0.02))[0]
    targets = list(np.resize(path, (SINGLE_CALLS, 3)))

    def warm(mod):
        state = {"q": mod.solve_ik(path[0]).q}

        def call(p):
            state["q"] = mod.solve_ik(p, q_guess=state["q"]).q

        return call

    out["warm_seed_path_50hz"] = _single_case(warm(ik), warm(old) if old else None, targets)

    q = rng.uniform(lo, hi, size=(SINGLE_CALLS, 5))
    reachable = list(ee_position(q))
    out["cold_random_reachable"] = _single_case(
        ik.solve_ik, old.solve_ik if old else None, reachable, aim_us=AIM_SINGLE_COLD_US
    )
    pitched = [(p, float(a)) for p, a in zip(reachable, q[:, 1:4].sum(axis=1), strict=True)]
    out["fixed_pitch_random_reachable"] = _single_case(
        lambda pa: ik.solve_ik(pa[0], pitch=pa[1]),
        (lambda pa: old.solve_ik(pa[0], pitch=pa[1])) if old else None,
        pitched,
    )
    # Unreachable: 0.5-1.0 m from the shoulder (reach 0.46 m), random directions.
    d = rng.normal(size=(SINGLE_CALLS, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    far = d * rng.uniform(0.5, 1.0, (SINGLE_CALLS, 1)) + [0.0, 0.0, RX150_DH.d[0]]
    far_list = list(far)
    out["unreachable"] = _single_case(
        ik.solve_ik,
        old.solve_ik if old else None,
        far_list,
        far_list[:UNREACHABLE_CALLS_BEFORE],
        aim_us=AIM_UNREACHABLE_US,
    )
    out["unreachable"]["all_fail"] = not any(ik.solve_ik(p).success for p in far_list[:200])
    med, _ = _median_us(lambda p: ik.solve_ik(p, nearest=True), far_list[:UNREACHABLE_CALLS_BEFORE])
    out["unreachable_nearest_true_median_us"] = med
    return out


def bench_batch(rng: np.random.Generator, old) -> dict:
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
        res = ik.solve_ik_batch(targets, **kwargs)  # warm-up, and the success rate
        fns = {
            "fk": lambda: ee_position(q),
            "after": lambda kw=kwargs: ik.solve_ik_batch(targets, **kw),
        }
        if old is not None:
            fns["before"] = lambda kw=kwargs: old.solve_ik_batch(targets, **kw)
            q_diff = float(np.abs(old.solve_ik_batch(targets, **kwargs).q - res.q).max())
        best = dict.fromkeys(fns, np.inf)
        for _ in range(BATCH_REPEATS):  # interleaved, so load changes hit all alike
            for key, fn in fns.items():
                t0 = time.perf_counter()
                fn()
                best[key] = min(best[key], time.perf_counter() - t0)
        case = {
            "fk_s": best["fk"],
            "after": {"ik_s": best["after"], "ratio_ik_over_fk": best["after"] / best["fk"]},
            "success_rate": float(np.mean(res.success)),
            "meets_aim": best["after"] / best["fk"] <= AIM_BATCH_RATIO,
        }
        if old is not None:
            case["before"] = {
                "ik_s": best["before"],
                "ratio_ik_over_fk": best["before"] / best["fk"],
            }
            case["speedup"] = best["before"] / best["after"]
            case["max_abs_q_difference_vs_before_rad"] = q_diff
        out[name] = case
    return out


def main() -> None:
    t0 = time.perf_counter()
    rng = np.random.default_rng(SEED)
    old = before("rx150_env/ik.py")
    result = {
        "benchmark": "rx150_env.arm.ik",
        "machine": _machine(),
        "before_rev": BEFORE_REV if old else None,
        "aims": {
            "single_cold_median_us": AIM_SINGLE_COLD_US,
            "single_unreachable_median_us": AIM_UNREACHABLE_US,
            "batch_ik_over_fk": AIM_BATCH_RATIO,
        },
        "single": bench_single(rng, old),
        "batch": {"targets": BATCH_SIZE, "repeats": BATCH_REPEATS, "cases": bench_batch(rng, old)},
    }
    result["wall_s"] = time.perf_counter() - t0
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
