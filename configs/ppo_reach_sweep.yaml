# A small-budget PPO Reach for sweeps on a shared 2-core machine: configs/ppo_reach_batch.yaml
# at 80k steps (a fiftieth of its budget), evaluated and checkpointed every 40k steps.
# results/sweep_ppo_reach_lr/: rx150 sweep configs/ppo_reach_sweep.yaml
#   --set ppo.learning_rate=3e-4,1e-3 --seeds 0,1,2 --episodes 64 --max-concurrent 2
name: ppo_reach_sweep
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2
n_envs: 16
vec_env: batch
total_timesteps: 80000
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-4
  lr_schedule: linear
  n_steps: 128
  batch_size: 512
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
  log_std_init: -1.0
  ortho_init: true
eval: {freq: 40000, n_episodes: 32, n_envs: 4}
checkpoint_freq: 40000
