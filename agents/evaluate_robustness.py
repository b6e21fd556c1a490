"""Robustness table: policies nominal vs randomised on the same held-out episodes.

``python agents/evaluate_robustness.py [--ppo NAME=RUN ...] [--no-baselines] [--out FILE]``
(``--ablation N``: the seed-mission baseline with one recipe key at a time instead)
runs ``rx150_env.rl.robustness.evaluate_robustness`` and merges its suites into ``--out``
(default ``results/robustness.json``; suites already there and not rerun are kept), then
prints the markdown table of everything in the file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rx150_env.rl.robustness import ablate_recipe, evaluate_robustness, markdown_table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ppo", action="append", default=[], metavar="NAME=RUN")
    ap.add_argument("--no-baselines", action="store_true")
    ap.add_argument("--reach-episodes", type=int, default=200)
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--seed-mission-episodes", type=int, default=20)
    ap.add_argument("--out", default="results/robustness.json")
    ap.add_argument(
        "--ablation",
        type=int,
        default=0,
        metavar="N",
        help="instead: the seed-mission baseline with one recipe key at a time, N seeds each, "
        "written to the 'ablation' entry of --out",
    )
    args = ap.parse_args()
    out = Path(args.out)
    if args.ablation:
        merged = json.loads(out.read_text()) if out.is_file() else {}
        merged["ablation"] = ablate_recipe(episodes=args.ablation, progress=print)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(merged, indent=2))
        return
    runs = dict(item.split("=", 1) for item in args.ppo)
    new = evaluate_robustness(
        runs,
        baselines=not args.no_baselines,
        reach_episodes=args.reach_episodes,
        waypoint_missions=args.missions,
        seed_mission_episodes=args.seed_mission_episodes,
        progress=print,
    )
    merged = json.loads(out.read_text()) if out.is_file() else {**new, "results": {}}
    merged.setdefault("results", {})
    if (
        merged.setdefault("randomize", new["randomize"]) != new["randomize"]
        or merged.setdefault("first_seed", new["first_seed"]) != new["first_seed"]
    ):
        raise SystemExit(f"{out} holds another recipe or seed set; choose another --out")
    merged["results"].update(new["results"])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(merged, indent=2))
    print(markdown_table(merged))


if __name__ == "__main__":
    main()
