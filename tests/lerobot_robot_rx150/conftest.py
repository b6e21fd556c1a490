"""The follower's tests run against the simulated servo chain on a pseudo-terminal, in bounded
time: a test still running after ``LIMIT_S`` fails (subprocesses have their own timeouts).

Every client of the chain allows ``chain_sim.SIM_LATENCY_MS`` of latency: its replies come
from a thread, which a loaded machine may leave unscheduled past the SDK's U2D2 timeout."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from time_limit import time_limit

LIMIT_S = 120


@pytest.fixture(autouse=True)
def _bounded_time() -> Iterator[None]:
    with time_limit(LIMIT_S, "follower test"):
        yield


@pytest.fixture
def chain() -> Iterator:
    """A simulated RX150 chain resting at the home pose (where the simulator's episodes
    start), keeping its 100 Hz joint log."""
    from rx150_env.hardware.chain_sim import SimulatedChain

    with SimulatedChain(start_pose="home", record=True) as c:
        yield c
