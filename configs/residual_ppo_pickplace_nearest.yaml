# Residual PPO (configs/residual_ppo_pickplace.yaml's recipe, route D) on the clone of
# configs/tqc_dagger_pickplace_nearest.yaml (issue 33; docs/results.md, "The expert's yaw
# branch": 99.5 / 100 / 99.0 % over seeds 0-2 on the test block). Every choice (the best
# evaluation) on the validation seeds 1,500,000-1,500,099; the test figure on
# 6,700,000-6,700,199, once. Seed 0 ships as agents/pretrained/residual_ppo_pickplace_nearest.
# python agents/train_residual_pickplace.py --config configs/residual_ppo_pickplace_nearest.yaml --seed 0 --out runs/residual_nearest_s0
algorithm: residual_ppo
name: residual_ppo_pickplace_nearest
env_id: RX150PickPlace-v0
env_kwargs:
  action_mode: cartesian
base: runs/tqc_dagger_pickplace_nearest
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
  lift: 0.5
  place: 0.5
  success: 1.0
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
