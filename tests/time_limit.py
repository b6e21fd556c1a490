"""A bound on a test's wall-clock time, for tests that talk to a simulated device over a
pseudo-terminal: a hang there must fail the test, not the whole run."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator


@contextlib.contextmanager
def time_limit(seconds: int, what: str) -> Iterator[None]:
    """Raise ``TimeoutError`` in the main thread if the block runs past ``seconds``."""

    def expired(signum, frame):  # noqa: ANN001
        raise TimeoutError(f"{what} ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
