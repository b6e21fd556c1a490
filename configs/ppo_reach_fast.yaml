# The faster Reach recipe (issue 33): configs/ppo_reach.yaml's env and 64 batched worlds with
# a 16x smaller network (64x64 tanh, 256x256 there) updated 4x as often (rollouts of 16 steps
# per world and minibatches of 256, 64 and 1024 there; the same 10 epochs and learning rate).
# PPO's gradient epochs were 63 % of that config's learning time; the small net makes four
# times the updates cheaper than the big net's one, and they reach the target in fewer steps.
# benchmarks/bench_time_to_target.py races the two side by side (docs/benchmarks.md): 99 % of
# the validation targets in 0.50x the default's training wall clock and 0.375x its env steps.
# Not the default: after 1 M steps (11 min) its median final distance is 2.24 mm on 512
# validation targets, against the default's 0.89 mm.
name: ppo_reach_fast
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
  n_steps: 16
  batch_size: 256
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
policy_kwargs:
  net_arch: [64, 64]
  activation_fn: tanh
  log_std_init: -1.5
  ortho_init: true
eval: {freq: 200000, n_episodes: 128, n_envs: 4}
checkpoint_freq: 1000000
