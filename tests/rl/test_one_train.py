"""One ``train()`` for every way a run starts (``rx150_env.rl.training``): the CLI, the sweep and
the scripts call it, never the loop beneath it; it refuses arguments that do not fit the way in;
an off-policy config trains through ``rx150 train`` too; the scripts in ``agents/`` are thin."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

import rx150_env  # noqa: F401  (registers the env ids)
from rx150_env.errors import ConfigError
from rx150_env.rl import training

REPO = Path(__file__).resolve().parents[2]
#: What only ``rl/training.py`` may call: the loop and the off-policy and residual recipes
#: beneath ``train``,
#: and ``resume``, the old second way in (now ``train(resume=...)``).
BENEATH_TRAIN = {"learn", "train_offpolicy", "train_residual", "resume"}
TINY_TQC = {
    "name": "tiny_tqc",
    "algorithm": "tqc",
    "total_timesteps": 150,
    "tqc": {"buffer_size": 5000, "batch_size": 32, "learning_starts": 100, "train_freq": 2},
    "net_arch": [16, 16],
    "demos": {"episodes": 1, "fraction": 0.5},
    "bc": {"epochs": 1, "batch_size": 32},
    "eval": {"freq": 150, "n_episodes": 1},
}


def _calls(path: Path) -> list[str]:
    """``name(...)`` and ``module.name(...)`` calls of the names in ``BENEATH_TRAIN``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
            if name in BENEATH_TRAIN and not (
                isinstance(f, ast.Attribute) and ast.unparse(f.value) in ("model", "self.model")
            ):
                found.append(f"{path.relative_to(REPO)}:{node.lineno}: {ast.unparse(f)}(...)")
    return found


