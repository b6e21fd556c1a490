"""The servo-faithful option: the MuJoCo servos see the Dynamixel time-based profile."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from rx150_env.arm.servo_profile import time_based_profile
from rx150_env.errors import ConfigError
from rx150_env.sim.model import load_model
from rx150_env.sim.servos import (
    INTERBOTIX_DEFAULT,
    ProfiledServos,
    ProfileSettings,
    load_profile_settings,
)


def _rest() -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = load_model("scene")
    d = mujoco.MjData(m)
    d.qpos[5:7] = (0.0195, -0.0195)
    d.ctrl[5] = 0.0195
    mujoco.mj_forward(m, d)
    return m, d


def test_settings_resolve_and_validate() -> None:
    assert load_profile_settings(None) is None
    assert load_profile_settings("interbotix") == INTERBOTIX_DEFAULT == ProfileSettings(2.0, 0.3)
    assert load_profile_settings({"moving_time": 0.1, "accel_time": 0.05}) == ProfileSettings(
        0.1, 0.05
    )
    with pytest.raises(ConfigError, match="unknown key 'speed'"):
        load_profile_settings({"moving_time": 0.1, "accel_time": 0.05, "speed": 1})
    with pytest.raises(ConfigError, match="needs 'accel_time'"):
        load_profile_settings({"moving_time": 0.1})
    with pytest.raises(ConfigError, match=r"moving_time must be in \[0, 10\] s"):
        load_profile_settings({"moving_time": -1.0, "accel_time": 0.0})
    with pytest.raises(ConfigError, match="servo_profile must be"):
        load_profile_settings("fast")


def test_the_servos_see_the_trapezoid_physics_step_by_physics_step() -> None:
    T, ta, goal, n = 0.2, 0.05, 0.5, 150
    m, d = _rest()
    servos = ProfiledServos(ProfileSettings(T, ta))
    servos.reset(d)
    ctrl = d.ctrl.copy()
    ctrl[0] = goal
    servos.step(m, d, ctrl, n)  # one goal, 0.3 s of physics
    # The same physics fed the profile formula's targets by hand, one physics step at a time.
    m2, d2 = _rest()
    for _ in range(n):
        q, _ = time_based_profile(0.0, goal, d2.time, T, ta)
        d2.ctrl[0] = q
        mujoco.mj_step(m2, d2)
    assert np.array_equal(d.qpos, d2.qpos) and np.array_equal(d.qvel, d2.qvel)
    assert d.qpos[0] == pytest.approx(goal, abs=0.01)  # arrived: T has passed


def test_profile_slows_the_step_response_to_its_trapezoid() -> None:
    def peak_speed(settings: ProfileSettings | None) -> float:
        m, d = _rest()
        ctrl = d.ctrl.copy()
        ctrl[0] = 0.5
        servos = ProfiledServos(settings) if settings else None
        if servos:
            servos.reset(d)
        peak = 0.0
        for _ in range(100):
            if servos:
                servos.step(m, d, ctrl, 1)
            else:
                d.ctrl[:] = ctrl
                mujoco.mj_step(m, d)
            peak = max(peak, abs(d.qvel[0]))
        return peak

    T, ta = 0.2, 0.05
    cruise = 0.5 / (T - ta)  # the trapezoid's top speed
    assert peak_speed(ProfileSettings(T, ta)) < 1.1 * cruise < peak_speed(None)


def test_streamed_goals_restart_the_profile_as_on_the_real_servos() -> None:
    # The SDK's 2 s move re-written at 50 Hz restarts from rest every 20 ms: the arm crawls.
    m, d = _rest()
    servos = ProfiledServos(INTERBOTIX_DEFAULT)
    servos.reset(d)
    ctrl = d.ctrl.copy()
    ctrl[0] = 0.5
    for _ in range(50):  # 1 s
        servos.step(m, d, ctrl, 10)
    assert 0.0 < d.qpos[0] < 0.05 * 0.5
