# PPO on RX150Reach-v0 with absolute joint targets: the recipe of agents/pretrained/ppo_reach
# (96.4 % mean over 3 seeds on the 512 held-out targets; the default is now ppo_reach.yaml, the
# relative-to-IK recipe). See rx150_env/rl/ppo_config.py for every field.
name: ppo_reach_absolute
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2     # damps the near-goal chatter of absolute joint targets
n_envs: 16
vec_env: dummy               # on 2 cores the policy update dominates; subprocs do not pay
total_timesteps: 4000000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch: [256, 256]
  activation_fn: tanh
  log_std_init: -1.0
  ortho_init: true
eval: {freq: 100000, n_episodes: 128, n_envs: 4}
checkpoint_freq: 1000000
