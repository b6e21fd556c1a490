"""How the compensated baseline was tuned: an ablation of its options and a lookahead sweep.

``python agents/tune_baseline.py [--random N] [--out FILE]`` runs each configuration on the
seed mission and on N held-out random missions (seeds 100..) and writes one JSON file (default
``results/baseline_sweep.json``) plus a table on stdout. The README's baseline section quotes it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.rl.scripted_scores import baseline_table, tune_baseline


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=10, help="random missions per config")
    parser.add_argument("--out", default="results/baseline_sweep.json")
    args = parser.parse_args()
    result = tune_baseline(args.random)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(baseline_table(result))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
