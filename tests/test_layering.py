"""The architecture, checked on the source: which folder may import which, and no cycles.

* Each folder of ``rx150_env`` may import only the layers below it (``LAYERS``), directly or
  through other modules, function-local imports included.
* The pure folders (``arm``, ``missions``, ``logs``) never reach MuJoCo, Gymnasium, SciPy or
  torch; they also import, in a subprocess where importing MuJoCo or Gymnasium fails.
* The environments never import a policy, the RL layer or the CLI: the residual env takes its
  base policy as an object.
* There is no import cycle among the package's modules, function-local imports included.
* The package face (``import rx150_env``, ``from rx150_env import __version__``) counts as the
  ``__init__`` layer, which runs the registry: only the CLI imports it; the version string
  comes from ``rx150_env.version``, below every layer.
* No private name (``_x``, not a dunder) is imported across a module boundary, or read as a
  module's attribute (``module._x``), in the package, ``agents/``, ``benchmarks/`` and the two
  LeRobot plugins: a name another module needs is public, with a docstring. Outside ``rl/``
  (checked with ``agents/`` and ``benchmarks/`` by its own test) no private attribute is read
  off another module's object either (``physics._wp``: a name the reading file never
  defines), but the few of other libraries in ``THIRD_PARTY_PRIVATE``; ``private_crossings``
  is the one scanner, over any set of roots.
* The real bus path (``hardware.xs_driver`` and the driver it drives) reaches only the pure
  hardware modules, ``arm``, ``logs`` and the mirror's pure ``xs_sdk`` contract, and imports
  in a subprocess where importing modern_robotics and MuJoCo fails.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from collections.abc import Iterable
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "rx150_env"
#: layer -> the layers (folders or top-level modules) it may import. The top-level helpers
#: ``errors`` and ``yaml_io`` are open to every layer.
BASE = {"errors", "yaml_io", "version"}
LAYERS: dict[str, set[str]] = {
    "errors": set(),
    "yaml_io": {"errors"},
    "version": set(),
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
    # Demonstrations: datasets, LeRobot's env view and policy, teleoperation; above ``rl``.
    "demos": BASE | {"arm", "missions", "logs", "sim", "envs", "policies", "registration", "rl"},
    # The browser viewer: every source of a run (logs, the twin, env episodes, datasets).
    "viewer": BASE
    | {"arm", "missions", "logs", "sim", "twin", "envs", "policies", "registration", "rl", "demos"},
    "cli": set(),  # filled below: everything
    "__init__": {"registration", "sim", "version"},
}
LAYERS["cli"] = set(LAYERS) - {"cli"}
PURE = ("arm", "missions", "logs")
#: The hardware modules that talk to the bus: never a simulator, never the mirror.
HARDWARE_PURE = ("protocol", "control_table", "rx150", "driver", "goal_check", "port_lock",
                 "replies", "eeprom", "bus_setup", "restore")  # fmt: skip
#: The mirror's driver on the real bus: it may also reach the joint logs and the mirror's pure
#: driver contract, never the mirror's classes or its simulated driver.
HARDWARE_BUS = {"rx150_env.hardware.xs_driver": {"rx150_env.interbotix.xs_sdk"}}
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
        if (m == "rx150_env" or m.startswith("rx150_env."))
        and _layer(m) not in allowed
        and m in MODULES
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


def _packages(module: str) -> set[str]:
    """The packages whose ``__init__`` runs when ``module`` is imported."""
    parts = module.split(".")
    return {".".join(parts[:k]) for k in range(1, len(parts))}


@pytest.mark.parametrize("module", sorted(HARDWARE_BUS))
def test_the_real_bus_path_reaches_only_pure_modules(module: str) -> None:
    allowed_layers = {"arm", "errors", "yaml_io", "version", "logs"}
    reached = _reachable(module)
    assert "rx150_env.hardware.driver" in reached  # the walk follows real imports
    for mod in sorted(reached):
        if mod in HARDWARE_BUS[module] or mod == module or _layer(mod) in allowed_layers:
            pass
        elif mod.startswith("rx150_env.hardware."):
            assert mod.rsplit(".", 1)[1] in HARDWARE_PURE, f"{module} reaches {mod}"
        else:
            raise AssertionError(f"{module} reaches {mod}")
        bad = {m for m in _imports(mod) if m.split(".")[0] in FORBIDDEN or m.startswith("<")}
        assert not bad, f"{module} reaches {mod}, which imports {bad}"
    # The packages above the modules it reaches run too: the mirror's must stay lazy.
    for package in sorted(set().union(*map(_packages, reached)) - {"rx150_env"}):
        imported = {m for m in _imports(package) if m.startswith("rx150_env.")}
        assert imported <= reached, f"{package}/__init__ imports {sorted(imported - reached)}"


def test_the_package_face_is_for_the_cli_only() -> None:
    facing = sorted(m for m in MODULES if "rx150_env" in _imports(m))
    assert facing, "the walk sees `import rx150_env`"
    assert {_layer(m) for m in facing} <= {"cli"}, f"{facing} import the package face"
    # The face runs the registry; the version string does not need it.
    assert "rx150_env.registration" in _imports("rx150_env")
    assert not _reachable("rx150_env.version") - {"rx150_env.version"}


def test_the_hardware_path_imports_where_modern_robotics_and_mujoco_cannot() -> None:
    code = textwrap.dedent(
        """
        import sys
        class Refuse:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("mujoco", "modern_robotics", "torch", "scipy"):
                    raise ImportError(f"{name} is not installed here")
        sys.meta_path.insert(0, Refuse())
        import rx150_env.hardware.xs_driver, rx150_env.hardware.driver
        from rx150_env.hardware.xs_driver import HardwareXSDriver, hardware_factory
        from rx150_env import __version__
        from rx150_env.version import __version__ as same
        assert __version__ == same
        import rx150_env.interbotix as mirror
        assert "InterbotixManipulatorXS" in dir(mirror)
        import contextlib, io
        from rx150_env.cli.app import main  # rx150 hw: a port that cannot open is one line
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["hw", "scan", "/dev/no-such-rx150-port"]) == 2
        names = ("mujoco", "modern_robotics", "rx150_env.interbotix.arm", "rx150_env.sim.model")
        print(sorted(m for m in names if m in sys.modules))
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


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


