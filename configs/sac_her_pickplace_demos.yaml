# SAC + HER on RX150PickPlace-v0 seeded with 200 scripted-expert episodes in the replay buffer
# (agents/train_sac_her.py, demos). Otherwise configs/sac_her_pickplace.yaml.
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
  episodes: 200          # scripted-expert episodes put in the replay buffer first
eval:
  freq: 10000            # env steps between evaluations
  n_episodes: 20         # held-out seeds from 3000000
