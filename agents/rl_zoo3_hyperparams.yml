# PPO hyperparameters for the rx150_env tasks in RL Baselines3 Zoo's format (hyperparams/ppo.yml),
# mirroring configs/ppo_reach.yaml, configs/ppo_waypoints.yaml and
# configs/ppo_waypoints_residual.yaml (tests/test_training.py checks that they agree):
#
#   python -m rl_zoo3.train --algo ppo --env RX150Reach-v0 --gym-packages rx150_env \
#       --conf-file agents/rl_zoo3_hyperparams.yml
#
# env_kwargs in this file needs an rl_zoo3 that reads them from the hyperparameters (its docs,
# guide/config); with an older one pass them as e.g. --env-kwargs smoothness_weight:0.2.
#
# The config fields that are command-line options in the zoo, not hyperparameters, are:
#   seed: 0                                   --seed 0
#   vec_env: dummy                            --vec-env dummy  (Reach's config: batch, the
#                                             batched env the zoo does not build; same episodes)
#   eval: {freq, n_episodes, n_envs}          --eval-freq 200000 --eval-episodes 128
#                                             --n-eval-envs 4  (Reach; Waypoints: 200000, 16, 4)
#   checkpoint_freq                           --save-freq 1000000  (residual: 500000)
#   torch_threads: 1                          --num-threads 1  (and --device cpu)
# Like `rx150 train`, the zoo divides eval and save frequencies by n_envs and uses the agent's
# gamma for VecNormalize. Differences: the zoo's evaluation episodes are not the fixed held-out
# seeds of `rx150 train`; its Monitor wraps the env directly, so the Waypoints ids log
# is_success only (the score_* columns come from rx150_env.rl.training.EpisodeScoreInfo, which
# `rx150 train` puts inside its Monitor); and `rx150 evaluate` reads `rx150 train` run folders
# (model.zip, vecnormalize.pkl, config.yaml), not the zoo's logs/ layout.

RX150Reach-v0:
  env_kwargs:
    target_azimuth: true
    target_joint: true
    action_mode: relative
    max_delta: 0.1
  n_envs: 64
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[256, 256], vf=[256, 256]))"
  monitor_kwargs: "dict(info_keywords=('is_success', 'distance'))"

RX150Waypoints-v0:
  env_kwargs:
    mission: random
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[256, 256], vf=[256, 256]))"
  monitor_kwargs: "dict(info_keywords=('is_success',))"

RX150WaypointsResidual-v0:
  env_kwargs:
    mission: random
    residual_scale: 0.01
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.1
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, activation_fn=nn.Tanh,
                       net_arch=dict(pi=[256, 256], vf=[256, 256]))"
  monitor_kwargs: "dict(info_keywords=('is_success',))"
