name: reach_abs_tj_ft_s0
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2
  target_azimuth: true
  target_joint: true
eval_env_kwargs: {}
curriculum: null
n_envs: 64
vec_env: batch
total_timesteps: 1500000
seed: 0
torch_threads: 1
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
ppo:
  learning_rate: 0.00015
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
  target_kl: null
policy_kwargs:
  net_arch:
  - 256
  - 256
  activation_fn: tanh
  log_std_init: -1.5
  ortho_init: true
eval:
  freq: 250000
  n_episodes: 128
  n_envs: 4
checkpoint_freq: 500000
run_id: ee2e264ae09244e5b2d5c0f5f4201c7b
