"""The tests that send SIGINT pass when the suite is started from a shell that ignores it
(``nohup make test``, ``make test &`` in a script; issue 30 §5)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Every test that interrupts its own process with SIGINT.
INTERRUPTING = (
    "tests/hardware/test_driver.py::test_ctrl_c_and_exceptions_switch_the_torque_off",
    "tests/rl/test_run_safety.py::test_ctrl_c_saves_the_run_and_resume_finishes_it",
)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what nohup and a script's & do


@pytest.mark.skipif(not os.environ.get("RX150_RUN_SLOW"), reason="slow: RX150_RUN_SLOW=1")
def test_interrupting_tests_pass_with_sigint_ignored_by_the_starting_shell() -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *INTERRUPTING],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=900,
        preexec_fn=_ignore_sigint, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:]
    assert "2 passed" in done.stdout
