"""SIGINT for tests that interrupt something, however the suite was started.

A shell that ignores SIGINT (``nohup``, ``&`` in a script) hands the ignored signal to pytest
and to every child it starts; Python then installs no KeyboardInterrupt handler. Tests that
send the signal restore its default first: ``default_sigint`` as a child's ``preexec_fn``, the
``sigint_raises`` fixture (tests/conftest.py) in the test's own process.
"""

from __future__ import annotations

import signal

__all__ = ["default_sigint"]


def default_sigint() -> None:
    """Give SIGINT its default disposition (a ``preexec_fn`` for a child to interrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
