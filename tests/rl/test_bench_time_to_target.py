"""``benchmarks/bench_time_to_target.py``: a leg stops at the evaluation that reaches its
target, says so when it never does, and the side-by-side comparison reports both legs.

Tiny configs (4 batched worlds, 128-step rollouts, 2 evaluation episodes): about 20 s.
"""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest
from env_helpers import TINY_TRAINING

from rx150_env.rl.training import validate_config

pytest.importorskip("stable_baselines3", reason="the train extra")

REPO = Path(__file__).resolve().parents[2]
SETTINGS = {"max_steps": 384, "eval_freq": 128, "eval_episodes": 2, "eval_envs": 2}


def _bench() -> Any:
    spec = importlib.util.spec_from_file_location(
        "bench_time_to_target", REPO / "benchmarks" / "bench_time_to_target.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _tiny(name: str) -> dict[str, Any]:
    return validate_config(dict(copy.deepcopy(TINY_TRAINING), name=name))


def test_a_leg_stops_at_the_first_evaluation_that_reaches_the_target(tmp_path: Path) -> None:
    bench = _bench()
    cfg = bench.leg_config(_tiny("t"), "leg", SETTINGS)
    assert cfg["eval"] == {"freq": 128, "n_episodes": 2, "n_envs": 2}
    assert cfg["max_steps"] == 384 and cfg["checkpoint_freq"] == 0
    leg = bench.run_leg(cfg, "success_rate", 0.0, tmp_path)  # any figure reaches 0
    assert leg["reached"] and leg["timesteps_to_target"] == 128
    assert [c["timesteps"] for c in leg["curve"]] == [128]  # stopped: no second evaluation
    assert 0 < leg["train_to_target_s"] <= leg["wall_to_target_s"]
    assert leg["eval_s"] > 0
    assert not (tmp_path / "leg" / "model.zip").exists()  # the stopped run keeps nothing


def test_a_leg_that_never_reaches_the_target_runs_to_its_cap(tmp_path: Path) -> None:
    bench = _bench()
    cfg = bench.leg_config(dict(_tiny("t"), total_timesteps=4096), "leg", SETTINGS)
    leg = bench.run_leg(cfg, "success_rate", 1.5, tmp_path)  # no success rate is 1.5
    assert not leg["reached"] and leg["timesteps_to_target"] is None
    # Stopped at the cap (384), though the config's schedule runs to 4096 steps.
    assert [c["timesteps"] for c in leg["curve"]] == [128, 256, 384]


def test_side_by_side_comparison_and_curves(tmp_path: Path) -> None:
    bench = _bench()
    slow = _tiny("slow")
    fast = validate_config(
        dict(copy.deepcopy(TINY_TRAINING), ppo={"n_steps": 32, "batch_size": 64, "n_epochs": 2})
    )
    body = bench.compare(slow, fast, "success_rate", 0.0, SETTINGS, [0])
    assert body["summary"]["before"]["reached"] == 1 == body["summary"]["after"]["reached"]
    assert body["recipes"]["after"]["n_epochs"] == 2
    assert body["recipes"]["before"]["gradient_steps_per_rollout"] == 2  # 1 epoch x 128 / 64
    ratio = body["after_over_before"]["per_seed"][0]
    assert ratio["timesteps"] == 1.0 and ratio["wall"] > 0
    result = {
        "task": "reach",
        "figure": "success_rate",
        "target": 0.0,
        "configs": {"before": "slow", "after": "fast"},
        **body,
    }
    png = tmp_path / "curves.png"
    bench.plot_curves(result, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    json.dumps(result)  # the benchmark's output is plain JSON


def test_a_waypoints_leg_reads_the_rms_tracking_error_and_stops_below_its_target(
    tmp_path: Path,
) -> None:
    """The Waypoints figure is an error: the evaluation hands the validation missions' mean
    RMS tracking error to the leg, which stops at or below the target (and not above it)."""
    from rx150_env.rl.training import load_config

    bench = _bench()
    assert bench.reached(0.0009, 0.001, lower=True) and not bench.reached(0.0011, 0.001, True)
    assert bench.reached(0.99, 0.99, lower=False) and not bench.reached(None, 0.0, False)
    cfg = load_config(REPO / "configs" / "ppo_waypoints_joint.yaml")
    cfg.update(n_envs=2, total_timesteps=512)
    cfg["ppo"].update(n_steps=128, batch_size=128, n_epochs=1)
    settings = {"max_steps": 256, "eval_freq": 256, "eval_episodes": 1, "eval_envs": 1}
    leg = bench.run_leg(bench.leg_config(cfg, "wp", settings), "rms_error_m", 1e-9, tmp_path, True)
    assert not leg["reached"]  # no policy tracks to a nanometre
    (point,) = leg["curve"]
    assert 0.0 < point["rms_error_m"] < 1.0  # an untrained policy's error, in metres
    leg = bench.run_leg(
        bench.leg_config(cfg, "wp2", settings), "rms_error_m", 1.0, tmp_path, lower=True
    )
    assert leg["reached"] and leg["timesteps_to_target"] == 256


def test_a_pickplace_leg_runs_the_offpolicy_stages_and_counts_their_episodes(
    tmp_path: Path,
) -> None:
    """The off-policy pipeline's leg: a row per stage (BC, each DAgger round), its env steps
    the episodes collected so far (150 steps each), stopped at the first stage at target."""
    from rx150_env.rl.offpolicy_config import validate_offpolicy_config

    bench = _bench()
    cfg = validate_offpolicy_config(
        {
            "total_timesteps": 1,
            "max_minutes": 0.1,  # past when cloning ends: no TQC step
            "demos": {"episodes": 2, "fraction": 0.5},
            "bc": {"epochs": 1, "dagger_rounds": 2, "dagger_episodes": 1},
            "expert": {"yaw_branch": "nearest"},
            "tqc": {"buffer_size": 1000, "learning_starts": 0},
        }
    )
    assert bench.is_offpolicy(cfg) and not bench.is_offpolicy(_tiny("t"))
    cfg = bench.leg_config(cfg, "pp", SETTINGS)
    assert cfg["eval"]["n_episodes"] == 2 and cfg["torch_threads"] == 1
    assert bench.recipe(cfg)["expert_yaw_branch"] == "nearest"
    assert bench.collected_steps(cfg, "tqc", 7) == 4 * 150 + 7
    never = bench.run_leg(cfg, "success_rate", 1.5, tmp_path / "never")
    assert not never["reached"] and never["eval_s"] > 0
    assert [c["stage"] for c in never["curve"]][:3] == ["bc", "dagger1", "dagger2"]
    assert [c["timesteps"] for c in never["curve"]][:3] == [300, 450, 600]
    first = bench.run_leg(cfg, "success_rate", 0.0, tmp_path / "first")
    assert first["reached"] and first["stage_at_target"] == "bc"
    assert first["timesteps_to_target"] == 300 and len(first["curve"]) == 1
    assert 0 < first["train_to_target_s"] <= first["wall_to_target_s"]
