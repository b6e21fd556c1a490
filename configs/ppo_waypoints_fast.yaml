# PPO from scratch on RX150Waypoints-v0: the joint-space recipe of ppo_waypoints_joint.yaml
# with one change, a wider initial policy noise (log_std_init -1.0 instead of -1.6: std 0.37
# instead of 0.20 of max_delta's 0.15 rad). The time-to-target races (issue 33 item 3,
# benchmarks/bench_time_to_target.py --task waypoints, docs/benchmarks.md "Time to target")
# found the tracking error falls with env steps whatever the curriculum's pace, and faster the
# more the policy explores: to a mean RMS of 1 mm on 8 validation missions it takes 300k steps
# here against 650k for ppo_waypoints_joint.yaml (log_std -2.5: 5.1 mm and -3.0: 7.4 mm at
# 750k). Raced side by side on a quiet machine: 0.48x today's training wall clock to 1 mm
# (0.45x / 0.51x, seeds 0 / 1). What it costs at the end: seed 0 after 1 M steps tracks 50
# validation missions at 0.60 mm RMS (ppo_waypoints_joint 0.53 mm), so it is not the default.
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
total_timesteps: 1000000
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
  net_arch: [256, 256]
  activation_fn: tanh
  log_std_init: -1.0         # ppo_waypoints_joint: -1.6; -2.5 and -3.0 learn far slower
  ortho_init: true
eval: {freq: 200000, n_episodes: 16, n_envs: 4}
checkpoint_freq: 500000
