# SAC hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# Tuned as ppo.yml (`python -m benchmarks.tune --env ID --algo sac`, ranked on the training
# paths), 300k steps per candidate. tight_obsnorm_300k (cross-track weight 4, VecNormalize on
# the observations and not on the rewards) ranked first on the ids that use it, over the
# zoo's defaults (rewards normalised too).
_base: &sac_base  # the untuned starting point of the tuning: the zoo's defaults
  n_envs: 4
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: true
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
  env_kwargs: {}
SlipSteerRover-v0: &sac_default
  # tuned: tight_obsnorm_300k
  <<: *sac_base
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_weights: {cross_track: 4.0}
SlipSteerRoverSlope-v0:
  <<: *sac_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
ConventionalSteerRover-v0:
  <<: *sac_default
ConventionalSteerRoverSlope-v0:
  <<: *sac_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
