"""SAC + HER on RX150PickPlace-v0 from a validated YAML config.

``python agents/train_sac_her.py --config configs/sac_her_pickplace.yaml --out runs/sac_her``

A command-line face of ``rx150_env.rl.sac_her.train_sac_her`` (the recipe, the seeds and the
files it writes are described there), with three overrides of the config.
"""

from __future__ import annotations

import argparse

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.errors import check_number
from rx150_env.rl.sac_her import DEMO_SEED, EVAL_SEED, add_demonstrations, train_sac_her
from rx150_env.rl.sac_her import load_sac_her_config as load_config

__all__ = ["DEMO_SEED", "EVAL_SEED", "load_config", "add_demonstrations", "main"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--max-minutes", type=float, help="override max_minutes")
    parser.add_argument("--eval-freq", type=int, help="override eval.freq")
    parser.add_argument("--eval-episodes", type=int, help="override eval.n_episodes")
    args = parser.parse_args()
    cfg = load_config(args.config)
    if args.max_minutes is not None:
        cfg["max_minutes"] = check_number(args.max_minutes, "--max-minutes", 0.1, 10_000)
    if args.eval_freq is not None:
        cfg["eval"]["freq"] = check_number(args.eval_freq, "--eval-freq", 1, 10**8, integer=True)
    if args.eval_episodes is not None:
        n = check_number(args.eval_episodes, "--eval-episodes", 1, 10**4, integer=True)
        cfg["eval"]["n_episodes"] = n
    train_sac_her(cfg, args.out)


if __name__ == "__main__":
    main()
