"""``rx150 evaluate RUN --nominal`` and ``--env-kwargs KEY=VALUE``: a shipped run evaluated under
other env keywords without editing its config, the values parsed as YAML scalars and checked
by the env's own config checks before any episode runs."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import pytest
import yaml

from rx150_env.cli.app import main
from rx150_env.cli.learning import parse_env_kwargs
from rx150_env.errors import ConfigError

PRETRAINED = Path(__file__).resolve().parents[2] / "agents" / "pretrained"
RANDOMIZED = PRETRAINED / "ppo_reach_randomized"  # trained with randomize: default
needs_sb3 = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs the train extra"
)


def _evaluate(capsys, *args: str) -> dict:
    assert main(["evaluate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_env_kwargs_values_are_yaml_scalars():
    got = parse_env_kwargs(
        ["reset_noise_scale=0.0", "target_azimuth=true", "randomize=default", "n=3", "x=null"]
    )
    assert got == {
        "reset_noise_scale": 0.0,
        "target_azimuth": True,
        "randomize": "default",
        "n": 3,
        "x": None,
    }
    assert type(got["reset_noise_scale"]) is float and type(got["n"]) is int
    assert parse_env_kwargs(None) == {}


@pytest.mark.parametrize(
    ("items", "match"),
    [
        (["reset_noise_scale"], "KEY=VALUE"),
        (["=1"], "KEY=VALUE"),
        (["bad-key=1"], "KEY=VALUE"),
        (["a=1", "a=2"], "twice"),
        (["randomize=[1, 2]"], "randomize: the value must be"),
        (["randomize={a: 1}"], "randomize: the value must be"),
        (["x=!!python/object:os.system ls"], "tag not allowed"),
        (["x=[unclosed"], "not valid YAML"),
    ],
)
def test_bad_env_kwargs_are_refused(items, match):
    with pytest.raises(ConfigError, match=match):
        parse_env_kwargs(items)


@pytest.fixture
def no_episodes(monkeypatch):
    """Makes running any episode an error: the checks must come first."""
    from rx150_env.rl import comparison

    def refuse(*args, **kwargs):
        raise AssertionError("an episode ran before the keywords were checked")

    monkeypatch.setattr(comparison, "run_episode", refuse)


@needs_sb3
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--env-kwargs", "reset_noise_scale=-1"], "reset_noise_scale"),
        (["--env-kwargs", "no_such_keyword=1"], "no_such_keyword"),
        (["--env-kwargs", "target_azimuth=maybe"], "target_azimuth"),
        (["--nominal", "--env-kwargs", "randomize=default"], "nominal evaluation removes"),
        (["--env-kwargs", "randomize=[1]"], "must be a number"),
    ],
)
def test_invalid_overrides_fail_before_any_episode(tmp_path, capsys, no_episodes, args, message):
    code = main(["evaluate", str(RANDOMIZED), "--episodes", "1", "--out", str(tmp_path), *args])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "evaluate.json").exists()


@needs_sb3
def test_nominal_equals_the_run_with_randomize_removed(tmp_path, capsys):
    # The hand-edited copy: what --nominal spares the user.
    edited = tmp_path / "edited"
    shutil.copytree(RANDOMIZED, edited)
    cfg = yaml.safe_load((edited / "config.yaml").read_text())
    del cfg["env_kwargs"]["randomize"]
    (edited / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    ref = _evaluate(capsys, str(edited), "--episodes", "2", "--out", str(tmp_path / "a"))
    nominal = _evaluate(
        capsys, str(RANDOMIZED), "--episodes", "2", "--nominal", "--out", str(tmp_path / "b")
    )
    randomised = _evaluate(capsys, str(RANDOMIZED), "--episodes", "2", "--out", str(tmp_path / "c"))
    assert nominal["results"] == ref["results"]
    assert "randomize" not in nominal["env_kwargs"] and "randomize" in randomised["env_kwargs"]
    assert nominal["env_overrides"] == {"nominal": True, "env_kwargs": {}}
    assert "env_overrides" not in randomised  # as files written before the option
    # The randomised arm gives other episodes than the nominal one.
    assert nominal["results"]["ppo"] != randomised["results"]["ppo"]
    # An evaluate.json of other settings is not replaced without --overwrite.
    assert (
        main(
            [
                "evaluate",
                str(RANDOMIZED),
                "--episodes",
                "2",
                "--out",
                str(tmp_path / "c"),
                "--nominal",
            ]
        )
        == 2
    )
    assert "other settings" in capsys.readouterr().err


@needs_sb3
def test_env_kwargs_reach_the_policy_and_the_baseline(tmp_path, capsys):
    out = _evaluate(
        capsys,
        str(PRETRAINED / "ppo_reach"),
        "--episodes",
        "1",
        "--env-kwargs",
        "randomize=default",
        "reset_noise_scale=0.0",
        "--out",
        str(tmp_path),
    )
    assert out["env_kwargs"]["randomize"] == "default"
    assert out["env_kwargs"]["reset_noise_scale"] == 0.0
    assert out["env_overrides"]["env_kwargs"] == {"randomize": "default", "reset_noise_scale": 0.0}
    plain = _evaluate(
        capsys, str(PRETRAINED / "ppo_reach"), "--episodes", "1", "--out", str(tmp_path / "p")
    )
    for row in ("ppo", "baseline"):
        assert out["results"][row] != plain["results"][row]
