"""The table of a sweep: each trial's outcome read back, the settings' figures as mean and
spread over seeds, the best run, and the Markdown of it all (``table.md``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from rx150_env.errors import LoadError
from rx150_env.registration import TASKS, env_entry
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import read_text

__all__ = [
    "SPEC_FILE",
    "MAX_SPEC_BYTES",
    "UNFINISHED",
    "FAILED",
    "primary_figure",
    "rank_key",
    "read_json_object",
    "trial_outcome",
    "sweep_table",
    "table_markdown",
]

SPEC_FILE = "sweep.json"
#: Largest sweep.json / trial outcome read back (bytes).
MAX_SPEC_BYTES = 4 * 1024 * 1024
#: Table statuses of trials that a ``--resume`` runs (again).
UNFINISHED = ("interrupted", "not run")
#: Table statuses of trials that failed: the sweep exits non-zero and names them.
FAILED = ("error", "diverged")


def primary_figure(env_id: str) -> tuple[str, str]:
    """The figure a sweep ranks by and its direction: the task's first ``rx150 evaluate``
    figure (Reach: ``success_rate``, ``max``; Waypoints: ``rms_error_m``, ``min``)."""
    name = TASKS[env_entry(env_id).task][0]
    return name, "min" if name.endswith("_m") else "max"


def rank_key(figures: dict[str, Any], names: tuple[str, ...]) -> tuple[float, ...]:
    """A trial's rank key: its figures in the task's order, each signed so that larger is
    better (distances and errors count down), so that ties on the first figure (every trial at
    0 % success, say) go to the next; the lag, often undefined, is left out."""
    key = []
    for name in names:
        if name == "lag_s":
            continue
        value = figures.get(name)
        value = float(value) if isinstance(value, (int, float)) else math.nan
        value = -math.inf if not math.isfinite(value) else value
        key.append(-value if name.endswith("_m") and math.isfinite(value) else value)
    return tuple(key)


def read_json_object(path: Path, what: str) -> dict[str, Any]:
    """A JSON object of the sweep folder (``what`` names it in messages), size-limited.

    Raises:
        LoadError: unreadable, too large, not JSON, or not an object.
    """
    try:
        data = json.loads(read_text(path, what, MAX_SPEC_BYTES))
    except ValueError as exc:
        raise LoadError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise LoadError(f"{path}: not a JSON object")
    return data


def trial_outcome(sweep: Path, trial: str) -> dict[str, Any] | None:
    """What came of ``trial`` (``trials/<trial>.json``), or None if nothing has yet."""
    path = sweep / "trials" / f"{trial}.json"
    return read_json_object(path, "trial outcome") if path.is_file() else None


def _spread(values: list[float]) -> dict[str, Any]:
    if not values:
        return {"mean": None, "sd": None, "min": None, "max": None}
    a = np.asarray(values, dtype=float)
    return {
        "mean": float(a.mean()),
        "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        "min": float(a.min()),
        "max": float(a.max()),
    }


def sweep_table(out: str | Path, shown: str | Path | None = None) -> dict[str, Any]:
    """The table of the sweep in ``out`` from its trial outcomes: per setting the primary
    figure's mean, sample standard deviation and range over the complete seeds and the mean
    wall-clock per trial; every trial's row; the best complete run (by the task's figures in
    order, ``rank_key``; its folder relative to ``out``; the ``rx150 evaluate`` command with
    ``shown``, default ``out``, in front)."""
    out = Path(out)
    shown = out if shown is None else Path(shown)
    spec = read_json_object(out / SPEC_FILE, "sweep spec")
    env_id = spec["config"]["env_id"]
    figure, mode = primary_figure(env_id)
    names = TASKS[env_entry(env_id).task]
    rows = []
    for name, trial in spec["trials"].items():
        # No outcome: stopped while it ran (its run folder begun), or never started.
        started = (out / "runs" / name / "config.yaml").is_file()
        o = trial_outcome(out, name) or {"status": "interrupted" if started else "not run"}
        rows.append(
            {
                "trial": name,
                "setting": trial["setting"],
                "seed": trial["seed"],
                "status": o.get("status"),
                "figures": o.get("figures"),
                "wall_s": o.get("wall_s"),
                "train_wall_s": o.get("train_wall_s"),
                "run": o.get("run", f"runs/{name}"),
                "error": o.get("error"),
            }
        )
    settings = []
    for i, point in enumerate(spec["settings"]):
        mine = [r for r in rows if r["setting"] == i]
        done = [r for r in mine if r["status"] == "complete"]
        settings.append(
            {
                "setting": i,
                "values": point,
                "trials": len(mine),
                "complete": len(done),
                "figures": {k: _spread([r["figures"][k] for r in done]) for k in names},
                "wall_s": _spread([r["wall_s"] for r in mine if r["wall_s"] is not None]),
            }
        )
    done = [r for r in rows if r["status"] == "complete"]
    best = None
    if done:
        b = max(done, key=lambda r: rank_key(r["figures"], names) + (-r["seed"],))
        best = {
            "trial": b["trial"],
            "run": b["run"],
            figure: b["figures"][figure],
            "evaluate": f"rx150 evaluate {shown / b['run']}",
        }
    return {
        "env_id": env_id,
        "figure": figure,
        "mode": mode,
        "failed": [r["trial"] for r in rows if r["status"] in FAILED],
        "episodes": spec["episodes"],
        "grid": spec["grid"],
        "seeds": spec["seeds"],
        "settings": settings,
        "trials": rows,
        "best": best,
    }


def _fmt(value: Any, figure: str) -> str:
    if value is None:
        return "-"
    if figure.endswith("_rate") or figure.endswith("_fraction"):
        return f"{100 * value:.1f} %"
    if figure.endswith("_m"):
        return f"{1000 * value:.2f} mm"
    return f"{value:.3g}"


def _pm(spread: dict[str, Any], figure: str) -> str:
    if spread["mean"] is None:
        return "-"
    return f"{_fmt(spread['mean'], figure)} ± {_fmt(spread['sd'], figure)}"


def table_markdown(table: dict[str, Any]) -> str:
    """``table.json`` as Markdown: settings (mean +- sd over seeds, range), then trials."""
    fig = table["figure"]
    names = list(table["settings"][0]["figures"]) if table["settings"] else [fig]
    extra = next((n for n in names if n != fig and n.startswith("mean_")), None)
    keys = list(table["grid"])
    lines = [
        f"# Sweep: {table['env_id']}, {len(table['seeds'])} seeds per setting",
        "",
        f"Figure: `{fig}` ({table['mode']} is best) of `rx150 evaluate` on "
        f"{table['episodes']} validation episodes per trial (seeds from "
        f"{VALIDATION_SEED_BASE}; the test range stays for the chosen run); mean ± sample SD "
        "over the complete seeds, and their range.",
        "",
        "| setting |"
        + "".join(f" `{k}` |" for k in keys)
        + f" complete | {fig} mean ± sd | range |"
        + (f" {extra} mean ± sd |" if extra else "")
        + " wall s / trial |",
        "|---|" + "---|" * len(keys) + "---|---|---|" + ("---|" if extra else "") + "---|",
    ]
    for s in table["settings"]:
        f = s["figures"][fig]
        sd = "-" if f["sd"] is None else _fmt(f["sd"], fig)
        rng = "-" if f["min"] is None else f"{_fmt(f['min'], fig)} - {_fmt(f['max'], fig)}"
        wall = "-" if s["wall_s"]["mean"] is None else f"{s['wall_s']['mean']:.0f}"
        lines.append(
            f"| {s['setting']} |"
            + "".join(f" {s['values'][k]} |" for k in keys)
            + f" {s['complete']}/{s['trials']} | {_fmt(f['mean'], fig)} ± {sd} | {rng} |"
            + (f" {_pm(s['figures'][extra], extra)} |" if extra else "")
            + f" {wall} |"
        )
    lines += [
        "",
        f"| trial | seed | status | {fig} |"
        + (f" {extra} |" if extra else "")
        + " wall s | note |",
        "|---|---|---|---|" + ("---|" if extra else "") + "---|---|",
    ]
    for r in table["trials"]:
        figs = r["figures"] or {}
        wall = "-" if r["wall_s"] is None else f"{r['wall_s']:.0f}"
        note = (r["error"] or "").replace("|", "/")[:160]
        lines.append(
            f"| {r['trial']} | {r['seed']} | {r['status']} | {_fmt(figs.get(fig), fig)} |"
            + (f" {_fmt(figs.get(extra), extra)} |" if extra else "")
            + f" {wall} | {note} |"
        )
    failed = table.get("failed") or []
    if failed:
        lines += [
            "",
            f"**{len(failed)} trial(s) failed** (the note says why): {', '.join(failed)}.",
        ]
    if table["best"] is not None:
        lines += ["", f"Best run: `{table['best']['run']}`: `{table['best']['evaluate']}`."]
    return "\n".join(lines) + "\n"
