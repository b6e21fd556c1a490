"""The architecture, checked on the source: which folder may import which, and no cycles.

* Each folder of ``rx150_env`` may import only the layers below it (``LAYERS``), directly or
  through other modules, function-local imports included.
* The pure folders (``arm``, ``missions``, ``logs``) never reach MuJoCo, Gymnasium, SciPy or
  torch; they also import, in a subprocess where importing MuJoCo or Gymnasium fails.
* The environments never import a policy, the RL layer or the CLI: the residual env takes its
  base policy as an object.
* There is no import cycle among the package's modules, function-local imports included.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rx150_env"
#: layer -> the layers (folders or top-level modules) it may import. The top-level helpers
#: ``errors`` and ``yaml_io`` are open to every layer.
BASE = {"errors", "yaml_io"}
LAYERS: dict[str, set[str]] = {
    "errors": set(),
    "yaml_io": {"errors"},
    "arm": BASE,
    "missions": BASE | {"arm"},
    "logs": BASE | {"arm"},
    "sim": BASE | {"arm"},
    "envs": BASE | {"arm", "missions", "sim"},
    "policies": BASE | {"arm", "missions", "sim"},
    "twin": BASE | {"arm", "logs", "sim"},
    "interbotix": BASE | {"arm", "logs", "sim"},
    # The real arm: the pure protocol/driver modules (HARDWARE_PURE) and the simulated chain
    # and the mirror's hardware driver, which reach the simulator and the mirror's session.
    "hardware": BASE | {"arm", "logs", "sim", "interbotix"},
    # The composition root: string entry points, and the residual id's base policy.
    "registration": BASE | {"envs", "policies", "arm", "missions", "sim"},
    "rl": BASE | {"arm", "missions", "logs", "sim", "envs", "policies", "registration"},
    # The browser viewer: every source of a run (logs, the twin, env episodes, datasets).
    "viewer": BASE
    | {"arm", "missions", "logs", "sim", "twin", "envs", "policies", "registration", "rl"},
    "cli": set(),  # filled below: everything
    "__init__": {"registration", "sim"},
}
LAYERS["cli"] = set(LAYERS) - {"cli", "__init__"} | {"twin", "interbotix", "rl", "viewer"}
PURE = ("arm", "missions", "logs")
#: The hardware modules that talk to the bus: never a simulator, never the mirror.
HARDWARE_PURE = ("protocol", "control_table", "rx150", "driver", "goal_check", "port_lock",
                 "replies", "eeprom", "bus_setup", "restore")  # fmt: skip
FORBIDDEN = {"mujoco", "gymnasium", "scipy", "torch"}


def _modules() -> list[str]:
    out = []
    for p in sorted(PACKAGE.rglob("*.py")):
        rel = p.relative_to(PACKAGE.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out.append(".".join(parts))
    return out


MODULES = _modules()


def _path(module: str) -> Path:
    base = PACKAGE.parent / module.replace(".", "/")
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


@cache
def _imports(module: str) -> frozenset[str]:
    """Every module ``module`` imports, at any scope (``from pkg import submodule`` included)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(_path(module).read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                names.add(sub if sub in MODULES else node.module)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
            names.add("<dynamic import>")
    return frozenset(names)


def _layer(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def _reachable(module: str) -> set[str]:
    todo, seen = [module], set()
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        todo += [m for m in _imports(mod) if m in MODULES]
    return seen


def test_every_folder_has_a_layer_and_a_docstring() -> None:
    folders = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert folders <= set(LAYERS), f"no layering rule for {folders - set(LAYERS)}"
    top = [p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"]
    assert len(top) <= 8, f"the top level holds {len(top)} modules: {sorted(top)}"
    for init in PACKAGE.rglob("__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc, init
        assert "May import" in doc or init.parent == PACKAGE, f"{init}: say what it may import"


@pytest.mark.parametrize("module", MODULES)
def test_each_module_imports_only_the_layers_below_it(module: str) -> None:
    layer = _layer(module)
    allowed = LAYERS[layer] | {layer}
    bad = {
        m
        for m in _imports(module)
        if m.startswith("rx150_env.") and _layer(m) not in allowed and m in MODULES
    }
    assert not bad, f"{module} ({layer}) imports {sorted(bad)}; {layer} may import {allowed}"


@pytest.mark.parametrize("folder", PURE)
def test_pure_folders_never_reach_a_simulator(folder: str) -> None:
    members = [m for m in MODULES if _layer(m) == folder]
    assert len(members) >= 3
    for module in members:
        for mod in _reachable(module):
            bad = {m for m in _imports(mod) if m.split(".")[0] in FORBIDDEN or m.startswith("<")}
            assert not bad, f"{module} reaches {mod}, which imports {bad}"


@pytest.mark.parametrize("name", HARDWARE_PURE)
def test_the_hardware_driver_never_reaches_a_simulator(name: str) -> None:
    module = f"rx150_env.hardware.{name}"
    assert module in MODULES
    for mod in _reachable(module):
        assert _layer(mod) in {"hardware", "arm", "errors", "yaml_io"}, f"{module} reaches {mod}"
        if mod.startswith("rx150_env.hardware."):
            assert mod.rsplit(".", 1)[1] in HARDWARE_PURE, f"{module} reaches {mod}"
        bad = {m for m in _imports(mod) if m.split(".")[0] in FORBIDDEN or m.startswith("<")}
        assert not bad, f"{module} reaches {mod}, which imports {bad}"


def test_pure_folders_import_where_mujoco_and_gymnasium_cannot() -> None:
    code = textwrap.dedent(
        """
        import sys
        class Refuse:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("mujoco", "gymnasium", "torch", "scipy"):
                    raise ImportError(f"{name} is not installed here")
        sys.meta_path.insert(0, Refuse())
        import rx150_env.arm.kinematics, rx150_env.arm.ik, rx150_env.arm.trajectory
        import rx150_env.missions.mission, rx150_env.missions.scoring, rx150_env.logs
        from rx150_env.arm.kinematics import ee_position
        from rx150_env.logs import read_log
        print(sorted(m for m in ("mujoco", "gymnasium", "torch") if m in sys.modules))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_envs_never_reach_policies_rl_or_the_cli() -> None:
    envs = [m for m in MODULES if _layer(m) == "envs"]
    assert "rx150_env.envs.tasks.residual" in envs
    for module in envs:
        reached = _reachable(module)
        bad = {m for m in reached if _layer(m) in ("policies", "rl", "cli", "registration")}
        assert not bad, f"{module} reaches {bad}"


def test_the_robot_layer_knows_no_task() -> None:
    reached = _reachable("rx150_env.envs.robot")
    assert "rx150_env.arm.kinematics" in reached  # the walk follows real imports
    assert not {m for m in reached if m.startswith("rx150_env.envs.tasks")}
    assert not {m for m in reached if _layer(m) in ("missions", "registration")}


def _cycle() -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(_imports(m)):
            if n not in MODULES:
                continue
            if state.get(n) == 1:
                return stack[stack.index(n) :] + [n]
            if n not in state and (found := visit(n)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in MODULES:
        if m not in state and (found := visit(m)):
            return found
    return None


def test_there_is_no_import_cycle() -> None:
    cycle = _cycle()
    assert cycle is None, " -> ".join(cycle)


def test_the_checks_can_fail(monkeypatch) -> None:
    # A cycle and a forbidden import, planted in the parsed imports, are found.
    fake = dict.fromkeys(MODULES, frozenset())
    fake["rx150_env.arm.ik"] = frozenset({"rx150_env.arm.kinematics", "mujoco"})
    fake["rx150_env.arm.kinematics"] = frozenset({"rx150_env.arm.ik"})
    fake["rx150_env.envs.env"] = frozenset({"rx150_env.rl.training"})
    monkeypatch.setattr(sys.modules[__name__], "_imports", fake.__getitem__)
    assert _cycle() is not None
    with pytest.raises(AssertionError):
        test_pure_folders_never_reach_a_simulator("arm")
    with pytest.raises(AssertionError):
        test_envs_never_reach_policies_rl_or_the_cli()
    with pytest.raises(AssertionError):
        test_each_module_imports_only_the_layers_below_it("rx150_env.envs.env")
