default:
  policy: MlpPolicy
  n_envs: 8
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  env_kwargs:
    objective_window: episode
    divergence_penalty: 100000.0
  learning_rate: 0.0003
  buffer_size: 300000
  learning_starts: 2400
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
gains: {}
offset: {}
torque: {}
realistic-offset:
  env_kwargs:
    fixed_gains:
    - 10.0
    - 184.29816906297947
    - 428.2717046756515
