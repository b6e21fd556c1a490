"""The RX150's Dynamixel motors: which joint has which, their torque constants, effort units.

Two motor models drive the arm (``rx150_motor_config.yaml``): XM430-W350 on ``waist``,
``shoulder``, ``elbow``, XL430-W250 on ``wrist_angle``, ``wrist_rotate`` and the gripper.
The datasheet constants at 12 V (ROBOTIS e-manual; FACTS.md §9) are the priors; a real arm's
constants may differ (``ModelParams.torque_scale`` multiplies them per motor model):

* stall torque ``STALL_TORQUE`` (N m) at full PWM (``PWM_MAX`` = 885): PWM mode's
  ``torque = PWM / 885 * stall * scale - k_emf * speed``;
* current to torque (XM430-W350 only; the XL430-W250 senses no current): 4.1 N m at 2.3 A,
  ``K_T`` = 1.783 N m/A, times the scale.

Efforts in the units the Interbotix ``xs_sdk`` publishes in ``JointState.effort``
(``torque_to_effort`` / ``effort_to_torque``): the raw register times 2.69. On the XM430-W350
that is Present_Current x 2.69 = mA; on the XL430-W250 the register is Present_Load (0.1 % of
the stall torque), so the published number is 2.69 x 0.1 % units: no physical unit, here
converted with the datasheet stall torque. PWM (``torque_to_pwm``) is the Present_PWM the
motor needs to give a torque at a speed, in -885..885.

``speed_capped`` is the speed cap the simulated driver applies to a profile faster than a motor
turns (``rx150_env.interbotix.sim.driver``), on a precomputed setpoint sequence, for replay.

Pure NumPy: no MuJoCo.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MOTOR_MODELS",
    "JOINT_MOTOR",
    "STALL_TORQUE",
    "K_EMF",
    "K_T",
    "PWM_MAX",
    "CURRENT_MAX",
    "EFFORT_FACTOR",
    "CURRENT_SENSING",
    "torque_to_effort",
    "effort_to_torque",
    "torque_to_pwm",
    "NO_LOAD_SPEED",
    "CAP_ACCEL",
    "speed_capped",
]

#: Motor models, in ``ModelParams.torque_scale`` order.
MOTOR_MODELS = ("XM430-W350", "XL430-W250")
#: Motor model index of each arm joint (``ARM_JOINT_NAMES`` order).
JOINT_MOTOR = np.array([0, 0, 0, 1, 1])
#: Stall torque at 12 V (N m), per motor model.
STALL_TORQUE = np.array([4.1, 1.5])
#: Back-EMF constant (N m s/rad) = stall torque / no-load speed, per motor model.
K_EMF = np.array([0.85, 0.23])
#: XM430-W350 torque per mA of current (4.1 N m at 2300 mA).
K_T = 4.1 / 2300.0
#: Full PWM (Goal_PWM / Present_PWM units).
PWM_MAX = 885
#: XM430-W350 stall current at 12 V (mA).
CURRENT_MAX = 2300.0
#: The xs_sdk publishes the effort register times this.
EFFORT_FACTOR = 2.69
#: Whether each arm joint's motor senses current (its effort is mA, not a load fraction).
CURRENT_SENSING = JOINT_MOTOR == 0
#: No-load speed (rad/s) of each arm joint's motor at 12 V (FACTS.md section 4, ROBOTIS
#: datasheets): XM430-W350 46 rpm, XL430-W250 61 rpm.
NO_LOAD_SPEED = (4.82, 4.82, 4.82, 6.39, 6.39)
#: How fast a speed-capped setpoint may change speed, in no-load speeds per second.
CAP_ACCEL = 10.0
# XL430-W250 Present_Load: 0.1 % of the stall torque per unit.
_LOAD_UNIT = 0.001


def _per_joint_nm(torque_scale: ArrayLike) -> NDArray[np.float64]:
    """(5,) N m per published effort unit of each arm joint."""
    s = np.asarray(torque_scale, dtype=np.float64)[JOINT_MOTOR]
    per_load = _LOAD_UNIT * STALL_TORQUE[1] / EFFORT_FACTOR
    return np.where(CURRENT_SENSING, K_T, per_load) * s


def torque_to_effort(torque: ArrayLike, torque_scale: ArrayLike = (1.0, 1.0)) -> NDArray:
    """(..., 5) arm-joint torques (N m) as xs_sdk efforts (mA on the XM430-W350 joints,
    Present_Load x 2.69 on the XL430-W250 ones)."""
    return np.asarray(torque, dtype=np.float64) / _per_joint_nm(torque_scale)


def effort_to_torque(effort: ArrayLike, torque_scale: ArrayLike = (1.0, 1.0)) -> NDArray:
    """Inverse of ``torque_to_effort``."""
    return np.asarray(effort, dtype=np.float64) * _per_joint_nm(torque_scale)


def torque_to_pwm(
    torque: ArrayLike, speed: ArrayLike, torque_scale: ArrayLike = (1.0, 1.0)
) -> NDArray:
    """(..., 5) the PWM each arm joint's motor runs at to give ``torque`` (N m) at ``speed``
    (rad/s): ``torque = PWM / 885 * stall * scale - k_emf * speed``, clipped to +-885."""
    s = np.asarray(torque_scale, dtype=np.float64)[JOINT_MOTOR]
    stall = STALL_TORQUE[JOINT_MOTOR] * s
    pwm = PWM_MAX * (np.asarray(torque) + K_EMF[JOINT_MOTOR] * np.asarray(speed)) / stall
    return np.clip(pwm, -PWM_MAX, PWM_MAX)


def speed_capped(
    ref: NDArray, start_steps: ArrayLike, dt: float, vmax: ArrayLike = NO_LOAD_SPEED
) -> NDArray[np.float64]:
    """(K, 5) per-physics-step setpoints ``ref`` with each capped stretch chased as the
    simulated driver does: from each step in ``start_steps`` (a goal whose profile is faster
    than a motor turns) every joint's setpoint follows its profile position at no more than
    ``vmax``, speeding up or braking at most ``CAP_ACCEL * vmax`` per second, until every
    joint has caught up with a profile at rest. Unloaded: the driver also slows a loaded motor
    along its torque-speed line, which needs the torque of each step.
    """
    out = np.array(ref, dtype=np.float64)
    k_total = out.shape[0]
    vmax = np.asarray(vmax, dtype=np.float64)
    amax = CAP_ACCEL * vmax
    dv = amax * dt
    starts = sorted({int(k) for k in np.asarray(start_steps).ravel() if 0 <= int(k) < k_total})
    k = 0
    for k0 in starts:
        if k0 < k:
            continue  # already inside a capped stretch
        cur = out[k0 - 1].copy() if k0 > 0 else out[0].copy()
        sv = np.zeros_like(vmax)
        k = k0
        while k < k_total:
            target = ref[k]
            gap = target - cur
            want = np.sign(gap) * np.minimum(vmax, np.sqrt(2.0 * amax * np.abs(gap)))
            sv = np.clip(want, sv - dv, sv + dv)
            step = sv * dt
            done = np.abs(gap) <= np.abs(step)
            cur = np.where(done, target, cur + step)
            sv = np.where(done, gap / dt, sv)
            out[k] = cur
            k += 1
            at_rest = k >= k_total or np.array_equal(ref[k], target)
            if done.all() and at_rest and (k >= k_total or k not in starts):
                break
    return out
