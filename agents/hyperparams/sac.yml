# SAC hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# Tuning (the same method as ppo.yml: `python -m benchmarks.tune --env ID --algo sac`, seed 0,
# ranked on the training paths by completion, then RMS cross-track error; held-out paths only
# reported), so far on SlipSteerRover-v0 only, 300k steps per candidate on one core each
# (2026-12-15, env of commit de211ad): tight_obsnorm_300k (cross-track weight 4, VecNormalize
# on the observations only) completed 100% of the training paths at 0.125 m RMS e; base_300k
# (the zoo's defaults below with reward normalisation) 100% at 0.280 m; tight_300k 70% at
# 0.199 m. Held out: tight_obsnorm_300k 100% at 0.140 m (PPO's tuned entry: 0.051 m).
# The other ids use the same values with their task settings: not tuned per id yet (one
# run each of these entries is in the README).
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
