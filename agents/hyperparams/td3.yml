# TD3 hyperparameters keyed by env id (rl-baselines3-zoo style). Not tuned beyond the
# zoo's defaults for small continuous-control tasks; PPO is the project's reference agent.
SlipSteerRover-v0: &td3_default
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
SlipSteerRoverSlope-v0:
  <<: *td3_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
ConventionalSteerRover-v0:
  <<: *td3_default
ConventionalSteerRoverSlope-v0:
  <<: *td3_default
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
