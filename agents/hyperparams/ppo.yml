# PPO hyperparameters keyed by env id (rl-baselines3-zoo style).
# Tuning: a small manual search on SlipSteerRover-v0 (1M steps, 3 seeds) over n_steps
# {256, 512}, learning rate {3e-4, lin_3e-4, 1e-3}, log_std_init {-1, -0.5}, n_envs {8, 16};
# the run folder's evaluation table is the score. See the README for the numbers.
SlipSteerRover-v0: &ppo_default
  n_envs: 16
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: true
  n_steps: 256
  batch_size: 512
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: lin_3e-4
  clip_range: 0.2
  max_grad_norm: 0.5
  vf_coef: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.0
    ortho_init: true
  env_kwargs: {}
SlipSteerRoverSlope-v0:
  <<: *ppo_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
ConventionalSteerRover-v0:
  <<: *ppo_default
ConventionalSteerRoverSlope-v0:
  <<: *ppo_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
