# RLlib PPO (new API stack) for wtim_gym/SlopeTraversal-v1:
# the hyperparameters of configs/ppo/slope_traversal_v1.yaml as RLlib spells them.
#   python -m agents.rllib_train --env wtim_gym/SlopeTraversal-v1 \
#       --config configs/rllib/ppo_slope_traversal_v1.yaml --seed 0 --out runs/rllib_slope_traversal_v1_s0
# Sections are PPOConfig methods called with these keyword arguments (docs/rllib.md). SB3's
# VecNormalize has no counterpart here (no observation filter, no reward scaling), and the
# learning rate is constant where SB3's decays linearly.
wtim_gym/SlopeTraversal-v1:
  env_config: {}                  # the env's keyword arguments (gymnasium.make), e.g. rover: husky
  total_timesteps: 500000
  checkpoint_every: 50            # iterations (about 100k env steps); 0: only checkpoint_final
  env_runners:
    num_env_runners: 2            # one per core of this 2-core machine; more on a cluster
    num_envs_per_env_runner: 4    # 8 envs in all, as the SB3 config
    rollout_fragment_length: auto
  training:
    train_batch_size_per_learner: 2048
    minibatch_size: 256
    num_epochs: 5
    lr: 3.0e-4
    gamma: 0.99
    lambda_: 0.95
    clip_param: 0.2
    vf_loss_coeff: 0.5
    entropy_coeff: 0.0
    grad_clip: 0.5
  rl_module:
    model_config:
      fcnet_hiddens: [64, 64]
      fcnet_activation: tanh
      vf_share_layers: false
