"""Evaluate a trained run: ``python agents/evaluate.py RUN_DIR [rx150 evaluate options]``.

The same as ``rx150 evaluate RUN_DIR``: reloads ``model.zip`` with the saved normalisation
statistics (``vecnormalize.npz``), runs it and the scripted baseline on the same held-out
episodes (reset seeds from ``rx150_env.rl.training.TEST_SEED_BASE``), prints the comparison table
and writes ``evaluate.json`` (into ``runs/evaluate/<run name>/``, or ``--out``).
"""

from __future__ import annotations

import sys

from rx150_env.cli.app import main

if __name__ == "__main__":
    sys.exit(main(["evaluate", *sys.argv[1:]]))
