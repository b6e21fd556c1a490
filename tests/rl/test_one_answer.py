"""One question, one answer (issue 30 §3): success is the task's own success in every output;
other distance rules have names of their own."""

from __future__ import annotations

import numpy as np
import pytest

from rx150_env.rl.evaluation import EpisodeLog, summarize


def _log(distance: float, success: bool) -> EpisodeLog:
    return EpisodeLog(
        seed=0,
        times=np.zeros(2),
        joints=np.zeros((2, 5)),
        final_distance=distance,
        target=np.zeros(3),
        success=success,
        total_reward=0.0,
    )


def test_success_is_the_envs_success_and_distance_rules_have_their_own_names() -> None:
    # PickPlace's success is the cube within 2 cm: 12 mm is a success, not a 5 mm hit.
    logs = [_log(0.012, True), _log(0.003, True), _log(0.030, False), _log(0.015, True)]
    out = summarize(logs)
    assert out["success_rate"] == pytest.approx(0.75)
    assert out["within_5mm_rate"] == pytest.approx(0.25)
    assert out["within_10mm_rate"] == pytest.approx(0.25)
    assert out["within_20mm_rate"] == pytest.approx(0.75)
    assert not [k for k in out if "success" in k and k != "success_rate"]
    assert [m["seed"] for m in out["misses"]] == [0]  # the one failure, not every 5 mm miss


def test_evaluate_of_a_lerobot_policy_folder_names_the_route(capsys) -> None:
    from pathlib import Path

    from rx150_env.cli.app import main

    act = Path(__file__).resolve().parents[2] / "agents" / "pretrained" / "act_pick_place"
    assert main(["evaluate", str(act), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "is a LeRobot policy" in err and "lerobot-eval --policy.path=" in err
    assert f"rx150 collect --policy lerobot:{act}" in err
