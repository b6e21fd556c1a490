checkpoint_freq: 500000
curriculum:
  end: 0.006
  fraction: 0.3
  start: 0.05
env_id: RX150Waypoints-v0
env_kwargs:
  action_mode: relative
  joint_reference: true
  kernel_scale: 0.002
  kernel_weight: 1.0
  max_delta: 0.15
  mission: random
  reference_init: 0.5
  termination_error: 0.05
  termination_penalty: 10.0
eval:
  freq: 200000
  n_envs: 4
  n_episodes: 16
eval_env_kwargs:
  reference_init: 0.0
  termination_error: 0.0
n_envs: 64
name: wp_cur03
normalize:
  clip_obs: 10.0
  obs: true
  reward: true
policy_kwargs:
  activation_fn: tanh
  log_std_init: -1.6
  net_arch:
  - 256
  - 256
  ortho_init: true
ppo:
  batch_size: 1024
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.98
  learning_rate: 0.0003
  lr_schedule: linear
  max_grad_norm: 0.5
  n_epochs: 10
  n_steps: 64
  vf_coef: 0.5
seed: 0
torch_threads: 1
total_timesteps: 1000000
vec_env: batch
