"""Learning and measuring: training configs, PPO and SAC + HER, runs, rollouts, evaluation.

``training`` (the one ``train()`` every run starts through: new, fine-tune, resume, off-policy)
over the PPO pieces ``ppo_config`` (the config's schema and validation), ``ppo_envs`` (the vec
envs), ``ppo_callbacks`` (evaluation, curriculum, checkpoints), ``ppo_model`` (the SB3 model:
new, fine-tuned, resumed), ``ppo_runs`` (a run folder: starting one, its latest save, loading
it) and ``ppo_learn`` (the loop); ``runs`` (safe run files), ``sb3_vec`` (the batched env as an
SB3 ``VecEnv``), ``rollout`` (the one episode loop every caller steps a policy through),
``evaluation`` (episode logs and their summary), ``comparison`` (``rx150 evaluate``), ``sweep``
(``rx150 sweep`` on Ray Tune; its grid ``sweep_grid``, its table ``sweep_table``),
``rllib_ppo`` (RLlib PPO on the registered ids), ``robustness`` (policies under
randomisation), ``offpolicy_config`` / ``offpolicy`` / ``offpolicy_training`` (TQC + HER with
demonstrations: the config; the demo-share replay buffer, LayerNorm critic, BC and the NumPy
actor archive; the BC + DAgger + RL recipe), ``sac_her`` (the SAC + HER recipe),
``scripted_scores`` (the scripted policies' reference figures), ``seeds`` (the training,
validation and test seed ranges) and ``report`` (plots, videos).
Every config is in the one grammar of ``rx150_env.errors``.

May import every layer below it (``arm``, ``missions``, ``logs``, ``sim``, ``envs``,
``policies``), Stable-Baselines3, torch and Ray (the ``ray`` extra, imported only inside the
functions that need it). Never the CLI, never ``rx150_env.demos`` (the datasets, LeRobot and
teleoperation, which sit above it).
"""
