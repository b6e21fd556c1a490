"""Issue 31: efforts in every log, the parameters a real arm differs in, what a log cannot tell.

* Efforts travel through every log form (CSV columns, ROS bags, ``rx150 run-script --log``) in
  the xs_sdk's units, and ``replay`` reproduces a simulated arm's efforts.
* ``gravity`` and ``payload`` change the static torques as the physics says, and at their
  priors leave the model bit for bit; ``torque_scale`` drives the mirror's PWM and current
  modes.
* ``sysid`` on a static sweep of a ground-truth arm (gravity x0.8, 60 g payload, 0.3 N m on the
  elbow) recovers gravity and static friction; on logs without efforts it names gravity as
  not identified, with the excitation that would.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from rx150_env.cli.app import main
from rx150_env.errors import LoadError
from rx150_env.logs import JointLog, read_log, write_csv
from rx150_env.logs.timing import DEFAULT_ACCEL_TIME, DEFAULT_MOVING_TIME, infer_profiles
from rx150_env.sim.inertia import INERTIAL_FIELDS
from rx150_env.sim.model import load_model
from rx150_env.sim.motors import K_T, torque_to_effort
from rx150_env.sim.params import PRIORS, ModelParams, apply_model_params, load_params, save_params
from rx150_env.twin.excite import (
    CENTER_POSE,
    STATIC_APPROACH,
    ExcitationConfig,
    check_safe,
    excitation_commands,
    excitation_goals,
    record,
)
from rx150_env.twin.replay import equilibrium_reference, replay
from rx150_env.twin.sysid import identify

NOMINAL = ModelParams.nominal()
_FL = list(NOMINAL.frictionloss)
_FL[2] = 0.3
#: The ground-truth arm of issue 31 (the delay aside: the static sweep does not need it).
TRUE = NOMINAL.replace(gravity=0.8, payload=0.06, frictionloss=_FL)
STATIC = ExcitationConfig(
    duration=16.0, seed=5, moving_time=1.0, accel_time=0.3, period=1.0, kind="static"
)


def _log(n: int = 4, effort: bool = True) -> JointLog:
    t = np.arange(n) * 0.01
    q = np.zeros((n, 5)) + t[:, None]
    eff = np.arange(n * 5, dtype=float).reshape(n, 5) if effort else None
    if eff is not None:
        eff[1, 4] = math.nan  # not measured there
    pwm = -np.arange(n * 5, dtype=float).reshape(n, 5) if effort else None
    return JointLog(t, q, effort=eff, pwm=pwm, source="mem")


def test_effort_and_pwm_columns_round_trip_through_csv(tmp_path):
    log = _log()
    joints, _ = write_csv(log, tmp_path)
    header = joints.read_text().splitlines()[0].split(",")
    assert header[-10:-5] == [
        f"{j}_effort" for j in ("waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate")
    ]
    back = read_log(tmp_path)
    np.testing.assert_array_equal(back.effort, log.effort)  # NaN where not measured
    np.testing.assert_array_equal(back.pwm, log.pwm)
    # A log without efforts writes no effort columns and reads back as NaN.
    write_csv(_log(effort=False), tmp_path / "bare")
    assert "effort" not in (tmp_path / "bare" / "joints.csv").read_text()
    assert np.isnan(read_log(tmp_path / "bare").effort).all()


def test_an_infinite_effort_is_refused_naming_the_column(tmp_path):
    write_csv(_log(), tmp_path)
    p = tmp_path / "joints.csv"
    lines = p.read_text().splitlines()
    cells = lines[2].split(",")
    cells[10] = "inf"  # shoulder_effort of row 1
    lines[2] = ",".join(cells)
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(LoadError, match="shoulder_effort is infinite at row 1"):
        read_log(tmp_path)


def test_bags_carry_the_joint_state_efforts(tmp_path):
    pytest.importorskip("rosbags")
    from rx150_env.logs.bags import write_bag

    log = _log(effort=True)
    full = JointLog(log.time, log.q, effort=np.nan_to_num(log.effort), source="mem")
    back = read_log(write_bag(full, tmp_path / "bag"))
    np.testing.assert_allclose(back.effort, full.effort)
    bare = read_log(write_bag(_log(effort=False), tmp_path / "bare"))
    assert np.isnan(bare.effort).all() and not bare.has_effort


def test_run_script_logs_efforts_in_xs_sdk_units_and_replay_reproduces_them(tmp_path, capsys):
    script = tmp_path / "hold.py"
    script.write_text(
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        'bot = InterbotixManipulatorXS("rx150", "arm", "gripper")\n'
        "bot.arm.set_joint_positions([0.0, -0.3, 0.2, 0.4, 0.0], moving_time=1.0, accel_time=0.3)\n"
        "import time\ntime.sleep(1.5)\n"
    )
    assert main(["run-script", "--log", str(tmp_path / "log"), str(script)]) == 0
    header = (tmp_path / "log" / "joints.csv").read_text().splitlines()[0]
    assert "shoulder_effort" in header and "shoulder_pwm" in header
    log = read_log(tmp_path / "log")
    assert log.has_effort and log.has_pwm
    # At rest the shoulder and elbow hold gravity: effort = gravity torque / K_T (mA).
    m = load_model("scene")
    d = mujoco.MjData(m)
    d.qpos[:5] = log.q[-1]
    mujoco.mj_forward(m, d)
    want = d.qfrc_bias[:3] / K_T
    np.testing.assert_allclose(log.effort[-1, 1:3], want[1:3], rtol=0.02, atol=20.0)
    res = replay(log, setpoint="logged")
    assert res.effort_rms_ma < 1.0, res.effort_rms
    capsys.readouterr()
    assert main(["replay", str(tmp_path / "log"), "--setpoint", "logged", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["effort_units"][:3] == ["mA"] * 3 and out["effort_rms_ma"] < 1.0
    assert len(out["effort_rms"]) == 5 and all(v is not None for v in out["effort_rms"])


def _shoulder_bias(params: ModelParams, q) -> float:
    m = load_model("scene", params=params)
    d = mujoco.MjData(m)
    d.qpos[:5] = q
    mujoco.mj_forward(m, d)
    return float(d.qfrc_bias[1])


def test_gravity_and_payload_change_the_static_torques_as_the_physics_says():
    q = np.array([0.0, -0.3, 0.2, 0.4, 0.0])
    base = _shoulder_bias(NOMINAL, q)
    assert _shoulder_bias(NOMINAL.replace(gravity=0.8), q) == pytest.approx(0.8 * base, rel=1e-9)
    # 60 g at the ee_gripper site: m g times the site's horizontal lever about the shoulder.
    m = load_model("scene")
    d = mujoco.MjData(m)
    d.qpos[:5] = q
    mujoco.mj_forward(m, d)
    axis = d.xanchor[m.joint("shoulder").id]
    lever = d.site("ee_gripper").xpos[0] - axis[0]
    extra = _shoulder_bias(NOMINAL.replace(payload=0.06), q) - base
    assert abs(extra) == pytest.approx(0.06 * 9.81 * abs(lever), rel=1e-3)


def test_new_parameters_at_their_priors_leave_the_model_bit_for_bit():
    plain = load_model("scene")
    with_params = load_model("scene", params=NOMINAL)
    for name in INERTIAL_FIELDS:
        np.testing.assert_array_equal(getattr(plain, name), getattr(with_params, name))
    # Applied again and again on one model (as sysid's pool does after restoring), no drift.
    m = load_model("scene", params=NOMINAL)
    for p in (TRUE, NOMINAL, TRUE):
        for name in INERTIAL_FIELDS:
            getattr(m, name)[:] = getattr(plain, name)
        apply_model_params(m, p)
    ref = load_model("scene", params=TRUE)
    for name in INERTIAL_FIELDS:
        np.testing.assert_array_equal(getattr(m, name), getattr(ref, name))


def test_params_yaml_records_priors_and_sources_and_reads_older_files(tmp_path):
    path = save_params(tmp_path / "p.yaml", TRUE)
    text = path.read_text()
    for key in ("gravity", "payload", "torque_scale", "priors", "source"):
        assert key in text
    assert load_params(path).params == TRUE
    assert set(PRIORS) >= {"gravity", "payload", "frictionloss", "torque_scale"}
    # A version-1 file written before these fields loads at their priors.
    old = text.split("  gravity:")[0] + "\n"
    old_path = tmp_path / "old.yaml"
    old_path.write_text(old.replace("priors:", "#"))
    p = load_params(old_path).params
    assert (p.gravity, p.payload, p.torque_scale) == (1.0, 0.0, (1.0, 1.0))


def test_the_mirror_pwm_and_current_modes_run_on_the_torque_constants():
    from rx150_env.interbotix.sim.driver import SimulatedXSDriver

    for ts in ((1.0, 1.0), (0.75, 1.3)):
        drv = SimulatedXSDriver(start_pose="home", record=False, torque_scale=ts)
        drv.set_operating_modes("single", "elbow", "pwm")
        drv.set_operating_modes("single", "wrist_rotate", "pwm")
        drv.set_operating_modes("single", "shoulder", "current")
        m, a = drv.model, drv._act
        assert m.actuator_gainprm[a[2], 0] == pytest.approx(4.1 * ts[0] / 885)
        assert m.actuator_forcerange[a[4], 1] == pytest.approx(1.5 * ts[1])
        assert m.actuator_gainprm[a[1], 0] == pytest.approx(4.1 / 2300 * ts[0])
    # A PWM step of wrist_rotate turns faster with a stronger torque constant.
    speeds = []
    for ts in ((1.0, 1.0), (1.3, 1.3)):
        drv = SimulatedXSDriver(start_pose="home", record=False, torque_scale=ts)
        drv.set_operating_modes("single", "wrist_rotate", "pwm")
        drv.write_joint_command("wrist_rotate", 212)  # 24 % duty
        drv.advance_to(0.3)
        speeds.append(abs(drv.joint_states()[2][4]))
    assert speeds[1] > 1.2 * speeds[0]


def test_the_static_sweep_approaches_every_pose_from_both_sides():
    goals = excitation_goals(STATIC)
    check_safe(excitation_commands(None, STATIC), np.array(CENTER_POSE))
    # Each held pose (a row repeated) is preceded by pose + d then pose - d, pose.
    held = [i for i in range(1, len(goals)) if np.array_equal(goals[i], goals[i - 1])]
    assert held
    sides = set()
    for i in held:
        k = i - 1
        while k > 0 and np.array_equal(goals[k], goals[i]):
            k -= 1
        diff = np.round(goals[k] - goals[i], 3)
        if np.allclose(np.abs(diff), STATIC_APPROACH, atol=2e-3):
            sides.add(int(np.sign(diff[1])))
    assert sides == {-1, 1}


@pytest.fixture(scope="module")
def sweep():
    cmds = excitation_commands(None, STATIC)
    return record(cmds, float(cmds.time[-1]) + 1.0, params=TRUE)


def test_a_static_sweep_with_efforts_identifies_gravity_and_static_friction(sweep):
    res = identify([sweep], fit=["gravity", "payload", "frictionloss"], max_iter=8)
    assert "gravity" in res.fitted and "frictionloss.elbow" in res.fitted
    assert res.params.gravity == pytest.approx(0.8, rel=0.03)
    assert res.params.frictionloss[2] == pytest.approx(0.3, rel=0.2)
    assert res.params.payload == pytest.approx(0.06, abs=0.01)
    # Every fitted parameter carries its uncertainty; the truth is within a few sigma.
    assert set(res.uncertainty) == set(res.fitted)
    assert abs(res.params.gravity - 0.8) < 5 * res.uncertainty["gravity"] + 1e-3


def test_without_efforts_gravity_is_named_not_identified(sweep):
    # Joint angles alone: masses, gains, damping, friction and rotor inertia scaled together
    # move the arm the same, so gravity is not identified.
    n = 500  # the first 5 s
    c = sweep.commands
    first = c.time < sweep.time[n - 1]
    cmds = type(c)(
        c.time[first], c.joint[first], c.position[first], c.moving_time[first], c.accel_time[first]
    )
    bare = JointLog(sweep.time[:n], sweep.q[:n], commands=cmds, source="bare")
    groups = ["gravity", "kp", "kv", "damping", "frictionloss", "armature"]
    res = identify([bare], fit=groups, max_iter=1)
    assert "gravity" not in res.fitted and res.params.gravity == 1.0
    why = res.not_identified["gravity"]
    assert "kept at 1x" in why and "rx150 excite --static" in why


def test_default_profile_is_kept_where_the_motion_fits_it():
    arm = NOMINAL.replace(
        kp=np.array(NOMINAL.kp) * 0.85,
        kv=np.array(NOMINAL.kv) * 1.3,
        frictionloss=np.array(NOMINAL.frictionloss) * 2,
        delay=0.010,
    )
    cfg = ExcitationConfig(duration=8.0, seed=1, moving_time=2.0, accel_time=0.3, period=2.1)
    log = record(excitation_commands(None, cfg), 10.0, params=arm)
    c = log.commands
    nan = np.full(len(c), np.nan)
    untimed = log.with_commands(type(c)(c.time, c.joint, c.position, nan, nan))
    timed, notes = infer_profiles(untimed)
    assert len(notes) <= 1  # a small first move off rest may fit no profile well (warned)
    assert (timed.commands.moving_time == DEFAULT_MOVING_TIME).all()
    assert (timed.commands.accel_time == DEFAULT_ACCEL_TIME).all()
    # Moves on another profile are still inferred.
    fast = ExcitationConfig(duration=4.0, seed=1, moving_time=0.6, accel_time=0.2, period=0.75)
    flog = record(excitation_commands(None, fast), 5.0, params=arm)
    fc = flog.commands
    fnan = np.full(len(fc), np.nan)
    inferred, _ = infer_profiles(
        flog.with_commands(type(fc)(fc.time, fc.joint, fc.position, fnan, fnan))
    )
    assert np.median(inferred.commands.moving_time) == pytest.approx(0.6, rel=0.2)


def test_equilibrium_reference_uses_the_identified_gravity():
    q = np.zeros(load_model("scene").nq)
    q[:5] = (0.0, -0.3, 0.2, 0.4, 0.0)
    nominal = equilibrium_reference(load_model("scene"), q)
    lighter = equilibrium_reference(load_model("scene", params=NOMINAL.replace(gravity=0.8)), q)
    sag = nominal - q[:5]
    np.testing.assert_allclose(lighter - q[:5], 0.8 * sag, rtol=1e-6, atol=1e-12)
    assert torque_to_effort(np.ones(5))[0] == pytest.approx(1 / K_T)


def test_a_cartesian_trajectory_bag_without_timing_is_warned_about_by_name(tmp_path, capsys):
    pytest.importorskip("rosbags")
    from rx150_env.logs.bags import write_bag

    script = tmp_path / "cartesian.py"
    script.write_text(
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        'bot = InterbotixManipulatorXS("rx150", "arm", "gripper")\n'
        "bot.arm.go_to_home_pose()\n"
        "bot.arm.set_ee_cartesian_trajectory(x=-0.05, z=0.05, moving_time=1.0)\n"
    )
    assert main(["run-script", "--log", str(tmp_path / "log"), str(script)]) == 0
    rec = tmp_path / "rec"
    rec.mkdir()
    write_bag(read_log(tmp_path / "log"), rec / "bag")  # no timing.json beside it
    capsys.readouterr()
    assert main(["replay", str(rec / "bag"), "--json"]) == 0
    err = capsys.readouterr().err
    assert "goals streamed closer together" in err and "set_ee_cartesian_trajectory" in err
    assert "timing.json" in err


def test_replay_caps_moves_faster_than_the_motors_as_run_script_does(tmp_path, capsys):
    script = tmp_path / "fast.py"
    script.write_text(
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        'bot = InterbotixManipulatorXS("rx150", "arm", "gripper")\n'
        "bot.arm.go_to_home_pose(moving_time=1.5)\n"
        "fast = dict(moving_time=0.3, accel_time=0.1)\n"
        "bot.arm.set_joint_positions([1.2, -0.3, 0.4, 0.2, 1.0], **fast)\n"
        "bot.arm.set_joint_positions([-1.0, 0.2, -0.2, -0.3, -1.0], **fast)\n"
    )
    assert main(["run-script", "--log", str(tmp_path / "log"), str(script)]) == 0
    log = read_log(tmp_path / "log")
    capped = replay(log, setpoint="logged")
    uncapped = replay(log, setpoint="logged", speed_limit=False)
    # 27.8 mm with the cap ignored, 6.9 mm with it (the run's cap also slows a loaded motor).
    assert uncapped.ee_rms_mm > 20.0 and capped.ee_rms_mm < 0.35 * uncapped.ee_rms_mm


def test_sysid_refuses_a_bag_whose_profile_times_came_from_its_motion(tmp_path, capsys):
    """Without the times, an excitation bag's fit was nonsense with exit 0 (issue 31): it is
    refused in one line naming the options, fitted only when asked (with the warning)."""
    pytest.importorskip("rosbags")
    from rx150_env.logs.bags import write_bag

    cmds = excitation_commands(None, ExcitationConfig(duration=3.0, seed=1))
    bag = write_bag(record(cmds, 4.0), tmp_path / "excite")  # an rx150 excite run, untimed
    argv = ["sysid", str(bag), "--fit", "delay", "--max-iter", "1", "--json"]
    assert main([*argv, "--out", str(tmp_path / "a.yaml")]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]  # (after a ProfileWarning of the move it could not fit)
    assert "warning" not in last and "inferred from the motion" in last, err
    assert "--fit-inferred-times" in last
    assert not (tmp_path / "a.yaml").exists()
    assert main([*argv, "--fit-inferred-times", "--out", str(tmp_path / "a.yaml")]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "inferred from the motion" in err
    assert "--moving-time / --accel-time" in err
    given = ["--moving-time", "0.6", "--accel-time", "0.2", "--out", str(tmp_path / "b.yaml")]
    assert main([*argv, *given]) == 0
    assert "inferred from the motion" not in capsys.readouterr().err
