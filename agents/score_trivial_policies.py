"""Reference points for the reward scales: zero, random and hold-still policies.

``python agents/score_trivial_policies.py`` scores each on 10 random missions and the seed
mission (RX150Waypoints-v0) and on 100 targets (RX150Reach-v0), seeds from 3,000,000, and writes
``results/trivial_policies.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.rl.scripted_scores import score_trivial_policies


def main() -> None:
    out = score_trivial_policies()
    path = Path("results/trivial_policies.json")
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
