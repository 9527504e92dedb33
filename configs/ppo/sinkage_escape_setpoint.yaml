# PPO over the slip controller's set-points for wtim_gym/SinkageEscape-v0, rl_zoo3 format: every
# control step the agent chooses the slip target (0.05-0.5) and the cruise speed (0.2-1.0 x
# nominal) of agents.heuristics.SlipControlPolicy, which drives the wheels (agents/setpoint.py).
#   python -m agents.train --env wtim_gym/SinkageEscape-v0 \
#       --config configs/ppo/sinkage_escape_setpoint.yaml --seed 0 --out runs/sppo_sinkage_s0
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/SinkageEscape-v0 --gym-packages wtim_gym \
#       --conf-file configs/ppo/sinkage_escape_setpoint.yaml   (from the repository root)
# gamma 0.995 for 20 Hz episodes of up to 600 steps; the energy weight of the training reward is
# raised (w_energy 3: among successful escapes the default reward differs by < 1 unit of ~43, so
# the gradient must see energy) and the exploration is small (log_std_init -1.5: std 0.22 of the
# set-point range); evaluation uses the default env. This is variant "B" of docs/baselines.md.
# On the recalibrated trap (0c14794: the slip controller needs ~25 of the 30 s) w_energy 10, the
# weight of the first trap, made PPO creep: 0 % escapes at 200 k steps on seeds 0 and 1 (made
# good 2.6 of 3.5 m). Variant "A" (w_energy 5, log_std_init -0.5, 150k steps) was trained on the
# first trap only. Retrained unchanged on the converged physics of 4cb087a (30 s episodes again):
# 100 % escapes at 188-190 J/m on seeds 2000..2099 (docs/baselines.md).
wtim_gym/SinkageEscape-v0:
  n_envs: 2
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_wrapper:
    - agents.setpoint.SetpointActionWrapper:
        slip_range: [0.05, 0.5]
        cruise_range: [0.2, 1.0]
  env_kwargs:
    reward: {w_progress: 10.0, w_energy: 3.0, w_success: 10.0, w_tip: 10.0}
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
