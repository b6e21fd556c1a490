"""Errors stay one line: every number and name goes through the project's one validator.

Each case was a traceback, a silent acceptance or a wrong refusal before:

* a deeply nested randomisation recipe (``RecursionError``), a recipe's ``5e-3`` (refused as a
  string), a CSV with a 200 KB field (``_csv.Error``), a CSV with a byte-order mark (refused),
  duplicate joint names in a CSV header or a bag's ``JointState`` (accepted, or a NumPy error);
* booleans and strings as gains in ``params.yaml`` (accepted as 1.0 and 50.0);
* the simulated ``time.sleep("1")`` (accepted; the real one raises ``TypeError``);
* ``reset(seed=True)`` on the batched env (a bare ``TypeError``).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import yaml

from rx150_env.cli.app import main
from rx150_env.errors import ConfigError, LoadError
from rx150_env.logs import JointLog, read_csv, read_log, write_csv
from rx150_env.logs.bags import write_bag

HEADER = "time,waist,shoulder,elbow,wrist_angle,wrist_rotate"


def _one_line_exit_2(capsys, argv: list[str], *needles: str) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    return err


def _log(n: int = 20) -> JointLog:
    t = np.arange(n) * 0.01
    q = np.zeros((n, 5)) + 0.1 * np.sin(t)[:, None]
    return JointLog(t, q, np.full(n, math.nan), np.full((n, 2), math.nan), None, source="t")


# --- recipes ---------------------------------------------------------------------------------


def test_a_deeply_nested_recipe_is_one_error(tmp_path) -> None:
    from rx150_env.sim.randomization import load_recipe

    deep = tmp_path / "deep.yaml"
    deep.write_text("servo_stiffness: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(LoadError, match="deep.yaml"):
        load_recipe(str(deep))
    with pytest.raises(LoadError):
        gym.make("RX150Reach-v0", randomize=str(deep))


def test_a_recipe_reads_5e_3_as_a_number(tmp_path) -> None:
    from rx150_env.sim.randomization import load_recipe

    path = tmp_path / "r.yaml"
    path.write_text("qpos_noise: 5e-3\nservo_stiffness: [9e-1, 1.1]\n")
    recipe = load_recipe(str(path))
    assert recipe.qpos_noise == 5e-3 and recipe.servo_stiffness == (0.9, 1.1)


# --- CSV logs --------------------------------------------------------------------------------


def test_a_huge_csv_field_is_one_error(tmp_path, capsys) -> None:
    d = tmp_path / "log"
    d.mkdir()
    (d / "joints.csv").write_text(f"{HEADER}\n0,{'1' * 200_000},0,0,0,0\n0.1,0,0,0,0,0\n")
    with pytest.raises(LoadError, match="row 2"):
        read_csv(d / "joints.csv")
    _one_line_exit_2(capsys, ["score", str(d)], "row 2")


def test_a_csv_with_a_byte_order_mark_is_read(tmp_path) -> None:
    path = tmp_path / "joints.csv"
    path.write_text("\ufeff" + HEADER + "\n0,0,0,0,0,0\n0.1,0.5,0,0,0,0\n", encoding="utf-8")
    log = read_csv(path)
    assert log.q[1, 0] == 0.5


def test_duplicate_columns_in_a_csv_are_refused(tmp_path, capsys) -> None:
    path = tmp_path / "joints.csv"
    path.write_text(HEADER + ",waist\n0,0,0,0,0,0,1\n0.1,0,0,0,0,0,1\n")
    with pytest.raises(LoadError, match="duplicate column.*waist"):
        read_csv(path)
    _one_line_exit_2(capsys, ["score", str(path)], "duplicate column")
    cmds = tmp_path / "commands.csv"
    write_csv(_log(), tmp_path / "ok")
    cmds.write_text("time,joint,position,position\n0,waist,0,0\n")
    with pytest.raises(LoadError, match="duplicate column.*position"):
        read_csv(tmp_path / "ok" / "joints.csv", cmds)


def test_duplicate_joint_names_in_a_bag_are_refused(tmp_path) -> None:
    """A ``JointState`` naming a joint twice (two drivers on one topic?) is refused, not read
    as whichever came last."""
    from rosbags.rosbag2 import Writer

    from rx150_env.logs.bags import typestore

    store = typestore()
    types = store.types
    out = tmp_path / "dup"
    with Writer(out, version=9) as writer:
        conn = writer.add_connection("/rx150/joint_states", "sensor_msgs/msg/JointState",
                                     typestore=store)  # fmt: skip
        for i in range(3):
            tn = 1_000_000_000 + i * 10_000_000
            stamp = types["builtin_interfaces/msg/Time"](sec=1, nanosec=i * 10_000_000)
            msg = types["sensor_msgs/msg/JointState"](
                header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                name=["waist", "shoulder", "elbow", "wrist_angle", "wrist_rotate", "waist"],
                position=np.array([0.0, 0, 0, 0, 0, 1.0]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(conn, tn, store.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    with pytest.raises(LoadError, match="names joint 'waist' twice"):
        read_log(out)
    write_bag(_log(), tmp_path / "fine")  # and an ordinary bag still reads
    assert len(read_log(tmp_path / "fine")) == 20


# --- params.yaml -----------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [True, "50", None, [1, 2]])
def test_params_gains_must_be_numbers(tmp_path, capsys, bad) -> None:
    from rx150_env.sim.params import ModelParams, load_params, save_params

    path = save_params(tmp_path / "p.yaml", ModelParams.nominal())
    doc = yaml.safe_load(path.read_text())
    doc["params"]["kp"][2] = bad
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(LoadError, match="kp of elbow"):
        load_params(path)
    with pytest.raises(ConfigError, match="kp of elbow"):
        ModelParams(**{**ModelParams.nominal().to_dict(), "kp": doc["params"]["kp"]})
    write_csv(_log(), tmp_path / "log")
    _one_line_exit_2(capsys, ["replay", str(tmp_path / "log"), "--params", str(path)], "kp")


# --- the simulated clock ---------------------------------------------------------------------


@pytest.mark.parametrize("bad", ["1", None, [1], b"1"])
def test_simulated_sleep_takes_numbers_only(bad) -> None:
    from rx150_env.interbotix.sim.clock import SimClock

    clock = SimClock()
    with pytest.raises(TypeError, match="sleep length"):
        clock.sleep(bad)
    for bad_value in (float("nan"), -1.0):
        with pytest.raises(ValueError, match="non-negative"):
            clock.sleep(bad_value)
    with pytest.raises(ValueError, match="sleep length must be a finite"):
        clock.sleep(float("inf"))
    clock.sleep(np.float32(0.5))
    clock.sleep(1)
    assert clock.now() == 1.5


def test_a_script_sleeping_a_string_gets_the_real_type_error(capsys, tmp_path) -> None:
    script = tmp_path / "s.py"
    script.write_text("import time\ntime.sleep('1')\n")
    code = main(["run-script", str(script)])
    assert code == 1 and "TypeError: sleep length must be a number" in capsys.readouterr().err


# --- the batched env -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [True, 1.5, "3", [0, True], [0, -1], [0, "a"], -3])
def test_batched_reset_seeds_are_validated(seed) -> None:
    env = gym.make_vec("RX150Reach-v0", num_envs=2, vectorization_mode="vector_entry_point")
    try:
        with pytest.raises(ConfigError, match="seed"):
            env.reset(seed=seed)
        obs, _ = env.reset(seed=[3, None])
        assert obs.shape[0] == 2
        env.reset(seed=np.int64(7))
    finally:
        env.close()
