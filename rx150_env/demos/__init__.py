"""Demonstrations: recorded episodes, by a scripted expert, a trained policy or a person.

``lerobot_dataset`` (LeRobot v3 datasets: ``FrameSpec``, how an env's observations become
LeRobot features, and ``DatasetWriter``, the one writer that collection, Minari conversion and
teleoperation write through, staged beside the target and renamed when complete),
``lerobot_env`` (the env in LeRobot's conventions, for ``lerobot_env_rx150``),
``lerobot_policy`` (a LeRobot checkpoint as a policy), ``teleop`` (``rx150 teleop``: keyboard
and gamepad teleoperation), ``comparison`` (``rx150 compare-demos``) and ``minari_datasets``
(``rx150 collect``: Minari datasets). LeRobot and Minari are imported only inside functions
(LeRobot lives in ``.venv-lerobot``).

May import every layer below the CLI but the mirror and the hardware: ``arm``, ``missions``,
``logs``, ``sim``, ``envs``, ``policies``, ``registration`` and ``rl`` (the episode loop
``rollout``, ``evaluation``'s normalised policies, ``training``'s run loading). ``rl`` never
imports it.
"""
