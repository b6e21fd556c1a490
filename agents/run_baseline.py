"""Run the scripted baseline: ``python agents/run_baseline.py [rx150 baseline options]``.

The same as ``rx150 baseline``: cubic path through the mission's waypoints, IK per sample,
joint targets to the servos; prints the DH episode scores and writes the plots.
"""

from __future__ import annotations

import sys

from rx150_env.cli.app import main

if __name__ == "__main__":
    sys.exit(main(["baseline", *sys.argv[1:]]))
