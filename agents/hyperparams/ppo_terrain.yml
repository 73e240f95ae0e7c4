# PPO entries for the sloped ids on generated terrain (train.py --hyperparams
# agents/hyperparams/ppo_terrain.yml --env ID): the ppo.yml entries of the sloped ids, with
# the planes of slope_deg_range replaced by generated terrain whose maps each draw a mean
# slope of 0-15 degrees (mean_slope_range, radians) under the default roughness and
# craters, without a slope preview, as the benchmark's uneven-terrain family drives it.
# The five-seed evaluation is on the training page.
_base: &ppo_base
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
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -1.0
    ortho_init: true
  env_kwargs: &terrain_kwargs
    terrain_profile: {mean_slope_range: [0.0, 0.2618]}
    randomize: {mass: 0.2}
    reward_weights: {cross_track: 4.0}
ConventionalSteerRoverSlope-v0:
  # ppo.yml's wide_tight_3M on terrain
  <<: *ppo_base
SlipSteerRoverSlope-v0:
  # ppo.yml's tight_speeds_6M on terrain: the target speed drawn per episode and observed
  <<: *ppo_base
  n_timesteps: 6000000
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, log_std_init: -1.0, ortho_init: true}
  env_kwargs:
    <<: *terrain_kwargs
    target_speed_range: [0.2, 2.5]
