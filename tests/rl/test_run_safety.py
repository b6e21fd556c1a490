"""Run folders are trusted with nothing: loading executes no code from them, a folder of mixed
runs is refused, run names cannot escape ``--out``, existing runs are not overwritten, and an
interrupted training saves its state and resumes.

Hostile folders are built from one real 256-step run (copied and tampered with per test); each
payload would create a marker file if it ever ran. Every case is tried on each way in: the
library's ``load_run``, ``rx150 evaluate`` and ``training.resume``.
"""

from __future__ import annotations

import base64
import importlib.util
import json
import os
import pickle
import shutil
import signal
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml

import rx150_env  # noqa: F401
from rx150_env.errors import ConfigError, LoadError
from rx150_env.rl import ppo_envs, training
from rx150_env.rl.runs import (
    check_run_name,
    convert_legacy_run,
    model_run_id,
    read_normalization_meta,
    save_normalization,
)

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None,
    reason="needs the train extra: pip install -e '.[train]'",
)

REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs"


def _tiny(name: str, **fields: Any) -> dict[str, Any]:
    cfg = training.load_config(CONFIGS / "ppo_reach.yaml")
    # One env object per world (dummy), as the Ctrl-C test wraps env 0.
    cfg.update(name=name, n_envs=2, vec_env="dummy", total_timesteps=256, checkpoint_freq=0)
    cfg["ppo"].update(n_steps=128, batch_size=128, n_epochs=1)
    cfg["eval"].update(freq=0, n_episodes=1, n_envs=1)
    cfg.update(fields)
    return cfg


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    return training.train(_tiny("good"), tmp_path_factory.mktemp("runs"), progress_bar=False)


@pytest.fixture
def run(good_run: Path, tmp_path: Path) -> Path:
    """A fresh copy of the good run, to tamper with."""
    return Path(shutil.copytree(good_run, tmp_path / "run"))


