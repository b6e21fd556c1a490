"""Every registered configuration still behaves as its id promised (``tests/fingerprints.py``).

Compared with a tolerance, so the test holds on any x86-64 BLAS kernel; a change of reward,
observation or dynamics fails it until the id's version is bumped and the change is written in
``CHANGELOG.md``.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import mujoco
import pytest
from env_helpers import CONFIG_IDS, CONFIGS, ENV_IDS
from fingerprints import PATH, differences, record, stored_fingerprints

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def stored() -> dict:
    """The fingerprints the installed MuJoCo must reproduce (its own where it has some)."""
    return stored_fingerprints(json.loads(PATH.read_text()), mujoco.__version__)


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS, ids=CONFIG_IDS)
def test_each_configuration_matches_its_fingerprint(env_id, kwargs, stored):
    name = CONFIG_IDS[CONFIGS.index((env_id, kwargs))]
    assert name in stored, f"{name} has no fingerprint: run python tests/fingerprints.py"
    assert differences(stored[name], record(env_id, kwargs)) == [], f"MuJoCo {mujoco.__version__}"


def test_the_file_names_its_mujoco_and_a_release_s_own_entries_win():
    data = json.loads(PATH.read_text())
    assert data["mujoco"] == "4.0.1"  # what every common entry was recorded on
    name = next(iter(data["configs"]))
    moved = copy.deepcopy(data["configs"][name])
    moved["rewards"][0] += 1.0
    data["by_mujoco"] = {"4.2": {name: moved}}
    assert stored_fingerprints(data, "4.2.0")[name] == moved
    assert stored_fingerprints(data, "4.2.3")[name] == moved  # the whole series
    assert stored_fingerprints(data, "4.0.1")[name] == data["configs"][name]
    assert stored_fingerprints(data, "4.1.0")[name] == data["configs"][name]


def test_a_behaviour_change_beyond_the_tolerance_is_caught(stored):
    fp = next(iter(stored.values()))
    assert differences(fp, copy.deepcopy(fp)) == []
    for key, bump in (("rewards", 1e-4), ("observations", 1e-4), ("last_observation", 1e-4)):
        moved = copy.deepcopy(fp)
        if key == "observations":
            moved[key][-1][0] += bump
        else:
            moved[key][0] += bump
        assert differences(fp, moved), key
    moved = copy.deepcopy(fp)
    moved["action_space"] = "Box(-1.0, 1.0, (7,), float32)"
    assert differences(fp, moved)


def test_every_registered_id_has_a_changelog_entry():
    text = (ROOT / "CHANGELOG.md").read_text()
    listed = set(re.findall(r"`(RX150\w+-v\d+)`", text))
    assert set(ENV_IDS) <= listed, f"CHANGELOG.md lacks {set(ENV_IDS) - listed}"
