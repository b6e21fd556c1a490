# PPO on RX150Reach-v0 with absolute joint-position targets (the design card's action: [-1, 1]
# maps onto each servo's range, nothing added to it) that also observes the target's azimuth and
# the env's IK solution of the target (target_azimuth, target_joint: 11 entries). Against
# ppo_reach_absolute.yaml (4 M steps, 96.4 % mean over 3 seeds): the waist seam's wrong-way
# turns are gone (every miss within 13 mm), 64 batched worlds, log_std_init -1.5, 3 M steps.
# Seeds 0/1/2, 3.0 M steps each (49 min, 1,026 fps, three runs side by side on 2 cores): on the
# 512 test targets 99.4 / 99.6 / 98.4 % within 5 mm, 100 / 100 / 99.8 % within 10 mm, median
# 1.45-1.53 mm (results/ppo_reach_absolute_ik/, docs/results.md "Absolute targets, observing
# the IK solution"). No checkpoint was chosen: each figure is the run's last model.
name: ppo_reach_absolute_ik
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2     # damps the near-goal chatter of absolute joint targets
  target_azimuth: true
  target_joint: true
n_envs: 64
vec_env: batch
total_timesteps: 3000000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear        # annealed to 0 at 3 M: the last million steps refine precision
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
eval: {freq: 250000, n_episodes: 128, n_envs: 4}
checkpoint_freq: 1000000
