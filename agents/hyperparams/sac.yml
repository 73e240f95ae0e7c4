# SAC hyperparameters keyed by env id (rl-baselines3-zoo style). Not tuned beyond the
# zoo's defaults for small continuous-control tasks; PPO is the project's reference agent.
# Measured baseline (2026-12-14, 2-core CPU): `python train.py --algo sac` on
# SlipSteerRover-v0, 300k steps in 719 s: 60% of the held-out paths completed, RMS 0.29 m.
SlipSteerRover-v0: &sac_default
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
SlipSteerRoverSlope-v0:
  <<: *sac_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
ConventionalSteerRover-v0:
  <<: *sac_default
ConventionalSteerRoverSlope-v0:
  <<: *sac_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
