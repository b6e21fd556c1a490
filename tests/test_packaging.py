"""Packaging tests: the wheel is self-contained, and the ``rx150`` command line works.

The wheel is built offline (``--no-isolation``: no network for build dependencies) from a copy
of the source tree, so the build leaves no ``build/`` or ``*.egg-info`` in the checkout and
cannot race other test runs. It is installed with ``pip --target`` into a temporary folder and
exercised from a subprocess whose working directory is outside the repository, so the installed
copy, not the source tree, is what gets imported.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

import rx150_env

REPO = Path(__file__).resolve().parent.parent
# What the setuptools build reads: pyproject.toml names the packages; assets/ and configs/ are
# mapped into rx150_env.assets / rx150_env.configs (see [tool.setuptools.package-dir]).
BUILD_INPUTS = (
    "pyproject.toml",
    "README.md",
    "LICENSE",
    "MANIFEST.in",
    "rx150_env",
    "assets",
    "configs",
    "agents/pretrained",  # -> rx150_env.pretrained (the shipped policies)
    "examples",  # -> rx150_env.examples
    "lerobot_env_rx150",
    "lerobot_robot_rx150",
)
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build", "dist")


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kwargs)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _build_wheel(src: Path, out: Path) -> Path:
    try:
        import build  # noqa: F401
    except ImportError:
        cmd = [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-w",
            str(out),
            str(src),
        ]
    else:
        # --skip-dependency-check: pyproject lists "wheel" as a build requirement, but
        # setuptools >= 70.1 builds wheels itself, and "wheel" may not be installed.
        cmd = [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--skip-dependency-check",
            "--outdir",
            str(out),
            str(src),
        ]
    _run(cmd, cwd=src)
    wheels = sorted(out.glob("rx150_env-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(wheel, site): a wheel built from a copy of the tree, installed with pip --target."""
    root = tmp_path_factory.mktemp("pkg")
    src = root / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=IGNORE)
        elif path.is_file():
            shutil.copy2(path, src / name)
    wheel = _build_wheel(src, root / "dist")
    site = root / "site"
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "--disable-pip-version-check",
            "--target",
            str(site),
            str(wheel),
        ]
    )
    return wheel, site


