# PPO hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# _base is the untuned starting point: the zoo's usual continuous-control values (tanh MLP,
# lin_3e-4, gae 0.95, 10 epochs), sized n_envs x n_steps = 4096 for the batched env. Each
# tuned entry overrides it with the candidate `python -m benchmarks.tune --env ID --algo ppo`
# ranked first on the training paths (completion, then RMS cross-track error; the held-out
# paths are only reported). The candidates and the evaluation of the shipped agents are on
# the training page of the documentation (docs/training.md).
_base: &ppo_base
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
SlipSteerRover-v0:
  # tuned: tight_3M (3M steps, cross-track reward weight 4), ranked first over the budget
  # (1M, 3M), the network width (64, 128) and the control-rate weight.
  <<: *ppo_base
  n_timesteps: 3000000
  env_kwargs:
    reward_weights: {cross_track: 4.0}
SlipSteerRoverSlope-v0:
  # tuned: tight_speeds_6M. Trained over the slopes, masses and speeds it is evaluated on:
  # a policy trained at 1 m/s only lost every case away from 1 m/s (its observation is
  # scaled by a target speed it never saw change), so the target speed is drawn per episode
  # and observed; 6M steps because 3M were not enough with the speed range, and 12M or a
  # cross-track weight of 8 did not rank higher.
  <<: *ppo_base
  n_timesteps: 6000000
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
    target_speed_range: [0.2, 2.5]
ConventionalSteerRover-v0:
  # tuned: wide_smooth_3M (128x128 network, control-rate weight 1): the control-rate term
  # is there because the untuned policy rode the wheels at the friction limit, with many
  # times the controllers' sliding energy for its precision.
  <<: *ppo_base
  n_timesteps: 3000000
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0, ortho_init: true}
  env_kwargs:
    reward_weights: {control_rate: 1.0}
ConventionalSteerRoverSlope-v0:
  # tuned: wide_tight_3M (128x128 network, cross-track weight 4), ranked above each change
  # alone, trained over random slopes of 0-15 degrees and masses.
  <<: *ppo_base
  n_timesteps: 3000000
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0, ortho_init: true}
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
