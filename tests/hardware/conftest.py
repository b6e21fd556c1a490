"""Every hardware test ends in bounded time: a test still running after ``LIMIT_S`` fails.

The simulated chain answers from a thread, so every client of it here allows
``chain_sim.SIM_LATENCY_MS`` of latency (a packet timeout of about half a second): with the
SDK's U2D2 timeout (34 ms) a loaded machine (``pytest -n 2`` beside other jobs) reads as a
silent servo."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from time_limit import time_limit

LIMIT_S = 90


@pytest.fixture(autouse=True)
def _bounded_time() -> Iterator[None]:
    with time_limit(LIMIT_S, "hardware test"):
        yield


@pytest.fixture
def chain() -> Iterator:
    pytest.importorskip("dynamixel_sdk")
    from rx150_env.hardware.chain_sim import SimulatedChain

    with SimulatedChain(record=False) as c:
        yield c
