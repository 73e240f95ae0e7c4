# A residual PPO entry over lqr whose reward shapes the cross-track error alone (train.py
# --hyperparams agents/hyperparams/ppo_residual_tracking.yml --env SlipSteerRover-v0): the
# ppo.yml entry of SlipSteerRover-v0 (cross-track weight 4) for 1M steps, as the residual
# runs of the training page, with the heading, speed, control-effort and control-rate
# weights set to 0, so that besides progress along the path the only thing the reward
# prices is what the benchmark measures. It tests the training page's guess that the other
# terms are why the residual at the scale 0.25 loses precision against lqr; the five-seed
# evaluation is on the training page.
SlipSteerRover-v0:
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
  residual: {controller: lqr, scale: 0.25}
  env_kwargs:
    reward_weights:
      cross_track: 4.0
      heading: 0.0
      speed: 0.0
      control_effort: 0.0
      control_rate: 0.0
