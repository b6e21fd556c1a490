"""``rx150 view SOURCE`` and the ``--view`` of ``evaluate`` and ``replay``: write a run's
browser page and open it where there is a browser to open (``rx150_env.viewer``)."""

from __future__ import annotations

import argparse
import os
import sys
import webbrowser
from pathlib import Path
from typing import Any

from rx150_env.cli.common import TRUST_PICKLE_HELP
from rx150_env.errors import ConfigError
from rx150_env.logs.joint_log import MAX_GAP_S

__all__ = ["add_view_arguments", "cmd_view_source", "write_page"]

#: Where pages go without ``--out``.
DEFAULT_DIR = Path("runs") / "view"


def _has_browser() -> bool:
    # Without a display, webbrowser would start a text browser in the terminal (and block).
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def write_page(page: Any, out: str | Path, open_it: bool, announce: bool = True) -> Path:
    """Save ``page`` (a ``ViewPage``) to ``out``, print where (``announce``), and open it in a
    browser when ``open_it`` and there is a display."""
    path = page.save(out)
    if announce:
        size = len(page) / 1e6
        print(f"wrote {path} ({size:.2f} MB): open it in a browser (no network or server needed)")
    if open_it and _has_browser():
        webbrowser.open(path.resolve().as_uri())
    return path


def _default_name(source: str) -> str:
    p = Path(source)
    name = p.stem if p.suffix in (".csv", ".bag", ".db3", ".mcap") else p.name
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "view"


def cmd_view_source(args: argparse.Namespace) -> int:
    """``rx150 view SOURCE``: the page of a log, a replay, a run, an env id or a dataset."""
    from rx150_env.viewer import view

    out = Path(args.out) if args.out else None
    if out is not None and out.is_dir():
        raise ConfigError(f"--out {args.out!r} is a folder, not a file name")
    log_kwargs = {"max_gap": args.max_gap, "robot_name": args.robot_name}
    page = view(
        args.source,
        seed=args.seed,
        episode=args.episode,
        mission=args.mission,
        replay=args.replay,
        params=args.params,
        trust_pickle=args.trust_pickle,
        log_kwargs=log_kwargs,
    )
    if out is None:
        suffix = "-replay" if args.replay else ""
        DEFAULT_DIR.mkdir(parents=True, exist_ok=True)
        out = DEFAULT_DIR / f"{_default_name(args.source)}{suffix}.html"
    write_page(page, out, not args.no_open)
    return 0


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``rx150 view SOURCE`` (the source itself is optional: without it,
    ``rx150 view`` is MuJoCo's interactive viewer)."""
    p.add_argument(
        "source",
        nargs="?",
        help="a joint log (bag, CSV, run-script --log folder), a run folder, an env id "
        "(its scripted episode) or a Minari/LeRobot dataset: written as one HTML page "
        "(default: the interactive MuJoCo viewer, which needs a display)",
    )
    p.add_argument(
        "--out", help="the page's file, its folder created (default runs/view/<source>.html)"
    )
    p.add_argument("--no-open", action="store_true", help="write the page, do not open it")
    p.add_argument("--seed", type=int, help="env id or run: the episode's seed")
    p.add_argument("--episode", type=int, default=0, help="dataset: which episode (default 0)")
    p.add_argument("--mission", help="log: score it against this mission (seed | FILE.yaml)")
    p.add_argument("--replay", action="store_true", help="log: show it beside its twin")
    p.add_argument("--params", help="log with --replay: identified parameters (YAML)")
    p.add_argument(
        "--max-gap",
        type=float,
        default=MAX_GAP_S,
        help=f"log: largest gap between samples (s, default {MAX_GAP_S:g})",
    )
    p.add_argument("--robot-name", default="rx150", help="bag topic namespace (default rx150)")
    p.add_argument("--trust-pickle", action="store_true", help=TRUST_PICKLE_HELP)
