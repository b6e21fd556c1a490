name: wj_s0
env_id: RX150Waypoints-v0
env_kwargs:
  mission: random
  joint_reference: true
  action_mode: relative
  max_delta: 0.15
  reference_init: 0.5
  termination_error: 0.05
  termination_penalty: 10.0
  kernel_weight: 1.0
  kernel_scale: 0.002
eval_env_kwargs:
  reference_init: 0.0
  termination_error: 0.0
curriculum:
  start: 0.05
  end: 0.006
  fraction: 0.7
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
  learning_rate: 0.0003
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
  target_kl: null
policy_kwargs:
  net_arch:
  - 256
  - 256
  activation_fn: tanh
  log_std_init: -1.6
  ortho_init: true
eval:
  freq: 200000
  n_episodes: 16
  n_envs: 4
checkpoint_freq: 500000
run_id: 8de5a071884b4020bf02127eaf98f0ca
