# PPO hyperparameters for wtim_gym/HillsideTraversal-v0, in rl_zoo3's format (top-level key = env id).
#   python -m agents.train --env wtim_gym/HillsideTraversal-v0 --config configs/ppo/hillside_traversal.yaml \
#       --seed 0 --vec-env batched --n-workers 2 --out runs/hill_ppo_s0 --eval-freq 100000 --eval-episodes 10
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/HillsideTraversal-v0 --gym-packages wtim_gym \
#       --conf-file configs/ppo/hillside_traversal.yaml --num-threads 1
# The env's own action (twist drive commands) with the terrain observation (9 x 9 heights and
# sinkage indices), no wrapper; SlopeTraversal-v1's hyperparameters: 8 envs x 256 steps = 2048 per
# update, 5 epochs of minibatches of 256, gamma 0.99, a learning rate decaying linearly to 0,
# observation + reward normalisation, a (64, 64) network. A first try with gamma 0.995, 512 steps
# and (128, 128) did worse (docs/benchmark.md, which has the results).
wtim_gym/HillsideTraversal-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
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
