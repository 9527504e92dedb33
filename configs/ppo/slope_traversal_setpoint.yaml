# PPO over the slip controller's set-points for wtim_gym/SlopeTraversal-v0, rl_zoo3 format: every
# control step the agent chooses the slip target (0.1-0.45) and the cruise speed (0.5-1.0 x
# nominal) of agents.heuristics.SlipControlPolicy, which drives the wheels (agents/setpoint.py).
#   python -m agents.train --env wtim_gym/SlopeTraversal-v0 \
#       --config configs/ppo/slope_traversal_setpoint.yaml --seed 0 --out runs/sppo_slope_s0
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/SlopeTraversal-v0 --gym-packages wtim_gym \
#       --conf-file configs/ppo/slope_traversal_setpoint.yaml   (from the repository root)
# gamma 0.995 for 20 Hz episodes of ~200 steps to the goal; the energy weight of the training
# reward is 4x the default (among successful climbs the default reward differs by < 1 unit of
# ~13), the exploration small (log_std_init -1.5; variant "B" of docs/baselines.md, "A" had
# w_energy 2, log_std_init -0.5, 150k steps);
# with w_energy 5 and a cruise range down to 0.2 the agent learned to crawl and was stopped by
# the stuck rule (success 80 % -> 0 % in 30k steps), hence the narrower ranges: slip target
# 0.1-0.45, cruise 0.5-1.0 x nominal. Evaluation uses the default env.
wtim_gym/SlopeTraversal-v0:
  n_envs: 2
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - agents.setpoint.SetpointActionWrapper:
        slip_range: [0.1, 0.45]
        cruise_range: [0.5, 1.0]
  env_kwargs:
    reward: {w_progress: 1.0, w_energy: 4.0, w_success: 10.0, w_fail: 10.0}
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
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
