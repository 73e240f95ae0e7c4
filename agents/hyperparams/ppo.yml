# PPO hyperparameters keyed by env id (rl-baselines3-zoo style).
# Tuning method: start from the zoo's usual continuous-control values (tanh 64x64 MLP,
# lin_3e-4, gae 0.95, 10 epochs), sized n_envs x n_steps = 4096 for the batched env, and judge a
# full default run by train.py's evaluation table. Two 1M-step runs so far (seed 0): the first
# exposed an uncapped progress reward (the agent drove 50% too fast), the second is the README's.
# The entries for the other ids reuse these values untuned.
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
