"""Ground truth for identification: a perturbed "real" arm, recorded as ROS bags.

The "real" arm is the shipped model with stiffness -15 %, servo and joint damping +30 %,
frictionloss x2 and a 10 ms command delay (MuJoCo's native actuator delay). It runs the
excitation (the command sequence the ``rx150 excite`` script sends) with the servos following
``ServoProfile`` at every physics step, and is logged at 100 Hz into bags, as a real recording.
``rx150 sysid`` must then bring the held-out replay error under a quarter of the shipped
model's and find the delay within one physics step (2 ms), and replay with the true
parameters must reproduce the log to numerical precision.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rx150_env.cli.app import main  # noqa: E402
from rx150_env.errors import ConfigError  # noqa: E402
from rx150_env.logs import JointLog, read_log  # noqa: E402
from rx150_env.logs.bags import write_bag  # noqa: E402
from rx150_env.sim.params import ModelParams, load_params  # noqa: E402
from rx150_env.twin.excite import ExcitationConfig, excitation_commands, record  # noqa: E402
from rx150_env.twin.replay import replay  # noqa: E402
from rx150_env.twin.sysid import identify  # noqa: E402

NOMINAL = ModelParams.nominal()
TRUE = NOMINAL.replace(
    kp=np.array(NOMINAL.kp) * 0.85,
    kv=np.array(NOMINAL.kv) * 1.3,
    damping=np.array(NOMINAL.damping) * 1.3,
    frictionloss=np.array(NOMINAL.frictionloss) * 2,
    delay=0.010,
)
DURATION = 3.0  # s per log: four goals for every joint


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """A fit bag (ROS 2 MCAP) and a held-out bag (ROS 1) of the perturbed arm."""
    root = tmp_path_factory.mktemp("real_arm")
    out = {}
    for name, seed, fmt in (("fit", 1, "ros2-mcap"), ("holdout.bag", 2, "ros1")):
        cfg = ExcitationConfig(duration=DURATION, seed=seed)
        log = record(excitation_commands(None, cfg), DURATION, params=TRUE)
        out[name] = write_bag(log, root / name, fmt=fmt)
    return out


def test_true_parameters_reproduce_the_log(bags):
    log = read_log(bags["holdout.bag"], moving_time=0.6, accel_time=0.2)
    res = replay(log, TRUE, moving_time=0.6, accel_time=0.2)
    assert res.rms_all_deg < 1e-9 and res.max_deg.max() < 1e-9
    assert replay(log, moving_time=0.6, accel_time=0.2).rms_all_deg > 0.3  # the model differs


def test_sysid_recovers_the_real_arm(bags, tmp_path, capsys):
    out = tmp_path / "params.yaml"
    rc = main(
        [
            "sysid",
            str(bags["fit"]),
            "--holdout",
            str(bags["holdout.bag"]),
            "--moving-time",
            "0.6",
            "--accel-time",
            "0.2",
            "--max-iter",
            "4",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert rc == 0
    result = json.loads(capsys.readouterr().out)
    hold = result["errors_rms_deg"]["holdout"]
    assert hold["after"][0] < 0.25 * hold["before"][0]
    assert (
        result["errors_rms_deg"]["fit"]["after"][0]
        < 0.25 * result["errors_rms_deg"]["fit"]["before"][0]
    )
    delay = result["parameters"]["delay"]
    assert abs(delay["value"] - 0.010) <= 0.002
    assert delay["low"] == 0.0 and delay["high"] > delay["value"]
    for p in result["parameters"].values():  # every parameter stayed within its bounds
        assert p["low"] <= p["value"] <= p["high"]
    # The params file loads everywhere the model does and replays the held-out log as well.
    identified = load_params(out)
    assert identified.params.delay == pytest.approx(delay["value"])
    assert identified.fit["errors_rms_deg"] == result["errors_rms_deg"]
    assert (tmp_path / "params.png").read_bytes()[:4] == b"\x89PNG"
    rc = main(
        [
            "replay",
            str(bags["holdout.bag"]),
            "--params",
            str(out),
            "--moving-time",
            "0.6",
            "--accel-time",
            "0.2",
            "--json",
        ]
    )
    assert rc == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["rms_all_deg"] == pytest.approx(hold["after"][0], rel=1e-9)


def test_sysid_refuses_logs_without_commands():
    log = JointLog(np.arange(10) * 0.01, np.zeros((10, 5)), source="bare.csv")
    with pytest.raises(ConfigError, match="'bare.csv' has no commands"):
        identify([log])
    cmds = excitation_commands(None, ExcitationConfig(duration=1.0))
    with pytest.raises(ConfigError, match="fit groups"):
        identify([JointLog(log.time, log.q, commands=cmds)], fit=["mass"])
