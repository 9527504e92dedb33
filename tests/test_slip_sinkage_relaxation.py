"""The relaxed slip of Ding's slip-sinkage exponent (``Simulation(slip_sinkage_length=...)``).

With the instantaneous law n = n0 + n1 |s| (the core's, ``slip_sinkage_length = 0``), a MER
wheel starting to creep in SinkageEscape-v0's trap (rim 1 cm/s, the slip controller's floor)
softens its soil by ~10x within one 5 ms step: the total wheel load fell from 647 N (the weight,
651 N at Mars gravity) to 81 N on the first driving step and the rover sank from 28 to 90-130 mm
with ~1 cm of rim travel. Relaxing s (signed; the exponent takes its magnitude) over a travel
of ``slip_sinkage_length`` wheel radii keeps the load (and the sinkage) continuous.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import wtim_gym  # noqa: F401

MER_TRAP = dict(rover="mer", max_episode_steps=2400, trap_length=1.5, exit_grade=0.5,
                exit_margin=0.3, gravity=3.721)


def _first_steps(length: float, n: int = 40) -> tuple[np.ndarray, float, list[float]]:
    env = gym.make("wtim_gym/SinkageEscape-v0", slip_sinkage_length=length, **MER_TRAP)
    u = env.unwrapped
    env.reset(seed=0)
    sim = u.sim
    sim.set_wheel_commands(np.full(u.n_drive, 0.08))  # rad/s: rim 1 cm/s
    loads = []
    for _ in range(n):
        sim.step(1)
        loads.append(float(sim.snapshot().wheels().force[:, 2].sum()))
    weight = u.rover_cfg.mass * sim.gravity
    relaxed = sim._coupler.slip_sinkage()
    env.close()
    return np.array(loads), weight, relaxed


def test_instantaneous_law_collapses_the_load_at_creep():
    """The artefact the relaxation removes (documents the default, length 0)."""
    loads, weight, relaxed = _first_steps(0.0)
    assert loads.min() < 0.2 * weight
    assert relaxed == [0.0] * 6


def test_relaxed_law_keeps_the_load_at_creep():
    loads, weight, relaxed = _first_steps(1.0)
    assert loads.min() > 0.6 * weight
    assert all(abs(s) < 0.5 for s in relaxed)


def test_relaxed_slip_follows_a_spinning_wheel():
    """A Husky wheel spun at full speed in the trap: the relaxed slip approaches the kinematic
    slip within a few wheel radii of travel (lumped rigid-chassis path)."""
    env = gym.make("wtim_gym/SinkageEscape-v0", slip_sinkage_length=0.25)
    u = env.unwrapped
    env.reset(seed=0)
    u.sim.set_wheel_commands(np.full(u.n_drive, u._omega_max))
    u.sim.step(100)  # 0.5 s
    relaxed = np.array(u.sim._coupler.slip_sinkage())
    slip = u.sim.snapshot().slip
    env.close()
    assert np.all(relaxed > 0.0)
    assert np.all(np.abs(relaxed - slip) < 0.35)


def test_length_is_validated():
    env = gym.make("wtim_gym/SinkageEscape-v0", slip_sinkage_length=0.0)
    env.reset(seed=0)
    c = env.unwrapped.sim._coupler
    with pytest.raises(ValueError, match="slip-sinkage length"):
        c.set_slip_sinkage(-1.0)
    with pytest.raises(ValueError, match="slip-sinkage length"):
        c.set_slip_sinkage(float("nan"))
    c.set_slip_sinkage(0.5)
    c.set_slip_sinkage(0.0)
    assert c.slip_sinkage() == [0.0] * c.n
    env.close()
