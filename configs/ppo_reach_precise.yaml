# A fine-tune of the default Reach policy (configs/ppo_reach.yaml, shipped as ppo_reach_relative)
# toward the scripted baseline's precision: the same env, action (relative to the target's IK,
# max_delta 0.1 rad) and network, plus Reach's kernel reward term kernel_weight * exp(-d /
# kernel_scale) at a 1 mm scale. Below 5 mm the default reward is -d alone (0.001 a step per
# millimetre), so PPO stops improving near 0.9 mm; the kernel pays 0.37 at 1 mm and 0.90 at
# 0.1 mm. 1 M more steps at lr 1e-4 (linear), from the default run's weights and statistics:
#
#   rx150 train --config configs/ppo_reach_precise.yaml --init-from agents/pretrained/ppo_reach_relative --out runs
#
# Seed 0 (shipped as agents/pretrained/ppo_reach_precise): 512 validation targets (1,000,000..)
# median 0.089 mm against ppo_reach_relative's 0.89 mm (the baseline 0.086 mm); on the 512 test
# targets (6,000,000..) 100 % within 5 mm, median 0.092 mm (the baseline 0.085 mm); seeds 1 / 2
# of the fine-tune 0.086 / 0.077 mm (results/ppo_reach_precise/). docs/results.md,
# "Reach at the baseline's precision".
name: ppo_reach_precise
env_id: RX150Reach-v0
env_kwargs:
  target_azimuth: true
  target_joint: true
  action_mode: relative
  max_delta: 0.1
  kernel_weight: 1.0
  kernel_scale: 0.001
n_envs: 64
vec_env: batch
total_timesteps: 1000000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 1.0e-4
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
  net_arch: [256, 256]
  activation_fn: tanh
  log_std_init: -1.5
  ortho_init: true
eval: {freq: 200000, n_episodes: 128, n_envs: 4}
checkpoint_freq: 1000000
