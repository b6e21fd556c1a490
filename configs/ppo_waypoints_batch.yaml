# PPO from scratch on RX150Waypoints-v0 (random missions, no residual), long: 10 M steps on the
# batched env. configs/ppo_waypoints.yaml otherwise, with 64 worlds x 64 steps per rollout
# (the same 4096 samples per update as 16 x 256: the batch is faster with more worlds).
name: ppo_waypoints_batch
env_id: RX150Waypoints-v0
env_kwargs:
  mission: random
n_envs: 64
vec_env: batch
total_timesteps: 10000000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.98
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
eval: {freq: 500000, n_episodes: 16, n_envs: 4}
checkpoint_freq: 1000000
