# PPO hyperparameters for wtim_gym/SinkageEscapeInching-v0 (MER with an actuated wheelbase), in
# rl_zoo3's format. NOT TRAINED OR TUNED on this env: SinkageEscape-v0's settings with a longer
# horizon (gamma 0.995, 512-step rollouts) for episodes of up to 3600 steps, of which the inching
# gait needs ~1560. An env step costs ~10 ms (40 physics steps of MER at 1.25 ms: RTF ~5), so
# 2e5 steps take ~35 min with 2 envs on 2 cores. A starting point, not a baseline
# (docs/environments.md: the baselines of this env are heuristic).
#   python -m agents.train --env wtim_gym/SinkageEscapeInching-v0 \
#       --config configs/ppo/sinkage_escape_inching.yaml --seed 0 --out runs/inch_ppo
wtim_gym/SinkageEscapeInching-v0:
  n_envs: 2
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-0.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
