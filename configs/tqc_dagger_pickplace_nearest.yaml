# The pick-and-place clone for residual RL (issue 33, docs/results.md "The expert's yaw
# branch"): BC on 200 episodes of the Cartesian expert with expert.yaw_branch: nearest (the
# grasp yaw nearest the wrist, so no label flips a quarter turn across the cube's diagonal),
# then 6 DAgger rounds of 200 clone episodes labelled by the same expert, 20 epochs a round.
# Clone only: the TQC stage never runs (max_minutes 0.1 has passed when cloning ends). The
# run's policy.npz is its best round on the validation seeds from 1,000,000 (eval); 10.3 min
# on the idle 2-core machine. rx150 train --config configs/tqc_dagger_pickplace_nearest.yaml
# writes runs/tqc_dagger_pickplace_nearest, the base of configs/residual_ppo_pickplace_nearest.yaml.
name: tqc_dagger_pickplace_nearest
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
