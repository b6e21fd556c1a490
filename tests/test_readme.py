"""The README's quick start runs as pasted: every Python block, and every ``rx150`` line of its
bash block, in a fresh folder that holds what the commands read (``agents/``, ``examples/``,
``configs/``). Slow (it trains nothing, but runs a few episodes and a script)."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
QUICK = README[README.index("## Quick start") : README.index("## Results")]
BLOCKS = re.findall(r"```(\w+)\n(.*?)```", QUICK, flags=re.S)

pytestmark = pytest.mark.skipif(
    not os.environ.get("RX150_RUN_SLOW"), reason="slow: run with RX150_RUN_SLOW=1"
)


def _folder(tmp_path: Path) -> Path:
    for name in ("agents", "examples", "configs"):
        (tmp_path / name).symlink_to(REPO / name)
    return tmp_path


def test_the_quick_start_has_python_and_shell_blocks() -> None:
    kinds = [k for k, _ in BLOCKS]
    assert kinds.count("python") >= 1 and kinds.count("bash") == 1


@pytest.mark.parametrize("index", [i for i, (k, _) in enumerate(BLOCKS) if k == "python"])
def test_python_blocks_run(index: int, tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-c", BLOCKS[index][1]],
        cwd=_folder(tmp_path),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "(8, 26) (8,)" in out.stdout  # the printed shapes are what the comment says


def test_shell_lines_run(tmp_path: Path) -> None:
    (code,) = [c for k, c in BLOCKS if k == "bash"]
    lines = [ln.split("#")[0].strip() for ln in code.splitlines()]
    lines = [ln for ln in lines if ln.startswith("rx150 ")]
    assert len(lines) >= 4
    rx150 = Path(sys.executable).with_name("rx150")
    cmd = [str(rx150)] if rx150.is_file() else [sys.executable, "-m", "rx150_env.cli"]
    cwd = _folder(tmp_path)
    for line in lines:
        out = subprocess.run(
            [*cmd, *shlex.split(line)[1:]],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert out.returncode == 0, f"{line}: {out.stderr[-2000:]}"
    assert (cwd / "runs" / "quickstart" / "pose.png").is_file()
    assert sorted(p.name for p in cwd.iterdir()) == ["agents", "configs", "examples", "runs"]
