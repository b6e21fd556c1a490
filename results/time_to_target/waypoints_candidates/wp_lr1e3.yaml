# A candidate 'after' recipe of benchmarks/bench_time_to_target.py --task waypoints (issue 33 item 3):
# configs/ppo_waypoints_joint.yaml with the changes named below; its race is results/time_to_target/waypoints_lr1e3.json.
# Neither candidate halved the time to 1 mm (docs/benchmarks.md). The comments below are the joint recipe's.
# PPO from scratch on RX150Waypoints-v0 (random missions) with the joint-space recipe: the
# observation adds the env's own IK of the reference (joint_reference), the action is a
# correction of up to max_delta = 0.15 rad around that IK reference (action_mode: relative; a
# zero action holds the reference, no controller's output is involved), half the episodes
# start at a random point along the mission on the reference (reference_init), an episode ends
# early when the tracking error exceeds termination_error, which the curriculum lowers from
# 5 cm to 6 mm over the first 70 % of training, and a kernel exp(-d / 2 mm) gives the reward a
# slope at the millimetre scale. Evaluation runs without RSI and without early termination.
# Seed 0, 1.0 M steps (29 min, 568 fps on 2 shared cores): 50 held-out random missions 0.53 mm
# RMS, 100 % of waypoints; seed mission 0.64 mm (agents/pretrained/ppo_waypoints_joint).
name: wp_lr1e3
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
  learning_rate: 1.0e-3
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
  log_std_init: -1.6
  ortho_init: true
eval: {freq: 200000, n_episodes: 16, n_envs: 4}
checkpoint_freq: 500000
