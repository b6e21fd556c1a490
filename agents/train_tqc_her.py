"""TQC + HER on RX150PickPlace-v0 with demonstrations: BC pre-training, then RL fine-tuning.

``python agents/train_tqc_her.py --config configs/tqc_her_pickplace.yaml --out runs/tqc``

A command-line face of ``rx150_env.rl.training.train``, which runs an off-policy config
(``algorithm: tqc``) through ``rx150_env.rl.offpolicy_training.train_offpolicy`` (the recipe,
the seeds and the files it writes are described there), into the new folder ``--out`` (its
name becomes the run's ``name``), with two overrides of the config. The same as
``rx150 train --config FILE --out PARENT``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.errors import check_number
from rx150_env.rl.offpolicy_config import load_offpolicy_config
from rx150_env.rl.training import train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--max-minutes", type=float, help="override max_minutes")
    parser.add_argument("--total-timesteps", type=int, help="override total_timesteps")
    args = parser.parse_args()
    cfg = load_offpolicy_config(args.config)
    if args.max_minutes is not None:
        cfg["max_minutes"] = check_number(args.max_minutes, "--max-minutes", 0.1, 10_000)
    if args.total_timesteps is not None:
        cfg["total_timesteps"] = check_number(
            args.total_timesteps, "--total-timesteps", 1, 10**9, integer=True
        )
    out = Path(args.out)
    cfg["name"] = out.name
    train(cfg, out.parent)


if __name__ == "__main__":
    main()
