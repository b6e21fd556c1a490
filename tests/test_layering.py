"""The architecture, checked on the source: which modules may import which.

* The pure-math modules stay pure: no MuJoCo, Gymnasium or SciPy, even through each other.
  Kinematics, trajectory, IK, missions, scoring and the observation layout work on NumPy
  arrays only, so that they score and slice logs from a real arm and run where no simulator
  is installed. The check follows the package's own imports (not the package ``__init__``,
  which registers the environments).
* The environments never import a policy (``rx150_env.policies``), directly or through other
  modules: the residual env takes its base policy as an object.
* The robot layer knows no task.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rx150_env"
FORBIDDEN = {"mujoco", "gymnasium", "scipy"}
PURE = {
    "rx150_env.kinematics": set(),
    "rx150_env.trajectory": set(),
    "rx150_env.ik": {"rx150_env.kinematics"},
    "rx150_env.mission": {"rx150_env.ik", "rx150_env.trajectory", "rx150_env.kinematics"},
    "rx150_env.scoring": {"rx150_env.mission", "rx150_env.kinematics"},
    "rx150_env.layout": set(),
    "rx150_env.logs": {"rx150_env.kinematics", "rx150_env.errors"},
}
#: Reached from the pure modules and pure too, but with nothing numeric to do.
NO_NUMPY = {"rx150_env.yaml_io"}
ENVS = sorted(
    "rx150_env.envs." + p.stem for p in (PACKAGE / "envs").glob("*.py") if p.stem != "__init__"
)


def _path(module: str) -> Path:
    base = PACKAGE / module.split(".", 1)[1].replace(".", "/")
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


def _imports(module: str) -> set[str]:
    path = _path(module)
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
            names.add("<dynamic import>")
    return names


@pytest.mark.parametrize("module", sorted(PURE))
def test_pure_module_never_reaches_a_simulator(module: str) -> None:
    todo, seen = [module], set()
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        imports = _imports(mod)
        assert "numpy" in imports or mod in NO_NUMPY  # the walk reads real code
        bad = {m for m in imports if m.split(".")[0] in FORBIDDEN or m.startswith("<")}
        assert not bad, f"{mod} imports {bad}"
        todo += [m for m in imports if m.startswith("rx150_env.")]
    assert PURE[module] <= seen  # the walk followed the package's own imports


def _reachable(module: str) -> set[str]:
    """Every rx150_env module ``module`` imports, directly or through others (any scope)."""
    todo, seen = [module], set()
    while todo:
        mod = todo.pop()
        if mod in seen or not _path(mod).is_file():
            continue
        seen.add(mod)
        todo += [m for m in _imports(mod) if m.startswith("rx150_env.")]
    return seen


@pytest.mark.parametrize("module", ENVS)
def test_envs_never_import_policies(module: str) -> None:
    assert len(ENVS) >= 6  # robot, task, rx150_env, waypoints, reach, residual
    reached = _reachable(module)
    assert module in reached
    bad = {m for m in reached if m.startswith("rx150_env.policies")}
    assert not bad, f"{module} reaches {bad}"


def test_the_robot_layer_knows_no_task() -> None:
    reached = _reachable("rx150_env.envs.robot")
    assert "rx150_env.kinematics" in reached  # the walk follows real imports
    tasks = {m for m in reached if m.startswith("rx150_env.envs.") and m != "rx150_env.envs.robot"}
    assert not tasks, f"the robot layer imports {tasks}"
    assert not {"rx150_env.mission", "rx150_env.scoring", "rx150_env.registration"} & reached
