"""Fine-tune a trained PPO run on a (new) config: ``python agents/finetune_ppo.py --config FILE
--init-from RUN [--out runs] [--timesteps N] [--name NAME]``.

The same as ``rx150 train --config FILE --init-from RUN``: the policy weights, optimiser state
and observation/return normalisation statistics start from ``RUN`` instead of from scratch,
and the new config's learning-rate schedule, env keywords (``randomize`` say) and budget
apply. Writes the same files as ``rx150 train`` plus ``finetune.json`` (where it started).
"""

from __future__ import annotations

import argparse

from rx150_env.rl.training import load_config, train


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", required=True, help="an rx150 train config (YAML)")
    ap.add_argument("--init-from", required=True, help="a run folder (model.zip, vecnormalize.npz)")
    ap.add_argument("--out", default="runs", help="parent folder of the run (default runs/)")
    ap.add_argument("--timesteps", type=int, default=None, help="override total_timesteps")
    ap.add_argument("--name", default=None, help="run folder name (default: the config's)")
    args = ap.parse_args()
    cfg = load_config(args.config)
    if args.timesteps is not None:
        cfg["total_timesteps"] = args.timesteps
    if args.name is not None:
        cfg["name"] = args.name
    print(train(cfg, args.out, progress_bar=False, init_from=args.init_from))


if __name__ == "__main__":
    main()
