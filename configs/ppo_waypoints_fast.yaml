# PPO from scratch on RX150Waypoints-v0: the joint-space recipe of ppo_waypoints_joint.yaml with
# what the time-to-target profile says costs the wall clock cut down (issue 33 item 3): 128x128
# networks (the gradient epochs were 63 % of the learning time with 256x256) and 0.7 M steps,
# so the termination curriculum (5 cm -> 6 mm over the first 70 % of training) ends at 490k
# steps instead of 700k. benchmarks/bench_time_to_target.py --task waypoints races it against
# ppo_waypoints_joint.yaml to a mean RMS of 1 mm on validation missions. Measured (seed 0,
# docs/benchmarks.md "Time to target"): it does NOT reach 1 mm: 1.32 mm at its last step
# (700k, 213 s) while ppo_waypoints_joint.yaml reaches 0.97 mm at 650k (274 s) side by side;
# each step costs 0.72x but learns less. Kept as the bench's candidate to beat.
name: ppo_waypoints_fast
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
curriculum: {start: 0.05, end: 0.006, fraction: 0.7}
n_envs: 64
vec_env: batch
total_timesteps: 700000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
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
policy_kwargs:
  net_arch: [128, 128]
  activation_fn: tanh
  log_std_init: -1.6
  ortho_init: true
eval: {freq: 200000, n_episodes: 16, n_envs: 4}
checkpoint_freq: 500000
