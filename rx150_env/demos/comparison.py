"""``rx150 compare-demos``: a person's episodes against the expert's and a policy's, same seeds.

Each dataset is a LeRobot dataset written here (``rx150 collect --format lerobot``,
``rx150 teleop``, ...), whose ``meta/rx150.json`` gives every episode's seed. Only the seeds
present in every dataset are compared, so the same cubes and targets are behind every figure.
Per episode, from the stored frames:

| metric | how |
|---|---|
| ``success`` | the task's success at the episode's end (``rx150.json``) |
| ``time_to_place_s`` | first time from which ``next.success`` holds to the end; None if never |
| ``path_length_m`` | length of the end-effector path: DH FK of ``observation.state``'s joints |
| ``jerk_rms`` | RMS of the end effector's third finite difference at the dataset's fps (m/s^3) |
| ``min_ee_height_m`` | closest approach of the end effector (``ee_gripper``) to the desk (z = 0) |
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.arm.kinematics import NUM_ARM_JOINTS, ee_position
from rx150_env.errors import ConfigError
from rx150_env.yaml_io import write_json

__all__ = ["episode_metrics", "compare_demos", "METRICS"]

METRICS = ("success", "time_to_place_s", "path_length_m", "jerk_rms", "min_ee_height_m")


def _metrics(state: np.ndarray, success: np.ndarray, fps: int, final: bool) -> dict[str, Any]:
    ee = ee_position(np.asarray(state, dtype=np.float64)[:, :NUM_ARM_JOINTS])
    steps = np.linalg.norm(np.diff(ee, axis=0), axis=1)
    jerk = np.diff(ee, n=3, axis=0) * fps**3
    ok = np.asarray(success, dtype=bool).reshape(-1)
    # The first frame from which the task stays successful to the end.
    tail = np.flatnonzero(~ok)
    first = 0 if tail.size == 0 else int(tail[-1]) + 1
    placed = final and first < ok.size
    return {
        "success": bool(final),
        "time_to_place_s": (first + 1) / fps if placed else None,
        "path_length_m": float(steps.sum()),
        "jerk_rms": float(np.sqrt(np.mean(np.sum(jerk**2, axis=1)))) if len(jerk) else 0.0,
        "min_ee_height_m": float(ee[:, 2].min()),
    }


def episode_metrics(root: str | Path) -> tuple[str, list[dict[str, Any]]]:
    """``(label, per-episode metrics with their seeds)`` of one dataset."""
    from rx150_env.demos.lerobot_dataset import episode_arrays, load_lerobot, read_rx150_meta

    meta = read_rx150_meta(root)
    dataset = load_lerobot(root)
    out = []
    for i, record in enumerate(meta["episodes"]):
        cols = episode_arrays(dataset, i)
        m = _metrics(
            cols["observation.state"], cols["next.success"], int(dataset.fps), record["success"]
        )
        out.append({"seed": int(record["seed"]), **m})
    return f"{dataset.repo_id} ({meta.get('source', '?')})", out


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def mean(key: str) -> float | None:
        vals = [r[key] for r in rows if r[key] is not None]
        return float(np.mean(vals)) if vals else None

    times = [r["time_to_place_s"] for r in rows if r["time_to_place_s"] is not None]
    return {
        "episodes": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "median_time_to_place_s": float(np.median(times)) if times else None,
        "mean_path_length_m": mean("path_length_m"),
        "mean_jerk_rms": mean("jerk_rms"),
        "min_ee_height_m": float(min(r["min_ee_height_m"] for r in rows)),
    }


def compare_demos(roots: list[str | Path], out: str | Path | None = None) -> dict[str, Any]:
    """Compare datasets on their common seeds; with ``out``, write ``compare_demos.json`` and
    ``compare_demos.png`` there.

    Raises:
        ConfigError: fewer than two datasets, or no seed common to all of them.
    """
    if len(roots) < 2:
        raise ConfigError(f"datasets: give at least two to compare; got {len(roots)}")
    loaded = [episode_metrics(r) for r in roots]
    common = set.intersection(*({e["seed"] for e in eps} for _, eps in loaded))
    if not common:
        raise ConfigError("datasets share no episode seed; collect them on the same seeds")
    table = []
    for (label, eps), root in zip(loaded, roots, strict=True):
        by_seed = {e["seed"]: e for e in eps}
        rows = [by_seed[s] for s in sorted(common)]
        table.append({"dataset": label, "path": str(root), **_summary(rows), "per_episode": rows})
    result = {"seeds": sorted(common), "table": table}
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        write_json(folder / "compare_demos.json", result)
        _plot(table, folder / "compare_demos.png")
    return result


def _plot(table: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [t["dataset"].split(" ")[0].split("/")[-1] for t in table]
    panels = (
        ("success_rate", "success rate", 1.0),
        ("median_time_to_place_s", "median time to place (s)", 1.0),
        ("mean_path_length_m", "end-effector path (m)", 1.0),
        ("mean_jerk_rms", "RMS jerk (m/s^3)", 1.0),
        ("min_ee_height_m", "closest approach to desk (mm)", 1000.0),
    )
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.2))
    for ax, (key, title, scale) in zip(axes, panels, strict=True):
        vals = [np.nan if t[key] is None else t[key] * scale for t in table]
        ax.bar(range(len(vals)), vals, color=[f"C{i}" for i in range(len(vals))])
        ax.set_xticks(range(len(vals)), labels, rotation=30, ha="right", fontsize=8)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"{table[0]['episodes']} common seeds", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
