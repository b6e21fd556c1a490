"""Fail safe: no command loses or mixes data, and its output is strict JSON.

* ``rx150 baseline`` refuses a folder it did not write, and its own earlier output without
  ``--overwrite`` (``make baseline`` passes it);
* ``rx150 sysid`` never writes over an input, a non-params file, or to a non-.yaml path;
* ``rx150 run-script --log`` replaces an earlier log whole and refuses a folder of other files;
* ``rx150 score`` stops at the mission's end (``--end``) and hints at a wrong ``--start``;
* every JSON written or printed parses with a strict parser (no NaN / Infinity).
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from rx150_env.cli.app import main
from rx150_env.logs import JointLog, from_episode, write_csv
from rx150_env.policies import CONTROLLERS, ScriptedBaseline
from rx150_env.rl.evaluation import run_episode
from rx150_env.yaml_io import OUTPUT_MARKER, to_json

ROOT = Path(__file__).resolve().parents[2]
MISSION = "name: short\nwaypoints: [[0.25, -0.03, 0.25], [0.24, -0.05, 0.24]]\ntimes: [0, 0.5]\n"


def strict_loads(text: str):
    """``json.loads`` that refuses NaN, Infinity and -Infinity, as standard parsers do."""

    def refuse(name: str):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture
def mission(tmp_path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text(MISSION)
    return path


def _episode(mission: Path, controller: str = "compensated"):
    env = gym.make("RX150Waypoints-v0", mission=str(mission))
    policy = ScriptedBaseline(env, CONTROLLERS[controller])
    out = run_episode(env, policy, 0, 0, policy.reset)
    env.close()
    return out


# --- the helper ----------------------------------------------------------------------------------


def test_to_json_is_strict_json() -> None:
    value = {"a": float("nan"), "b": [np.float64("inf"), -np.inf], "c": np.arange(2), "d": (1,)}
    assert strict_loads(to_json(value)) == {"a": None, "b": [None, None], "c": [0, 1], "d": [1]}
    assert strict_loads(to_json({"f": _episode})) == {"f": f"{__name__}:_episode"}


# --- rx150 baseline ------------------------------------------------------------------------------


def test_baseline_never_replaces_what_it_did_not_write(tmp_path, mission, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["baseline", "--mission", str(mission), "--out", str(out)]
    assert main(argv) == 2
    assert "did not write" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 2  # not even with --overwrite
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_baseline_replaces_its_own_output_only_with_overwrite(tmp_path, mission, capsys) -> None:
    out = tmp_path / "out"
    argv = ["baseline", "--mission", str(mission), "--out", str(out), "--json"]
    assert main(argv) == 0
    first = strict_loads(capsys.readouterr().out)
    assert (out / OUTPUT_MARKER).is_file() and (out / "scores.json").is_file()
    assert main(argv) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main([*argv, "--overwrite"]) == 0
    assert strict_loads(capsys.readouterr().out)["mean"] == first["mean"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


def test_make_baseline_can_be_rerun() -> None:
    rule = (ROOT / "Makefile").read_text().split("\nbaseline:")[1].split("\n\n")[0]
    assert "rx150 baseline --overwrite" in rule


def test_baseline_json_is_strict_when_a_figure_is_nan(tmp_path, mission, capsys) -> None:
    """The naive controller on a short mission has no lag estimate (NaN): null in JSON."""
    out = tmp_path / "out"
    argv = ["baseline", "--controller", "naive", "--mission", str(mission), "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    printed = strict_loads(capsys.readouterr().out)
    assert printed["episodes"][0]["lag_s"] is None
    assert strict_loads((out / "scores.json").read_text())["mean"] == printed["mean"]


# --- rx150 sysid ---------------------------------------------------------------------------------


def _sysid(tmp_path: Path, *extra: str) -> list[str]:
    log = tmp_path / "fit.csv"
    if not log.exists():
        log.write_text("not read: the outputs are checked first\n")
    return ["sysid", str(log), *extra]


def test_sysid_never_writes_over_an_input(tmp_path, capsys) -> None:
    log = tmp_path / "fit.csv"
    for out in ([str(log)], ["p.yaml", "--report", str(log)]):
        assert main(_sysid(tmp_path, "--out", *out, "--overwrite")) == 2
        assert "one of the inputs" in capsys.readouterr().err
    initial = tmp_path / "initial.yaml"
    initial.write_text("x: 1\n")
    argv = _sysid(tmp_path, "--initial", str(initial), "--out", str(initial), "--overwrite")
    assert main(argv) == 2
    assert "one of the inputs" in capsys.readouterr().err
    assert log.read_text().startswith("not read") and initial.read_text() == "x: 1\n"


def test_sysid_params_must_be_yaml_and_the_report_png(tmp_path, capsys) -> None:
    assert main(_sysid(tmp_path, "--out", str(tmp_path / "report.png"))) == 2
    assert "--out" in (err := capsys.readouterr().err) and ".yaml" in err
    assert main(_sysid(tmp_path, "--out", "p.yaml", "--report", str(tmp_path / "r.yaml"))) == 2
    assert "--report" in (err := capsys.readouterr().err) and ".png" in err


def test_sysid_replaces_only_a_params_file_it_wrote(tmp_path, capsys) -> None:
    from rx150_env.sim.params import ModelParams, save_params
    from rx150_env.twin.sysid import check_outputs

    other = tmp_path / "other.yaml"
    other.write_text("format: something-else\n")
    assert main(_sysid(tmp_path, "--out", str(other))) == 2
    assert "not a params file written by sysid" in capsys.readouterr().err
    assert other.read_text() == "format: something-else\n"
    # An earlier fit's params file is replaced; any file with --overwrite.
    ours = save_params(tmp_path / "fit.yaml", ModelParams.nominal(), fit={"iterations": 3})
    assert check_outputs(ours, None, [tmp_path / "fit.csv"]) == (ours, ours.with_suffix(".png"))
    assert check_outputs(other, None, [], overwrite=True)[0] == other


# --- rx150 run-script --log ----------------------------------------------------------------------


def _script(tmp_path: Path, name: str, body: str) -> str:
    path = tmp_path / name
    path.write_text(body)
    return str(path)


def test_run_script_log_is_replaced_whole_never_mixed(tmp_path, capsys) -> None:
    log = tmp_path / "log"
    a = _script(tmp_path, "a.py", "print('a')\n")
    assert main(["run-script", "--log", str(log), a]) == 0
    # A stale file of an earlier run (say objects.json of a table scene) must not survive.
    (log / "objects.json").write_text("{}\n")
    assert main(["run-script", "--log", str(log), a]) == 0
    assert not (log / "objects.json").exists() and (log / "calls.jsonl").is_file()
    assert (log / OUTPUT_MARKER).is_file()


def test_run_script_refuses_a_log_folder_of_other_files(tmp_path, capsys) -> None:
    log = tmp_path / "log"
    log.mkdir()
    (log / "thesis.tex").write_text("mine")
    ran = tmp_path / "ran"
    script = _script(tmp_path, "s.py", f"open({str(ran)!r}, 'w').close()\n")
    assert main(["run-script", "--log", str(log), script]) == 2
    assert "did not write" in capsys.readouterr().err
    assert not ran.exists()  # refused before the script ran
    assert sorted(p.name for p in log.iterdir()) == ["thesis.tex"]


# --- rx150 score ---------------------------------------------------------------------------------


def test_score_stops_at_the_missions_end(tmp_path, mission, capsys) -> None:
    """A move to sleep after the mission no longer counts, unless --end says so."""
    episode = _episode(mission)
    log = from_episode(episode)
    after = log.time[-1] + 0.02 * np.arange(1, 51)
    to_sleep = log.q[-1] + np.linspace(0, 1, 50)[:, None] * (np.zeros(5) - log.q[-1])
    write_csv(
        JointLog(np.concatenate([log.time, after]), np.vstack([log.q, to_sleep])), tmp_path / "l"
    )
    argv = ["score", str(tmp_path / "l"), "--mission", str(mission), "--json"]
    assert main(argv) == 0
    default = strict_loads(capsys.readouterr().out)
    assert main([*argv, "--end", "mission"]) == 0
    assert strict_loads(capsys.readouterr().out) == default
    assert main([*argv, "--end", "log"]) == 0
    whole = strict_loads(capsys.readouterr().out)
    assert whole["max_error_m"] > 5 * default["max_error_m"]
    assert main([*argv, "--end", "0.2"]) == 2  # before the mission's end: the log is short
    assert main([*argv, "--end", "soon"]) == 2
    assert "--end" in capsys.readouterr().err


def test_score_hints_when_the_start_looks_wrong(tmp_path, mission, capsys) -> None:
    episode = _episode(mission)
    log = from_episode(episode)
    rest = 0.02 * np.arange(50)  # 1 s at rest at the home pose, far from the first waypoint
    write_csv(
        JointLog(np.concatenate([rest, 1.0 + log.time]), np.vstack([np.zeros((50, 5)), log.q])),
        tmp_path / "l",
    )
    argv = ["score", str(tmp_path / "l"), "--mission", str(mission), "--json"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "hint" in err and "is --start right?" in err and "starts moving 1.0" in err
    assert main([*argv, "--start", "1.0"]) == 0
    assert "hint" not in capsys.readouterr().err


def test_score_json_is_strict_on_a_log_without_a_lag(tmp_path, mission, capsys) -> None:
    write_csv(from_episode(_episode(mission, "naive")), tmp_path / "l")
    out = tmp_path / "o"
    argv = ["score", str(tmp_path / "l"), "--mission", str(mission), "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    printed = strict_loads(capsys.readouterr().out)
    assert printed["lag_s"] is None
    assert strict_loads((out / "score.json").read_text())["lag_s"] is None
