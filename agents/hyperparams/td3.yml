# TD3 hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# Tuning (the same method as ppo.yml: `python -m benchmarks.tune --env ID --algo td3`, seed 0,
# ranked on the training paths by completion, then RMS cross-track error; held-out paths only
# reported), 300k steps per candidate on one core each (2026-12-15, env of commit de211ad),
# training / held-out RMS e (completed share):
#   SlipSteerRover-v0: tight_obsnorm_300k (cross-track weight 4, VecNormalize on the
#     observations only) 0.151 (100%) / 0.145 (100%); tight_300k 0.159 (100%) / 0.164 (100%);
#     base_300k (the zoo's defaults below, with reward normalisation) 0.273 (100%) / 0.243.
#   ConventionalSteerRover-v0: base_300k 0.192 (100%) / 0.180 (100%); tight_obsnorm_300k
#     0.220 (100%) / 0.221 (100%): the untuned defaults win here.
#   SlipSteerRoverSlope-v0: tight_obsnorm_300k 0.229 (100%) / 0.184 (100%); base_300k
#     0.308 (100%) / 0.390 (80%).
#   ConventionalSteerRoverSlope-v0: tight_obsnorm_300k 0.217 (100%) / 0.200 (100%);
#     base_300k 0.414 (100%) / 0.398 (90%).
# (tight_300k only on the first id.)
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
