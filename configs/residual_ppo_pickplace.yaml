# Residual PPO on the frozen BC + DAgger clone (agents/pretrained/bc_dagger_pickplace) for
# RX150PickPlace-v0 with Cartesian actions: action = clip(clone(obs) + residual_scale * r),
# the residual's last layer zero at the start (the untrained policy is the clone). Trained on
# 64 batched worlds (world i of seed s resets from s * 1000 + i) with the shaped reward of
# rx150_env.rl.residual.shaped_reward; every choice (the best evaluation) on the validation
# seeds 1,500,000-1,500,099 (eval.first_seed); the test figure on 6,500,000-6,500,199, once.
# docs/results.md, "Pick and place past imitation: residual PPO on the clone".
algorithm: residual_ppo
name: residual_ppo_pickplace
env_id: RX150PickPlace-v0
env_kwargs: {action_mode: cartesian}
base: agents/pretrained/bc_dagger_pickplace
seed: 0
total_timesteps: 768000
max_minutes: 62.0
torch_threads: 1
n_envs: 64
# dx, dy, dz, dyaw, gripper: the gripper channel is absolute (-1 closed, +1 open), so its
# residual spans the whole range; close_only keeps only its closing part: the clone's main
# failure is hovering over the cube without closing, and exploration noise that opens a
# closed gripper drops the cube.
residual_scale: [0.5, 0.5, 0.5, 0.5, 2.0]
gripper_residual: close_only
reward: {reach: 0.25, lift: 0.5, place: 0.5, success: 1.0}
ppo:
  learning_rate: 3.0e-4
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
# Small exploration of the moves (std 0.135 x 0.5 cm per step), more of the gripper (0.37).
policy: {pi: [64, 64], vf: [256, 256], log_std_init: -2.0, gripper_log_std: -1.0}
eval: {freq: 96000, episodes: 100, first_seed: 1500000}
