algorithm: residual_ppo
name: s0
env_id: RX150PickPlace-v0
env_kwargs:
  action_mode: cartesian
base: runs/dagger/dagger6_near_s0
seed: 0
total_timesteps: 576000
max_minutes: 45.0
torch_threads: 1
n_envs: 64
residual_scale:
- 0.5
- 0.5
- 0.5
- 0.5
- 2.0
gripper_residual: close_only
reward:
  reach: 0.25
  align: 0.0
  lift: 0.5
  place: 0.5
  success: 1.0
  final: 0.0
ppo:
  learning_rate: 0.0003
  n_steps: 150
  batch_size: 600
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.05
  use_sde: false
  sde_sample_freq: -1
policy:
  pi:
  - 64
  - 64
  vf:
  - 256
  - 256
  log_std_init: -2.0
  gripper_log_std: -1.0
eval:
  freq: 96000
  episodes: 100
  first_seed: 1500000
replay:
  fraction: 0.0
  first_seed: 100000
  episodes: 2000
run_id: s0-seed0-1798208634
