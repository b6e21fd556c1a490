"""``rx150 sweep`` (``rl.sweep``): grids of real training runs on a local Ray Tune.

The grid checks (``parse_set``, ``build_spec``, refusals) need no Ray. The sweeps start one
local Ray per module (``num_cpus=2``, token-authenticated, no dashboard) and run tiny
budgets (256 steps, 2 held-out episodes): a 2-setting x 2-seed grid (four run folders, the
table), a grid with a diverging trial (reported; the other finishes) and its resume (nothing
complete is rerun), and ``rx150 sweep`` stopped by Ctrl-C and resumed. Together about 3 min on
2 shared cores (6 min under heavy load), so they run with ``RX150_RUN_SLOW=1`` (``make test``
sets it) or ``-m slow``.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from env_helpers import TINY_TRAINING as TINY
from sigint import default_sigint

from rx150_env.cli.app import main
from rx150_env.errors import ConfigError
from rx150_env.rl import sweep
from rx150_env.rl.seeds import VALIDATION_SEED_BASE
from rx150_env.yaml_io import OUTPUT_MARKER

pytest.importorskip("stable_baselines3", reason="the train extra")


def _slow_enabled(config: pytest.Config) -> bool:
    return bool(os.environ.get("RX150_RUN_SLOW")) or "slow" in (config.option.markexpr or "")


@pytest.fixture(scope="module")
def local_ray(request: pytest.FixtureRequest):
    if not _slow_enabled(request.config):
        pytest.skip("slow (Ray sweeps): run with RX150_RUN_SLOW=1 or -m slow")
    ray = pytest.importorskip("ray", reason="the ray extra (pip install -e .[ray])")
    from ray._private.authentication.authentication_utils import is_token_auth_enabled

    started = sweep.init_ray(None, 2)
    assert len(ray.nodes()) == 1 and ray.cluster_resources()["CPU"] == 2
    assert is_token_auth_enabled()  # Ray 2.60 cannot bind to loopback only: the token guards
    yield ray
    if started:
        ray.shutdown()


# -- the grid, without Ray ------------------------------------------------------------------


def test_parse_set_reads_yaml_values() -> None:
    assert sweep.parse_set("ppo.learning_rate=1e-4,3e-4") == ("ppo.learning_rate", [1e-4, 3e-4])
    assert sweep.parse_set("policy_kwargs.net_arch=[64,64],[256, 256]") == (
        "policy_kwargs.net_arch",
        [[64, 64], [256, 256]],
    )
    assert sweep.parse_set("normalize.reward=true,false")[1] == [True, False]
    for bad in ("ppo.learning_rate", "=1,2", "ppo.gamma=0.9,", "ppo.gamma=!!python/none x"):
        with pytest.raises(ConfigError, match="--set"):
            sweep.parse_set(bad)


def test_parse_seeds() -> None:
    assert sweep.parse_seeds("0,1,2") == [0, 1, 2]
    for bad, match in (("0,a", "integers"), ("0,0", "repeated"), ("1000", "--seeds")):
        with pytest.raises(ConfigError, match=match):
            sweep.parse_seeds(bad)


def test_build_spec_names_and_validates_every_trial() -> None:
    spec = sweep.build_spec(TINY, {"ppo.learning_rate": [1e-3, 3e-4], "ppo.gamma": [0.9]}, [0, 1])
    assert list(spec.trials) == ["tiny_s0_seed0", "tiny_s0_seed1", "tiny_s1_seed0", "tiny_s1_seed1"]
    t = spec.trials["tiny_s1_seed1"]
    assert (t["setting"], t["seed"]) == (1, 1)
    assert t["config"]["ppo"]["learning_rate"] == 3e-4 and t["config"]["ppo"]["gamma"] == 0.9
    assert t["config"]["seed"] == 1 and t["config"]["name"] == "tiny_s1_seed1"
    assert spec.settings == [
        {"ppo.learning_rate": 1e-3, "ppo.gamma": 0.9},
        {"ppo.learning_rate": 3e-4, "ppo.gamma": 0.9},
    ]
    # Each trial's config is validated before anything runs, naming the field and the setting.
    with pytest.raises(ConfigError, match=r"ppo\.gamma.*setting \{'ppo.gamma': 2\}|setting.*gamma"):
        sweep.build_spec(TINY, {"ppo.gamma": [0.9, 2]}, [0])
    with pytest.raises(ConfigError, match="unknown key"):
        sweep.build_spec(TINY, {"ppo.learning_rat": [1e-3]}, [0])
    with pytest.raises(ConfigError, match="'env_id' is not a mapping"):
        sweep.build_spec(TINY, {"env_id.x": [1]}, [0])
    with pytest.raises(ConfigError, match="--seeds"):
        sweep.build_spec(TINY, {"seed": [1, 2]}, [0])
    with pytest.raises(ConfigError, match="limit"):
        sweep.build_spec(TINY, {"ppo.gamma": list(np.linspace(0.5, 0.99, 501))}, [0, 1])


def test_best_run_ties_go_to_the_next_figure() -> None:
    names = ("success_rate", "within_10mm_rate", "mean_final_distance_m")
    near = {"success_rate": 0.0, "within_10mm_rate": 0.0, "mean_final_distance_m": 0.10}
    far = {**near, "mean_final_distance_m": 0.15}
    good = {**far, "success_rate": 0.5}
    assert sweep.rank_key(near, names) > sweep.rank_key(far, names)
    assert sweep.rank_key(good, names) > sweep.rank_key(near, names)
    assert sweep.rank_key({**near, "mean_final_distance_m": None}, names) < sweep.rank_key(
        far, names
    )
    wp = ("rms_error_m", "max_error_m", "waypoints_reached_fraction", "lag_s", "success_rate")
    low = {
        "rms_error_m": 0.01,
        "max_error_m": 0.02,
        "waypoints_reached_fraction": 1.0,
        "lag_s": None,
        "success_rate": 1.0,
    }
    assert sweep.rank_key(low, wp) > sweep.rank_key({**low, "rms_error_m": 0.02}, wp)


def test_cli_refuses_bad_grids_before_ray(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    for args, match in (
        (["--set", "ppo.gamma"], "KEY=V1,V2"),
        (["--set", "ppo.gamma=0.9", "--set", "ppo.gamma=0.8"], "given twice"),
        (["--seeds", "x"], "--seeds"),
        (["--set", "ppo.n_steps=1"], "ppo.n_steps"),
        (["--max-concurrent", "0"], "--max-concurrent"),
    ):
        out = tmp_path / "sweep"
        assert main(["sweep", str(config), "--out", str(out), *args]) == 2
        assert match in capsys.readouterr().err
        assert not out.exists()  # nothing written, no Ray started
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    assert main(["sweep", str(config), "--out", str(tmp_path / "mine")]) == 2
    assert "did not write" in capsys.readouterr().err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    assert main(["sweep", str(config), "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert "not a sweep folder" in capsys.readouterr().err


# -- sweeps on a local Ray ------------------------------------------------------------------


def test_sweep_2_settings_x_2_seeds(local_ray, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    table = sweep.run_sweep(
        TINY, {"ppo.learning_rate": [1e-3, 3e-4]}, [0, 1], out, episodes=2, max_concurrent=2
    )
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == ["tiny_s0_seed0", "tiny_s0_seed1", "tiny_s1_seed0", "tiny_s1_seed1"]
    for name in runs:
        run = out / "runs" / name
        for f in ("config.yaml", "model.zip", "vecnormalize.npz", "eval.json", "evaluations.npz"):
            assert (run / f).is_file(), (name, f)
        cfg = yaml.safe_load((run / "config.yaml").read_text())
        assert cfg["seed"] == int(name[-1])
        assert cfg["ppo"]["learning_rate"] == (1e-3 if "_s0_" in name else 3e-4)
        summary = json.loads((run / "eval.json").read_text())
        assert summary["status"] == "complete" and summary["total_timesteps"] == 256
        ev = json.loads((out / "evaluate" / name / "evaluate.json").read_text())
        assert ev["run_id"] == cfg["run_id"] and ev["episodes"] == 2
        # The best run is a choice: made on validation seeds, never on the test range.
        assert ev["first_seed"] == VALIDATION_SEED_BASE
    assert (out / OUTPUT_MARKER).is_file()
    assert table == json.loads((out / "table.json").read_text())
    assert table["figure"] == "success_rate" and table["mode"] == "max"
    assert [s["complete"] for s in table["settings"]] == [2, 2]
    assert [r["status"] for r in table["trials"]] == ["complete"] * 4
    for s in table["settings"]:
        values = [
            json.loads((out / "evaluate" / r["trial"] / "evaluate.json").read_text())["results"][
                "ppo"
            ]["mean_final_distance_m"]
            for r in table["trials"]
            if r["setting"] == s["setting"]
        ]
        f = s["figures"]["mean_final_distance_m"]
        assert f["mean"] == pytest.approx(np.mean(values))
        assert f["sd"] == pytest.approx(np.std(values, ddof=1))
        assert s["wall_s"]["mean"] > 0
    md = (out / "table.md").read_text()
    assert len(re.findall(r"^\| tiny_s\d_seed\d \| \d \| complete \|", md, re.M)) == 4
    assert "`ppo.learning_rate`" in md and "± " in md
    assert table["best"]["run"].startswith("runs/tiny_s")
    assert (out / table["best"]["run"] / "model.zip").is_file()
    # Each trial reported its evaluations to Tune while it trained (two, at 128 and 256 steps).
    progress = [
        json.loads(line)
        for p in (out / "tune").rglob("result.json")
        for line in p.read_text().splitlines()
    ]
    train = [r for r in progress if r.get("phase") == "train"]
    assert len(train) == 8 and {r["timesteps"] for r in train} == {128, 256}
    assert len([r for r in progress if r.get("phase") == "final"]) == 4


def test_diverging_trial_is_reported_and_resume_reruns_nothing_complete(
    local_ray, tmp_path: Path
) -> None:
    # lr 1 with a huge entropy bonus drives log_std to inf within one update: SB3 raises on
    # NaN; with ent_coef 0 the same run trains to the end.
    base = {
        **TINY,
        "ppo": {**TINY["ppo"], "learning_rate": 1.0, "lr_schedule": "constant", "n_epochs": 100},
    }
    grid = {"ppo.ent_coef": [0.0, 1e6]}
    out = tmp_path / "sweep"
    table = sweep.run_sweep(base, grid, [0], out, episodes=2, max_concurrent=2)
    rows = {r["trial"]: r for r in table["trials"]}
    assert rows["tiny_s0_seed0"]["status"] == "complete"
    bad = rows["tiny_s1_seed0"]
    assert bad["status"] == "diverged" and "nan" in bad["error"] and bad["figures"] is None
    assert [s["complete"] for s in table["settings"]] == [1, 0]
    assert table["best"]["trial"] == "tiny_s0_seed0"
    assert "| tiny_s1_seed0 | 0 | diverged |" in (out / "table.md").read_text()

    done = out / "runs" / "tiny_s0_seed0"
    run_id = yaml.safe_load((done / "config.yaml").read_text())["run_id"]
    stamp = (done / "model.zip").stat().st_mtime_ns
    outcome = (out / "trials" / "tiny_s0_seed0.json").read_text()
    again = sweep.run_sweep(base, grid, [0], out, episodes=2, resume=True)
    assert again["resumed"] == {"skipped_complete": 1, "ran": 1}
    assert yaml.safe_load((done / "config.yaml").read_text())["run_id"] == run_id
    assert (done / "model.zip").stat().st_mtime_ns == stamp
    assert (out / "trials" / "tiny_s0_seed0.json").read_text() == outcome
    assert {r["trial"]: r["status"] for r in again["trials"]} == {
        "tiny_s0_seed0": "complete",
        "tiny_s1_seed0": "diverged",
    }
    # A resume must find the same grid; a new sweep must not replace this one silently.
    with pytest.raises(ConfigError, match="differs in"):
        sweep.run_sweep(base, {"ppo.ent_coef": [0.0]}, [0], out, episodes=2, resume=True)
    with pytest.raises(ConfigError, match="--overwrite"):
        sweep.run_sweep(base, grid, [0], out, episodes=2)
    assert (done / "model.zip").stat().st_mtime_ns == stamp


def test_interrupted_sweep_resumes_where_it_stopped(
    local_ray, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``rx150 sweep`` in a subprocess (its own local Ray), Ctrl-C once the first of two trials
    is done: exit 130, the table says which trial was cut short; ``--resume`` runs only it."""
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "sweep"
    args = ["sweep", str(config), "--seeds", "0,1", "--episodes", "2", "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "rx150_env.cli", *args, "--max-concurrent", "1", "--num-cpus", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,  # the child gets Ctrl-C however the suite was started
    )
    first = out / "trials" / "tiny_s0_seed0.json"
    deadline = time.monotonic() + 600
    while not first.is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.5)
    assert first.is_file(), proc.communicate(timeout=60)
    time.sleep(3)  # the second trial starts
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "--resume" in err.strip().splitlines()[-1]
    table = json.loads((out / "table.json").read_text())
    status = {r["trial"]: r["status"] for r in table["trials"]}
    assert status["tiny_s0_seed0"] == "complete"
    assert status["tiny_s0_seed1"] in ("interrupted", "not run")
    run_id = yaml.safe_load((out / "runs" / "tiny_s0_seed0" / "config.yaml").read_text())["run_id"]
    done = first.read_text()

    capsys.readouterr()
    assert main([*args, "--resume", "--json"]) == 0
    table = json.loads((out / "table.json").read_text())
    assert json.loads(capsys.readouterr().out) == table  # stdout holds the JSON alone
    assert table["resumed"] == {"skipped_complete": 1, "ran": 1}
    assert [r["status"] for r in table["trials"]] == ["complete", "complete"]
    assert first.read_text() == done
    cfg = yaml.safe_load((out / "runs" / "tiny_s0_seed0" / "config.yaml").read_text())
    assert cfg["run_id"] == run_id


