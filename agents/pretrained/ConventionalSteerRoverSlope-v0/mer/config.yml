env: ConventionalSteerRoverSlope-v0
algo: ppo
seed: 0
timesteps: 3000000
env_kwargs:
  slope_deg_range: &id001
  - 0.0
  - 15.0
  randomize: &id002
    mass: 0.2
  reward_weights: &id003
    cross_track: 4.0
  vehicle: mer
hyperparams:
  n_envs: 16
  n_timesteps: 3000000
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
    net_arch:
    - 128
    - 128
    activation_fn: tanh
    log_std_init: -1.0
    ortho_init: true
  env_kwargs:
    slope_deg_range: *id001
    randomize: *id002
    reward_weights: *id003
device: cpu
