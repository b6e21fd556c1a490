"""Benchmark: the single env's step cost before and after a refactoring, in one run.

The tree at ``--before`` (default: the commit before the one-house layout) is unpacked with
``git archive`` into a temporary folder, and ``bench_env.py --quick`` runs alternately on that
tree and on this one (``--rounds`` times each, A B A B ...), so both see the same machine load.
For each id it reports the median ``env.step`` time of both trees and their ratio to the raw
physics (``ratio_vs_nstep``) and to Gymnasium's Reacher-v5 measured in the same process; the
after/before ratio of those is the figure that travels between machines (aim: <= 1.0).

Run: ``python benchmarks/bench_layout.py [--before REV] [--rounds 3]`` (about 30 s a round).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
#: The last commit with the flat layout (before "One house").
BEFORE_REV = "ca60b5d"
IDS = ("RX150Waypoints-v0", "RX150Reach-v0")


def unpack(rev: str, into: Path) -> Path:
    """The tree of ``rev`` (``git archive``), unpacked under ``into``."""
    archive = into / "tree.tar"
    with archive.open("wb") as f:
        subprocess.run(["git", "archive", rev], cwd=REPO, stdout=f, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree"


def _bench(tree: Path) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(tree), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    out = subprocess.run(
        [sys.executable, str(tree / "benchmarks" / "bench_env.py"), "--quick"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(out[out.index("{") :])


def _summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for env_id in (*IDS, "Reacher-v5"):
        rows = [r["step_vs_raw"][env_id]["unwrapped"] for r in runs]
        out[env_id] = {
            "env_step_us": statistics.median(r["env_step_us"] for r in rows),
            "ratio_vs_nstep": statistics.median(r["ratio_vs_nstep"] for r in rows),
        }
    for env_id in IDS:
        out[env_id]["vs_reacher_v5"] = round(
            statistics.median(
                r["step_vs_raw"][env_id]["unwrapped"]["env_step_us"]
                / r["step_vs_raw"]["Reacher-v5"]["unwrapped"]["env_step_us"]
                for r in runs
            ),
            3,
        )
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=BEFORE_REV, help="git revision of the 'before' tree")
    parser.add_argument("--rounds", type=int, default=3, help="runs of each tree (default 3)")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict[str, Any]]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": unpack(args.before, Path(tmp)), "after": REPO}
        for _ in range(args.rounds):
            for name, tree in trees.items():
                runs[name].append(_bench(tree))
    before, after = _summary(runs["before"]), _summary(runs["after"])
    ratio = {
        env_id: {k: round(after[env_id][k] / before[env_id][k], 3) for k in after[env_id]}
        for env_id in IDS
    }
    result = {
        "benchmark": "single env step, before vs after (bench_env.py --quick, alternating)",
        "before_rev": args.before,
        "rounds": args.rounds,
        "before": before,
        "after": after,
        "after_over_before": ratio,
        "machine": runs["after"][-1]["machine"],
    }
    print(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
