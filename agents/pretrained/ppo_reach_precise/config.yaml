name: reach_rel_kernel_ft
env_id: RX150Reach-v0
env_kwargs:
  target_azimuth: true
  target_joint: true
  action_mode: relative
  max_delta: 0.1
  kernel_weight: 1.0
  kernel_scale: 0.001
eval_env_kwargs: {}
curriculum: null
n_envs: 64
vec_env: batch
total_timesteps: 1000000
seed: 0
torch_threads: 1
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
ppo:
  learning_rate: 0.0001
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
  freq: 200000
  n_episodes: 128
  n_envs: 4
checkpoint_freq: 1000000
run_id: 0bf12152f1b843edb0dc277ab0121b1e
