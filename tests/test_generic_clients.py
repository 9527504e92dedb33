"""Generic clients: a training script that only calls ``gym.make(id)``, as CleanRL's do.

Such a script never imports wtim_gym, so Gymnasium cannot know the plain id
``"wtim_gym/SinkageEscape-v0"`` (it raises ``NamespaceNotFound``: Gymnasium 1.x has no plugin
auto-import); the module-prefixed id ``"wtim_gym:wtim_gym/SinkageEscape-v0"`` imports the package
first and works everywhere, in spawned workers too. The loop below follows CleanRL's
``ppo_continuous_action.py`` (a vector of envs, RecordEpisodeStatistics, ClipAction, an actor-critic
MLP, GAE and one clipped-surrogate update), written for this test, in a fresh interpreter, so
that nothing of the test session (an import of wtim_gym) leaks into it. CI runs it on the newest
Gymnasium and on 0.29.1 (.ci/oldest.txt).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

ROOT = Path(__file__).resolve().parents[1]

_CLEANRL_STYLE = r'''
import json, sys
import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from torch.distributions.normal import Normal

torch.set_num_threads(1)
assert "wtim_gym" not in sys.modules
try:
    gym.make("wtim_gym/SinkageEscape-v0")
    plain = "made"
except gym.error.NamespaceNotFound:
    plain = "NamespaceNotFound"

ENV_ID, NUM_ENVS, NUM_STEPS, SEED = "wtim_gym:wtim_gym/SinkageEscape-v0", 2, 32, 1


def make_env(env_id, idx):
    def thunk():
        env = gym.make(env_id, max_episode_steps=20)
        env = gym.wrappers.FlattenObservation(env)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        env = gym.wrappers.ClipAction(env)
        return env
    return thunk


def layer_init(layer, std=np.sqrt(2), bias_const=0.0):
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    def __init__(self, envs):
        super().__init__()
        n_obs = int(np.prod(envs.single_observation_space.shape))
        n_act = int(np.prod(envs.single_action_space.shape))
        self.critic = nn.Sequential(layer_init(nn.Linear(n_obs, 64)), nn.Tanh(),
                                    layer_init(nn.Linear(64, 1), std=1.0))
        self.actor_mean = nn.Sequential(layer_init(nn.Linear(n_obs, 64)), nn.Tanh(),
                                        layer_init(nn.Linear(64, n_act), std=0.01))
        self.actor_logstd = nn.Parameter(torch.zeros(1, n_act))

    def get_value(self, x):
        return self.critic(x)

    def get_action_and_value(self, x, action=None):
        mean = self.actor_mean(x)
        probs = Normal(mean, torch.exp(self.actor_logstd.expand_as(mean)))
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


torch.manual_seed(SEED)
envs = gym.vector.SyncVectorEnv([make_env(ENV_ID, i) for i in range(NUM_ENVS)])
agent = Agent(envs)
optimizer = torch.optim.Adam(agent.parameters(), lr=3e-4, eps=1e-5)
obs_buf = torch.zeros((NUM_STEPS, NUM_ENVS) + envs.single_observation_space.shape)
act_buf = torch.zeros((NUM_STEPS, NUM_ENVS) + envs.single_action_space.shape)
logp_buf, rew_buf, done_buf, val_buf = (torch.zeros((NUM_STEPS, NUM_ENVS)) for _ in range(4))
next_obs, _ = envs.reset(seed=SEED)
next_obs, next_done = torch.Tensor(next_obs), torch.zeros(NUM_ENVS)
returns_seen = []
for step in range(NUM_STEPS):
    obs_buf[step], done_buf[step] = next_obs, next_done
    with torch.no_grad():
        action, logprob, _, value = agent.get_action_and_value(next_obs)
    val_buf[step], act_buf[step], logp_buf[step] = value.flatten(), action, logprob
    next_obs, reward, terminations, truncations, infos = envs.step(action.cpu().numpy())
    rew_buf[step] = torch.tensor(reward, dtype=torch.float32)
    next_obs = torch.Tensor(next_obs)
    next_done = torch.Tensor(np.logical_or(terminations, truncations).astype(np.float32))
    if "final_info" in infos:  # Gymnasium 0.29: the finished episodes' infos (else None)
        returns_seen += [float(np.ravel(info["episode"]["r"])[0]) for info in infos["final_info"]
                         if info and "episode" in info]
    elif "episode" in infos:  # Gymnasium 1.x: a dict of arrays with a mask
        returns_seen += [float(r) for r, m in zip(infos["episode"]["r"], infos["_episode"]) if m]
with torch.no_grad():  # GAE
    next_value = agent.get_value(next_obs).reshape(1, -1)
    adv = torch.zeros_like(rew_buf)
    last = 0
    for t in reversed(range(NUM_STEPS)):
        nonterminal = 1.0 - (next_done if t == NUM_STEPS - 1 else done_buf[t + 1])
        nv = next_value if t == NUM_STEPS - 1 else val_buf[t + 1]
        delta = rew_buf[t] + 0.99 * nv * nonterminal - val_buf[t]
        adv[t] = last = delta + 0.99 * 0.95 * nonterminal * last
    ret = adv + val_buf
b_obs = obs_buf.reshape((-1,) + envs.single_observation_space.shape)
b_act = act_buf.reshape((-1,) + envs.single_action_space.shape)
_, newlogp, entropy, newvalue = agent.get_action_and_value(b_obs, b_act)
ratio = (newlogp - logp_buf.reshape(-1)).exp()
b_adv = adv.reshape(-1)
b_adv = (b_adv - b_adv.mean()) / (b_adv.std() + 1e-8)
pg_loss = torch.max(-b_adv * ratio, -b_adv * torch.clamp(ratio, 0.8, 1.2)).mean()
v_loss = 0.5 * ((newvalue.view(-1) - ret.reshape(-1)) ** 2).mean()
loss = pg_loss - 0.0 * entropy.mean() + 0.5 * v_loss
optimizer.zero_grad()
loss.backward()
optimizer.step()
envs.close()
print(json.dumps({"plain": plain, "loss": float(loss), "returns": returns_seen,
                  "gymnasium": gym.__version__, "obs_dim": int(b_obs.shape[1])}))
'''


def test_a_cleanrl_style_loop_trains_on_the_module_prefixed_id():
    run = subprocess.run([sys.executable, "-c", _CLEANRL_STYLE], capture_output=True, text=True,
                         timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["plain"] == "NamespaceNotFound"  # the plain id needs `import wtim_gym` first
    assert out["loss"] == out["loss"] and abs(out["loss"]) < 1e6  # finite
    # 20-step episodes over 32 steps in 2 envs: at least two finished, their returns reported
    assert len(out["returns"]) >= 2 and all(r == r for r in out["returns"])
    assert out["obs_dim"] > 10
