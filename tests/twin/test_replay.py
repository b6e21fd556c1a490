"""Replay: the servo reference, replay metrics and plots, the excitation and its script."""

from __future__ import annotations

import ast
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rx150_env.arm.kinematics import ee_position
from rx150_env.arm.servo_profile import ServoProfile
from rx150_env.cli.app import main
from rx150_env.errors import ConfigError
from rx150_env.logs import CommandLog, JointLog, write_csv
from rx150_env.twin.excite import (
    CENTER_POSE,
    MAX_SPEED,
    MIN_EE_HEIGHT_M,
    ExcitationConfig,
    check_safe,
    excitation_commands,
    excitation_goals,
    record,
)
from rx150_env.twin.replay import estimate_time_lag, replay, servo_reference

SHORT = ExcitationConfig(duration=1.5, seed=4)


@settings(max_examples=15, deadline=None)
@given(
    data=st.data(),
    m=st.integers(1, 12),
    delay=st.sampled_from([0.0, 0.004, 0.0103]),
)
def test_servo_reference_is_the_profile_stepped_per_step(data, m, delay):
    """Block evaluation equals a ServoProfile written goal by goal and read every step."""
    times = np.sort(data.draw(st.lists(st.floats(0.0, 0.5), min_size=m, max_size=m)))
    joints = data.draw(st.lists(st.integers(0, 4), min_size=m, max_size=m))
    goals = data.draw(st.lists(st.floats(-1.0, 1.0), min_size=m, max_size=m))
    mts = data.draw(st.lists(st.sampled_from([np.nan, 0.0, 0.3, 1.0]), min_size=m, max_size=m))
    cmds = CommandLog(
        np.array(times), np.array(joints), np.array(goals), np.array(mts), np.full(m, 0.1)
    )
    start = np.linspace(-0.2, 0.2, 5)
    grid = np.arange(400) * 0.002
    got = servo_reference(cmds, grid, start, delay=delay, moving_time=2.0, accel_time=0.3)
    profile = ServoProfile(start, 2.0, 0.3)
    want = np.empty_like(got)
    i = 0
    for k, t in enumerate(grid):
        while i < m and times[i] + delay <= t + 1e-9:
            mt = 2.0 if np.isnan(mts[i]) else mts[i]
            profile.set_times([joints[i]], mt, 0.1)
            profile.set_goal(times[i] + delay, [joints[i]], [goals[i]])
            i += 1
        want[k] = profile.position(t)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_replay_of_a_shifted_copy_reports_the_lag():
    log = record(excitation_commands(None, SHORT), 1.5)
    res = replay(log)
    assert res.rms_all_deg < 1e-9  # the shipped model replays its own recording
    late = JointLog(
        log.time,
        np.array([np.interp(log.time - 0.03, log.time, log.q[:, j]) for j in range(5)]).T,
        commands=log.commands,
    )
    assert estimate_time_lag(late.time, late.q, res.simulated) == pytest.approx(0.03, abs=1e-3)


