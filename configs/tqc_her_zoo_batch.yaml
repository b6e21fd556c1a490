# RL Zoo's FetchPickAndPlace / PandaPickAndPlace TQC + HER settings (batch 2048, three 512-wide
# layers, lr 1e-3, gamma 0.95, tau 0.05, 4 'future' goals, buffer 1e6; no demonstrations, no
# behaviour cloning), collecting from 64 batched worlds of RX150PickPlace-v0 in Cartesian mode
# (rx150 train or agents/train_tqc_her.py; keys and ranges: rx150_env.rl.offpolicy_config).
# RL Zoo runs one update per env step for about 1 M steps; utd_ratio trades updates for
# wall clock here (1/64: one gradient step per batched step of 64 worlds).
name: tqc_her_zoo_batch
algorithm: tqc
env_id: RX150PickPlace-v0
env_kwargs: {action_mode: cartesian}
seed: 0
total_timesteps: 1000000
max_minutes: 12
torch_threads: 1
vec_env: batch
n_envs: 64
physics_threads: 2
utd_ratio: 0.015625
tqc:
  learning_rate: 0.001
  buffer_size: 1000000
  batch_size: 2048
  gamma: 0.95
  tau: 0.05
  learning_starts: 10000
  train_freq: 1
  n_quantiles: 25
  top_quantiles_to_drop_per_net: 2
  n_critics: 2
  ent_coef: auto
her: {n_sampled_goal: 4, goal_selection_strategy: future}
net_arch: [512, 512, 512]
critic_layer_norm: false
normalize_obs: false
grasp_yaw_features: false
demos: {episodes: 0, fraction: 0.0}
bc: {epochs: 0}
actor_warmup: 0
eval: {freq: 10000, n_episodes: 20}
