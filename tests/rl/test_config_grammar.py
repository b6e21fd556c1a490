"""The package's one config grammar (``rx150_env.errors``: ``fill_defaults``, ``check_fields``
and the frozen rules) as the PPO, off-policy and SAC + HER configs use it: every field has a
rule, unknown keys are refused by their dotted name, required fields are named when missing,
and a resolved config goes out to YAML and comes back the same."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.errors import (
    REQUIRED,
    ConfigError,
    Number,
    check_fields,
    fill_defaults,
)
from rx150_env.rl import rllib_ppo
from rx150_env.rl.offpolicy_config import (
    OFFPOLICY_DEFAULTS,
    OFFPOLICY_RULES,
    load_offpolicy_config,
    validate_offpolicy_config,
)
from rx150_env.rl.ppo_config import DEFAULTS, RULES, load_config, validate_config
from rx150_env.rl.residual import load_residual_config
from rx150_env.rl.sac_her import (
    SAC_HER_DEFAULTS,
    SAC_HER_RULES,
    load_sac_her_config,
    validate_sac_her_config,
)
from rx150_env.yaml_io import write_yaml

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
SAC_CONFIG = yaml.safe_load((CONFIGS / "sac_her_pickplace.yaml").read_text())

#: (defaults, rules, the fields checked in code, the free mappings) of each config.
GRAMMARS = {
    "ppo": (DEFAULTS, RULES, {"name", "env_id", "curriculum"}, {"env_kwargs", "eval_env_kwargs"}),
    "offpolicy": (
        OFFPOLICY_DEFAULTS,
        OFFPOLICY_RULES,
        {"name", "env_id", "tqc.ent_coef", "physics_threads", "utd_ratio"},
        {"env_kwargs"},
    ),
    "sac_her": (SAC_HER_DEFAULTS, SAC_HER_RULES, set(), {"env_kwargs"}),
    "rllib": (rllib_ppo.DEFAULTS, rllib_ppo.RULES, {"env_id"}, {"env_kwargs"}),
}
VALIDATORS = {
    "ppo": (validate_config, {}),
    "offpolicy": (validate_offpolicy_config, {}),
    "sac_her": (validate_sac_her_config, SAC_CONFIG),
    "rllib": (rllib_ppo.validate_settings, {}),
}


def _leaves(defaults: dict, free: set[str], prefix: str = "") -> set[str]:
    out = set()
    for key, value in defaults.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and dotted not in free:
            out |= _leaves(value, free, f"{dotted}.")
        else:
            out.add(dotted)
    return out


@pytest.mark.parametrize("kind", GRAMMARS)
def test_every_field_has_one_rule(kind: str) -> None:
    defaults, rules, in_code, free = GRAMMARS[kind]
    leaves = _leaves(defaults, free)
    assert set(rules) | in_code == leaves, (set(rules) | in_code) ^ leaves
    assert not set(rules) & in_code


@pytest.mark.parametrize(
    ("kind", "where"),
    [(k, w) for k in VALIDATORS for w in ("", "eval.") if not (k == "rllib" and w)],
)
def test_an_unknown_key_is_refused_by_its_dotted_name(kind: str, where: str) -> None:
    validate, base = VALIDATORS[kind]
    config = yaml.safe_load(yaml.safe_dump(base))  # a copy
    if where:
        config["eval"] = {**config.get("eval", {}), "bogus": 1}
    else:
        config["bogus"] = 1
    with pytest.raises(ConfigError, match=rf"config field '{where}bogus': unknown key; allowed"):
        validate(config)


def test_a_required_field_is_named_when_missing() -> None:
    with pytest.raises(ConfigError, match=r"config field 'sac': missing"):
        validate_sac_her_config({k: v for k, v in SAC_CONFIG.items() if k != "sac"})
    partial = {**SAC_CONFIG, "eval": {"n_episodes": 3}}
    with pytest.raises(ConfigError, match=r"config field 'eval.freq': missing"):
        validate_sac_her_config(partial)
    with pytest.raises(ConfigError, match=r"config field 'a.b': missing from x"):
        fill_defaults({"a": {}}, {"a": {"b": REQUIRED, "c": 1}}, "x")


def test_the_rules_are_frozen_and_return_plain_values() -> None:
    import numpy as np

    rule = Number(0, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rule.low = -1  # type: ignore[misc]
    for rules in (RULES, OFFPOLICY_RULES, SAC_HER_RULES, rllib_ppo.RULES):
        for r in rules.values():
            assert dataclasses.is_dataclass(r) and r.__dataclass_params__.frozen
    cfg = {"a": {"x": np.float32(0.5), "n": np.int64(3)}}
    check_fields(cfg, {"a.x": Number(0, 1), "a.n": Number(0, 9, integer=True)})
    assert type(cfg["a"]["x"]) is float and type(cfg["a"]["n"]) is int


def test_the_defaults_are_not_shared_with_a_resolved_config() -> None:
    cfg = validate_config({})
    cfg["ppo"]["gamma"] = 0.5
    cfg["policy_kwargs"]["net_arch"].append(7)
    assert DEFAULTS["ppo"]["gamma"] == 0.97 and DEFAULTS["policy_kwargs"]["net_arch"] == [256, 256]


LOADERS = {
    "ppo": load_config,
    "tqc": load_offpolicy_config,
    "sac_her": load_sac_her_config,
    "residual": load_residual_config,
}


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.stem)
def test_a_shipped_config_goes_out_to_yaml_and_back_the_same(path: Path, tmp_path: Path) -> None:
    kind = next((k for k in LOADERS if path.stem.startswith(k)), "ppo")
    resolved = LOADERS[kind](path)
    out = write_yaml(tmp_path / "resolved.yaml", resolved)  # how a run writes its config
    assert LOADERS[kind](out) == resolved


@settings(max_examples=25, deadline=None)
@given(
    gamma=st.floats(0.0, 1.0, exclude_min=True),
    n_epochs=st.integers(1, 1000),
    clip_obs=st.floats(1e-3, 1e6),
)
def test_valid_numbers_resolve_and_round_trip_through_yaml(
    gamma: float, n_epochs: int, clip_obs: float
) -> None:
    cfg = validate_config(
        {"ppo": {"gamma": gamma, "n_epochs": n_epochs}, "normalize": {"clip_obs": clip_obs}}
    )
    assert (cfg["ppo"]["gamma"], cfg["ppo"]["n_epochs"]) == (gamma, n_epochs)
    assert validate_config(yaml.safe_load(yaml.safe_dump(cfg))) == cfg


def test_a_resolved_config_with_a_utd_ratio_reads_back() -> None:
    # A TQC run's config.yaml holds utd_ratio and the gradient_steps it made; reading it back
    # (rx150 evaluate RUN) must not refuse the pair, while a disagreeing pair is still refused.
    cfg = validate_offpolicy_config({"n_envs": 4, "tqc": {"train_freq": 2}, "utd_ratio": 0.5})
    assert cfg["tqc"]["gradient_steps"] == 4
    assert validate_offpolicy_config(yaml.safe_load(yaml.safe_dump(cfg))) == cfg
    with pytest.raises(ConfigError, match=r"utd_ratio.*gradient_steps = 4, not 3.*not both"):
        validate_offpolicy_config({**cfg, "tqc": {**cfg["tqc"], "gradient_steps": 3}})


def test_the_tasks_declare_their_ranges_as_rules_of_the_grammar() -> None:
    from rx150_env.envs.tasks.pick_place import PickPlaceConfig
    from rx150_env.envs.tasks.reach import ReachConfig
    from rx150_env.envs.tasks.waypoints import WaypointsConfig

    for config in (ReachConfig, PickPlaceConfig, WaypointsConfig):
        assert config.RANGES and all(isinstance(r, Number) for r in config.RANGES.values())
        fields = {f.name for f in dataclasses.fields(config)}
        assert set(config.RANGES) <= fields, config
    # A constructor keyword is named as it is passed, with its unit.
    with pytest.raises(ConfigError, match=r"^distance_threshold must be in \(0, 0.1\] m; got 0$"):
        ReachConfig(distance_threshold=0)
    assert type(WaypointsConfig(settle_time=1).settle_time) is float


def test_params_files_and_recipes_are_in_the_grammar() -> None:
    import numpy as np

    from rx150_env.errors import Each, Interval
    from rx150_env.sim.params import PARAM_RULES, ModelParams
    from rx150_env.sim.randomization import RECIPE_RULES, RandomizationRecipe

    for cls, rules in ((ModelParams, PARAM_RULES), (RandomizationRecipe, RECIPE_RULES)):
        assert set(rules) == {f.name for f in dataclasses.fields(cls)}, cls
        assert all(dataclasses.is_dataclass(r) for r in rules.values())
    # One value per joint, each named by its joint; a range or one number, named by its key.
    with pytest.raises(ConfigError, match=r"^kp of elbow must be in \[0.001, 10000\] N m/rad"):
        ModelParams.nominal().replace(kp=[50.0, 50.0, -1.0, 50.0, 50.0])
    rule = Each(("a", "b"), Number(0, 1))
    assert rule(np.array([0.5, 1]), "x", str) == (0.5, 1.0)
    with pytest.raises(ConfigError, match=r"^x must have 2 values, one per item \(a, b\)"):
        rule([0.5], "x", str)
    assert Interval(0, 2, "kg")(1, "m", str) == (1.0, 1.0)
    with pytest.raises(ConfigError, match=r"randomize.payload_mass\[1\] must be in \[0, 0.5\] kg"):
        RandomizationRecipe.from_mapping({"payload_mass": [0.0, 0.6]})