def test_every_way_to_start_a_run_goes_through_train() -> None:
    files = [
        p
        for folder in ("rx150_env", "agents", "benchmarks")
        for p in sorted((REPO / folder).rglob("*.py"))
        if p != REPO / "rx150_env" / "rl" / "training.py"
    ]
    assert not [hit for p in files for hit in _calls(p)]
    # ... and the ways in do call it.
    for path, call in [
        ("rx150_env/cli/learning.py", "training.train"),
        ("rx150_env/rl/sweep.py", "training.train"),
        ("agents/finetune_ppo.py", "train"),
        ("agents/train_tqc_her.py", "train"),
        ("agents/train_residual_pickplace.py", "train"),
    ]:
        tree = ast.parse((REPO / path).read_text(encoding="utf-8"))
        calls = {ast.unparse(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
        assert call in calls, path


def test_resume_takes_no_config_and_a_new_run_needs_one(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="resume continues the run with its own config; drop cfg"):
        training.train({"name": "x"}, resume=tmp_path)
    with pytest.raises(ConfigError, match="drop init_from, overwrite"):
        training.train(resume=tmp_path, init_from=tmp_path, overwrite=True)
    with pytest.raises(ConfigError, match="needs a config"):
        training.train(None, tmp_path)
    with pytest.raises(ConfigError, match="trust_pickle"):
        training.train({"name": "x"}, tmp_path, trust_pickle=True)


def test_an_offpolicy_run_takes_no_ppo_only_arguments(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"algorithm: tqc\) takes no init_from, overwrite"):
        training.train(TINY_TQC, tmp_path, init_from=tmp_path, overwrite=True)
    (tmp_path / "tiny_tqc").mkdir()
    (tmp_path / "tiny_tqc" / "x").write_text("not ours")
    with pytest.raises(ConfigError, match="exists"):
        training.train(TINY_TQC, tmp_path, progress_bar=False)
    assert (tmp_path / "tiny_tqc" / "x").read_text() == "not ours"


def test_rx150_train_trains_an_offpolicy_config(tmp_path: Path, capsys) -> None:
    pytest.importorskip("sb3_contrib")
    from rx150_env.cli.app import main

    config = tmp_path / "tqc.yaml"
    config.write_text(yaml.safe_dump(TINY_TQC))
    out = tmp_path / "runs"
    code = main(["train", "--config", str(config), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    run = out / "tiny_tqc"
    assert {"config.yaml", "policy.npz", "policy_last.npz", "progress.json"} <= {
        p.name for p in run.iterdir()
    }
    assert "best held-out success" in capsys.readouterr().out
    from rx150_env.rl.offpolicy import load_actor_run

    _, cfg = load_actor_run(run)
    assert cfg["total_timesteps"] == 150 and cfg["name"] == "tiny_tqc"


def _long_functions(path: Path, limit: int = 80) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        f"{path.relative_to(REPO)}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)"
        for n in ast.walk(tree)
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
        and n.end_lineno - n.lineno + 1 > limit
    ]


def test_the_scripts_are_thin_and_rl_has_no_function_over_80_lines() -> None:
    rl = sorted((REPO / "rx150_env/rl").glob("*.py"))
    assert not [hit for p in rl for hit in _long_functions(p)]
    # A script parses its arguments, calls the package and writes: no function of 50 lines,
    # no class of its own (a policy, a callback: they belong to the package).
    scripts = sorted((REPO / "agents").glob("*.py"))
    assert not [hit for p in scripts for hit in _long_functions(p, 50)]
    classes = [
        f"{p.name}: {n.name}"
        for p in scripts
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
        if isinstance(n, ast.ClassDef)
    ]
    assert not classes, classes
    # The training scripts hold no learning code of their own: no torch, no SB3.
    for script in (
        "train_tqc_her.py",
        "train_sac_her.py",
        "finetune_ppo.py",
        "train_ppo.py",
        "train_residual_pickplace.py",
    ):
        tree = ast.parse((REPO / "agents" / script).read_text(encoding="utf-8"))
        imported = {
            (n.module if isinstance(n, ast.ImportFrom) else a.name).split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, (ast.Import, ast.ImportFrom))
            for a in n.names
        }
        assert not imported & {"torch", "stable_baselines3", "sb3_contrib"}, script


#: A tiny residual recipe on the shipped clone: 2 worlds, one rollout, 2 validation episodes.
TINY_RESIDUAL = {
    "algorithm": "residual_ppo",
    "name": "tiny_residual",
    "base": str(REPO / "agents" / "pretrained" / "bc_dagger_pickplace"),
    "total_timesteps": 300,
    "n_envs": 2,
    "ppo": {"n_steps": 150, "batch_size": 100, "n_epochs": 1},
    "policy": {"pi": [8], "vf": [8]},
    "eval": {"freq": 300, "episodes": 2, "first_seed": 1_500_000},
}


def test_rx150_train_trains_a_residual_config_and_keeps_what_is_not_its_own(
    tmp_path: Path, capsys
) -> None:
    from rx150_env.cli.app import main
    from rx150_env.rl.pretrained import load_policy

    with pytest.raises(ConfigError, match=r"algorithm: residual_ppo\) takes no init_from"):
        training.train(TINY_RESIDUAL, tmp_path, init_from=tmp_path)
    config = tmp_path / "residual.yaml"
    config.write_text(yaml.safe_dump(TINY_RESIDUAL))
    out = tmp_path / "runs"
    code = main(["train", "--config", str(config), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    run = out / "tiny_residual"
    assert {"config.yaml", "base_actor.npz", "residual.npz", "progress.json"} <= {
        p.name for p in run.iterdir()
    }
    assert "best validation success" in capsys.readouterr().out
    policy, cfg = load_policy(run)
    assert cfg["name"] == "tiny_residual" and callable(policy.predict)
    # A second run of the same name is refused, the first one untouched.
    before = (run / "residual.npz").read_bytes()
    with pytest.raises(ConfigError, match="exists"):
        training.train(TINY_RESIDUAL, out, progress_bar=False)
    assert (run / "residual.npz").read_bytes() == before
