"""``interbotix.sim.driver`` and ``interbotix.sim.clock``: the servo follows the profile; time
is lockstep."""

from __future__ import annotations

import time

import numpy as np
import pytest

from rx150_env.arm.servo_profile import time_based_profile
from rx150_env.errors import ConfigError
from rx150_env.interbotix.sim.clock import SimClock, SimTimeLimit
from rx150_env.interbotix.sim.driver import SimulatedXSDriver, finger_to_horn, horn_to_finger


@pytest.fixture(scope="module")
def waist_move():
    """A 1.0 rad waist goal with the default 2.0 s / 0.3 s profile, sampled every 2 ms."""
    drv = SimulatedXSDriver(start_pose="home", record=False)
    t0 = 0.5
    drv.advance_to(t0)
    drv.write_joint_command("waist", 1.0)
    ts = np.arange(0.0, 3.5, 0.002)
    q = []
    for t in ts:
        drv.advance_to(t0 + t)
        q.append(drv.joint_states()[1][0])
    return drv, ts, np.array(q)


def test_waist_follows_the_trapezoid_within_the_servo_lag(waist_move) -> None:
    drv, ts, q = waist_move
    m, a = drv.model, drv._act[0]
    kp, kv = m.actuator_gainprm[a, 0], -m.actuator_biasprm[a, 2]
    dof = m.jnt_dofadr[m.joint("waist").id]
    damping, friction = m.dof_damping[dof], m.dof_frictionloss[dof]
    ref, _ = time_based_profile(0.0, 1.0, ts, 2.0, 0.3)
    # A position servo tracking a ramp of speed v without feed-forward lags by
    # ((kv + damping) v + frictionloss) / kp (waist: no gravity); v peaks at 1/1.7 rad/s.
    lag = ((kv + damping) / 1.7 + friction) / kp
    assert 0.03 < lag < 0.04
    for t in (0.3, 1.0, 2.0):
        i = int(round(t / 0.002))
        assert ref[i] - lag - 1e-4 <= q[i] <= ref[i] + 1e-4, t
    assert ref[int(round(0.3 / 0.002))] == pytest.approx(0.08824, abs=1e-5)
    # Cruise: the lag is the steady-state value, to 1 mrad.
    assert q[500] == pytest.approx(ref[500] - lag, abs=1e-3)
    # Settled a second after the move: inside the friction dead band frictionloss / kp.
    assert abs(q[-1] - 1.0) <= friction / kp


def test_profile_registers_in_ms_and_accel_cap(waist_move) -> None:
    drv = SimulatedXSDriver(start_pose="home", record=False)
    drv.set_registers("group", "arm", "Profile_Velocity", 1000)
    drv.set_registers("group", "arm", "Profile_Acceleration", 900)  # capped to 500 ms
    drv.write_commands("arm", [1.0, 0, 0, 0, 0])
    assert drv.profile.position(0.5)[0] == pytest.approx(0.5)  # a triangle: half way at T/2
    assert drv.get_registers("single", "waist", "Profile_Acceleration") == [900]
    with pytest.raises(ConfigError, match=r"Profile_Velocity must be in \[0, 32767\]"):
        drv.set_registers("group", "arm", "Profile_Velocity", 40000)
    with pytest.raises(ConfigError, match="reg must be one of"):
        drv.set_registers("group", "arm", "Profile_Speed", 1)
    with pytest.raises(ConfigError, match=r"got 6 commands for 5 joints \('waist'"):
        drv.write_commands("arm", [0.0] * 6)


def test_trajectory_points_become_goals_at_their_times() -> None:
    drv = SimulatedXSDriver(start_pose="home")
    drv.set_registers("group", "arm", "Profile_Velocity", 0)  # steps: the goal is the reference
    drv.write_trajectory("group", "arm", "position", [(0.0, [0.1] * 5), (0.5, [0.2] * 5)])
    drv.advance_to(0.25)
    assert drv.profile.goal[0] == 0.1
    drv.advance_to(0.6)
    assert drv.profile.goal[0] == 0.2
    log = drv.joint_log()
    assert list(log.commands.position[::5]) == [0.1, 0.2]
    assert log.commands.time[5] == pytest.approx(0.5)


def test_gripper_crank_round_trip() -> None:
    assert horn_to_finger(0.0) == pytest.approx(0.019494, abs=1e-6)
    for x in (0.015, 0.02, 0.037):
        assert horn_to_finger(finger_to_horn(x)) == pytest.approx(x, abs=1e-12)


def test_lockstep_clock_fires_timers_and_stops_at_max_sim_time() -> None:
    clock = SimClock(max_sim_time=1.0)
    drv = SimulatedXSDriver(record=False)
    clock.add_driver(drv)
    ticks = []
    clock.add_timer(0.02, lambda: ticks.append(drv.time))
    wall = time.perf_counter()
    clock.sleep(0.5)
    assert time.perf_counter() - wall < 0.5  # faster than real time
    assert clock.now() == 0.5 and drv.time == pytest.approx(0.5)
    assert len(ticks) == 25 and ticks[0] == pytest.approx(0.02)
    with pytest.raises(SimTimeLimit, match="max_sim_time = 1 s"):
        clock.sleep(0.6)
    with pytest.raises(ValueError, match="non-negative"):
        clock.sleep(-1)


def test_realtime_clock_runs_physics_in_the_background() -> None:
    clock = SimClock(realtime=True)
    drv = SimulatedXSDriver(record=False)
    clock.add_driver(drv)
    clock.start()
    try:
        clock.sleep(0.2)
        assert 0.15 < drv.time < 1.0 and clock.error is None
    finally:
        clock.close()
