"""Score pick-and-place actors on a range of reset seeds, on batched worlds.

    python agents/evaluate_pickplace_seeds.py RUN [RUN ...] --first-seed 6500000 --episodes 200 \\
        --out results/residual_ppo_pickplace/test.json

``RUN``: a run folder or shipped name whose policy acts on batches (``policy.npz``:
``offpolicy.ActorPolicy``; ``residual.npz``: ``residual.ResidualPolicy``), loaded with
``rx150_env.rl.pretrained.load_policy``. One episode per seed, deterministic actions, success
at the last step (``rx150_env.rl.residual.evaluate_seeds``); the same episodes as
``rx150 evaluate RUN --seed FIRST --episodes N`` on one world, in a fraction of its time.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rx150_env.errors import RX150Error
from rx150_env.rl.pretrained import load_policy
from rx150_env.rl.residual import evaluate_seeds
from rx150_env.yaml_io import write_atomic


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run folders or shipped names")
    parser.add_argument("--first-seed", type=int, required=True)
    parser.add_argument("--episodes", type=int, required=True)
    parser.add_argument("--out", default=None, help="JSON file to write (default: print only)")
    args = parser.parse_args(argv)
    results = {}
    try:
        for run in args.runs:
            policy, cfg = load_policy(run)
            if not hasattr(policy, "act"):
                raise RX150Error(f"{run}: its policy does not act on batches (an SB3 run?)")
            score = evaluate_seeds(policy, cfg["env_kwargs"], args.first_seed, args.episodes)
            results[str(run)] = score
            mm = 1000 * score["mean_final_distance_m"]
            print(
                f"{run}: {100 * score['success_rate']:.1f} % of {args.episodes} seeds from "
                f"{args.first_seed} (mean final distance {mm:.1f} mm)"
            )
    except RX150Error as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out:
        write_atomic(Path(args.out), json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
