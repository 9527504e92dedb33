# PPO hyperparameters for wtim_gym/HillsideTraversal-v1 (the hillside at 2.5 Hz), in rl_zoo3's
# format (top-level key = env id).
#   python -m agents.train --env wtim_gym/HillsideTraversal-v1 --config configs/ppo/hillside_traversal_v1.yaml \
#       --seed 0 --vec-env batched --n-workers 2 --out runs/hill_v1_s0 --eval-freq 50000 --eval-episodes 20
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/HillsideTraversal-v1 --gym-packages wtim_gym \
#       --conf-file configs/ppo/hillside_traversal_v1.yaml --num-threads 1
# HillsideTraversal-v0's configuration (configs/ppo/hillside_traversal.yaml) on the 2.5 Hz task:
# the env's own action (twist drive commands) with the terrain observation, no wrapper; 8 envs x
# 256 steps = 2048 per update, 5 epochs of minibatches of 256, gamma 0.99 (a horizon of about
# 40 s at 2.5 Hz), a learning rate decaying linearly to 0, observation + reward normalisation, a
# (64, 64) network; 300k steps (120,000 s of driving, 9 min on 2 cores).
wtim_gym/HillsideTraversal-v1:
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_kwargs:
    observation: terrain
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-0.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
