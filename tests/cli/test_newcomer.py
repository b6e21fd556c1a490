"""What a newcomer trips over: litter from the tests, silent long commands, options without help,
and ``--video`` meaning two things.

* the tests run outside the repository (MuJoCo's ``MUJOCO_LOG.TXT`` lands in a temporary
  folder) and Stable-Baselines3 leaves no empty ``SB3-*`` folder in the temp folder;
* ``collect``, ``sysid`` and ``evaluate`` show progress on stderr when it is a terminal, and not
  with ``--quiet`` or when stderr is not a terminal (the same rule for every command);
* every option of every command has a help text;
* ``--video`` is a flag everywhere (the file goes into the command's output folder).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from rx150_env.cli.app import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
PPO_REACH = ROOT / "agents" / "pretrained" / "ppo_reach"


# --- litter ----------------------------------------------------------------------------------


def test_tests_run_outside_the_repository(tmp_path) -> None:
    """MuJoCo writes its warnings to ``MUJOCO_LOG.TXT`` in the working folder: the test session
    works in a folder of its own, so a diverging simulation leaves nothing in the repository."""
    import mujoco

    cwd = Path.cwd().resolve()
    assert ROOT != cwd and ROOT not in cwd.parents
    before = (
        (ROOT / "MUJOCO_LOG.TXT").stat().st_mtime_ns if (ROOT / "MUJOCO_LOG.TXT").exists() else None
    )
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='.1'/>"
                                           "</body></worldbody></mujoco>")  # fmt: skip
    data = mujoco.MjData(model)
    data.qvel[:] = np.inf  # "Nan, Inf or huge value in QVEL": a MuJoCo warning
    mujoco.mj_step(model, data)
    assert (cwd / "MUJOCO_LOG.TXT").is_file()
    after = (
        (ROOT / "MUJOCO_LOG.TXT").stat().st_mtime_ns if (ROOT / "MUJOCO_LOG.TXT").exists() else None
    )
    assert after == before


def test_sb3_learn_leaves_no_folder_in_the_temp_folder() -> None:
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    import gymnasium as gym
    from stable_baselines3 import PPO

    tmp = Path(tempfile.gettempdir())
    before = set(tmp.glob("SB3-*"))
    env = gym.make("RX150Reach-v0")
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, device="cpu", seed=0,
                policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.learn(64)
    env.close()
    assert set(tmp.glob("SB3-*")) == before


# --- progress --------------------------------------------------------------------------------


@pytest.fixture
def terminal(monkeypatch):
    """Make stderr look like a terminal (capsys's stand-in is not one)."""

    def on() -> None:
        monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)

    return on


@pytest.mark.parametrize("mode", ["tty", "quiet", "pipe"])
def test_collect_shows_progress_on_a_terminal_only(tmp_path, capsys, terminal, mode) -> None:
    pytest.importorskip("minari", reason="needs the data extra")
    if mode != "pipe":
        terminal()
    argv = ["collect", "--env", "RX150Reach-v0", "--episodes", "3", "--out", str(tmp_path)]
    assert main([*argv, *(["--quiet"] if mode == "quiet" else [])]) == 0
    err = capsys.readouterr().err
    assert ("3/3" in err) == (mode == "tty"), err


def _sysid_log(tmp_path: Path) -> Path:
    from rx150_env.logs import write_csv
    from rx150_env.twin.excite import ExcitationConfig, excitation_commands, record

    cfg = ExcitationConfig(duration=3.0, seed=0)
    log = record(excitation_commands(None, cfg), 3.0)
    write_csv(log, tmp_path / "log")
    return tmp_path / "log"


@pytest.mark.parametrize("mode", ["tty", "quiet", "pipe"])
def test_sysid_shows_progress_on_a_terminal_only(tmp_path, capsys, terminal, mode) -> None:
    log = _sysid_log(tmp_path)
    if mode != "pipe":
        terminal()
    argv = ["sysid", str(log), "--fit", "delay", "--max-iter", "2", "--out",
            str(tmp_path / "p.yaml")]  # fmt: skip
    assert main([*argv, *(["--quiet"] if mode == "quiet" else [])]) == 0
    err = capsys.readouterr().err
    assert ("iteration" in err.lower()) == (mode == "tty"), err


