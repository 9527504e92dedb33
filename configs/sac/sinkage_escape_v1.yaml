# SAC hyperparameters for wtim_gym/SinkageEscape-v1, in rl_zoo3's format (top-level key = env id).
#   python -m agents.train --algo sac --env wtim_gym/SinkageEscape-v1 \
#       --config configs/sac/sinkage_escape_v1.yaml --seed 0 --out runs/sac_se_v1_s0
#   python -m rl_zoo3.train --algo sac --env wtim_gym/SinkageEscape-v1 --gym-packages wtim_gym \
#       --conf-file configs/sac/sinkage_escape_v1.yaml --num-threads 1
# The env's own action (twist drive commands), no wrapper. 4 envs; one gradient step per two
# vector steps (8 env steps): 630 env steps/s on one core here, against 380 with one per vector
# step. Observation normalisation only (SAC's entropy tuning sets its own reward scale).
wtim_gym/SinkageEscape-v1:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0)"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 2
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64])"
