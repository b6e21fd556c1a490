# PPO on RX150Reach-v0, batched, observing the target azimuth (target_azimuth: true): the
# configs/ppo_reach_batch.yaml setup otherwise unchanged (rx150 train --config THIS).
name: ppo_reach_azimuth
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2     # damps the near-goal chatter of absolute joint targets
  target_azimuth: true       # observe the target azimuth: no waist seam to learn (issue 15)
n_envs: 16
vec_env: batch               # all 16 worlds in one process on mujoco.batch (rx150_env.vector)
total_timesteps: 4000000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  n_steps: 128
  batch_size: 512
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
  log_std_init: -1.0
  ortho_init: true
eval: {freq: 100000, n_episodes: 128, n_envs: 4}
checkpoint_freq: 1000000
