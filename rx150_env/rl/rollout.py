"""The episode loop: one function that every caller runs a policy through.

Evaluation (``run_episode``), ``rx150 evaluate`` (comparison), robustness sweeps, dataset
collection, the scripted baselines of the CLI and the agents' scripts all step an env the same
way: reset with a seed, reset a stateful policy, ask the policy for an action, step until the
episode ends. ``rollout`` is that loop, written once; callers read what they need from the
``Step`` records it yields (observations for datasets, joints for DH scoring, first success for
pick-and-place timing), so none of them re-implements the reset order or the end condition.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

__all__ = ["Step", "rollout"]


@dataclass(frozen=True)
class Step:
    """What one ``env.step`` returned (or, with ``index`` 0, what the reset returned).

    Attributes:
        index: Steps taken so far (0: the reset; its ``action`` is None, ``reward`` 0).
        obs: The observation after the step.
        action: The action the env was stepped with.
        reward: The step's reward.
        terminated: Gymnasium's ``terminated``.
        truncated: Gymnasium's ``truncated``.
        info: The step's ``info``.
    """

    index: int
    obs: Any
    action: NDArray | None
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]

    @property
    def done(self) -> bool:
        """True on the episode's last step."""
        return self.terminated or self.truncated


def rollout(
    env: gym.Env,
    policy: Any,
    seed: int | None,
    *,
    deterministic: bool = True,
    on_reset: Callable[[], None] | None = None,
    options: dict[str, Any] | None = None,
    action_dtype: type | None = None,
) -> Iterator[Step]:
    """Run one episode of ``env`` with ``policy`` and yield every step, the reset first.

    Args:
        env: A Gymnasium env (``gymnasium.make``'d).
        policy: Has SB3's ``predict(obs, deterministic=...) -> (action, state)``; its
            ``reset()``, if it has one, is called after the env's reset (stateful scripted
            policies plan from the first observation).
        seed: ``env.reset(seed=...)``.
        deterministic: Passed to ``predict``.
        on_reset: Called after the reset instead of ``policy.reset`` (None: ``policy.reset``
            when it exists).
        options: ``env.reset(options=...)``.
        action_dtype: Cast actions to this dtype before stepping (None: step with the
            policy's array as it is; datasets store float32, the action space's dtype).

    Yields:
        ``Step(0, ...)`` for the reset, then one ``Step`` per ``env.step`` up to and including
        the one that terminates or truncates the episode.
    """
    obs, info = env.reset(seed=seed, options=options)
    hook = on_reset if on_reset is not None else getattr(policy, "reset", None)
    if hook is not None:
        hook()
    yield Step(0, obs, None, 0.0, False, False, info)
    index = 0
    while True:
        action, _ = policy.predict(obs, deterministic=deterministic)
        if action_dtype is not None:
            action = np.asarray(action, dtype=action_dtype)
        obs, reward, terminated, truncated, info = env.step(action)
        index += 1
        step = Step(index, obs, action, float(reward), bool(terminated), bool(truncated), info)
        yield step
        if step.done:
            return
