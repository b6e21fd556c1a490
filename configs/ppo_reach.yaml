# PPO on RX150Reach-v0 (nominal arm) with an action relative to the target's IK solution:
# target_joint observes the env's IK of the target (and it minus the joints), action_mode:
# relative commands q_target + action * max_delta (0.1 rad), so a zero action drives the servos
# to the IK solution and the policy learns the correction (gravity droop, settling): no
# limit cycle behind the base, where absolute actions must learn the waist's wrap-around.
# The default Reach config since issue 21 (the absolute-target recipe: ppo_reach_absolute.yaml).
# Seed 0, 1.0 M steps (27.5 min, 608 fps on 2 shared cores): 100 % of the 512 held-out targets
# within 5 mm, median 0.91 mm (agents/pretrained/ppo_reach_relative).
name: ppo_reach
env_id: RX150Reach-v0
env_kwargs:
  target_azimuth: true
  target_joint: true
  action_mode: relative
  max_delta: 0.1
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
