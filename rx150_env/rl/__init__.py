"""Learning and measuring: training configs, PPO and SAC + HER, runs, rollouts, evaluation.

``training`` (validated configs, SB3 PPO / SAC + HER training and resuming), ``runs`` (safe run
folders), ``sb3_vec`` (the batched env as an SB3 ``VecEnv``), ``rollout`` (the one episode loop
every caller steps a policy through), ``evaluation`` (episode logs and their summary),
``comparison`` (``rx150 evaluate``), ``sweep`` (``rx150 sweep`` on Ray Tune), ``rllib_ppo``
(RLlib PPO on the registered ids), ``robustness`` (policies under randomisation), ``offpolicy``
(TQC + HER with demonstrations: config, demo-share replay buffer, LayerNorm critic, BC, the
NumPy actor archive), ``seeds`` (the training, validation and test seed ranges) and ``report``
(plots and videos).

May import every layer below it (``arm``, ``missions``, ``logs``, ``sim``, ``envs``,
``policies``), Stable-Baselines3, torch and Ray (the ``ray`` extra, imported only inside the
functions that need it). Never the CLI, never ``rx150_env.demos`` (the datasets, LeRobot and
teleoperation, which sit above it).
"""
