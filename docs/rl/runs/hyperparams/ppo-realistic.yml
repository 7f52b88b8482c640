default:
  policy: MlpPolicy
  n_envs: 16
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  env_kwargs:
    objective_window: episode
    divergence_penalty: 100000.0
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
gains: {}
offset: {}
torque: {}
realistic-offset:
  env_kwargs:
    fixed_gains:
    - 10.0
    - 184.29816906297947
    - 428.2717046756515
