"""Nothing of a run is deleted before its replacement exists (issue 30 §1).

``train --overwrite`` sets the earlier run aside and deletes it only once the new run has saved a
model; ``--init-from`` is checked against the config before any folder is made.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from rx150_env.errors import LoadError
from rx150_env.rl import training
from rx150_env.rl.training import load_config

REPO = Path(__file__).resolve().parents[2]


def _tiny(name: str, seed: int = 0, **fields: Any) -> dict[str, Any]:
    """One rollout of 2 x 128 Reach steps, no evaluation, no checkpoints."""
    cfg = load_config(REPO / "configs" / "ppo_reach.yaml")
    cfg.update(
        name=name, seed=seed, n_envs=2, vec_env="dummy", total_timesteps=256, checkpoint_freq=0
    )
    cfg["ppo"].update(n_steps=128, batch_size=128, n_epochs=2)
    cfg["eval"].update(freq=0, n_episodes=1, n_envs=1)
    cfg.update(fields)
    return cfg


def _weights(run: Path) -> dict[str, np.ndarray]:
    with zipfile.ZipFile(run / "model.zip") as z, z.open("policy.pth") as f:
        state = torch.load(f, weights_only=True)
    return {k: v.numpy() for k, v in state.items()}


def _files(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in run.rglob("*") if p.is_file()}


def test_init_from_the_run_that_overwrite_replaces_starts_from_its_weights(tmp_path):
    first = training.train(_tiny("same"), tmp_path, progress_bar=False)
    before = _weights(first)
    still = _tiny("same", seed=1)
    still["ppo"].update(learning_rate=1e-12, lr_schedule="constant")
    tuned = training.train(still, tmp_path, progress_bar=False, overwrite=True, init_from=first)
    assert tuned == first
    after = _weights(tuned)
    assert all(np.allclose(before[k], after[k], atol=1e-6) for k in before)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same"]  # nothing set aside is left


def test_init_from_another_network_is_refused_before_any_folder(tmp_path):
    first = training.train(
        _tiny("small", policy_kwargs={"net_arch": [16]}), tmp_path, progress_bar=False
    )
    with pytest.raises(LoadError, match=r"net_arch is \[16\], the config's \[256, 256\]"):
        training.train(_tiny("big"), tmp_path, progress_bar=False, init_from=first)
    assert not (tmp_path / "big").exists()  # the rerun is not blocked by a half-made folder
    training.train(
        _tiny("big", policy_kwargs={"net_arch": [16]}),
        tmp_path,
        progress_bar=False,
        init_from=first,
    )


def test_a_failed_overwrite_leaves_the_earlier_run_as_it_was(tmp_path, monkeypatch):
    first = training.train(_tiny("kept"), tmp_path, progress_bar=False)
    saved = _files(first)

    def fail(*args: Any, **kwargs: Any) -> None:
        raise RuntimeError("the physics failed before any save")

    monkeypatch.setattr(training, "learn", fail)
    with pytest.raises(RuntimeError, match="physics failed"):
        training.train(_tiny("kept", seed=3), tmp_path, progress_bar=False, overwrite=True)
    assert _files(first) == saved
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]


def test_train_says_what_the_run_came_to_below_the_evaluation_interval(tmp_path, capsys):
    """issue 30 §7: below eval.freq, train printed no result and left best/ empty."""
    import yaml

    from rx150_env.cli.app import main

    cfg = _tiny("short")
    cfg["eval"].update(freq=100_000)
    config = tmp_path / "short.yaml"
    config.write_text(yaml.safe_dump(cfg))
    assert main(["train", "--config", str(config), "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "256 steps in" in out and "no evaluation ran (eval.freq 100000 steps" in out
    assert not (tmp_path / "short" / "best").exists()


def test_evaluate_says_where_it_wrote(tmp_path, capsys):
    from rx150_env.cli.app import main

    run = REPO / "agents" / "pretrained" / "ppo_reach"
    assert main(["evaluate", str(run), "--episodes", "1", "--out", str(tmp_path / "e")]) == 0
    assert f"written: {tmp_path / 'e' / 'evaluate.json'}" in capsys.readouterr().err
