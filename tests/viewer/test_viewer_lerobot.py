"""A LeRobot dataset episode in the viewer: its actions replayed from its seed reproduce its
stored rewards. Runs in ``.venv-lerobot`` (``make test-lerobot``); skipped where LeRobot is not
installed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lerobot", reason="LeRobot lives in .venv-lerobot (scripts/setup_lerobot.sh)")
pytestmark = pytest.mark.lerobot

from rx150_env.demos.lerobot_dataset import (  # noqa: E402
    collect_lerobot,
    episode_arrays,
    load_lerobot,
)
from rx150_env.policies import PickPlaceExpert  # noqa: E402
from rx150_env.viewer import view  # noqa: E402


def test_a_lerobot_episode_is_replayed_to_its_stored_rewards(tmp_path: Path) -> None:
    root = collect_lerobot("RX150PickPlace-v0", PickPlaceExpert, 2, tmp_path / "data", seed=3)
    page = view(root, episode=1)
    rec = page.recording
    assert rec.kind == "dataset" and rec.summary["seed"] == 4
    assert rec.summary["max |replayed - stored reward|"] == 0.0
    stored = episode_arrays(load_lerobot(root), 1)
    series = next(s for p in rec.plots for s in p.series if s.name == "reward (stored)")
    np.testing.assert_array_equal(series.values[1:], np.ravel(stored["next.reward"]))
    assert rec.time.size == len(stored["action"]) + 1
    assert page.html.startswith("<!DOCTYPE html>")
