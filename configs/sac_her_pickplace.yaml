# SAC + HER on RX150PickPlace-v0 (agents/train_sac_her.py). Hyperparameters after RL Zoo's
# FetchPickAndPlace / panda-gym entries (gamma 0.95, lr 1e-3, tau 0.05, 'future' goals x4),
# with smaller networks and batches for a 2-core CPU.
env_id: RX150PickPlace-v0
env_kwargs: {}
seed: 0
total_timesteps: 1000000
max_minutes: 600          # wall-clock stop (the run saves what it has)
sac:
  learning_rate: 0.001
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.95
  tau: 0.05
  learning_starts: 1000
  train_freq: 1
  gradient_steps: 1
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
net_arch: [256, 256, 256]
demos:
  episodes: 0            # scripted-expert episodes put in the replay buffer first
eval:
  freq: 10000            # env steps between evaluations
  n_episodes: 20         # held-out seeds from 3000000
