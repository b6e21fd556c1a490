"""``RX150WaypointsResidual-v0``: the policy corrects a base controller's joint targets.

Residual RL: the action is a bounded offset added to what a base policy commands, so a zero
action reproduces the base policy and the learner only has to learn what it gets wrong. The
registered id uses the compensated scripted baseline
(``rx150_env.policies.compensated_baseline``); this module never imports a policy: the base
comes in as an object.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rx150_env.envs.robot import NUM_ACTIONS, validate_actions
from rx150_env.envs.tasks.waypoints import RX150WaypointsEnv
from rx150_env.errors import ConfigError, check_number

__all__ = ["RX150WaypointsResidualEnv", "BasePolicy"]


class BasePolicy(Protocol):
    """What the residual env needs of its base: SB3-style ``predict`` on the observation."""

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> tuple[NDArray, Any]: ...


class RX150WaypointsResidualEnv(RX150WaypointsEnv):
    """``RX150Waypoints-v0`` with actions that correct a base policy.

    The env sends ``clip(base + residual_scale * clip(a, -1, 1), -1, 1)`` (normalised
    absolute actions) to the arm, where ``base`` is the base policy's action for the latest
    observation. Observations, rewards and episode ends are the Waypoints env's; the
    observation's ``prev_action`` is the combined action that was sent. With
    ``residual_scale`` 0.02 the correction reaches 0.02 * pi = 0.063 rad on the waist and
    0.02 * half-range on the other joints.

    ## Arguments
    | keyword | default | meaning |
    |---|---|---|
    | base_policy | (required) | an object with ``predict(obs) -> (action, state)``, or a callable ``env -> policy`` (the registered id passes ``rx150_env.policies.compensated_baseline``); its optional ``reset()`` is called at every reset |
    | residual_scale | 0.02 | size of the correction, in (0, 1] normalised units |
    | everything else | | as ``RX150Waypoints-v0`` (``action_mode`` must stay ``"absolute"``) |

    ## Version history
    * v0: initial release (a wrapper until the env-class refactor; same numbers).
    """

    def __init__(
        self,
        base_policy: BasePolicy | Callable[[Any], BasePolicy] | None = None,
        residual_scale: float = 0.02,
        **kwargs: Any,
    ) -> None:
        self.residual_scale = check_number(
            residual_scale, "residual_scale", 0.0, 1.0, low_open=True
        )
        if base_policy is None:
            raise ConfigError(
                "base_policy is required: a policy with predict(obs), or a callable env -> "
                "policy (gym.make('RX150WaypointsResidual-v0') passes the compensated baseline)"
            )
        if kwargs.get("action_mode", "absolute") != "absolute":
            raise ConfigError(
                f"the residual env needs action_mode='absolute'; got {kwargs['action_mode']!r}"
            )
        super().__init__(**kwargs)
        policy = base_policy if hasattr(base_policy, "predict") else base_policy(self)
        if not callable(getattr(policy, "predict", None)):
            raise ConfigError(f"base_policy must have a predict method; got {policy!r}")
        self.base_policy = policy
        self._last_obs: NDArray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        reset = getattr(self.base_policy, "reset", None)
        if callable(reset):
            reset()
        self._last_obs = obs
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = validate_actions(action)
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        base, _ = self.base_policy.predict(self._last_obs)
        base = np.asarray(base, dtype=np.float64).reshape(NUM_ACTIONS)
        combined = np.clip(base + self.residual_scale * a, -1.0, 1.0)
        obs, reward, terminated, truncated, info = super().step(combined)
        self._last_obs = obs
        return obs, reward, terminated, truncated, info
