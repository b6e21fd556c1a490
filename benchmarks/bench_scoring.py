"""Benchmark: the DH episode score (``score_episode``) of seed-mission episodes, before and after.

One episode per scripted controller (``report``, ``naive``, ``compensated``,
``inverse-dynamics``) on the seed mission, logged once; then ``score_episode`` on each log,
timed (median of repeated calls) with the current code and with the scoring code before the
speed work (``benchmarks/_before.py``), interleaved in one process. Also reports both lags:
they must agree to the 0.1 ms lattice (``lag_agrees``), except where the new rule reports NaN
(a best shift not clearly better than none).

Run: ``python benchmarks/bench_scoring.py`` (about 10-30 s).
"""

from __future__ import annotations

import json
import math
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym

sys.path.insert(0, str(Path(__file__).resolve().parent))
from before_tree import BEFORE_REV, before  # noqa: E402

import rx150_env  # noqa: E402,F401  (registers the ids)
from rx150_env.missions import scoring  # noqa: E402
from rx150_env.policies import CONTROLLERS, ScriptedBaseline  # noqa: E402
from rx150_env.rl.evaluation import run_episode  # noqa: E402

REPEATS = 30
AIM_MS = 2.0


def _median_ms(fn, repeats: int = REPEATS) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    t0 = time.perf_counter()
    old = before("rx150_env/scoring.py")
    env = gym.make("RX150Waypoints-v0")
    cases = {}
    for name, config in CONTROLLERS.items():
        policy = ScriptedBaseline(env, config)
        log = run_episode(env, policy, 0, 0, policy.reset)
        t, q, m = log.times, log.joints, log.mission
        new_score = scoring.score_episode(t, q, m)
        case = {
            "samples": int(len(t)),
            "after_ms": _median_ms(lambda t=t, q=q, m=m: scoring.score_episode(t, q, m)),
            "lag_after_s": new_score.lag_s,
        }
        if old is not None:
            old_score = old.score_episode(t, q, m)
            case["before_ms"] = _median_ms(lambda t=t, q=q, m=m: old.score_episode(t, q, m))
            case["speedup"] = case["before_ms"] / case["after_ms"]
            case["lag_before_s"] = old_score.lag_s
            case["lag_agrees"] = (
                math.isnan(new_score.lag_s)
                or abs(new_score.lag_s - old_score.lag_s) < 0.5 * scoring.LAG_RESOLUTION_S
            )
            case["other_fields_equal"] = {
                k: v for k, v in new_score.to_dict().items() if k != "lag_s"
            } == {k: v for k, v in old_score.to_dict().items() if k != "lag_s"}
        case["meets_aim"] = case["after_ms"] < AIM_MS
        cases[name] = case
    env.close()
    result = {
        "benchmark": "rx150_env.missions.scoring.score_episode, seed mission",
        "before_rev": BEFORE_REV if old else None,
        "aim_ms": AIM_MS,
        "repeats": REPEATS,
        "cases": cases,
        "wall_s": time.perf_counter() - t0,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
