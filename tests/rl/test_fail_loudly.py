"""Nothing waits forever, nothing fails quietly (issue 30 §2), without Ray running.

Sweeps that cannot be scheduled or reached are refused in one line before an earlier sweep is
touched; inputs are resolved before anything is submitted; a second ``--env-kwargs`` adds to the
first; a run's statistics and an actor archive are range-checked on loading.
"""

from __future__ import annotations

import io
import json
import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from env_helpers import TINY_TRAINING as TINY

from rx150_env.cli.app import main
from rx150_env.errors import ConfigError, LoadError
from rx150_env.rl import sweep
from rx150_env.yaml_io import OUTPUT_MARKER

REPO = Path(__file__).resolve().parents[2]
PRETRAINED = REPO / "agents" / "pretrained"


def _earlier_sweep(out: Path) -> dict[str, bytes]:
    out.mkdir()
    (out / OUTPUT_MARKER).write_text(json.dumps({"written_by": sweep.OWNER}))
    (out / "table.md").write_text("the earlier sweep\n")
    return {p.name: p.read_bytes() for p in out.iterdir()}


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_address_is_refused_quickly_and_the_earlier_sweep_kept(
    tmp_path, capsys
) -> None:
    pytest.importorskip("ray.tune")
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "sweep"
    before = _earlier_sweep(out)
    start = time.monotonic()
    args = ["sweep", str(config), "--out", str(out), "--overwrite", "--seeds", "0"]
    assert main([*args, "--address", f"127.0.0.1:{_closed_port()}"]) == 2
    assert time.monotonic() - start < 60
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no Ray cluster answers there" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_trials_that_ask_for_more_cpus_than_there_are_are_refused(tmp_path, capsys) -> None:
    pytest.importorskip("ray.tune")
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump({**TINY, "torch_threads": 64}))
    out = tmp_path / "sweep"
    before = _earlier_sweep(out)
    args = ["sweep", str(config), "--out", str(out), "--overwrite", "--num-cpus", "2"]
    assert main([*args, "--seeds", "0"]) == 2
    err = capsys.readouterr().err
    assert "'torch_threads': each trial asks Ray for 64 CPUs" in err and err.count("\n") == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_relative_input_files_are_resolved_before_submitting(tmp_path, monkeypatch) -> None:
    from rx150_env.sim.params import ModelParams, save_params

    params = ModelParams.nominal().replace(delay=0.01)
    save_params(tmp_path / "params.yaml", params)
    monkeypatch.chdir(tmp_path)
    spec = sweep.build_spec({**TINY, "env_kwargs": {"model_params": "params.yaml"}}, {}, [0])
    monkeypatch.chdir(REPO)  # where a Ray worker runs is not where the sweep was started
    (tmp_path / "params.yaml").unlink()
    trial = next(iter(spec.trials.values()))
    assert trial["config"]["env_kwargs"]["model_params"] == params.to_dict()
    with pytest.raises(ValueError, match="params.yaml"):  # ConfigError or LoadError
        sweep.build_spec({**TINY, "env_kwargs": {"model_params": "params.yaml"}}, {}, [0])


def test_a_bad_sweep_out_is_one_line_without_errno(tmp_path, capsys) -> None:
    pytest.importorskip("ray.tune")
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(TINY))
    (tmp_path / "a_file").write_text("x")
    assert main(["sweep", str(config), "--out", str(tmp_path / "a_file" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot make the sweep folder there" in err and "Errno" not in err


def test_the_table_of_a_sweep_without_set_has_one_column_per_cell() -> None:
    table = {
        "env_id": "RX150Reach-v0",
        "figure": "success_rate",
        "mode": "max",
        "episodes": 2,
        "grid": {},
        "seeds": [0],
        "failed": ["tiny_s0_seed1"],
        "settings": [
            {
                "setting": 0,
                "values": {},
                "trials": 2,
                "complete": 1,
                "figures": {"success_rate": {"mean": 0.5, "sd": 0.0, "min": 0.5, "max": 0.5}},
                "wall_s": {"mean": 3.0},
            }
        ],
        "trials": [],
        "best": None,
    }
    lines = sweep.table_markdown(table).splitlines()
    rows = [line for line in lines[4:7] if line.startswith("|")]
    assert len({line.count("|") for line in rows}) == 1, rows
    assert "1 trial(s) failed" in sweep.table_markdown(table)


def test_a_second_env_kwargs_flag_adds_to_the_first(monkeypatch) -> None:
    from rx150_env.rl import comparison

    seen = {}

    def fake_evaluate_run(run_dir, **kwargs):
        seen.update(kwargs["env_kwargs"])
        return {}

    monkeypatch.setattr(comparison, "evaluate_run", fake_evaluate_run)
    args = ["evaluate", "x", "--env-kwargs", "randomize=default", "--env-kwargs", "frame_skip=4"]
    assert main([*args, "--json"]) == 0
    assert seen == {"randomize": "default", "frame_skip": 4}
    assert main([*args[:4], "--env-kwargs", "randomize=null"]) == 2  # the same key twice


def _stats_with(tmp_path: Path, **changes) -> Path:
    src = PRETRAINED / "ppo_reach"
    run = tmp_path / "run"
    shutil.copytree(src, run)
    with np.load(run / "vecnormalize.npz", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"][()]))
    for key, value in changes.items():
        if key in meta:
            meta[key] = value
        else:
            arrays[key] = value
    arrays["meta"] = np.array(json.dumps(meta))
    with (run / "vecnormalize.npz").open("wb") as f:
        np.savez(f, **arrays)
    return run


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"clip_obs": -10.0}, r"clip_obs must be in \(0, 1e\+06\]; got -10.0"),
        ({"gamma": 1.5}, r"gamma must be in \[0, 1\]"),
        ({"obs/var": None}, r"obs/var must be >= 0"),
    ],
)
def test_statistics_out_of_range_are_refused(tmp_path, change, match) -> None:
    pytest.importorskip("stable_baselines3")
    from rx150_env.rl.training import load_run

    if "obs/var" in change:
        with np.load(PRETRAINED / "ppo_reach" / "vecnormalize.npz") as data:
            var = data["obs/var"].copy()
        var[0] = -1.0
        change = {"obs/var": var}
    run = _stats_with(tmp_path, **change)
    with pytest.raises(LoadError, match=match):
        load_run(run)


def test_an_actor_archive_with_an_index_out_of_range_is_refused(tmp_path) -> None:
    from rx150_env.rl.offpolicy import ActorPolicy

    src = PRETRAINED / "bc_dagger_pickplace" / "policy.npz"
    with np.load(src, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(bytes(arrays["header"]).decode())
    policy = ActorPolicy(src)
    import gymnasium as gym

    import rx150_env  # noqa: F401

    env = gym.make("RX150PickPlace-v0", action_mode="cartesian")
    o, _ = env.reset(seed=0)
    env.close()
    obs = {k: np.atleast_2d(o[k]) for k in policy.keys}
    width = obs["observation"].shape[1]
    assert policy.act(obs).shape[0] == 1
    header["yaw_index"] = [width + 5, 0, 1]
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    bad = tmp_path / "policy.npz"
    bad.write_bytes(buf.getvalue())
    with pytest.raises(ConfigError, match="yaw_index must be 3 indices"):
        ActorPolicy(bad).act(obs)