REPO = PACKAGE.parent
#: Where no private name may cross a module boundary: the package, the scripts, the benchmarks
#: and the LeRobot plugins.
PRIVATE_SCOPE = ("rx150_env", "agents", "benchmarks", "lerobot_env_rx150", "lerobot_robot_rx150")


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _ours(module: str) -> bool:
    """A module of this repository: the three import packages, or a script beside another
    (``benchmarks/bench_layout.py`` imported by ``bench_instructions.py``)."""
    top = module.split(".")[0]
    if top in ("rx150_env", "lerobot_env_rx150", "lerobot_robot_rx150"):
        return True
    return any((REPO / folder / f"{top}.py").is_file() for folder in ("agents", "benchmarks"))


def _private_crossings(path: Path) -> list[str]:
    """``from ours import _x``, ``import ours._x`` and ``ours_module._x`` in one source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    where = path.relative_to(REPO) if path.is_relative_to(REPO) else path
    found, names = [], {}  # names: local name -> what of ours it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and _ours(node.module):
            for alias in node.names:
                if _is_private(alias.name) or any(map(_is_private, node.module.split("."))):
                    found.append(f"{where}:{node.lineno}: from {node.module} import {alias.name}")
                else:
                    names[alias.asname or alias.name] = f"{node.module}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in (a for a in node.names if _ours(a.name)):
                if any(map(_is_private, alias.name.split("."))):
                    found.append(f"{where}:{node.lineno}: import {alias.name}")
                names[alias.asname or alias.name.split(".")[0]] = alias.name
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            base = node.value
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name) and base.id in names:
                found.append(f"{where}:{node.lineno}: {ast.unparse(node)} ({names[base.id]})")
    return found


def test_no_private_name_crosses_a_module_boundary() -> None:
    files = [p for folder in PRIVATE_SCOPE for p in sorted((REPO / folder).rglob("*.py"))]
    assert len(files) > 120 and REPO / "benchmarks" / "bench_instructions.py" in files
    found = [hit for path in files for hit in _private_crossings(path)]
    assert not found, "private names used across modules:\n" + "\n".join(found)


#: Private attributes of other libraries that the package reads, each for want of a public
#: equivalent (the attribute check below accepts these names and no others).
THIRD_PARTY_PRIVATE = {
    "_SubParsersAction": "argparse: the type add_subparsers() returns (annotations, isinstance)",
    "_actions": "argparse: a parser's actions (the CLI names nested commands, lists flags)",
    "_get_viewer": "gymnasium's MujocoRenderer: a mode's viewer, to make its context current",
    "_viewers": "gymnasium's MujocoRenderer: its viewers, each freed in its own GL context",
    "_getframe": "sys: CPython's documented caller frame (the rclpy logger's file and line)",
    "_exit": "os: documented; the run-script child exits without running cleanup twice",
}


def _foreign_private_attributes(path: Path, allow: Iterable[str] = ()) -> list[str]:
    """``obj._x`` reads in one source file of a private name the file itself never defines
    (no ``def _x``, ``class _x``, ``_x = ...``, ``obj._x = ...`` or parameter ``_x``): the name
    belongs to another module (``physics._wp``, ``core._driver``, ``env._obs``), whose object
    the file reaches into. Names in ``THIRD_PARTY_PRIVATE`` and ``allow`` are let through."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    where = path.relative_to(REPO) if path.is_relative_to(REPO) else path
    defined = set(THIRD_PARTY_PRIVATE) | set(allow)
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            defined.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            defined.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            defined.add(node.id)
        elif isinstance(node, ast.arg):
            defined.add(node.arg)
    return [
        f"{where}:{node.lineno}: {ast.unparse(node)}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute) and _is_private(node.attr) and node.attr not in defined
    ]


