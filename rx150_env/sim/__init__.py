"""The simulated arm, task-free: the MuJoCo model, identified parameters, delay, randomisation.

``model`` (the MJCF scenes and compiling them, optionally with identified parameters),
``params`` (``ModelParams`` and ``params.yaml``), ``delay`` (the command-delay history),
``randomization`` (domain randomisation as one draw at reset), ``servos`` (stepping the physics
through the Dynamixel profile) and ``table_scene`` (the desk and its cube).

May import: MuJoCo, NumPy, ``rx150_env.arm``, ``rx150_env.errors``, ``rx150_env.yaml_io``.
Never Gymnasium, a task, a policy or torch.
"""
