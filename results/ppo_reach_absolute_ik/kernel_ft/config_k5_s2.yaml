name: reach_abs_k5_s2
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2
  target_azimuth: true
  target_joint: true
  kernel_weight: 1.0
  kernel_scale: 0.005
n_envs: 64
vec_env: batch
total_timesteps: 1000000
seed: 2
torch_threads: 1
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
ppo:
  learning_rate: 3.0e-05
  lr_schedule: linear
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch:
  - 256
  - 256
  activation_fn: tanh
  log_std_init: -1.5
  ortho_init: true
eval:
  freq: 200000
  n_episodes: 128
  n_envs: 4
checkpoint_freq: 500000
