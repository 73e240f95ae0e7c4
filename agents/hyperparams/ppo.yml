# PPO hyperparameters keyed by env id (rl-baselines3-zoo style).
#
# _base is the untuned starting point: the zoo's usual continuous-control values (tanh MLP,
# lin_3e-4, gae 0.95, 10 epochs), sized n_envs x n_steps = 4096 for the batched env.
# Tuning method, the same for every id: `python -m benchmarks.tune --env ID --algo ppo`
# trains named candidates that override _base (seed 0, train.py's evaluation), ranks them on
# the training paths (completion, then RMS cross-track error) and only reports the held-out
# paths; the winner's overrides are written below with its numbers (2-core CPU, 2026-12-14,
# env kernel of commit b1af147; the retrain with today's kernel is in the README).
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
  # tuned: tight_3M (3M steps, cross-track reward weight 4). Training-path RMS e: tight_3M
  # 0.044 m, wide_3M 0.049, wide_tight_3M 0.091, base_1M 0.145, base_3M 0.152; held-out
  # 0.041 m (linear feedforward 0.096, steady-state feedforward 0.031). smooth_3M (control-
  # rate weight 1), retrained after the control-rate fix: 0.062 m, base_3M beside it 0.089.
  <<: *ppo_base
  n_timesteps: 3000000
  env_kwargs:
    reward_weights: {cross_track: 4.0}
SlipSteerRoverSlope-v0:
  # tuned: tight_speeds_6M (6M steps, cross-track reward weight 4, a random target speed of
  # 0.2-2.5 m/s per episode in the observation), env of commit de211ad. Training-path RMS e
  # (random speeds): tight_speeds_6M 0.041 m, tighter_speeds_6M (weight 8) 0.046,
  # tight_speeds_3M 0.081, tight_speeds_12M 0.090, wide_tight_speeds_3M 0.235; held-out
  # 0.035 m, 80% completed (steady-state feedforward 0.162 m, 60%; PID 0.321 m, 70%).
  # Before the speed range (1 m/s only): tight_3M 0.054 m, wide_3M 0.119.
  <<: *ppo_base
  n_timesteps: 6000000
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
    target_speed_range: [0.2, 2.5]
ConventionalSteerRover-v0:
  # tuned: wide_smooth_3M (3M steps, 128x128 MLP, control-rate reward weight 1), the two
  # retrained side by side after the control-rate fix (before it the kernel weighted that
  # term by the control period): training-path RMS e wide_smooth_3M 0.113 m, wide_3M 0.149;
  # held-out 0.116 m at 15.0 J/m drive and 0.11 J/m sliding (wide_3M 0.203 m, 0.65 J/m;
  # pure pursuit 0.016 m, linear feedforward 0.024 m, PID 0.145 m). One seed each: wide_3M
  # ranged over 0.088-0.149 m in three seeds.
  <<: *ppo_base
  n_timesteps: 3000000
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0, ortho_init: true}
  env_kwargs:
    reward_weights: {control_rate: 1.0}
ConventionalSteerRoverSlope-v0:
  # tuned: wide_tight_3M (3M steps, 128x128 MLP, cross-track reward weight 4), with the env
  # kernel of commit a4f769e. Training-path RMS e: wide_tight_3M 0.038 m, tight_3M 0.073,
  # wide_3M 0.129; held-out 0.036 m at 19.3 J/m drive and 11.4 J/m sliding (pure pursuit
  # 0.025 m, steady-state feedforward 0.025 m, linear feedforward 0.032 m, PID 0.135 m).
  <<: *ppo_base
  n_timesteps: 3000000
  policy_kwargs: {net_arch: [128, 128], activation_fn: tanh, log_std_init: -1.0, ortho_init: true}
  env_kwargs:
    slope_deg_range: [0.0, 15.0]
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
