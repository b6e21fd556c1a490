"""Plot EvalCallback learning curves of several runs: ``python agents/plot_learning_curves.py
OUT.png RUN_DIR [RUN_DIR ...]``.

Reads each run's ``evaluations.npz`` (written by SB3's EvalCallback on the fixed held-out seed
set) and draws the success rate (when the env reports ``is_success``) and the mean return
against environment steps, one line per run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--title", default="PPO learning curves (EvalCallback, held-out seeds)")
    args = parser.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=100)
    for run in args.runs:
        data = np.load(Path(run) / "evaluations.npz")
        steps = data["timesteps"] / 1e6
        label = Path(run).name
        if "successes" in data and data["successes"].size:
            axes[0].plot(steps, 100 * data["successes"].mean(axis=1), marker="o", label=label)
        axes[1].plot(steps, data["results"].mean(axis=1), marker="o", label=label)
    axes[0].set_ylabel("success rate [%]")
    axes[0].set_ylim(0, 102)  # a curve at 100 % stays visible above the frame
    axes[1].set_ylabel("mean return")
    for ax in axes:
        ax.set_xlabel("environment steps [millions]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(args.title)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
