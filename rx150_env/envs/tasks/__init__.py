"""The tasks: goal, reward, success, failure and the task's observation blocks.

``base`` (the task interface), ``reach``, ``waypoints``, ``pick_place``, ``residual`` (one world
each) and ``batched`` (the same tasks over N worlds for the batched env).

May import what ``rx150_env.envs`` may.
"""