def _isolated_env(site: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(site)
    env["PYTHONNOUSERSITE"] = "1"
    return env


def test_wheel_contains_models_configs_and_model_card(installed) -> None:
    wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for want in (
        "rx150_env/__init__.py",
        "rx150_env/arm/kinematics.py",
        "rx150_env/envs/__init__.py",
        "rx150_env/policies/__init__.py",
        "rx150_env/envs/layout.py",
        "rx150_env/assets/rx150.xml",
        "rx150_env/assets/scene.xml",
        "rx150_env/assets/scene_table.xml",
        "rx150_env/assets/objects/cube.xml",
        "rx150_env/assets/README.md",
        "rx150_env/assets/CHANGELOG.md",
        "rx150_env/configs/missions/seed.yaml",
        "rx150_env/pretrained/README.md",
        "rx150_env/pretrained/ppo_reach_relative/model.zip",
        "rx150_env/pretrained/ppo_reach_relative/vecnormalize.npz",
        "rx150_env/pretrained/ppo_reach_relative/config.yaml",
        "rx150_env/pretrained/bc_dagger_pickplace/policy.npz",
        "rx150_env/pretrained/act_pick_place/model.safetensors",
        "rx150_env/examples/interbotix/pick_place_table.py",
        # The browser viewer's page, with the vendored three.js and its licence.
        "rx150_env/viewer/static/page.html",
        "rx150_env/viewer/static/viewer.js",
        "rx150_env/viewer/static/viewer.css",
        "rx150_env/viewer/static/three.module.min.js",
        "rx150_env/viewer/static/three.LICENSE",
        "rx150_env/viewer/static/VENDORED.md",
    ):
        assert want in names, want
    assert not any(n.startswith(("assets/", "configs/", "tests/")) for n in names)
    entry = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    assert "rx150 = rx150_env.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


def test_installed_wheel_works_outside_the_source_tree(installed, tmp_path: Path) -> None:
    _, site = installed
    script = textwrap.dedent(
        """
        import json, sys
        import mujoco
        import rx150_env
        from rx150_env.missions.mission import load_mission
        model = rx150_env.load_model("scene")
        robot = rx150_env.load_model("rx150")
        table = rx150_env.load_model("scene_table")  # includes objects/cube.xml
        mission = load_mission("seed")
        print(json.dumps({
            "file": rx150_env.__file__,
            "asset": str(rx150_env.asset_path()),
            "nu": model.nu, "robot_nbody": robot.nbody, "table_nbody": table.nbody,
            "mission": mission.name, "waypoints": mission.num_waypoints,
            "version": rx150_env.__version__,
        }))
        """
    )
    proc = _run([sys.executable, "-c", script], cwd=tmp_path, env=_isolated_env(site))
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    assert Path(info["file"]).resolve().is_relative_to(site.resolve()), info["file"]
    assert Path(info["asset"]).resolve().is_relative_to(site.resolve()), info["asset"]
    assert info["nu"] == 6 and info["robot_nbody"] == 11 and info["table_nbody"] == 13
    assert info["mission"] == "seed" and info["waypoints"] == 5
    assert info["version"] == rx150_env.__version__

    cli = _run(
        [sys.executable, "-m", "rx150_env.cli", "info"], cwd=tmp_path, env=_isolated_env(site)
    )
    assert str(site) in cli.stdout  # the model path printed is the installed copy
    assert "actuators 6" in cli.stdout

    # The browser viewer's page is built from the installed package data alone.
    view = _run(
        [sys.executable, "-m", "rx150_env.cli", "view", "RX150Reach-v0", "--out", "p.html"],
        cwd=tmp_path,
        env={**_isolated_env(site), "DISPLAY": ""},
    )
    assert "wrote p.html" in view.stdout
    assert "three.js 0.170.0" in (tmp_path / "p.html").read_text()


# --------------------------------------------------------------------------- the CLI in the venv


def test_cli_version() -> None:
    proc = _run([sys.executable, "-m", "rx150_env.cli", "--version"])
    assert proc.stdout.strip() == f"rx150-env {rx150_env.__version__}"


def test_cli_info_reports_model_and_servo_gains() -> None:
    out = _run([sys.executable, "-m", "rx150_env.cli", "info"]).stdout
    assert "bodies 11  joints 7  dofs 7  actuators 6" in out
    assert "mass 1.7722 kg" in out and "timestep 0.002 s" in out
    # ee_gripper at q=0 is the Interbotix M matrix translation (mr_descriptions.py).
    assert "[0.358575, 0.0, 0.25457]" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[3:10]}
    assert list(rows) == [
        "waist",
        "shoulder",
        "elbow",
        "wrist_angle",
        "wrist_rotate",
        "left_finger",
        "right_finger",
    ]
    for joint, force in (("waist", "+-4.1"), ("elbow", "+-4.1"), ("wrist_angle", "+-1.5")):
        assert rows[joint][-1] == force and rows[joint][5] == "50"
        assert float(rows[joint][6]) > 0  # kv derived from dampratio, shown per joint
    assert "coupled" in " ".join(rows["right_finger"])
    assert "home, sleep, upright" in out


def test_console_script_entry_point() -> None:
    script = Path(sys.executable).with_name("rx150")
    if not script.exists():
        pytest.skip(f"no console script next to {sys.executable}")
    assert _run([str(script), "--version"]).stdout.strip() == f"rx150-env {rx150_env.__version__}"
    assert "actuators 6" in _run([str(script), "info"]).stdout
    bare = subprocess.run([str(script)], capture_output=True, text=True, timeout=60)
    assert bare.returncode == 2 and "info" in bare.stdout  # help, and a usage error code


def test_pyproject_lists_every_package_and_setup_installs_every_extra() -> None:
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    project = tomllib.loads((REPO / "pyproject.toml").read_text())
    listed = set(project["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(REPO).parts)
        for p in (REPO / "rx150_env").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert "rx150_env.interbotix" in found  # the walk sees the subpackages
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    extras = set(project["project"]["optional-dependencies"])
    names: set[str] = set()
    # setup.sh builds .venv; setup_lerobot.sh builds .venv-lerobot (LeRobot needs Python 3.12).
    for script in ("setup.sh", "setup_lerobot.sh"):
        setup = (REPO / "scripts" / script).read_text()
        installed = re.search(r'install -e "\.\[([^\]]*)\]"', setup)
        assert installed, f"scripts/{script} has no pip install -e .[extras] line"
        names |= set(installed.group(1).split(","))
    # The warp extras of the other MuJoCo series are alternatives to `warp` (tests/test_compat.py).
    extras -= {"warp41", "warp42"}
    assert extras <= names, f"extras the set-up scripts do not install: {sorted(extras - names)}"
    assert "lerobot_env_rx150" in listed  # LeRobot's env plugin ships in this distribution
    assert "lerobot_robot_rx150" in listed  # and its follower plugin for the real arm
