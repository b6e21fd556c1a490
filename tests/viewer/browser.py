"""Headless Chromium for the viewer's tests: open a page, read its state, take a screenshot.

Debian's ``chromium`` package (``scripts/setup.sh`` installs it; CI runs that), run without a
display, a GPU or the network: ``--dump-dom`` gives the page's DOM once its scripts have run
(the page writes its state, ``window.rx150.state()``, into ``<pre id="rx150-state">``), and
``--screenshot`` a PNG; the time to show is the page's ``?t=`` query.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

#: Flags of every run: no sandbox (a container's root), software WebGL (SwiftShader), and
#: nothing that reaches the network.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--virtual-time-budget=4000",
)
TIMEOUT_S = 120  # one page load on a loaded 2-core machine with software GL


def chromium() -> str:
    """The browser's path (``RX150_CHROMIUM``, else ``chromium`` on the PATH); skips the test
    where there is none."""
    path = os.environ.get("RX150_CHROMIUM") or shutil.which("chromium")
    if not path:
        pytest.skip("chromium is not installed (scripts/setup.sh installs Debian's package)")
    return path


def _run(page: Path, query: str, out: list[str], profile: Path) -> str:
    url = page.resolve().as_uri() + (f"?{query}" if query else "")
    cmd = [chromium(), *FLAGS, f"--user-data-dir={profile}", *out, url]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    if proc.returncode != 0:
        raise AssertionError(f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return proc.stdout


def page_state(page: Path, query: str, profile: Path) -> tuple[dict[str, Any], str]:
    """The page's state after loading with ``query``, and its DOM."""
    dom = _run(page, query, ["--dump-dom"], profile)
    found = re.search(r'<pre id="rx150-state"[^>]*>(.*?)</pre>', dom, re.S)
    assert found, "the page wrote no state (its script failed?)"
    return json.loads(html.unescape(found.group(1))), dom


def screenshot(page: Path, query: str, profile: Path, size: str = "1200,760") -> np.ndarray:
    """The page as (H, W, 3) uint8 pixels after loading with ``query``."""
    from matplotlib.image import imread

    png = profile / f"shot-{abs(hash(query))}.png"
    _run(page, query, [f"--screenshot={png}", f"--window-size={size}"], profile)
    img = imread(png)
    return (255 * img[..., :3]).round().astype(np.uint8) if img.dtype != np.uint8 else img[..., :3]
