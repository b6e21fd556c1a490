name: tqc_her_zoo_batch
algorithm: tqc
env_id: RX150PickPlace-v0
env_kwargs:
  action_mode: cartesian
seed: 0
total_timesteps: 1000000
max_minutes: 11.0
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
  gradient_steps: 1
  n_quantiles: 25
  top_quantiles_to_drop_per_net: 2
  n_critics: 2
  ent_coef: auto
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
net_arch:
- 512
- 512
- 512
critic_layer_norm: false
normalize_obs: false
grasp_yaw_features: false
demos:
  episodes: 0
  fraction: 0.0
bc:
  epochs: 0
  dagger_rounds: 0
  dagger_episodes: 50
  batch_size: 256
  learning_rate: 0.001
actor_warmup: 0
eval:
  freq: 10000
  n_episodes: 20
