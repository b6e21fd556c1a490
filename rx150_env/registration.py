"""Gymnasium registration, generated from one table of ids (panda-gym style)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ENV_SPECS", "register_envs"]

#: Outer time limit of the waypoint ids (60 s at 50 Hz); a longer mission is refused up front.
WAYPOINTS_MAX_EPISODE_STEPS = 3000

#: id -> (entry point, max_episode_steps)
ENV_SPECS: dict[str, tuple[str, int]] = {
    "RX150Waypoints-v0": (
        "rx150_env.envs.waypoints:RX150WaypointsEnv",
        WAYPOINTS_MAX_EPISODE_STEPS,
    ),
    "RX150Reach-v0": ("rx150_env.envs.reach:RX150ReachEnv", 100),
    "RX150WaypointsResidual-v0": (
        "rx150_env.envs.residual:make_waypoints_residual",
        WAYPOINTS_MAX_EPISODE_STEPS,
    ),
}


def register_envs() -> None:
    """Register every id in ``ENV_SPECS`` (idempotent)."""
    for env_id, (entry_point, steps) in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)