class _Payload:
    """Pickles to a call that creates ``marker``: proof that something was unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _pickled(marker: Path) -> dict[str, str]:
    """An SB3 ``:serialized:`` entry that runs the payload when SB3 unpickles it."""
    return {":type:": "<class 'x'>", ":serialized:": base64.b64encode(
        pickle.dumps(_Payload(marker))).decode()}  # fmt: skip


def _rewrite_zip(path: Path, name: str, payload: bytes) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, payload if info.filename == name else src.read(info))
    tmp.replace(path)


def _edit_model_data(path: Path, **entries: Any) -> None:
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
    data.update(entries)
    _rewrite_zip(path, "data", json.dumps(data).encode())


def _edit_config(run: Path, **fields: Any) -> None:
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg.update(fields)
    (run / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))


def _mark_interrupted(run: Path) -> None:
    summary = json.loads((run / "eval.json").read_text())
    (run / "eval.json").write_text(json.dumps({**summary, "status": "interrupted"}))


def _via_load_run(run: Path) -> None:
    _, venv, _ = training.load_run(run)
    venv.close()


def _via_cli_evaluate(run: Path) -> None:
    from rx150_env.cli.app import main

    out = run.parent / "eval_out"
    if main(["evaluate", str(run), "--episodes", "1", "--out", str(out), "--json"]) != 2:
        raise AssertionError("rx150 evaluate accepted the folder")
    raise LoadError("refused by rx150 evaluate")


def _via_resume(run: Path) -> None:
    _mark_interrupted(run)
    _edit_model_data(run / "model.zip", num_timesteps=0)  # so that resume loads and trains
    training.resume(run, progress_bar=False)


ENTRY_POINTS = [
    pytest.param(_via_load_run, id="load_run"),
    pytest.param(_via_cli_evaluate, id="rx150-evaluate"),
    pytest.param(_via_resume, id="resume"),
]


def _tamper_policy_class(run: Path, marker: Path) -> None:
    # A known pickled entry: it is replaced from the config, so the payload is never read.
    _edit_model_data(run / "model.zip", policy_class=_pickled(marker))


def _tamper_every_pickled_entry(run: Path, marker: Path) -> None:
    with zipfile.ZipFile(run / "model.zip") as z:
        data = json.loads(z.read("data"))
    pickled = [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    assert len(pickled) >= 10, pickled  # SB3 pickles the spaces, schedules, buffers, ...
    _edit_model_data(run / "model.zip", **{k: _pickled(marker) for k in pickled})


def _tamper_unknown_entry(run: Path, marker: Path) -> None:
    _edit_model_data(run / "model.zip", surprise=_pickled(marker))


def _tamper_weights(run: Path, marker: Path) -> None:
    _rewrite_zip(run / "model.zip", "policy.pth", pickle.dumps(_Payload(marker)))


def _tamper_stats_pickle(run: Path, marker: Path) -> None:
    (run / "vecnormalize.npz").unlink()
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))


def _tamper_stats_object_array(run: Path, marker: Path) -> None:
    path = run / "vecnormalize.npz"
    arrays = dict(np.load(path))
    arrays["obs/mean"] = np.array([_Payload(marker)], dtype=object)
    with path.open("wb") as f:
        np.savez(f, **arrays)


def _tamper_env_id(run: Path, marker: Path) -> None:
    module = run.parent / "evil_module.py"
    module.write_text(
        f"open({str(marker)!r}, 'w').close()\n"
        "import gymnasium\nclass Evil(gymnasium.Env):\n    pass\n"
    )
    _edit_config(run, env_id="evil_module:Evil")


def _tamper_yaml_tag(run: Path, marker: Path) -> None:
    text = (run / "config.yaml").read_text()
    text = text.replace(
        "env_kwargs:", f'hook: !!python/object/apply:os.system ["touch {marker}"]\nenv_kwargs:'
    )
    (run / "config.yaml").write_text(text)


#: name -> (tamper, what the refusal says; None: the folder still loads, the payload unread)
ATTACKS = {
    "model-policy-class": (_tamper_policy_class, None),
    "model-every-pickled-entry": (_tamper_every_pickled_entry, None),
    "model-unknown-pickled-entry": (_tamper_unknown_entry, "refusing to unpickle"),
    "model-weights-pickle": (_tamper_weights, "model"),
    "stats-pickle": (_tamper_stats_pickle, "pickle"),
    "stats-object-array": (_tamper_stats_object_array, "statistics"),
    "config-env-id-module": (_tamper_env_id, "env_id"),
    "config-yaml-python-tag": (_tamper_yaml_tag, "tag not allowed"),
}


@pytest.mark.parametrize("attack", list(ATTACKS))
@pytest.mark.parametrize("entry", ENTRY_POINTS)
def test_a_malicious_run_folder_runs_nothing(run, tmp_path, monkeypatch, capsys, attack, entry):
    monkeypatch.syspath_prepend(str(run.parent))  # the evil module would be importable
    marker = tmp_path / "pwned"
    tamper, refusal = ATTACKS[attack]
    tamper(run, marker)
    if refusal is None:
        if entry is _via_cli_evaluate:
            pytest.skip("a loadable folder: covered by load_run (the CLI runs whole episodes)")
        else:
            entry(run)
    else:
        with pytest.raises(LoadError) as exc:
            entry(run)
        err = capsys.readouterr().err
        assert refusal in str(exc.value) or refusal in err, (str(exc.value), err)
        assert "Traceback" not in err
    assert not marker.exists(), "code from the run folder ran"


# --------------------------------------------------------------------------------------------
# one run, one id; missing files


@pytest.mark.parametrize("which", ["config.yaml", "model.zip", "vecnormalize.npz", "eval.json"])
def test_files_of_another_run_are_detected_and_refused(run, good_run, which):
    other = "0" * 32
    if which == "config.yaml":
        _edit_config(run, run_id=other)
    elif which == "model.zip":
        _edit_model_data(run / "model.zip", run_id=other)
    elif which == "vecnormalize.npz":
        from rx150_env.rl.runs import load_normalization

        vn = load_normalization(run / which, training.make_vec_env(
            training.read_run_config(run)[0], 1, 0, None))  # fmt: skip
        save_normalization(vn, run / which, other)
        vn.close()
    else:
        summary = json.loads((run / which).read_text())
        (run / which).write_text(json.dumps({**summary, "run_id": other}))
    with pytest.raises(LoadError, match="mixes files of different runs") as exc:
        training.load_run(run)
    assert which in str(exc.value) and other in str(exc.value)


def test_every_file_of_a_run_carries_its_id(good_run):
    run_id = yaml.safe_load((good_run / "config.yaml").read_text())["run_id"]
    assert model_run_id(good_run / "model.zip") == run_id
    assert read_normalization_meta(good_run / "vecnormalize.npz")["run_id"] == run_id
    assert json.loads((good_run / "eval.json").read_text())["run_id"] == run_id
    model, venv, _ = training.load_run(good_run)
    assert model.run_id == run_id
    venv.close()


def test_a_missing_statistics_file_is_an_error_naming_it(run):
    (run / "vecnormalize.npz").unlink()
    with pytest.raises(LoadError, match=r"vecnormalize\.npz is missing.*normalize\.obs"):
        training.load_run(run)


def test_a_run_config_is_validated_like_a_training_config(run):
    _edit_config(run, ppo={"n_steps": -1})
    with pytest.raises(LoadError, match=r"config\.yaml.*'ppo\.n_steps'"):
        training.load_run(run)


def test_the_saved_statistics_round_trip_exactly(good_run):
    from rx150_env.rl.runs import load_normalization

    cfg, _ = training.read_run_config(good_run)
    vn = load_normalization(good_run / "vecnormalize.npz", training.make_vec_env(cfg, 1, 0, None))
    data = np.load(good_run / "vecnormalize.npz")
    np.testing.assert_array_equal(vn.obs_rms.mean, data["obs/mean"])
    np.testing.assert_array_equal(vn.obs_rms.var, data["obs/var"])
    assert vn.obs_rms.count == data["obs/count"] and vn.training is False
    vn.close()


def test_legacy_pickle_needs_trust_and_converts_once(run):
    from stable_baselines3.common.vec_env import VecNormalize

    from rx150_env.rl.runs import load_normalization

    cfg, _ = training.read_run_config(run)
    vn = load_normalization(run / "vecnormalize.npz", training.make_vec_env(cfg, 1, 0, None))
    vn.save(str(run / "vecnormalize.pkl"))  # what training wrote before this format existed
    (run / "vecnormalize.npz").unlink()
    with pytest.raises(LoadError, match="--trust-pickle"):
        training.load_run(run)
    _, venv, _ = training.load_run(run, trust_pickle=True)
    assert isinstance(venv, VecNormalize)
    venv.close()
    with pytest.raises(LoadError, match="--trust-pickle"):
        convert_legacy_run(run)
    written = convert_legacy_run(run, trust_pickle=True)
    assert run / "vecnormalize.npz" in written and not (run / "vecnormalize.pkl").exists()
    _, venv2, _ = training.load_run(run)
    np.testing.assert_array_equal(venv2.obs_rms.mean, vn.obs_rms.mean)
    venv2.close()
    vn.close()


# --------------------------------------------------------------------------------------------
# run names and existing folders

BAD_NAMES = ["..", ".", "../escape", "a/b", "a\\b", "", ".hidden", "-x", "x" * 101, "a b", 3]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_run_names_are_plain_names(name):
    with pytest.raises(ConfigError, match="config field 'name'"):
        check_run_name(name)
    with pytest.raises(ConfigError, match="config field 'name'"):
        training.validate_config({"name": name})


@pytest.mark.parametrize("name", ["..", "../escape", "a/b"])
def test_rx150_train_with_a_bad_name_writes_nothing(tmp_path, capsys, name):
    from rx150_env.cli.app import main

    out = tmp_path / "out" / "runs"
    cfg = CONFIGS / "ppo_reach.yaml"
    assert main(["train", "--config", str(cfg), "--out", str(out), "--name", name]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rx150 train: ") and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_an_existing_run_is_refused_then_replaced_with_overwrite(good_run, tmp_path):
    out = tmp_path / "runs"
    first = training.train(_tiny("again"), out, progress_bar=False)
    first_id = model_run_id(first / "model.zip")
    (first / "extra.txt").write_text("from the old run")
    with pytest.raises(ConfigError, match="exists; pass --overwrite"):
        training.train(_tiny("again"), out, progress_bar=False)
    assert model_run_id(first / "model.zip") == first_id  # untouched
    second = training.train(_tiny("again"), out, progress_bar=False, overwrite=True)
    assert second == first and not (second / "extra.txt").exists()
    assert model_run_id(second / "model.zip") != first_id
    _, venv, _ = training.load_run(second)
    venv.close()


def test_overwrite_never_deletes_a_folder_that_is_not_a_run(tmp_path):
    folder = tmp_path / "runs" / "mine"
    folder.mkdir(parents=True)
    (folder / "thesis.tex").write_text("precious")
    with pytest.raises(ConfigError, match="not a run folder"):
        training.train(_tiny("mine"), tmp_path / "runs", progress_bar=False, overwrite=True)
    assert (folder / "thesis.tex").read_text() == "precious"


# --------------------------------------------------------------------------------------------
# Ctrl-C and --resume


class _SigintAt(gym.Wrapper):
    """Sends this process a real SIGINT (what Ctrl-C does) at step ``at`` of env 0."""

    def __init__(self, env: gym.Env, at: int) -> None:
        super().__init__(env)
        self._at, self._n = at, 0

    def step(self, action):
        self._n += 1
        if self._n == self._at:
            signal.raise_signal(signal.SIGINT)
        return self.env.step(action)


def test_ctrl_c_saves_the_run_and_resume_finishes_it(tmp_path, monkeypatch, capsys, sigint_raises):
    from rx150_env.cli.app import main

    real = training.make_env_fn

    def interrupting(env_id, env_kwargs, monitor_file=None, append=False):
        make = real(env_id, env_kwargs, monitor_file, append)
        if monitor_file and monitor_file.endswith("env0") and not append:
            return lambda: _SigintAt(make(), 200)  # in the second rollout (128 steps each)
        return make

    monkeypatch.setattr(ppo_envs, "make_env_fn", interrupting)
    cfg_file = tmp_path / "tiny.yaml"
    cfg_file.write_text(yaml.safe_dump(_tiny("ctrl_c", total_timesteps=768, checkpoint_freq=256)))
    out = tmp_path / "runs"
    code = main(["train", "--config", str(cfg_file), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    run = out / "ctrl_c"
    assert code == 130
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"saved {run / 'model.zip'} and {run / 'vecnormalize.npz'}" in err
    assert f"rx150 train --resume {run}" in err
    summary = json.loads((run / "eval.json").read_text())
    assert summary["status"] == "interrupted"
    assert 256 < summary["total_timesteps"] < 768
    run_id = yaml.safe_load((run / "config.yaml").read_text())["run_id"]
    assert model_run_id(run / "model.zip") == run_id
    assert read_normalization_meta(run / "vecnormalize.npz")["run_id"] == run_id
    config_before = (run / "config.yaml").read_text()

    assert training.resume(run, progress_bar=False) == run
    summary = json.loads((run / "eval.json").read_text())
    assert summary["status"] == "complete" and summary["total_timesteps"] >= 768
    assert (run / "config.yaml").read_text() == config_before  # the same config and run id
    assert model_run_id(run / "model.zip") == run_id
    # The monitor files continued: episodes of both sessions are there.
    rows = (run / "monitor" / "env1.monitor.csv").read_text().splitlines()
    assert len(rows) - 2 >= 3  # 768 steps / 2 envs / 100-step episodes
    with pytest.raises(ConfigError, match="complete"):
        training.resume(run, progress_bar=False)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--resume", "R", "--seed", "3"], ["--seed"]),
        (["--resume", "R", "--overwrite"], ["--overwrite"]),
        (["--resume", "R", "--config", "c.yaml"], ["exactly one"]),
        ([], ["exactly one"]),
        (["--config", "configs/ppo_reach.yaml", "--trust-pickle"], ["--resume"]),
    ],
    ids=["resume-with-override", "resume-overwrite", "both", "neither", "trust-without-resume"],
)
def test_rx150_train_flag_combinations(capsys, args, words):
    from rx150_env.cli.app import main

    assert main(["train", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rx150 train: ") and len(err.splitlines()) == 1
    for word in words:
        assert word in err
