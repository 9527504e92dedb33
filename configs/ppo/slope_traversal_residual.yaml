# Residual PPO for wtim_gym/SlopeTraversal-v0, rl_zoo3 format: PPO learns a correction
# a_env = clip(a_slip + 0.5 a, -1, 1) on top of the slip controller (agents/residual.py).
#   python -m agents.train --env wtim_gym/SlopeTraversal-v0 \
#       --config configs/ppo/slope_traversal_residual.yaml --seed 0 --out runs/rppo_slope_s0
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/SlopeTraversal-v0 --gym-packages wtim_gym \
#       --conf-file configs/ppo/slope_traversal_residual.yaml   (from the repository root)
# The policy starts at the controller's behaviour (output ~0: ortho_init's 0.01 last layer) with a
# small exploration noise (std e^-1 x 0.5 = 0.18 action units) so the climb is not lost early;
# gamma 0.995 for 20 Hz episodes of ~200 steps to the goal.
wtim_gym/SlopeTraversal-v0:
  n_envs: 2
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - agents.residual.ResidualActionWrapper:
        base: slip
        scale: 0.5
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
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
