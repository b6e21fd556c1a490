"""Installed by name: a wheel of this tree, in a fresh virtual environment outside the checkout.

The wheel is built from a copy of the source tree (as ``tests/test_packaging.py`` does) and
installed with its ``train`` and ``interbotix`` extras into a new venv in a temporary folder
(torch first, the CPU build ``scripts/setup.sh`` installs: ``TORCH_VERSION``, default 2.13.0).
Everything then runs from a folder outside the repository with a clean environment (no
``PYTHONPATH``), so only the installed package can be found:

* ``gymnasium.make`` of every registered id, a reset and a step;
* ``rx150 baseline`` (the seed mission);
* ``rx150 run-script`` on a shipped example by the docs' path
  (``examples/interbotix/pick_place_table.py``, which is not there: the packaged copy runs);
* ``rx150 evaluate ppo_reach_relative`` (a shipped policy by name) and its Python equivalents,
  ``evaluate_run("ppo_reach_relative")`` and ``load_policy``.

It needs pip to reach the package index (or its cache) and takes minutes, so it runs with
``RX150_RUN_SLOW=1`` (``make test`` sets it). Measured on the shared 2-core machine at a load
average of 11-20, pip's cache warm: 10 min 12 s, of which 8 min 2 s to build the wheel and
install it with torch and its extras, 2 min 10 s for the checks; a second run, less loaded:
3 min 14 s (2 min 37 s set-up).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rx150_env.registration import ENV_SPECS

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not os.environ.get("RX150_RUN_SLOW"), reason="slow: run with RX150_RUN_SLOW=1"
    ),
    # One worker builds and installs (pip's cache is shared, and so would be the load).
    pytest.mark.xdist_group("wheel_install"),
]

REPO = Path(__file__).resolve().parent.parent
# What the setuptools build reads (pyproject.toml maps assets/, configs/, agents/pretrained/ and
# examples/ into the rx150_env package).
BUILD_INPUTS = (
    "pyproject.toml",
    "README.md",
    "LICENSE",
    "rx150_env",
    "assets",
    "configs",
    "agents/pretrained",
    "examples",
    "lerobot_env_rx150",
    "lerobot_robot_rx150",
)
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "build", "dist")
TIMINGS: dict[str, float] = {}


def _run(cmd: list[str], timeout: float = 600, **kwargs) -> subprocess.CompletedProcess[str]:
    t = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)
    TIMINGS[" ".join(str(c) for c in cmd[:3])] = time.monotonic() - t
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PYTHONNOUSERSITE"] = "1"
    env["MUJOCO_GL"] = os.environ.get("MUJOCO_GL", "egl")
    return env


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, float]]:
    """(venv, a work folder outside the checkout, timings): the wheel built and installed."""
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    for name in BUILD_INPUTS:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=IGNORE)
        else:
            src.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, src / name)
    t0 = time.monotonic()
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
        + ["-w", str(root / "dist"), str(src)],
        cwd=src,
    )
    wheel = next((root / "dist").glob("rx150_env-*.whl"))
    t1 = time.monotonic()
    env_dir = root / "venv"
    _run([sys.executable, "-m", "venv", str(env_dir)])
    py = str(env_dir / "bin" / "python")
    pip = [py, "-m", "pip", "--disable-pip-version-check", "-q", "install"]
    torch = os.environ.get("TORCH_VERSION", "2.13.0")
    _run(pip + [f"torch=={torch}"], env=_clean_env(), cwd=root)
    _run(pip + [f"{wheel}[train,interbotix]"], env=_clean_env(), cwd=root)
    t2 = time.monotonic()
    work = root / "work"
    work.mkdir()
    return env_dir, work, {"wheel_s": t1 - t0, "install_s": t2 - t1, "wheel_mb": 0.0}


def _py(venv: Path, work: Path, code: str) -> str:
    return _run(
        [str(venv / "bin" / "python"), "-c", textwrap.dedent(code)], cwd=work, env=_clean_env()
    ).stdout


def test_the_installed_package_is_the_one_imported_and_carries_the_policies(venv):
    env_dir, work, _ = venv
    info = json.loads(
        _py(
            env_dir,
            work,
            """
            import json, rx150_env
            from rx150_env.rl.pretrained import pretrained_dir, shipped_policies
            from rx150_env.interbotix.examples import examples_dir, shipped_examples
            print(json.dumps({"file": rx150_env.__file__, "pretrained": str(pretrained_dir()),
                              "policies": shipped_policies(), "examples": str(examples_dir()),
                              "scripts": shipped_examples()}))
            """,
        ).splitlines()[-1]
    )
    site = str(env_dir)
    assert info["file"].startswith(site) and info["pretrained"].startswith(site), info
    assert info["examples"].startswith(site), info
    assert "ppo_reach_relative" in info["policies"] and "bc_dagger_pickplace" in info["policies"]
    assert "pick_place_table" in info["scripts"]
    # Every file of every shipped run is in the wheel, and none is a pickle.
    shipped = REPO / "agents" / "pretrained"
    installed = Path(info["pretrained"])
    for f in shipped.rglob("*"):
        if f.is_file():
            assert (installed / f.relative_to(shipped)).is_file(), f
    assert not list(installed.rglob("*.pkl"))


def test_every_id_makes_resets_and_steps(venv):
    env_dir, work, _ = venv
    out = _py(
        env_dir,
        work,
        """
        import gymnasium as gym, rx150_env
        for env_id in rx150_env.ENV_SPECS:
            env = gym.make(env_id)
            env.reset(seed=0)
            env.step(env.action_space.sample())
            env.close()
            print("made", env_id)
        """,
    )
    assert [line.split()[1] for line in out.splitlines() if line.startswith("made")] == list(
        ENV_SPECS
    )


def test_rx150_baseline(venv):
    env_dir, work, _ = venv
    out = _run(
        [str(env_dir / "bin" / "rx150"), "baseline", "--json", "--out", "baseline"],
        cwd=work,
        env=_clean_env(),
    ).stdout
    result = json.loads(out)
    assert (work / "baseline").is_dir() and result


def test_rx150_run_script_on_a_shipped_example_by_the_docs_path(venv):
    env_dir, work, _ = venv
    assert not (work / "examples").exists()  # only the packaged copy can be found
    proc = _run(
        [str(env_dir / "bin" / "rx150"), "run-script", "--scene", "table", "--place", "0.2"]
        + ["0.15", "--log", "runlog", "examples/interbotix/pick_place_table.py"],
        cwd=work,
        env=_clean_env(),
    )
    assert (work / "runlog").is_dir(), proc.stdout + proc.stderr


def test_rx150_evaluate_a_shipped_policy_by_name_cli_and_python(venv):
    env_dir, work, _ = venv
    cli = json.loads(
        _run(
            [str(env_dir / "bin" / "rx150"), "evaluate", "ppo_reach_relative", "--episodes", "8"]
            + ["--json", "--out", "eval_cli"],
            cwd=work,
            env=_clean_env(),
        ).stdout
    )
    assert cli["run"].startswith(str(env_dir)), cli["run"]  # the packaged folder
    assert cli["env_id"] == "RX150Reach-v0" and cli["episodes"] == 8
    py = json.loads(
        _py(
            env_dir,
            work,
            """
            import json
            import gymnasium as gym
            from rx150_env.rl.comparison import evaluate_run
            from rx150_env.rl.pretrained import load_policy
            result = evaluate_run("ppo_reach_relative", episodes=8, out="eval_py", progress=False)
            policy, cfg = load_policy("ppo_reach_relative")
            env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
            obs, _ = env.reset(seed=0)
            action, _ = policy.predict(obs, deterministic=True)
            print(json.dumps({"results": result["results"], "action": len(action)}))
            """,
        ).splitlines()[-1]
    )
    assert py["results"] == cli["results"]  # the same episodes, the same figures
    assert py["action"] == 6
