"""The scripted pick-and-place expert's success on held-out seeds.

``python agents/score_pickplace_expert.py [--episodes 500] [--first-seed 100000]
[--object-size 0.03] [--out FILE]`` writes ``rx150_env.rl.scripted_scores.score_pickplace_expert``
(the success rate at the registered 2 cm threshold, final distances, first-success steps, the
failures' seeds, the wall-clock time) to ``results/pickplace_expert.json``. The tests use
seeds 0-7; seeds from 100,000 were never used while the expert was tuned.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.rl.scripted_scores import score_pickplace_expert


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--first-seed", type=int, default=100_000)
    parser.add_argument("--object-size", type=float, default=0.03, help="cube edge (m)")
    parser.add_argument(
        "--out", default=str(Path(__file__).parents[1] / "results" / "pickplace_expert.json")
    )
    args = parser.parse_args()
    result = score_pickplace_expert(args.episodes, args.first_seed, args.object_size)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("success_rate", "final_distance_m", "wall_s")}))


if __name__ == "__main__":
    main()
