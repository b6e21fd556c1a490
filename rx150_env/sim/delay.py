"""The command-delay history: how a compiled model carries a servo command delay.

MuJoCo's native ``actuator_delay`` reads each arm actuator's control history, which must be
compiled in (``reserve_delay_history``), sized by one rule (``history_samples``) and refilled
after a reset that set the controls (``reset_ctrl_history``). Every loader, env, replay and
the simulated driver use these three; nothing else sizes or fills the history.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from rx150_env.arm.kinematics import ARM_JOINT_NAMES
from rx150_env.errors import ConfigError

__all__ = ["MAX_DELAY_S", "history_samples", "reserve_delay_history", "reset_ctrl_history"]

#: Longest command delay a model can carry (s): the history buffer is sized for it.
MAX_DELAY_S = 0.1
# Linear interpolation of the actuator history: a delay between two physics steps is honoured.
_HISTORY_INTERP = 1


def history_samples(delay: float, timestep: float) -> int:
    """Actuator history samples MuJoCo needs to delay a command by ``delay`` s (interpolated).

    The one rule for both sides: ``compile_model`` reserves this many for ``MAX_DELAY_S``,
    and ``apply_model_params`` refuses a delay the model's history is too short for.
    """
    return int(math.ceil(delay / timestep - 1e-9)) + 1


def reset_ctrl_history(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Fill every delayed actuator's history with its present ``data.ctrl``.

    Call it after a reset that set ``data.ctrl``: ``mj_resetData`` leaves the history at zero,
    so a delayed servo would otherwise chase a zero setpoint for the first ``delay`` seconds.
    """
    for a in range(model.nu):
        n = int(model.actuator_history[a, 0])
        if n:
            mujoco.mj_initCtrlHistory(model, data, a, None, np.full((n, 1), data.ctrl[a]))


def reserve_delay_history(spec: mujoco.MjSpec, source: str | Path = "<spec>") -> None:
    """Give the arm actuators of ``spec`` a control history for delays up to ``MAX_DELAY_S``.

    MuJoCo's native ``actuator_delay`` needs the history at compile time; with it, identified
    (or randomised) delays can be set later on the compiled model. Linear interpolation, so a
    delay between two physics steps is honoured. Call before ``spec.compile()``.
    """
    nsample = history_samples(MAX_DELAY_S, spec.option.timestep)
    for name in ARM_JOINT_NAMES:
        act = spec.actuator(name)
        if act is None:
            raise ConfigError(f"{source}: not an RX150 model (no actuator {name!r})")
        act.nsample = max(int(act.nsample), nsample)
        act.interp = _HISTORY_INTERP
