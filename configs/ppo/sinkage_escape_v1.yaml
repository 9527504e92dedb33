# PPO hyperparameters for wtim_gym/SinkageEscape-v1, in rl_zoo3's format (top-level key = env id).
#   python -m agents.train --env wtim_gym/SinkageEscape-v1 --config configs/ppo/sinkage_escape_v1.yaml \
#       --seed 0 --out runs/ppo_se_v1_s0
#   python -m rl_zoo3.train --algo ppo --env wtim_gym/SinkageEscape-v1 --gym-packages wtim_gym \
#       --conf-file configs/ppo/sinkage_escape_v1.yaml --num-threads 1
# The env's own action (twist drive commands), no wrapper. 8 envs x 256 steps = 2048 per update,
# 5 epochs of minibatches of 256 (cheaper updates than SB3's 10 x 64), a learning rate decaying
# linearly to 0, observation + reward normalisation. docs/benchmark.md has the results.
# Faster on 2 cores, with the same 2048 samples per update (docs/benchmark.md, "Training throughput"):
#   add --n-envs 32 --hp n_steps=64 --vec-env batched --n-workers 2 --step-in-main --pin-workers
wtim_gym/SinkageEscape-v1:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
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
