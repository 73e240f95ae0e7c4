env: SlipSteerRover-v0
algo: ppo
seed: 0
timesteps: 3000000
env_kwargs:
  reward_weights: &id001
    cross_track: 4.0
  vehicle: lrv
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
    - 64
    - 64
    activation_fn: tanh
    log_std_init: -1.0
    ortho_init: true
  env_kwargs:
    reward_weights: *id001
device: cpu
