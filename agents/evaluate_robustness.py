"""Robustness table: policies nominal vs randomised on the same held-out episodes.

``python agents/evaluate_robustness.py [--ppo NAME=RUN ...] [--no-baselines] [--out FILE]``
runs ``rx150_env.robustness.evaluate_robustness`` and merges its suites into ``--out``
(default ``results/robustness.json``; suites already there and not rerun are kept), then
prints the markdown table of everything in the file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rx150_env.robustness import evaluate_robustness, markdown_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ppo", action="append", default=[], metavar="NAME=RUN")
    ap.add_argument("--no-baselines", action="store_true")
    ap.add_argument("--reach-episodes", type=int, default=200)
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--seed-mission-episodes", type=int, default=20)
    ap.add_argument("--out", default="results/robustness.json")
    args = ap.parse_args()
    runs = dict(item.split("=", 1) for item in args.ppo)
    new = evaluate_robustness(
        runs,
        baselines=not args.no_baselines,
        reach_episodes=args.reach_episodes,
        waypoint_missions=args.missions,
        seed_mission_episodes=args.seed_mission_episodes,
        progress=print,
    )
    out = Path(args.out)
    merged = json.loads(out.read_text()) if out.is_file() else {**new, "results": {}}
    if merged.get("randomize") != new["randomize"] or merged.get("first_seed") != new["first_seed"]:
        raise SystemExit(f"{out} holds another recipe or seed set; choose another --out")
    merged["results"].update(new["results"])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(merged, indent=2))
    print(markdown_table(merged))


if __name__ == "__main__":
    main()
