"""The package's reset-seed ranges: training, validation (every choice) and test (every figure).

A figure reported for a learned policy is only held out if no choice behind it (a checkpoint, a
curriculum stage, a DAgger round, a hyper-parameter, the best run of a sweep) looked at its
episodes. So the seeds are split into named, disjoint ranges:

=============  =========================  ====================================================
range          seeds                      used by
=============  =========================  ====================================================
TRAINING       0 - 999,999                training envs: env ``i`` of a run with seed ``s``
                                          (0-999) resets from ``s * 1000 + i`` (``i`` < 1000)
VALIDATION     1,000,000 - 1,999,999      every choice: the ``EvalCallback`` during training
                                          (and so ``best/``), ``rx150 sweep``'s best run, the
                                          pick-and-place agents' best stage
RETIRED        2,000,000 - 5,999,999      the earlier "held-out" range 2,000,000.. (DAgger
                                          rounds and ACT stages were chosen on it), the
                                          pick-and-place agents' earlier stage choice
                                          (3,000,000..), demonstrations (4,000,000..), DAgger
                                          episodes (5,000,000..): seen by training or a choice
TEST           6,000,000 - 6,999,999      ``rx150 evaluate`` by default: the figure reported,
                                          once, after every choice was made
=============  =========================  ====================================================

``check_disjoint`` is the rule as code: the ranges a run with ``n_envs`` worlds and ``episodes``
evaluation episodes actually touches never overlap.
"""

from __future__ import annotations

from rx150_env.errors import ConfigError

__all__ = [
    "TRAINING_SEEDS",
    "VALIDATION_SEEDS",
    "RETIRED_SEEDS",
    "TEST_SEEDS",
    "VALIDATION_SEED_BASE",
    "TEST_SEED_BASE",
    "training_seed",
    "seed_range",
    "check_disjoint",
]

#: Training resets: ``seed * 1000 + i`` for a run seed 0-999 and env index 0-999.
TRAINING_SEEDS = range(0, 1_000_000)
#: Every choice made while training or comparing runs (checkpoints, stages, sweeps).
VALIDATION_SEEDS = range(1_000_000, 2_000_000)
#: Seen before this split by a choice or by training; never a reported figure again.
RETIRED_SEEDS = range(2_000_000, 6_000_000)
#: The reported figures (``rx150 evaluate``'s default), used once per figure.
TEST_SEEDS = range(6_000_000, 7_000_000)

VALIDATION_SEED_BASE = VALIDATION_SEEDS.start
TEST_SEED_BASE = TEST_SEEDS.start

_RANGES = {
    "training": TRAINING_SEEDS,
    "validation": VALIDATION_SEEDS,
    "retired": RETIRED_SEEDS,
    "test": TEST_SEEDS,
}


def training_seed(run_seed: int, env_index: int) -> int:
    """The reset seed of env ``env_index`` (0-999) of a run seeded ``run_seed`` (0-999)."""
    if not 0 <= run_seed < 1000:
        raise ConfigError(f"seed: {run_seed} is outside 0-999")
    if not 0 <= env_index < 1000:
        raise ConfigError(f"n_envs: env index {env_index} is outside 0-999")
    return run_seed * 1000 + env_index


def seed_range(name: str, first: int, count: int) -> range:
    """``range(first, first + count)``, checked to lie inside the named range.

    Raises:
        ConfigError: ``name`` is not a range, or the seeds leave it.
    """
    if name not in _RANGES:
        raise ConfigError(f"seed range {name!r}: expected one of {', '.join(_RANGES)}")
    allowed = _RANGES[name]
    seeds = range(first, first + count)
    if count < 1 or seeds.start < allowed.start or seeds.stop > allowed.stop:
        raise ConfigError(
            f"{name} seeds {first}..{first + count - 1}: must lie in "
            f"{allowed.start}..{allowed.stop - 1}"
        )
    return seeds


def check_disjoint(
    n_envs: int, run_seed: int, validation_episodes: int, test_episodes: int
) -> None:
    """Check that what a run touches stays in its ranges: its training resets,
    ``validation_episodes`` from ``VALIDATION_SEED_BASE``, ``test_episodes`` from
    ``TEST_SEED_BASE``.

    Raises:
        ConfigError: a range overflows into the next one.
    """
    seed_range("training", training_seed(run_seed, 0), n_envs)
    training_seed(run_seed, n_envs - 1)
    seed_range("validation", VALIDATION_SEED_BASE, validation_episodes)
    seed_range("test", TEST_SEED_BASE, test_episodes)
