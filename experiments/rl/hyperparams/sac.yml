# SAC on Impedance2R-v0, in rl-baselines3-zoo's layout: one entry per key, merged in the order
# `default` < `<action mode>` < `<task>-<action mode>` (env_kwargs are merged key by key).
# Besides SAC's own arguments: policy, n_envs, normalize (VecNormalize: true or its arguments)
# and env_kwargs (of the training env; evaluation always scores the paper's window).
#
# Why these values (docs/rl.md has the measurements):
# - objective_window: episode. With the paper's window (first contact -> t_end) an agent that
#   never touches the wall scores 0, the best return, and one that touches late shortens the
#   window it pays for; scoring every step from t = 0 closes both loopholes.
# - divergence_penalty: a diverging episode ends early and stops paying; the penalty makes
#   that worse than any finished episode.
# - normalize: observations span 0.08 (x_d std) to 75 N (Fn std) and per-step rewards range
#   from ~0.02 (gains) to ~70 (torque, random actions) on one task: VecNormalize lets one set
#   of learning rates serve every task and action mode (the replay buffer keeps raw values).
# - net [64, 64]; n_envs 8 with train_freq 1 and gradient_steps 1: one gradient step per 8 env
#   steps (one per step of the 8-env vector env, train_rl --num-envs 8; docs/rl.md's
#   table gives the throughput); the buffer holds the whole run (300 000 >= the published
#   150 000 steps).
default:
  policy: MlpPolicy
  n_envs: 8
  normalize: {norm_obs: true, norm_reward: true, clip_obs: 10.0}
  env_kwargs: {objective_window: episode, divergence_penalty: 100000.0}
  learning_rate: 0.0003
  buffer_size: 300000
  learning_starts: 2400
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [64, 64]}
gains: {}
offset: {}
torque: {}
