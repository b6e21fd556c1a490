name: dagger6_near_s0
algorithm: tqc
env_id: RX150PickPlace-v0
env_kwargs:
  action_mode: cartesian
seed: 0
total_timesteps: 1
max_minutes: 0.1
torch_threads: 1
vec_env: dummy
n_envs: 1
physics_threads: null
utd_ratio: null
tqc:
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.95
  tau: 0.05
  learning_starts: 1000
  train_freq: 2
  gradient_steps: 1
  n_quantiles: 25
  top_quantiles_to_drop_per_net: 2
  n_critics: 2
  ent_coef: auto_0.01
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
net_arch:
- 256
- 256
- 256
critic_layer_norm: true
normalize_obs: true
grasp_yaw_features: true
demos:
  episodes: 200
  fraction: 0.5
bc:
  epochs: 20
  dagger_rounds: 6
  dagger_episodes: 200
  batch_size: 256
  learning_rate: 0.001
actor_warmup: 2000
eval:
  freq: 5000
  n_episodes: 100
expert:
  yaw_branch: nearest
