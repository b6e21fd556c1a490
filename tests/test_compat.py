"""The supported window (MuJoCo 4.0-4.2, Python 3.11-3.13) and the shipped things found by name.

``pyproject.toml`` declares the window, the README states it, ``make test-compat`` runs the core
tests on its newest pair (``scripts/compat_check.sh``; the oldest is ``.venv``), and each warp
extra installs ``mujoco`` and ``mujoco-warp`` of one release series. The shipped policies
(``agents/pretrained``) and example scripts (``examples/interbotix``) resolve by name, in the
source tree as in a wheel (``tests/test_wheel_install.py`` installs one).
"""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path

import pytest

from rx150_env.errors import LoadError
from rx150_env.interbotix.examples import examples_dir, resolve_script, shipped_examples
from rx150_env.rl.pretrained import pretrained_dir, resolve_run, shipped_policies

REPO = Path(__file__).resolve().parent.parent
#: The window: the MuJoCo release series and the Python minor versions supported and tested.
MUJOCO_SERIES = ("4.0", "4.1", "4.2")
PYTHONS = ("3.11", "3.12", "3.13")


def _project() -> dict:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _pins(requirements: list[str], name: str) -> str:
    """The version specifier ``requirements`` give ``name`` (one requirement per name)."""
    found = [r for r in requirements if re.match(rf"{re.escape(name)}\s*[<>=!~]", r)]
    assert len(found) == 1, (name, requirements)
    return found[0][len(name) :].strip()


def _series_of(spec: str) -> tuple[str, str]:
    """(lowest allowed, first excluded) of a ``>=a,<b`` specifier."""
    low = re.search(r">=\s*([\d.]+)", spec)
    high = re.search(r"<\s*([\d.]+)", spec)
    assert low and high, spec
    return low.group(1), high.group(1)


def test_pyproject_declares_the_window():
    project = _project()
    low, high = _series_of(_pins(project["dependencies"], "mujoco"))
    assert low == "4.0.1" and high == "4.3"  # 4.0.1 to every 4.2.x
    # MuJoCo 4 itself needs Python >= 3.11: a 3.10 install could only fail to resolve.
    assert project["requires-python"] == ">=3.11"
    listed = {c.rsplit(":: ", 1)[-1] for c in project["classifiers"] if "Python :: 3." in c}
    assert listed == set(PYTHONS)


def test_installed_mujoco_and_python_are_inside_the_window():
    """What a compatibility venv runs is what it claims (and what pip was allowed to pick)."""
    import mujoco

    assert ".".join(mujoco.__version__.split(".")[:2]) in MUJOCO_SERIES, mujoco.__version__
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in PYTHONS
    requires = metadata.metadata("mujoco").get("Requires-Python") or ""
    assert requires in ("", ">=3.11"), requires  # the floor pyproject repeats


def test_readme_states_the_window():
    text = (REPO / "README.md").read_text()
    assert "MuJoCo 4.0.1 to 4.2" in text and "Python 3.11 to 3.13" in text
    assert "make test-compat" in text


def test_each_warp_extra_pins_mujoco_and_mujoco_warp_to_one_series():
    from rx150_env.envs.warp_setup import WARP_EXTRAS

    extras = _project()["optional-dependencies"]
    assert set(WARP_EXTRAS) == set(MUJOCO_SERIES)
    for series, extra in WARP_EXTRAS.items():
        mj = _series_of(_pins(extras[extra], "mujoco"))
        mjw = _series_of(_pins(extras[extra], "mujoco-warp"))
        major, minor = (int(n) for n in series.split("."))
        nxt = f"{major}.{minor + 1}"
        assert mj[0].startswith(series) and mj[1] == nxt, (extra, mj)
        assert mjw[0].startswith(series) and mjw[1] == nxt, (extra, mjw)


def test_warp_setup_names_the_extra_of_the_installed_series():
    from rx150_env.envs import warp_setup

    with pytest.raises(ImportError, match=r"rx150-env\[warp42\]"):
        warp_setup.check_versions("4.2.0", "4.0.0")
    with pytest.raises(ImportError, match=r"rx150-env\[warp\]"):
        warp_setup.check_versions("4.0.1", "4.2.0")
    with pytest.raises(ImportError, match="outside the supported series"):
        warp_setup.check_versions("5.0.0", "4.2.0")
    warp_setup.check_versions("4.2.0", "4.2.1")


