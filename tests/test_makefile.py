"""``make test`` says when the LeRobot tests never ran (issue 30 §7): a failing main suite
stops make before ``test-lerobot``, and the last line says so. Run with stand-in interpreters
(``false``) and the set-up targets taken as done (``-o``), so nothing is installed or run."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_a_failing_suite_says_the_lerobot_tests_did_not_run() -> None:
    done = subprocess.run(
        ["make", "-s", "-o", "setup", "-o", "setup-lerobot", "test", "PY=false", "PY_LEROBOT=true"],
        cwd=REPO, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert done.returncode != 0
    said = [ln for ln in done.stderr.splitlines() if ln.startswith("make test:")]
    assert said and "the LeRobot tests (make test-lerobot" in said[0], done.stderr
    assert "did not run" in said[0]
