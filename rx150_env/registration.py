"""The registry: one table of every id, and the Gymnasium registration generated from it.

``ENV_SPECS`` maps each id to an ``EnvEntry``: its entry point, default keywords, episode
limit, task, success threshold, what ``rx150 evaluate`` reports for it, and the keyword
variants that change its spaces. The tests, ``rx150 info``, ``rx150 evaluate``, the training
config check and the rl-zoo3 file all iterate over this table, so a new id is one entry here
(plus its hyperparameters in ``agents/rl_zoo3_hyperparams.yml``).

Entry points are strings, resolved by Gymnasium at ``make`` time; the residual id's base
policy is imported only when that env is built (this module is where envs and policies are
composed; the envs themselves never import a policy).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from rx150_env.envs.limits import PICK_PLACE_MAX_EPISODE_STEPS, WAYPOINTS_MAX_EPISODE_STEPS
from rx150_env.errors import ConfigError

__all__ = [
    "EnvEntry",
    "ENV_SPECS",
    "TASKS",
    "WAYPOINTS_MAX_EPISODE_STEPS",
    "env_entry",
    "register_envs",
    "make_vector_env",
    "scripted_policy",
]

#: Task families, and the summary figures ``rx150 evaluate`` reports for each.
TASKS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "waypoints": (
            "rms_error_m",
            "max_error_m",
            "waypoints_reached_fraction",
            "lag_s",
            "success_rate",
        ),
        "reach": (
            "success_rate",
            "within_10mm_rate",
            "mean_final_distance_m",
            "median_final_distance_m",
        ),
        "pick_place": ("success_rate", "mean_final_distance_m", "median_final_distance_m"),
    }
)


@dataclass(frozen=True)
class EnvEntry:
    """One registered id.

    Attributes:
        id: The Gymnasium id.
        entry_point: ``"module:Class"`` of the env.
        max_episode_steps: The registered time limit.
        task: Task family (a key of ``TASKS``): decides what evaluation reports.
        success_threshold_m: Distance (m) under which the episode counts as a success
            (Waypoints: every waypoint at its time; Reach: the final distance).
        eval_episodes: Held-out episodes ``rx150 evaluate`` runs by default (Waypoints: random
            missions, plus the seed mission).
        baseline_id: The id the scripted baseline is evaluated on for comparison.
        kwargs: Default keyword arguments passed to the entry point.
        variants: Keyword sets that change the spaces (delta actions, goal observations);
            the test suite puts every id and each variant through the env checkers.
        vector_entry_point: A native batched env (Gymnasium's ``vector_entry_point``), or None.
    """

    id: str
    entry_point: str
    max_episode_steps: int
    task: str
    success_threshold_m: float
    eval_episodes: int
    baseline_id: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    variants: tuple[Mapping[str, Any], ...] = ()
    vector_entry_point: str | None = None

    @property
    def metrics(self) -> tuple[str, ...]:
        """The summary figures evaluation reports for this id."""
        return TASKS[self.task]


def _compensated_baseline(env: Any) -> Any:
    # The residual id's base policy, imported only when an env is built (envs never import
    # policies; this module is the composition root). Module-level, so specs pickle.
    from rx150_env.policies import compensated_baseline

    return compensated_baseline(env)


_ENTRIES = (
    EnvEntry(
        id="RX150Waypoints-v0",
        entry_point="rx150_env.envs.tasks.waypoints:RX150WaypointsEnv",
        max_episode_steps=WAYPOINTS_MAX_EPISODE_STEPS,
        task="waypoints",
        success_threshold_m=0.005,
        eval_episodes=50,
        baseline_id="RX150Waypoints-v0",
        variants=({"action_mode": "delta"},),
        vector_entry_point="rx150_env.envs.vector_env:RX150WaypointsVectorEnv",
    ),
    EnvEntry(
        id="RX150Reach-v0",
        entry_point="rx150_env.envs.tasks.reach:RX150ReachEnv",
        max_episode_steps=100,
        task="reach",
        success_threshold_m=0.005,
        eval_episodes=512,
        baseline_id="RX150Reach-v0",
        variants=({"action_mode": "delta"}, {"obs_mode": "goal"}),
        vector_entry_point="rx150_env.envs.vector_env:RX150ReachVectorEnv",
    ),
    EnvEntry(
        id="RX150PickPlace-v0",
        entry_point="rx150_env.envs.tasks.pick_place:RX150PickPlaceEnv",
        max_episode_steps=PICK_PLACE_MAX_EPISODE_STEPS,
        task="pick_place",
        success_threshold_m=0.02,
        eval_episodes=500,
        baseline_id="RX150PickPlace-v0",
        variants=({"action_mode": "delta"}, {"reward_type": "dense"}),
        vector_entry_point="rx150_env.envs.vector_env:RX150PickPlaceVectorEnv",
    ),
    EnvEntry(
        id="RX150WaypointsResidual-v0",
        entry_point="rx150_env.envs.tasks.residual:RX150WaypointsResidualEnv",
        max_episode_steps=WAYPOINTS_MAX_EPISODE_STEPS,
        task="waypoints",
        success_threshold_m=0.005,
        eval_episodes=50,
        baseline_id="RX150Waypoints-v0",
        kwargs={"base_policy": _compensated_baseline},
    ),
)
#: id -> EnvEntry, for every id this package registers.
ENV_SPECS: Mapping[str, EnvEntry] = MappingProxyType({e.id: e for e in _ENTRIES})


def env_entry(env_id: str) -> EnvEntry:
    """The registry entry of ``env_id`` (``ConfigError`` naming the ids if unknown)."""
    if env_id not in ENV_SPECS:
        raise ConfigError(f"env_id must be one of {sorted(ENV_SPECS)}; got {env_id!r}")
    return ENV_SPECS[env_id]


def register_envs() -> None:
    """Register every id in ``ENV_SPECS`` with Gymnasium (idempotent).

    Entry points are strings: registering imports Gymnasium but no env module and no MuJoCo.
    """
    import gymnasium as gym

    for env_id, e in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=e.entry_point,
                vector_entry_point=e.vector_entry_point,
                max_episode_steps=e.max_episode_steps,
                kwargs=dict(e.kwargs),
            )


def make_vector_env(env_id: str, num_envs: int, **kwargs: Any) -> Any:
    """The batched env of a registered id: ``gymnasium.make_vec(id, num_envs,
    vectorization_mode="vector_entry_point", **kwargs)`` (the registry's ``vector_entry_point``
    and time limit).

    Raises:
        ValueError: an id without a batched version, or a bad keyword.
    """
    import gymnasium as gym

    batched = sorted(i for i, e in ENV_SPECS.items() if e.vector_entry_point is not None)
    if env_id not in batched:
        raise ConfigError(f"env_id must be one of {batched} for the batched env; got {env_id!r}")
    register_envs()
    venv = gym.make_vec(
        env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    return venv


def scripted_policy(env_id: str) -> Callable[[Any], Any]:
    """The scripted policy of a registered id, as ``env -> policy``."""
    from rx150_env import policies

    entry = env_entry(env_id)
    if entry.baseline_id != env_id:
        raise ConfigError(
            f"--policy scripted: {env_id} has no scripted policy of its own (its baseline runs "
            f"on {entry.baseline_id})"
        )
    return {
        "pick_place": policies.PickPlaceExpert,
        "reach": policies.ReachBaseline,
        "waypoints": policies.compensated_baseline,
    }[entry.task]