def test_replay_cli_writes_numbers_and_plot(tmp_path, capsys):
    log = record(excitation_commands(None, SHORT), 1.5)
    write_csv(log, tmp_path / "log")
    assert main(["replay", str(tmp_path / "log"), "--out", str(tmp_path / "out"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert len(result["rms_deg"]) == 5 and max(result["max_deg"]) < 1e-7
    assert result["ee_rms_mm"] < 1e-6 and abs(result["lag_s"]) < 1e-3
    png = (tmp_path / "out" / "replay.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_bare_log_replays_its_own_angles_as_goals():
    t = np.arange(101) * 0.01
    q = np.tile(np.array(CENTER_POSE), (101, 1))
    q[:, 0] = 0.2 * np.sin(2 * np.pi * t)
    res = replay(JointLog(t, q))
    np.testing.assert_allclose(res.commanded, q, atol=1e-12)
    assert 0.0 < res.rms_deg[0] < 5.0  # the servo lags its goals a little


def test_excitation_is_safe_and_within_speed():
    config = ExcitationConfig(duration=30.0, seed=7)
    goals = excitation_goals(config)
    steps = np.abs(np.diff(np.vstack([CENTER_POSE, goals]), axis=0))
    assert steps.max() <= MAX_SPEED * (config.moving_time - config.accel_time) + 1e-6
    assert ee_position(goals)[:, 2].min() >= MIN_EE_HEIGHT_M
    assert (goals.std(axis=0) > 0.05).all()  # every joint is excited
    start = np.array([0.0, -1.8, 1.55, 0.8, 0.0])  # the sleep pose: approach slowly
    cmds = excitation_commands(start, config)
    check_safe(cmds, start)
    assert len(cmds) == 5 * (len(goals) + 2 * 2)
    bad = CommandLog(
        np.zeros(5),
        np.arange(5),
        np.array([0.0, 1.5, 1.6, 2.0, 0.0]),
        np.full(5, 0.6),
        np.full(5, 0.2),
    )
    with pytest.raises(ConfigError, match=r"z = -0.053 m, below 0.080 m"):
        check_safe(bad, np.array(CENTER_POSE))
    with pytest.raises(ConfigError, match="period must be in"):
        ExcitationConfig(period=0.3)


def test_excite_script_carries_the_same_goals(tmp_path):
    assert (
        main(["excite", "--out", str(tmp_path / "excite.py"), "--duration", "6", "--seed", "3"])
        == 0
    )
    tree = ast.parse((tmp_path / "excite.py").read_text())
    consts = {
        t.id: ast.literal_eval(node.value)
        for node in tree.body
        if isinstance(node, ast.Assign)
        for t in node.targets
        if isinstance(t, ast.Name)
    }
    config = ExcitationConfig(duration=6.0, seed=3)
    np.testing.assert_allclose(consts["GOALS"], excitation_goals(config), atol=5e-4)
    assert consts["MOVING_TIME"] == 0.6 and consts["PERIOD"] == 0.75
    # The script's own approach planner agrees with excitation_commands' (same rounding).
    namespace: dict = {}
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "approach")
    exec(
        compile(ast.Module([fn], []), "excite.py", "exec"),
        {"MAX_STEP": consts["MAX_STEP"]},
        namespace,
    )
    start = [0.0, -1.8, 1.55, 0.8, 0.0]
    cmds = excitation_commands(np.array(start), config)
    plan = namespace["approach"](start, consts["CENTER"])
    np.testing.assert_allclose(
        np.array(plan), cmds.position[: 5 * len(plan)].reshape(-1, 5), atol=5e-7
    )


def test_excite_script_runs_through_run_script(tmp_path, capsys):
    """End to end on the Interbotix mirror: the script's goals are what excitation_commands
    says, and replay (setpoints from the logged pose, as the mirror starts) reproduces the
    mirror's motion."""
    from rx150_env.cli.app import build_parser

    if "run-script" not in build_parser()[1]:
        pytest.skip("rx150 run-script (the Interbotix mirror) is not in this tree")
    from rx150_env.logs import read_log

    script = tmp_path / "excite.py"
    assert main(["excite", "--out", str(script), "--duration", "3", "--seed", "1"]) == 0
    assert main(["run-script", "--log", str(tmp_path / "log"), str(script)]) == 0
    capsys.readouterr()
    log = read_log(tmp_path / "log")
    sleep = log.q[0]
    want = excitation_commands(sleep, ExcitationConfig(duration=3.0, seed=1))
    got = log.commands
    np.testing.assert_allclose(got.position, want.position, atol=1e-6)
    np.testing.assert_allclose(got.time - got.time[0], want.time, atol=1e-9)
    assert (got.moving_time == 0.6).all() and (got.accel_time == 0.2).all()
    res = replay(log, setpoint="logged")
    assert res.max_deg.max() < 1e-3


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["replay", "missing.bag"], "does not exist"),
        (["score", "missing", "--mission", "seed"], "does not exist"),
        (["score", "missing", "--start", "nan"], "--start must be a finite number"),
        (["sysid", "missing", "--out", "p.yaml"], "does not exist"),
        (["sysid", "missing", "--out", "."], "--out '.' is a folder"),
        (["excite", "--out", "."], "--out '.' is a folder"),
        (["excite", "--out", "x.py", "--period", "0.2"], "period must be in"),
        (["excite", "--out", "x.py", "--accel-time", "0.5"], "accel_time must be in"),
    ],
)
def test_log_commands_refuse_bad_input_with_exit_2(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err
