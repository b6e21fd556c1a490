"""Plot lerobot-train's logged loss against the step (the ACT pick-and-place run's curve).

Usage: python agents/plot_lerobot_train_log.py OUT.png LOG[:START[:STEPS]] [...]
Each LOG is lerobot-train's output; START is the step its stage began from (a stage
initialised from an earlier stage's checkpoint at that step; default 0), STEPS how many of
its steps the next stage kept (its checkpoint; default all). Writes OUT.png and OUT.json.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# lerobot-train logs every log_freq steps; it prints the step rounded past 999 ("step:6K"),
# so the step of the i-th line is i * log_freq, log_freq read from the first (exact) line.
STEP = re.compile(r"step:([0-9.]+)([KMB]?) .*? loss:([0-9.]+)")


def main(out: str, logs: list[str]) -> None:
    points: list[tuple[int, float, int]] = []
    for stage, arg in enumerate(logs):
        log, _, rest = arg.partition(":")
        start, _, kept = rest.partition(":")
        offset = int(start or 0)
        last = int(kept) if kept else None
        lines = list(STEP.finditer(Path(log).read_text(errors="replace")))
        if not lines:
            continue
        if lines[0].group(2):
            raise SystemExit(f"{log}: the first logged step must be below 1000 (log_freq)")
        freq = int(lines[0].group(1))
        for i, m in enumerate(lines, 1):
            if last is None or i * freq <= last:
                points.append((offset + i * freq, float(m.group(3)), stage))
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for stage in sorted({p[2] for p in points}):
        xs = [p[0] for p in points if p[2] == stage]
        ys = [p[1] for p in points if p[2] == stage]
        label = f"stage {stage + 1}" if len(logs) > 1 else None
        ax.plot(xs, ys, marker=".", label=label)
    ax.set_xlabel("optimiser step (batch 64)")
    ax.set_ylabel("L1 loss (normalised actions)")
    ax.set_title("ACT on the expert's pick-and-place episodes")
    ax.set_yscale("log")
    if len(logs) > 1:
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    Path(out).with_suffix(".json").write_text(
        json.dumps([{"step": s, "loss": v, "stage": g + 1} for s, v, g in points], indent=1) + "\n"
    )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
