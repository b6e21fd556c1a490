"""Train PPO on an rx150_env task from a YAML config: ``python agents/train_ppo.py --config FILE``.

The same as ``rx150 train`` (options ``--out``, ``--seed``, ``--name``, ``--timesteps``,
``--overwrite``, ``--resume RUN_DIR``, ``--trust-pickle``,
``--no-progress``); see ``rx150_env.rl.training`` for the config schema.
"""

from __future__ import annotations

import sys

from rx150_env.cli.app import main

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]]))