@pytest.mark.parametrize("mode", ["tty", "quiet", "pipe"])
def test_evaluate_shows_progress_on_a_terminal_only(tmp_path, capsys, terminal, mode) -> None:
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    if mode != "pipe":
        terminal()
    argv = ["evaluate", str(PPO_REACH), "--episodes", "2", "--out", str(tmp_path / "e")]
    assert main([*argv, *(["--quiet"] if mode == "quiet" else [])]) == 0
    err = capsys.readouterr().err
    assert ("episodes" in err and "2/2" in err) == (mode == "tty"), err


def test_evaluate_draws_its_final_count_however_fast_the_episodes(
    tmp_path, capsys, terminal, monkeypatch
) -> None:
    """The tty case above raced the machine: tqdm draws at most every mininterval, and a bar
    closed with leave=False never drew its last state when the last episode ended sooner
    (issue 30 §7). With draws held off entirely, the final 2/2 must still be written."""
    pytest.importorskip("stable_baselines3", reason="needs the train extra")
    import tqdm.std

    init = tqdm.std.tqdm.__init__

    def slow_draws(self, *args, **kwargs):
        init(self, *args, **{**kwargs, "mininterval": 1e9, "miniters": 10**9})

    monkeypatch.setattr(tqdm.std.tqdm, "__init__", slow_draws)
    terminal()
    argv = ["evaluate", str(PPO_REACH), "--episodes", "2", "--out", str(tmp_path / "e")]
    assert main(argv) == 0
    assert "2/2" in capsys.readouterr().err


# --- the parser ------------------------------------------------------------------------------


def _subparsers(
    parser: argparse.ArgumentParser | None = None, prefix: str = ""
) -> dict[str, argparse.ArgumentParser]:
    """Every (sub)command's parser by its name (``hw scan``), nested ones included."""
    parser = build_parser()[0] if parser is None else parser
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, p in action.choices.items():
                out[prefix + name] = p
                out.update(_subparsers(p, prefix + name + " "))
    return out


def test_every_option_has_help() -> None:
    missing = []
    for name, p in _subparsers().items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"rx150 {name} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, "options without help: " + ", ".join(missing)


def test_help_texts_describe_without_markup_and_name_every_subcommand(capsys) -> None:
    """issue 30 §7: ``info`` had no description, ``rx150 --help`` showed raw ``rx150`` markup
    and ``hw --help`` left ``reboot`` out of its list."""
    parsers = _subparsers()
    assert parsers["info"].description
    for name in ("", "hw"):
        with pytest.raises(SystemExit):
            main([*name.split(), "--help"])
        text = capsys.readouterr().out
        assert "``" not in text, name
    hw_choices = [a for a in parsers["hw"]._actions if isinstance(a, argparse._SubParsersAction)]
    (group,) = hw_choices
    assert all(n in group.help for n in group.choices), group.help


def test_video_is_a_flag_in_every_command() -> None:
    with_video = {}
    for name, p in _subparsers().items():
        for action in p._actions:
            if "--video" in action.option_strings:
                with_video[name] = action
    assert {"baseline", "evaluate", "run-script"} <= set(with_video)
    for name, action in with_video.items():
        assert isinstance(action, argparse._StoreTrueAction), name
        assert "--out" in action.help or "--log" in action.help, (name, action.help)


def test_every_long_command_has_quiet() -> None:
    subs = _subparsers()
    for name in ("baseline", "collect", "sysid", "evaluate"):
        assert any("--quiet" in a.option_strings for a in subs[name]._actions), name


def test_a_bad_mission_names_every_kind_the_option_takes(capsys) -> None:
    """issue 30 §7: ``baseline --mission foo`` listed only ('seed',); 'random' is one too."""
    assert main(["baseline", "--mission", "foo"]) == 2
    err = capsys.readouterr().err
    assert "'random'" in err and "('seed',)" in err and "YAML file" in err
