"""Plot off-policy pick-and-place curves: ``python agents/plot_pickplace_curve.py OUT.png
PROGRESS.json [LABEL=PROGRESS.json ...]``.

Reads ``progress.json`` files (``agents/train_tqc_her.py`` / ``agents/train_sac_her.py`` /
``agents/train_residual_pickplace.py``: one row per evaluation) and draws the success rate
against env steps and against wall-clock minutes, one line per file. The BC / DAgger rows
(``stage`` other than ``tqc``) are drawn at step 0 and at the wall clock they finished.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("runs", nargs="+", help="PROGRESS.json or LABEL=PROGRESS.json")
    parser.add_argument(
        "--title",
        default="RX150PickPlace-v0: success within 2 cm on the validation seeds of each run",
    )
    args = parser.parse_args()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for spec in args.runs:
        label, _, path = spec.rpartition("=")
        data = json.loads(Path(path).read_text())
        # train_tqc_her.py / train_sac_her.py write "progress", train_residual_pickplace.py
        # "evaluations" (the same row fields).
        rows = data["progress"] if "progress" in data else data["evaluations"]
        label = label or Path(path).parent.name
        steps = [r["steps"] for r in rows]
        rate = [100 * r["success_rate"] for r in rows]
        minutes = [r["wall_s"] / 60 for r in rows]
        a.plot(steps, rate, "o-", label=label)
        b.plot(minutes, rate, "o-", label=label)
    a.set_xlabel("env steps (RL)")
    a.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    b.set_xlabel("wall clock (min, 2 shared CPU cores)")
    for ax in (a, b):
        ax.set_ylabel("success (%)")
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(args.title)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
