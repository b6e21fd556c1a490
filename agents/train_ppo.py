"""Train PPO on an rx150_env task from a YAML config: ``python agents/train_ppo.py CONFIG``.

The same as ``rx150 train --config CONFIG``; see ``rx150_env.training`` for the schema.
"""

from __future__ import annotations

import argparse

from rx150_env.training import load_config, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", help="YAML config, e.g. configs/ppo_reach.yaml")
    parser.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    parser.add_argument("--seed", type=int, help="override the config's seed")
    parser.add_argument("--name", help="override the config's run name")
    parser.add_argument("--timesteps", type=int, help="override total_timesteps")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args()
    cfg = load_config(args.config)
    for key, value in (
        ("seed", args.seed),
        ("name", args.name),
        ("total_timesteps", args.timesteps),
    ):
        if value is not None:
            cfg[key] = value
    run = train(cfg, args.out, progress_bar=not args.no_progress)
    print(f"run written to {run}")


if __name__ == "__main__":
    main()
