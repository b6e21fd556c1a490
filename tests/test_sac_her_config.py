"""The SAC + HER config (configs/sac_her_pickplace.yaml) and its validation
(agents/train_sac_her.py): the shipped file loads, and bad fields are refused by name."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

from rx150_env.errors import ConfigError, LoadError

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "sac_her_pickplace.yaml"


def _script():
    spec = importlib.util.spec_from_file_location(
        "train_sac_her", REPO / "agents" / "train_sac_her.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_shipped_config_loads() -> None:
    cfg = _script().load_config(CONFIG)
    assert (
        cfg["env_id"] == "RX150PickPlace-v0" and cfg["her"]["goal_selection_strategy"] == "future"
    )
    assert cfg["sac"]["gamma"] == 0.95 and cfg["net_arch"] == [256, 256, 256]


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda c: c["sac"].update(gamma=1.5), "sac.gamma"),
        (lambda c: c["sac"].update(batch_size=True), "sac.batch_size"),
        (lambda c: c["sac"].update(lr=1e-3), "lr"),
        (lambda c: c["her"].update(goal_selection_strategy="past"), "goal_selection_strategy"),
        (lambda c: c.update(env_id="RX150Reach-v0"), "env_id"),
        (lambda c: c.update(net_arch=[256, -1]), "net_arch"),
        (lambda c: c.pop("eval"), "eval"),
        (lambda c: c.update(total_timesteps=0), "total_timesteps"),
    ],
)
def test_bad_fields_are_refused_by_name(tmp_path: Path, edit, field: str) -> None:
    cfg = yaml.safe_load(CONFIG.read_text())
    edit(cfg)
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match=field):
        _script().load_config(path)


def test_python_tags_are_not_executed(tmp_path: Path) -> None:
    path = tmp_path / "evil.yaml"
    path.write_text("env_id: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(LoadError, match="evil.yaml"):
        _script().load_config(path)