# --------------------------------------------------------------------------- policies by name


def test_every_shipped_policy_resolves_by_name():
    names = shipped_policies()
    assert set(names) >= {
        "ppo_reach",
        "ppo_reach_relative",
        "ppo_reach_randomized",
        "ppo_waypoints_joint",
        "ppo_waypoints_residual",
        "bc_dagger_pickplace",
        "residual_ppo_pickplace",
        "residual_ppo_pickplace_nearest",
        "act_pick_place",
    }
    for name in names:
        assert resolve_run(name) == pretrained_dir() / name
        assert (resolve_run(name) / "config.yaml").is_file() or name == "act_pick_place"
    # Nothing shipped is a pickle (a wheel must not carry one).
    assert not [p for p in pretrained_dir().rglob("*") if p.suffix in (".pkl", ".pickle")]


def test_a_path_wins_over_a_name_and_an_unknown_name_lists_the_shipped_ones(tmp_path, monkeypatch):
    own = tmp_path / "ppo_reach_relative"
    own.mkdir()
    monkeypatch.chdir(tmp_path)
    assert resolve_run("ppo_reach_relative") == Path("ppo_reach_relative")  # the folder here
    assert resolve_run(REPO / "agents" / "pretrained" / "ppo_reach") == (
        REPO / "agents" / "pretrained" / "ppo_reach"
    )
    with pytest.raises(LoadError, match=r"'ppo_rech' is neither a run folder.*ppo_reach_relative"):
        resolve_run("ppo_rech")
    (tmp_path / "model.zip").write_bytes(b"")
    with pytest.raises(LoadError, match="is a file, not a run folder"):
        resolve_run("model.zip")


def test_evaluate_help_lists_the_shipped_names(capsys):
    from rx150_env.cli import main

    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "ppo_reach_relative" in out and "bc_dagger_pickplace" in out


def test_an_offpolicy_actor_loads_by_name_without_torch():
    """bc_dagger_pickplace (a NumPy actor) acts on its env through load_policy by name."""
    import gymnasium as gym
    import numpy as np

    import rx150_env  # noqa: F401  (registers the ids)
    from rx150_env.rl.pretrained import load_policy

    policy, cfg = load_policy("bc_dagger_pickplace")
    env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    obs, _ = env.reset(seed=0)
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=np.float32))
    env.close()


@pytest.mark.parametrize("name", ["residual_ppo_pickplace", "residual_ppo_pickplace_nearest"])
def test_the_shipped_residual_loads_by_name_and_keeps_its_test_figure(name: str):
    """A shipped residual (NumPy: a residual on its frozen clone) acts through load_policy
    by name and places the cube on the first 20 of its test seeds as its stored test run did
    (within one episode: another BLAS kernel may move a borderline cube)."""
    import json

    from rx150_env.rl.pretrained import load_policy
    from rx150_env.rl.residual import evaluate_seeds

    policy, cfg = load_policy(name)
    stored = json.loads((pretrained_dir() / name / "test.json").read_text())
    first = stored["first_seed"]
    score = evaluate_seeds(policy, cfg["env_kwargs"], first, 20)
    want = {s for s in stored["misses"] if s < first + 20}
    assert len(set(score["misses"]) ^ want) <= 1, (score["misses"], sorted(want))


# --------------------------------------------------------------------------- examples by name


def test_shipped_examples_resolve_by_name_and_by_the_docs_path(tmp_path, monkeypatch):
    names = shipped_examples()
    assert {"pick_place_table", "joint_moves", "pick_place"} <= set(names)
    monkeypatch.chdir(tmp_path)  # outside the checkout: the docs' relative path is not here
    want = examples_dir() / "pick_place_table.py"
    for given in (
        "pick_place_table",
        "pick_place_table.py",
        "examples/interbotix/pick_place_table.py",
    ):
        assert resolve_script(given) == want, given
    assert resolve_script("no_such_example") == Path("no_such_example")  # the runner says so
    mine = tmp_path / "pick_place_table.py"
    mine.write_text("print('mine')\n")
    assert resolve_script("pick_place_table.py") == Path("pick_place_table.py")  # a file wins