def private_crossings(
    roots: Iterable[Path], skip: Iterable[Path] = (), allow: Iterable[str] = ()
) -> list[str]:
    """Every private name that crosses a module boundary in the ``.py`` files under ``roots``
    (folders or files), but those under ``skip``: ``from ours import _x``, ``import ours._x``,
    ``ours_module._x`` (``_private_crossings``) and ``obj._x`` of a name the file never
    defines (``_foreign_private_attributes``; ``allow``: other libraries' private names a
    caller's roots need, each for want of a public one). The one scanner the checks below
    call, each with its own roots."""
    allow = tuple(allow)
    skipped = [Path(s) for s in skip]
    files = sorted(
        {
            path
            for root in map(Path, roots)
            for path in ([root] if root.is_file() else root.rglob("*.py"))
            if not any(path.is_relative_to(s) for s in skipped)
        }
    )
    assert files, f"no source files under {list(roots)}"
    return [
        hit
        for path in files
        for hit in (*_private_crossings(path), *_foreign_private_attributes(path, allow))
    ]


#: The package but its learning wing (``rl/``: checked with ``agents/`` and ``benchmarks/``
#: by its own test), and the plugins.
PACKAGE_ROOTS = (PACKAGE, REPO / "lerobot_env_rx150", REPO / "lerobot_robot_rx150")


def test_no_private_name_or_attribute_crosses_a_module_outside_rl() -> None:
    found = private_crossings(PACKAGE_ROOTS, skip=[PACKAGE / "rl"])
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_the_private_attribute_check_can_fail(tmp_path: Path) -> None:
    script = tmp_path / "planted.py"
    script.write_text(
        "import argparse\n"
        "class Env:\n"
        "    def __init__(self, physics):\n"
        "        self._own = physics._wp\n"
        "    def read(self, core):\n"
        "        return self._own, core._driver, argparse._SubParsersAction, self.__class__\n"
    )
    found = private_crossings([script])
    assert [hit.split(": ", 1)[1] for hit in found] == ["physics._wp", "core._driver"], found


def test_the_private_name_check_can_fail(tmp_path: Path) -> None:
    script = tmp_path / "planted.py"
    script.write_text(
        "from rx150_env.rl.sweep import _init_ray\n"
        "from rx150_env.arm import ik\n"
        "import rx150_env.interbotix.sim.ros_standins as ros\n"
        "from bench_layout import _unpack\n"
        "import numpy as np\n"
        "print(ik._D1, ros._NoOp, ik.__name__, np._pytesttester)\n"
    )
    found = _private_crossings(script)
    assert [hit.split(": ", 1)[1] for hit in found] == [
        "from rx150_env.rl.sweep import _init_ray",
        "from bench_layout import _unpack",
        "ik._D1 (rx150_env.arm.ik)",
        "ros._NoOp (rx150_env.interbotix.sim.ros_standins)",
    ], found


#: Where the divergence limits (``DIVERGENCE_WARNINGS``, ``STATE_LIMIT``) are defined.
DIVERGENCE_HOME = "rx150_env/sim/model.py"


