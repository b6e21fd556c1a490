"""Held-out means held out (``rl.seeds``): training, validation and test seeds never meet.

The ranges are disjoint, and they stay so for the largest sizes the package accepts (256
training worlds, 64 EvalCallback worlds, 100,000 evaluation episodes, 100 DAgger rounds of
10,000 episodes); ``rx150 evaluate`` defaults to the test range (a range no earlier choice saw,
not the retired 2,000,000..), the EvalCallback and ``rx150 sweep``'s choice of the best run to
the validation range.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest
from env_helpers import TINY_TRAINING
from hypothesis import given
from hypothesis import strategies as st

from rx150_env.errors import ConfigError
from rx150_env.rl import ppo_learn, training
from rx150_env.rl.seeds import (
    RETIRED_SEEDS,
    TEST_SEED_BASE,
    TEST_SEEDS,
    TRAINING_SEEDS,
    VALIDATION_SEED_BASE,
    VALIDATION_SEEDS,
    check_disjoint,
    seed_range,
    training_seed,
)

REPO = Path(__file__).resolve().parents[2]
RANGES = (TRAINING_SEEDS, VALIDATION_SEEDS, RETIRED_SEEDS, TEST_SEEDS)

needs_sb3 = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="the train extra"
)


def test_ranges_are_ordered_and_disjoint() -> None:
    for low, high in zip(RANGES, RANGES[1:], strict=False):
        assert low.stop <= high.start
    assert TEST_SEED_BASE == 6_000_000 and VALIDATION_SEED_BASE == 1_000_000
    # The earlier held-out range, on which DAgger rounds and ACT stages were chosen, is retired.
    assert 2_000_000 in RETIRED_SEEDS and 2_000_000 not in TEST_SEEDS


@given(st.integers(min_value=0, max_value=7_000_000))
def test_a_seed_is_in_at_most_one_range(seed: int) -> None:
    assert sum(seed in r for r in RANGES) <= 1


@given(
    run_seed=st.integers(0, 999),
    n_envs=st.integers(1, 256),
    validation=st.integers(1, 100_000),
    test=st.integers(1, 100_000),
)
def test_what_a_run_touches_stays_in_its_ranges(
    run_seed: int, n_envs: int, validation: int, test: int
) -> None:
    check_disjoint(n_envs, run_seed, validation, test)
    touched = {training_seed(run_seed, i) for i in range(n_envs)}
    assert all(s in TRAINING_SEEDS for s in touched)
    assert max(touched) < VALIDATION_SEED_BASE


def test_the_package_limits_fit_the_ranges() -> None:
    """The largest sizes the configs accept, read from the validators themselves."""
    cfg = training.validate_config(dict(TINY_TRAINING, n_envs=256, seed=999))
    cfg["eval"]["n_envs"] = 64
    training.validate_config(cfg)
    with pytest.raises(ConfigError, match="n_envs"):
        training.validate_config(dict(TINY_TRAINING, n_envs=257))
    with pytest.raises(ConfigError, match="seed"):
        training.validate_config(dict(TINY_TRAINING, seed=1000))
    check_disjoint(256, 999, 64, 100_000)  # rx150 evaluate takes at most 100,000 episodes
    # The pick-and-place agent chooses its best stage on validation seeds; its demonstrations
    # and DAgger episodes (at most 100 rounds of 10,000 from 5,000,000) stay below the test range.
    from rx150_env.rl import offpolicy_training as agent  # agents/train_tqc_her.py's recipe

    assert agent.EVAL_SEED == VALIDATION_SEED_BASE
    assert agent.DEMO_SEED in RETIRED_SEEDS
    assert agent.DAGGER_SEED + 100 * 10_000 - 1 < TEST_SEED_BASE


def test_seed_range_refuses_seeds_outside_the_named_range() -> None:
    assert seed_range("test", TEST_SEED_BASE, 200) == range(6_000_000, 6_000_200)
    with pytest.raises(ConfigError, match="validation seeds .* must lie in 1000000..1999999"):
        seed_range("validation", 1_999_990, 20)
    with pytest.raises(ConfigError, match="seed range 'held_out'"):
        seed_range("held_out", 0, 1)
    with pytest.raises(ConfigError, match="n_envs"):
        training_seed(0, 1000)


def test_evaluate_defaults_to_the_test_range(tmp_path: Path) -> None:
    """``rx150 evaluate`` of a shipped policy: its first episode is the test range's first."""
    pytest.importorskip("stable_baselines3", reason="the train extra")
    from rx150_env.rl.comparison import evaluate_run

    result = evaluate_run("ppo_reach_relative", episodes=1, out=tmp_path, progress=False)
    assert result["first_seed"] == TEST_SEED_BASE
    assert result["first_seed"] in TEST_SEEDS and result["first_seed"] not in RETIRED_SEEDS


def test_cli_evaluate_help_names_the_test_default(capsys: pytest.CaptureFixture) -> None:
    from rx150_env.cli.app import main

    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    assert "default 6000000" in " ".join(capsys.readouterr().out.split())


@needs_sb3
def test_the_eval_callback_runs_on_validation_seeds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A tiny training run: the EvalCallback's worlds are built from the validation range and
    the training worlds from the training range (recorded where ``_learn`` builds them)."""
    bases: list[tuple[str, int]] = []
    real = ppo_learn.make_vec_env

    def recording(cfg: dict[str, Any], n: int, seed: int, monitor_dir: Any, **kw: Any) -> Any:
        bases.append(("train" if monitor_dir is not None else "eval", seed))
        return real(cfg, n, seed, monitor_dir, **kw)

    monkeypatch.setattr(ppo_learn, "make_vec_env", recording)
    run = training.train(dict(TINY_TRAINING, seed=7), tmp_path, progress_bar=False)
    kinds = dict(bases)
    assert kinds["train"] == training_seed(7, 0) and kinds["train"] in TRAINING_SEEDS
    assert kinds["eval"] == VALIDATION_SEED_BASE
    summary = json.loads((run / "eval.json").read_text())
    assert summary["eval_seed_base"] in VALIDATION_SEEDS
