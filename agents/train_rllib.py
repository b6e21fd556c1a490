"""RLlib PPO on an RX150 id, evaluated like ``rx150 evaluate`` (``rx150_env.rl.rllib_ppo``).

The env runners build their envs with ``gymnasium.make_vec("rx150_env:<id>", ...)``: the
batched env with ``--vectorize-mode vector_entry_point`` (default), ``SyncVectorEnv`` of plain
envs with ``sync``. Needs the ray extra (``pip install -e .[ray]``). Writes ``--out``
(``rllib.json``, ``module.npz``, ``evaluate.json``)::

    python agents/train_rllib.py --iterations 50 --out runs/rllib_reach
    python agents/train_rllib.py --iterations 3 --num-env-runners 2 --vectorize-mode sync
"""

from __future__ import annotations

import argparse
import json
import sys

from rx150_env.errors import RX150Error
from rx150_env.rl.rllib_ppo import DEFAULTS, VECTORIZE_MODES, train_rllib


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default=DEFAULTS["env_id"], help="a registered id")
    p.add_argument("--iterations", type=int, default=DEFAULTS["iterations"])
    p.add_argument("--num-env-runners", type=int, default=DEFAULTS["num_env_runners"])
    p.add_argument("--envs-per-runner", type=int, default=DEFAULTS["num_envs_per_env_runner"])
    p.add_argument("--vectorize-mode", choices=VECTORIZE_MODES, default=DEFAULTS["vectorize_mode"])
    p.add_argument(
        "--rollout-fragment-length", type=int, default=DEFAULTS["rollout_fragment_length"]
    )
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"])
    p.add_argument(
        "--eval-episodes", type=int, help="held-out episodes (default: as rx150 evaluate)"
    )
    p.add_argument("--out", default="runs/rllib_reach")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier output in --out")
    args = p.parse_args(argv)
    settings = {
        "env_id": args.env,
        "iterations": args.iterations,
        "num_env_runners": args.num_env_runners,
        "num_envs_per_env_runner": args.envs_per_runner,
        "vectorize_mode": args.vectorize_mode,
        "rollout_fragment_length": args.rollout_fragment_length,
        "seed": args.seed,
        "eval_episodes": args.eval_episodes,
    }
    if args.env != DEFAULTS["env_id"]:
        settings["env_kwargs"] = {}
    try:
        summary = train_rllib(args.out, settings, overwrite=args.overwrite)
    except RX150Error as exc:
        print(f"train_rllib: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({k: summary[k] for k in ("env_runner_envs", "wall_s", "evaluate")}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
