"""The robustness evaluation: per-episode figures, cells, the table, and a small real run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rx150_env.rl.evaluation import EpisodeLog
from rx150_env.rl.robustness import (
    ablate_recipe,
    cell,
    episode_figures,
    evaluate_robustness,
    markdown_table,
)


def test_cells_are_mean_and_spread() -> None:
    c = cell([1.0, 2.0, 3.0])
    assert c == {"mean": 2.0, "spread": 1.0, "n": 3}  # sample standard deviation
    r = cell([1.0, 1.0, 1.0, 0.0], rate=True)
    assert r["mean"] == 0.75 and r["spread"] == pytest.approx(math.sqrt(0.75 * 0.25 / 4))


def test_episode_figures_reach_and_unscored() -> None:
    log = EpisodeLog(seed=0, times=np.zeros(1), joints=np.zeros((1, 5)), final_distance=0.004)
    assert episode_figures(log) == {"final_mm": 4.0, "success": 1.0}
    log.final_distance = 0.006
    assert episode_figures(log)["success"] == 0.0
    empty = EpisodeLog(seed=0, times=np.zeros(1), joints=np.zeros((1, 5)))
    assert episode_figures(empty) == {"success": 0.0}  # a physics error counts as a failure


def test_a_small_run_pairs_the_conditions_on_the_same_episodes(tmp_path) -> None:
    out = tmp_path / "r.json"
    result = evaluate_robustness(
        reach_episodes=3, waypoint_missions=1, seed_mission_episodes=1, out=out
    )
    assert json.loads(out.read_text()) == result
    rows = result["results"]
    assert set(rows) == {
        "waypoints_baseline/seed_mission",
        "waypoints_baseline/random_missions",
        "reach_baseline",
    }
    reach = rows["reach_baseline"]
    assert reach["nominal"]["success"]["n"] == reach["randomized"]["success"]["n"] == 3
    # The nominal Reach baseline is exact; randomisation moves the arm off its IK solution.
    assert reach["nominal"]["final_mm"]["mean"] < reach["randomized"]["final_mm"]["mean"]
    table = markdown_table(result)
    assert table.count("\n") == 2 + len(rows) - 1 and "`reach_baseline` | 3 |" in table


def test_ablation_applies_one_key_at_a_time() -> None:
    out = ablate_recipe({"command_delay": 0.01, "payload_mass": 0.1}, episodes=1)
    assert list(out) == ["none", "payload_mass", "command_delay", "all"]
    # A 10 ms delay on the seed mission's fast last waypoint costs millimetres; none costs none.
    assert out["none"]["worst_waypoint_mm"]["mean"] < 5.0
    assert (
        out["command_delay"]["worst_waypoint_mm"]["mean"] > out["none"]["worst_waypoint_mm"]["mean"]
    )
