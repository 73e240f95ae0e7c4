# TD3 hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# Tuned as ppo.yml (`python -m benchmarks.tune --env ID --algo td3`, ranked on the training
# paths), 300k steps per candidate. tight_obsnorm_300k (cross-track weight 4, VecNormalize on
# the observations and not on the rewards) ranked first on the ids that use it, over the
# zoo's defaults (rewards normalised too).
# On ConventionalSteerRover-v0 the zoo's defaults ranked first and are kept.
_base: &td3_base  # the untuned starting point of the tuning: the zoo's defaults
  n_envs: 4
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: true
  learning_rate: 1.0e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.1
  policy_kwargs:
    net_arch: [256, 256]
  env_kwargs: {}
SlipSteerRover-v0: &td3_default
  # tuned: tight_obsnorm_300k
  <<: *td3_base
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_weights: {cross_track: 4.0}
SlipSteerRoverSlope-v0:
  <<: *td3_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
ConventionalSteerRover-v0:
  # tuned: base_300k (the zoo's defaults)
  <<: *td3_base
ConventionalSteerRoverSlope-v0:
  <<: *td3_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