def test_a_failed_trial_makes_the_sweep_exit_non_zero_and_relative_inputs_reach_ray(
    local_ray, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    """A model_params file named relative to where the sweep starts trains in every trial (a
    Ray worker runs elsewhere); the diverging setting fails, and the command says which and
    exits 1 (issue 30 §2)."""
    from rx150_env.sim.params import ModelParams, save_params

    save_params(tmp_path / "params.yaml", ModelParams.nominal().replace(delay=0.01))
    base = {
        **TINY,
        "env_kwargs": {"model_params": "params.yaml"},
        "ppo": {**TINY["ppo"], "learning_rate": 1.0, "lr_schedule": "constant", "n_epochs": 100},
    }
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(base))
    monkeypatch.chdir(tmp_path)
    args = ["sweep", "tiny.yaml", "--set", "ppo.ent_coef=0.0,1e6", "--seeds", "0"]
    assert main([*args, "--out", "sw", "--episodes", "2", "--max-concurrent", "2"]) == 1
    err = capsys.readouterr().err
    assert "1 of 2 trial(s) failed: tiny_s1_seed0" in err
    table = json.loads((tmp_path / "sw" / "table.json").read_text())
    assert {r["trial"]: r["status"] for r in table["trials"]} == {
        "tiny_s0_seed0": "complete",
        "tiny_s1_seed0": "diverged",
    }
    assert table["failed"] == ["tiny_s1_seed0"]
