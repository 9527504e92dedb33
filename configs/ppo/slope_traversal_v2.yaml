# PPO hyperparameters for wtim_gym/SlopeTraversal-v2 (the slope at 2.5 Hz, the progress floored
# at the goal radius), in rl_zoo3's format (top-level key = env id).
#   python -m agents.train --env wtim_gym/SlopeTraversal-v2 --config configs/ppo/slope_traversal_v2.yaml \
#       --seed 0 --vec-env batched --n-workers 2 --out runs/slope_v2_s0 --eval-freq 25000 --eval-episodes 20
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/SlopeTraversal-v2 --gym-packages wtim_gym \
#       --conf-file configs/ppo/slope_traversal_v2.yaml --num-threads 1
# SlopeTraversal-v1's configuration with two changes (docs/benchmark.md has the pilots):
# * gamma 1: undiscounted, the return of every arrival is a constant less its energy, so the
#   return ranks policies as the score (J/m) does; a discount below 1 pays an early arrival more
#   than the few per cent of energy a slower drive saves;
# * log_std_init -1.5 (a standard deviation of 0.22 instead of 0.61): under the wider noise the
#   turn command zigzags and full throttle, which the noise steers least, wins.
# 8 envs x 256 steps = 2048 per update, 5 epochs of minibatches of 256, a learning rate
# decaying linearly to 0, observation + reward normalisation, a (64, 64) network; 200k steps
# (80,000 s of driving, about 9 min on 2 cores).
wtim_gym/SlopeTraversal-v2:
  n_envs: 8
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 256
  n_epochs: 5
  gamma: 1.0
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
