# PPO on RX150Reach-v0 under the shipped domain randomisation (docs/randomization.md).
# Stage 2: fine-tuned further from stage 1 (configs/ppo_reach_randomized.yaml):
#   python agents/finetune_ppo.py --config configs/ppo_reach_randomized_stage2.yaml \
#       --init-from runs/ppo_reach_randomized
# (``rx150 train --config`` with this file trains the same setup from scratch.)
name: ppo_reach_randomized_stage2
env_id: RX150Reach-v0
env_kwargs:
  smoothness_weight: 0.2     # as the pretrained policy
  randomize: default
n_envs: 16
vec_env: dummy
total_timesteps: 150000
seed: 3
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0}
ppo:
  learning_rate: 3.0e-5      # stage 2: a tenth of the from-scratch rate, from stage 1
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
  log_std_init: -1.0         # ignored when fine-tuning: the loaded policy keeps its own
  ortho_init: true
eval: {freq: 50000, n_episodes: 64, n_envs: 4}
checkpoint_freq: 50000
