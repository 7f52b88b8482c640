# PPO on Impedance2R-v0, in rl-baselines3-zoo's layout: one entry per key, merged in the order
# `default` < `<action mode>` < `<task>-<action mode>` (env_kwargs are merged key by key).
# Besides PPO's own arguments: policy, n_envs, normalize (VecNormalize: true or its arguments)
# and env_kwargs (of the training env; evaluation always scores the paper's window).
#
# Why these values (docs/rl.md has the measurements):
# - objective_window: episode, divergence_penalty: see sac.yml (the wall / window loopholes
#   and early termination by divergence).
# - normalize: as rl-zoo does for MuJoCo PPO; observations span 0.08 to 75 in std and per-step
#   rewards differ by ~3500x between action modes.
# - n_envs 16, n_steps 128: a 2048-step rollout (1.7 episodes) per update, as rl-zoo's
#   vectorised MuJoCo entries; batch 256 x 10 epochs = 80 gradient steps per update
#   on the 16-env native vector env (train_rl --num-envs 16); docs/rl.md's table gives the
#   training throughput this measured.
# - log_std_init -1 (std 0.37): with std 1 most actions saturate at the box edges, and gains
#   that jump across the box every 10 ms cost far more than the tuned ones.
default:
  policy: MlpPolicy
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  env_kwargs: {objective_window: episode, divergence_penalty: 100000.0}
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
gains: {}
offset: {}
torque: {}
