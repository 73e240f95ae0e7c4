# SAC hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# Tuning (the same method as ppo.yml: `python -m benchmarks.tune --env ID --algo sac`, seed 0,
# ranked on the training paths by completion, then RMS cross-track error; held-out paths only
# reported), 300k steps per candidate on one core each (2026-12-15, env of commit de211ad),
# training / held-out RMS e (completed share):
#   SlipSteerRover-v0: tight_obsnorm_300k (cross-track weight 4, VecNormalize on the
#     observations only) 0.125 (100%) / 0.140 (100%); base_300k (the zoo's defaults below,
#     with reward normalisation) 0.280 (100%) / 0.319 (50%); tight_300k 0.199 (70%).
#   ConventionalSteerRover-v0: tight_obsnorm_300k 0.177 (100%) / 0.175 (100%); base_300k
#     0.255 (100%) / 0.273 (80%).
#   SlipSteerRoverSlope-v0: tight_obsnorm_300k 0.188 (100%) / 0.173 (100%); base_300k
#     0.412 (70%) / 0.346 (90%).
#   ConventionalSteerRoverSlope-v0: tight_obsnorm_300k 0.238 (100%) / 0.213 (100%);
#     base_300k 0.339 (90%) / 0.273 (100%).
# (tight_300k only on the first id: it lost there.)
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
