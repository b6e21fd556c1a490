"""Benchmark: the single env's step cost before and after a change, in CPU instructions.

Wall-clock timings of a step move with the machine's load (on a shared 2-core machine, by 2x
and more between rounds); instruction counts do not. Each tree (``--before`` REV, unpacked with
``git archive``, and this working tree) runs ``env.step`` under ``valgrind --tool=callgrind``
twice, with ``--short`` and ``--long`` steps, so that the difference over the extra steps is
the cost of a step without the imports and ``make``. The raw physics (``mj_step`` with the
env's frame skip on the same model) and Gymnasium's Reacher-v5 are counted the same way, in
the same run, so the JSON carries the ratios that the wall-clock benchmarks report
(``bench_env.py``): instructions per step of ours / raw physics and ours / Reacher-v5, before
and after, and after / before (aim: <= 1.0).

Run: ``python benchmarks/bench_instructions.py [--before REV]`` (needs valgrind; about
10 minutes on two cores).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from bench_layout import unpack  # the same git-archive unpacking of the older tree

REPO = Path(__file__).resolve().parent.parent
IDS = ("RX150Waypoints-v0", "RX150Reach-v0")

#: Runs in the tree under test: make the env, step it STEPS times with a fixed action sequence.
_STEPPER = r"""
import gc
import sys
import numpy as np
import gymnasium as gym
kind, env_id, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
if kind == "raw":
    import mujoco
    import rx150_env
    env = gym.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    model, data, skip = u.model, u.data, u.frame_skip
    gc.collect()
    gc.disable()  # see _per_step
    for _ in range(steps):
        mujoco.mj_step(model, data, nstep=skip)
else:
    if kind == "ours":
        import rx150_env  # noqa: F401
    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (steps, *env.action_space.shape)).astype(np.float32)
    gc.collect()
    gc.disable()  # see _per_step
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
"""


def _instructions(tree: Path, kind: str, env_id: str, steps: int, tmp: Path) -> int:
    script = tmp / "stepper.py"
    script.write_text(_STEPPER)
    out = tmp / f"cg.{kind}.{steps}.out"
    env = {
        **os.environ,
        "PYTHONPATH": str(tree),
        "MUJOCO_GL": "egl",
        "OMP_NUM_THREADS": "1",
        "PYTHONHASHSEED": "0",
    }
    proc = subprocess.run(
        [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            sys.executable,
            str(script),
            kind,
            env_id,
            str(steps),
        ],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    match = re.search(r"Collected\s*:\s*(\d+)", proc.stderr)
    if match is None:
        raise RuntimeError(f"no instruction count in valgrind's output:\n{proc.stderr[-2000:]}")
    out.unlink(missing_ok=True)
    return int(match.group(1))


def _per_step(tree: Path, kind: str, env_id: str, short: int, long: int, tmp: Path) -> float:
    # The steps run with the garbage collector off (after one collection) and a fixed hash
    # seed: otherwise whether a full collection falls inside the long run's extra steps moves
    # the figure by +-1.5 % between two trees with the same step code.
    a = _instructions(tree, kind, env_id, short, tmp)
    b = _instructions(tree, kind, env_id, long, tmp)
    return (b - a) / (long - short)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="ca60b5d", help="git revision to compare with")
    parser.add_argument("--short", type=int, default=20, help="steps of the short run")
    parser.add_argument("--long", type=int, default=220, help="steps of the long run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        trees = {"before": unpack(args.before, tmp), "after": REPO}
        reacher = _per_step(REPO, "gym", "Reacher-v5", args.short, args.long, tmp)
        result: dict[str, Any] = {
            "benchmark": "single env step in CPU instructions (callgrind), before vs after",
            "before_rev": args.before,
            "steps": [args.short, args.long],
            "reacher_v5_instructions_per_step": round(reacher),
        }
        for name, tree in trees.items():
            result[name] = {}
            for env_id in IDS:
                ours = _per_step(tree, "ours", env_id, args.short, args.long, tmp)
                raw = _per_step(tree, "raw", env_id, args.short, args.long, tmp)
                result[name][env_id] = {
                    "instructions_per_step": round(ours),
                    "raw_physics_instructions_per_step": round(raw),
                    "ratio_vs_raw_physics": round(ours / raw, 4),
                    "ratio_vs_reacher_v5": round(ours / reacher, 4),
                }
                print(f"{name} {env_id}: {result[name][env_id]}", file=sys.stderr, flush=True)
        result["after_over_before"] = {
            env_id: round(
                result["after"][env_id]["instructions_per_step"]
                / result["before"][env_id]["instructions_per_step"],
                4,
            )
            for env_id in IDS
        }
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
