"""The pure-math modules stay pure: no MuJoCo, Gymnasium or SciPy, even through each other.

Kinematics, trajectory, IK, missions and scoring work on NumPy arrays only, so that they score
logs from a real arm and run where no simulator is installed. The check follows the package's
own imports (not the package ``__init__``, which registers the environments).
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
    "rx150_env.pick_place": {"rx150_env.ik", "rx150_env.kinematics", "rx150_env.errors"},
}


def _imports(module: str) -> set[str]:
    path = PACKAGE / (module.split(".", 1)[1].replace(".", "/") + ".py")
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
        assert "numpy" in imports  # the walk reads real code
        bad = {m for m in imports if m.split(".")[0] in FORBIDDEN or m.startswith("<")}
        assert not bad, f"{mod} imports {bad}"
        todo += [m for m in imports if m.startswith("rx150_env.")]
    assert PURE[module] <= seen  # the walk followed the package's own imports
