name: ppo_waypoints_residual
env_id: RX150WaypointsResidual-v0
env_kwargs:
  mission: random
  residual_scale: 0.01
n_envs: 16
vec_env: dummy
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
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.1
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
  n_episodes: 16
  n_envs: 4
checkpoint_freq: 500000
run_id: 1033ad3b25c24683bea0f74212816d06
