"""docs/viewer.md's commands run as written (its bash block, in a fresh folder). Slow: run with
``RX150_RUN_SLOW=1``."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOC = (REPO / "docs" / "viewer.md").read_text()

pytestmark = pytest.mark.skipif(
    not os.environ.get("RX150_RUN_SLOW"), reason="slow: run with RX150_RUN_SLOW=1"
)


def test_the_docs_commands_run(tmp_path: Path) -> None:
    (code,) = re.findall(r"```bash\n(.*?)```", DOC, flags=re.S)
    for name in ("agents", "examples", "configs"):
        (tmp_path / name).symlink_to(REPO / name)
    env = {**os.environ, "PYTHONPATH": str(REPO), "DISPLAY": "", "WAYLAND_DISPLAY": ""}
    for line in (ln.strip() for ln in code.splitlines()):
        if not line.startswith("rx150 "):
            continue
        cmd = [sys.executable, "-m", "rx150_env.cli", *shlex.split(line)[1:]]
        out = subprocess.run(
            cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert out.returncode == 0, f"{line}: {out.stderr}"
    for page in (
        "runs/view/waypoints.html",
        "runs/square-replay/replay.html",
        "runs/view/pickplace-ep1.html",
    ):
        assert (tmp_path / page).read_text().startswith("<!DOCTYPE html>"), page
