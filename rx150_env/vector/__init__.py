"""Many worlds per process: the batched physics, robot, tasks and vector env.

``RX150VectorEnv`` (``gymnasium.make_vec(id, N, vectorization_mode="vector_entry_point")``)
runs N worlds of one task on ``mujoco.batch``'s thread pool; ``BatchPhysics`` is the
task-free physics layer under it.
"""

from rx150_env.vector.batch_physics import BatchPhysics, usable_cores
from rx150_env.vector.vector_env import (
    MAX_NUM_ENVS,
    RX150ReachVectorEnv,
    RX150VectorEnv,
    RX150WaypointsVectorEnv,
    make_vector_env,
)

__all__ = [
    "BatchPhysics",
    "usable_cores",
    "RX150VectorEnv",
    "RX150ReachVectorEnv",
    "RX150WaypointsVectorEnv",
    "MAX_NUM_ENVS",
    "make_vector_env",
]
