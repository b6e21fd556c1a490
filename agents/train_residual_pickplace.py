"""Residual PPO on the frozen pick-and-place clone (``rx150_env.rl.residual``).

    python agents/train_residual_pickplace.py --config configs/residual_ppo_pickplace.yaml \\
        --seed 0 --out runs/residual_ppo_pickplace_s0

Writes the run folder (``config.yaml``, ``base_actor.npz``, ``residual.npz``: the best
validation evaluation, ``last/residual.npz``, ``progress.json``: the validation curve), which
``rx150 evaluate`` loads like any shipped policy. The run goes through the one
``rx150_env.rl.training.train`` (as ``rx150 train --config configs/residual_ppo_pickplace.yaml``
does), named after ``--out``; an existing, non-empty ``--out`` is refused.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rx150_env.errors import RX150Error
from rx150_env.rl.residual import load_residual_config
from rx150_env.rl.training import train


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="residual config (YAML)")
    parser.add_argument("--seed", type=int, default=None, help="replaces the config's seed")
    parser.add_argument("--out", required=True, help="run folder to write")
    args = parser.parse_args(argv)
    try:
        cfg = load_residual_config(args.config)
        if args.seed is not None:
            cfg["seed"] = args.seed
        out = Path(args.out)
        run = train({**cfg, "name": out.name}, out.parent)
    except RX150Error as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    record = json.loads((run / "progress.json").read_text())
    print(json.dumps({k: record[k] for k in ("best", "wall_s", "steps", "steps_per_s")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
