"""Plot lerobot-train's logged loss against the step (the ACT pick-and-place run's curve).

Usage: python agents/plot_lerobot_train_log.py OUT.png LOG[:START] [LOG[:START]...]
Each LOG is lerobot-train's output; START is the step its stage began from (a stage
initialised from an earlier stage's checkpoint at that step; default 0). Writes OUT.png and
OUT.json.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STEP = re.compile(r"step:(\d+) .*? loss:([0-9.]+)")


def main(out: str, logs: list[str]) -> None:
    points: list[tuple[int, float, int]] = []
    for stage, arg in enumerate(logs):
        log, _, start = arg.partition(":")
        offset = int(start or 0)
        for m in STEP.finditer(Path(log).read_text(errors="replace")):
            points.append((offset + int(m.group(1)), float(m.group(2)), stage))
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for stage in sorted({p[2] for p in points}):
        xs = [p[0] for p in points if p[2] == stage]
        ys = [p[1] for p in points if p[2] == stage]
        ax.plot(xs, ys, marker=".", label=f"stage {stage + 1}")
    ax.set_xlabel("optimiser step (batch 64)")
    ax.set_ylabel("L1 loss (normalised actions)")
    ax.set_title("ACT on 200 expert pick-and-place episodes")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    Path(out).with_suffix(".json").write_text(
        json.dumps([{"step": s, "loss": v, "stage": g + 1} for s, v, g in points], indent=1) + "\n"
    )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
