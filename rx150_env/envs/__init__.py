"""The Gymnasium environments: one robot layer, one file per task, one world or many.

``robot`` (actions in, observations out, for one world), ``batch_robot`` and
``batch_physics`` (the same over N worlds on ``mujoco.batch``), ``warp_physics`` and
``warp_setup`` (the same physics interface on MuJoCo Warp, ``backend="warp"``; optional: the
``warp`` extra), ``layout`` (named observation
blocks), ``env`` (the thin env that composes a robot with a task), ``vector_env`` (the batched
env, Gymnasium's ``vector_entry_point``) and ``tasks/`` (reward, success and observation of
each task).

May import: ``rx150_env.arm``, ``rx150_env.missions``, ``rx150_env.sim``, Gymnasium, MuJoCo
(and, lazily where asked for, ``warp`` / ``mujoco_warp`` and torch).
Never ``rx150_env.policies``, ``rx150_env.rl`` or the CLI: the residual env takes its base
policy as an object.
"""
