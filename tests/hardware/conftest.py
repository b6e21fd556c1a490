"""Every hardware test ends in bounded time: a test still running after ``LIMIT_S`` fails.

The simulated chain answers from a thread, so every client of it here allows
``chain_sim.SIM_LATENCY_MS`` of latency (a packet timeout of about half a second): with the
SDK's U2D2 timeout (34 ms) a loaded machine (``pytest -n 2`` beside other jobs) reads as a
silent servo."""

from __future__ import annotations

import signal
from collections.abc import Iterator

import pytest

LIMIT_S = 90


@pytest.fixture(autouse=True)
def _bounded_time() -> Iterator[None]:
    def expired(signum, frame):  # noqa: ANN001
        raise TimeoutError(f"hardware test ran past {LIMIT_S} s")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(LIMIT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture
def chain() -> Iterator:
    pytest.importorskip("dynamixel_sdk")
    from rx150_env.hardware.chain_sim import SimulatedChain

    with SimulatedChain(record=False) as c:
        yield c