def _named_once_violations(source: str, where: str) -> list[str]:
    """Literal arm-joint slices (``[:5]``, ``[0:5]``: ``NUM_ARM_JOINTS``) and divergence limits
    defined outside ``DIVERGENCE_HOME``, in the source of the file ``where``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Slice) and isinstance(node.upper, ast.Constant):
            lower = node.lower
            if node.upper.value == 5 and (lower is None or getattr(lower, "value", None) == 0):
                found.append(f"{where}:{node.lineno}: [{ast.unparse(node)}] (NUM_ARM_JOINTS)")
        elif isinstance(node, ast.Assign | ast.AnnAssign) and where != DIVERGENCE_HOME:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for name in (t.id for t in targets if isinstance(t, ast.Name)):
                if name.lstrip("_") in ("STATE_LIMIT", "DIVERGENCE_WARNINGS"):
                    found.append(f"{where}:{node.lineno}: {name} (defined in {DIVERGENCE_HOME})")
    return found


def test_the_joint_count_and_the_divergence_limits_are_named_once() -> None:
    files = [p for folder in PRIVATE_SCOPE for p in sorted((REPO / folder).rglob("*.py"))]
    found = [
        hit
        for path in files
        for hit in _named_once_violations(
            path.read_text(encoding="utf-8"), path.relative_to(REPO).as_posix()
        )
    ]
    assert not found, "\n".join(found)
    planted = "q = qpos[:5]\nr = qvel[0:5]\nok = x[:6], x[1:5]\n_STATE_LIMIT = 1e6\n"
    assert len(_named_once_violations(planted, "rx150_env/envs/robot.py")) == 3
    assert not _named_once_violations("STATE_LIMIT = 1e6\n", DIVERGENCE_HOME)


def test_the_checks_can_fail(monkeypatch) -> None:
    # A cycle and a forbidden import, planted in the parsed imports, are found.
    fake = dict.fromkeys(MODULES, frozenset())
    fake["rx150_env.arm.ik"] = frozenset({"rx150_env.arm.kinematics", "mujoco"})
    fake["rx150_env.arm.kinematics"] = frozenset({"rx150_env.arm.ik"})
    fake["rx150_env.envs.env"] = frozenset({"rx150_env.rl.training"})
    fake["rx150_env.twin.excite"] = frozenset({"rx150_env"})
    fake["rx150_env.hardware.xs_driver"] = frozenset(
        {"rx150_env.hardware.driver", "rx150_env.interbotix.sim.driver"}
    )
    monkeypatch.setattr(sys.modules[__name__], "_imports", fake.__getitem__)
    assert _cycle() is not None
    with pytest.raises(AssertionError):
        test_pure_folders_never_reach_a_simulator("arm")
    with pytest.raises(AssertionError):
        test_envs_never_reach_policies_rl_or_the_cli()
    with pytest.raises(AssertionError):
        test_each_module_imports_only_the_layers_below_it("rx150_env.envs.env")
    with pytest.raises(AssertionError):
        test_each_module_imports_only_the_layers_below_it("rx150_env.twin.excite")
    with pytest.raises(AssertionError):
        test_the_package_face_is_for_the_cli_only()
    with pytest.raises(AssertionError):
        test_the_real_bus_path_reaches_only_pure_modules("rx150_env.hardware.xs_driver")


#: Private members of Stable-Baselines3 that ``rl/``, ``agents/`` and ``benchmarks/`` read, each
#: for want of a public equivalent (the attribute check below lets these names through, no other).
RL_THIRD_PARTY_PRIVATE = {
    "_n_updates": "SB3: an off-policy model's count of gradient steps (no public accessor)",
    "_seeds": "SB3 VecEnv: the seeds seed() keeps for the next reset (DummyVecEnv reads them too)",
    "_options": "SB3 VecEnv: the options set_options() keeps for the next reset (likewise)",
    "_reset_seeds": "SB3 VecEnv: forgets the kept seeds after a reset (every VecEnv calls it)",
    "_reset_options": "SB3 VecEnv: forgets the kept options after a reset (likewise)",
}


def test_no_private_name_or_attribute_crosses_a_module_in_rl_agents_benchmarks(
    tmp_path: Path,
) -> None:
    roots = (PACKAGE / "rl", REPO / "agents", REPO / "benchmarks")
    found = private_crossings(roots, allow=RL_THIRD_PARTY_PRIVATE)
    assert not found, "private names used across modules:\n" + "\n".join(found)
    planted = tmp_path / "planted.py"
    planted.write_text(
        "from rx150_env.rl import ppo_learn\n"
        "class Loop:\n"
        "    def __init__(self, model):\n"
        "        self._mine = model._n_updates, model._last_obs\n"
        "        ppo_learn._finish, self._mine\n"
    )
    hits = private_crossings([planted], allow=RL_THIRD_PARTY_PRIVATE)
    assert sorted(h.split(": ", 1)[1] for h in hits) == [
        "model._last_obs",
        "ppo_learn._finish",  # both checks see a module's private name
        "ppo_learn._finish (rx150_env.rl.ppo_learn)",
    ], hits
