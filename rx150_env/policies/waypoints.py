"""The scripted Waypoints baseline: cubic reference path + IK -> joint servo targets.

This is the report's controller, rebuilt as a policy over ``RX150Waypoints-v0`` observations
with an SB3-style ``predict(obs)``, so the same evaluation code runs it and a trained agent.

Per control step at time t it commands the joints that put the end effector on the reference
at ``t + lookahead``. Options compensate what a position servo loses:

* ``lookahead`` (s): aim ahead along the path to cancel the servo's lag (the report: 0);
* ``velocity_feedforward``: ``ctrl += (kv / kp) * qd_ref``, so the servo's damping
  ``-kv * qd`` no longer drags the arm behind a moving target;
* ``gravity_compensation``: ``ctrl += g(q_ref) / kp``, the offset a P servo needs to hold
  the arm against gravity (otherwise it droops by g / kp);
* ``inverse_dynamics``: ``ctrl += tau_id(q_ref, qd_ref, qdd_ref) / kp`` (gravity, inertia,
  Coriolis, joint damping), superseding gravity compensation.

All feed-forward is expressed through the position target, the only input a Dynamixel in
position mode takes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rx150_env.arm.ik import solve_ik
from rx150_env.arm.kinematics import GRIPPER_HOME
from rx150_env.errors import ConfigError, check_choice, check_number
from rx150_env.missions.mission import Mission
from rx150_env.policies.controller_model import ControllerModel, require_absolute

__all__ = [
    "ScriptedBaseline",
    "BaselineConfig",
    "NAIVE",
    "REPORT",
    "COMPENSATED",
    "INVERSE_DYNAMICS",
    "CONTROLLERS",
]

_FD_STEP_S = 0.002  # finite-difference step for the joint velocity/acceleration of the path
_MAX_JOINT_SPEED = np.pi  # rad/s, the Velocity_Limit of every RX150 servo


@dataclass(frozen=True)
class BaselineConfig:
    """Settings of the scripted baseline (see the module docstring).

    Attributes:
        lookahead: Seconds ahead along the reference to aim at.
        velocity_feedforward: Add ``(kv / kp) * qd_ref`` to the target.
        gravity_compensation: Add ``g(q_ref) / kp`` to the target.
        inverse_dynamics: Add ``tau_id / kp`` (supersedes gravity compensation).
        warm_start: ``"reference"`` (previous reference solution) or ``"sensed"`` (measured
            joints, as the report did).
        command_filter: Time constant (s) of a first-order low-pass on the joint commands, 0
            for none. The report's Simulink model had such an input filter (0.3 s).
    """

    lookahead: float = 0.0
    velocity_feedforward: bool = False
    gravity_compensation: bool = False
    inverse_dynamics: bool = False
    warm_start: str = "reference"
    command_filter: float = 0.0

    def __post_init__(self) -> None:
        # Stored as plain Python values, so a NumPy scalar gives the same config (and JSON).
        set_ = object.__setattr__
        set_(self, "lookahead", check_number(self.lookahead, "lookahead", -1.0, 2.0, unit="s"))
        set_(
            self,
            "command_filter",
            check_number(self.command_filter, "command_filter", 0.0, 5.0, unit="s"),
        )
        for name in ("velocity_feedforward", "gravity_compensation", "inverse_dynamics"):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f"{name} must be True or False; got {value!r}")
            set_(self, name, bool(value))
        check_choice(self.warm_start, "warm_start", ("reference", "sensed"))


#: The report's controller: IK of the reference at t, warm-started from the sensed joints.
NAIVE = BaselineConfig(lookahead=0.0, warm_start="sensed")
#: NAIVE behind the report's 0.3 s input filter on the joint commands.
REPORT = BaselineConfig(lookahead=0.0, warm_start="sensed", command_filter=0.3)
#: Tuned: lookahead of half a control period (the mean delay of holding a target for one
#: period), velocity feed-forward and gravity compensation (sweep in README, "Baseline").
COMPENSATED = BaselineConfig(lookahead=0.01, velocity_feedforward=True, gravity_compensation=True)
#: COMPENSATED with the full inverse-dynamics feed-forward instead of gravity alone.
INVERSE_DYNAMICS = BaselineConfig(lookahead=0.01, velocity_feedforward=True, inverse_dynamics=True)
#: Named configurations, as the CLI offers them.
CONTROLLERS = {
    "report": REPORT,
    "naive": NAIVE,
    "compensated": COMPENSATED,
    "inverse-dynamics": INVERSE_DYNAMICS,
}


class ScriptedBaseline:
    """Cubic path + IK policy for ``RX150Waypoints-v0`` (any wrapping of it).

    Args:
        env: The environment it will act in. The policy reads from ``env.unwrapped`` only
            the task's plan (the current mission), the control period, the observation
            layout and the action mapping; the joints come from the observation, and the
            servo gains and dynamics from ``model`` (never the simulator's live model).
        config: A ``BaselineConfig``; ``COMPENSATED`` by default.
        model: What the controller believes about the arm; the shipped nominal arm by
            default.
    """

    def __init__(
        self,
        env: Any,
        config: BaselineConfig = COMPENSATED,
        model: ControllerModel | None = None,
    ) -> None:
        unwrapped = env.unwrapped
        if not hasattr(unwrapped, "mission"):
            raise ConfigError("ScriptedBaseline needs an RX150Waypoints-v0 environment")
        if not isinstance(config, BaselineConfig):
            raise ConfigError(f"config must be a BaselineConfig; got {config!r}")
        require_absolute(env)
        self.env = unwrapped
        self.config = config
        robot = unwrapped.robot
        self.dt = robot.dt
        self.arm = (model if model is not None else ControllerModel()).build()
        self.kp = self.arm.kp
        self.kv = self.arm.kv
        self.robot = robot
        self._phase_slice = unwrapped.obs_layout["phase"]
        self._q_slice = unwrapped.obs_layout["joint_pos"]
        self._mission: Mission | None = None
        self._q_prev: NDArray | None = None
        self._filtered: NDArray | None = None
        self._t_last = -np.inf

    def reset(self) -> None:
        """Forget the warm start and filter state (automatic when the mission changes)."""
        self._q_prev = None
        self._filtered = None

    def _ik(self, t: float, guess: NDArray | None) -> NDArray:
        pos = self._mission.reference(t)[0]
        return solve_ik(pos, q_guess=guess).q

    def command(self, t: float, q_sensed: NDArray) -> NDArray:
        """Servo targets (6,) for control time ``t`` given the sensed arm joints."""
        cfg = self.config
        mission = self.env.mission
        if mission is not self._mission or t < self._t_last:
            # A new mission, or time went back (a new episode of the same mission).
            self._mission = mission
            self.reset()
        self._t_last = t
        if self._q_prev is None:
            self._q_prev = solve_ik(mission.waypoints[0], q_guess=None).q
        guess = q_sensed if cfg.warm_start == "sensed" else self._q_prev
        ta = t + cfg.lookahead
        q_ref = self._ik(ta, guess)
        self._q_prev = q_ref
        ctrl = q_ref.copy()
        if cfg.velocity_feedforward or cfg.inverse_dynamics:
            h = _FD_STEP_S
            q_b = self._ik(ta + h, q_ref)
            # Servos top out at pi rad/s; a larger demand is a path through a singularity.
            qd = np.clip((q_b - q_ref) / h, -_MAX_JOINT_SPEED, _MAX_JOINT_SPEED)
            if cfg.velocity_feedforward:
                ctrl += self.kv / self.kp * qd
        if cfg.inverse_dynamics:
            q_c = self._ik(ta + 2 * h, q_b)
            qdd = (q_c - 2 * q_b + q_ref) / (h * h)
            ctrl += self._inverse_dynamics(q_ref, qd, qdd) / self.kp
        elif cfg.gravity_compensation:
            ctrl += self._inverse_dynamics(q_ref, np.zeros(5), np.zeros(5)) / self.kp
        if cfg.command_filter > 0:
            # Discrete first-order low-pass, exact for a command held over one period.
            alpha = 1.0 - np.exp(-self.dt / cfg.command_filter)
            self._filtered = (
                ctrl
                if self._filtered is None
                else (self._filtered + alpha * (ctrl - self._filtered))
            )
            ctrl = self._filtered.copy()
        return np.append(ctrl, GRIPPER_HOME)

    def _inverse_dynamics(self, q: NDArray, qd: NDArray, qdd: NDArray) -> NDArray:
        return self.arm.torque(q, qd, qdd)

    def predict(
        self,
        observation: NDArray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray, None]:
        """SB3-style: the absolute-mode action (6,) float32 for one observation."""
        obs = np.asarray(observation, dtype=np.float64)
        phase = float(obs[self._phase_slice][0])
        t = round(phase * self.env.mission.duration / self.dt) * self.dt
        ctrl = self.command(t, obs[self._q_slice])
        action = np.clip(self.robot.ctrl_to_action(ctrl), -1.0, 1.0)
        return action.astype(np.float32), None
